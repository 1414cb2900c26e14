"""Paired comparison of two learners over the same trials (docs/perturbations.md).

Small pure functions, written here rather than taken from the rliable package: rliable's
estimators (Agarwal et al. 2021) are a few lines each, and the package pulls in arch and
its own plotting stack for what the sweep report needs of it. The definitions follow rliable:

- stratified bootstrap: resample the runs of each task (stratum) with replacement,
  separately per task, and recompute the statistic; a percentile interval;
- interquartile mean (IQM): the mean of the middle 50 % of all scores (``trim_mean(x, 0.25)``);
- probability of improvement P(X > Y): per task, the Mann-Whitney probability that a run of X
  scores above a run of Y (ties count one half), averaged over tasks.

McNemar's test on paired binary outcomes uses scipy.stats (exact binomial and chi-square with
continuity correction).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Mapping, Sequence

import numpy as np
from scipy import stats

DEFAULT_SEED = 20160330
N_RESAMPLES = 2000
LEVEL = 0.95


@dataclass(frozen=True)
class Interval:
    estimate: float
    lo: float
    hi: float
    n: int  # runs over all strata


@dataclass(frozen=True)
class McNemar:
    a_only: int  # pairs where the first learner succeeded and the second did not
    b_only: int
    both: int
    neither: int
    chi2: float  # with continuity correction; nan when there are no discordant pairs
    p_chi2: float
    p_exact: float  # two-sided binomial test of a_only against b_only at 1/2

    @property
    def n(self) -> int:
        return self.a_only + self.b_only + self.both + self.neither


def _strata(x: Mapping | Sequence) -> list[np.ndarray]:
    vals = x.values() if isinstance(x, Mapping) else x
    return [np.asarray(v, float) for v in vals]


def stratified_bootstrap(strata: Mapping | Sequence, statistic: Callable[[list[np.ndarray]], float],
                         n_resamples: int = N_RESAMPLES, level: float = LEVEL, seed: int = DEFAULT_SEED) -> Interval:
    """Percentile interval of ``statistic(strata)``, resampling each stratum's runs on its own."""
    s = [v for v in _strata(strata) if len(v)]
    est = float(statistic(s))
    rng = np.random.default_rng(seed)
    idx = [rng.integers(0, len(v), (n_resamples, len(v))) for v in s]  # vectorised draws, one block per stratum
    boot = np.array([statistic([v[i[r]] for v, i in zip(s, idx)]) for r in range(n_resamples)])
    a = (1 - level) / 2
    lo, hi = np.quantile(boot, [a, 1 - a]) if len(s) else (np.nan, np.nan)
    return Interval(est, float(lo), float(hi), int(sum(len(v) for v in s)))


def pooled_mean(strata: list[np.ndarray]) -> float:
    x = np.concatenate(strata) if strata else np.array([])
    return float(x.mean()) if len(x) else float("nan")


def iqm(x) -> float:
    """Interquartile mean: the mean of the middle half of the scores."""
    x = np.asarray(x, float).ravel()
    return float(stats.trim_mean(x, 0.25)) if len(x) else float("nan")


def iqm_of_strata(strata: list[np.ndarray]) -> float:
    return iqm(np.concatenate(strata)) if strata else float("nan")


def prob_greater(x, y) -> float:
    """P(X > Y) + P(X = Y) / 2 for one run of x against one of y (the Mann-Whitney U / (n m))."""
    x, y = np.asarray(x, float).ravel(), np.asarray(y, float).ravel()
    if not len(x) or not len(y):
        return float("nan")
    d = x[:, None] - y[None, :]
    return float(((d > 0).sum() + 0.5 * (d == 0).sum()) / d.size)


def probability_of_improvement(x: Mapping, y: Mapping, n_resamples: int = N_RESAMPLES, level: float = LEVEL,
                               seed: int = DEFAULT_SEED) -> Interval:
    """rliable's P(X > Y): the per-task ``prob_greater`` averaged over the tasks both have, with a
    stratified bootstrap interval (each task's runs of x and of y resampled on their own)."""
    tasks = [t for t in x if t in y and len(x[t]) and len(y[t])]
    xs = [np.asarray(x[t], float) for t in tasks]
    ys = [np.asarray(y[t], float) for t in tasks]
    k = len(tasks)
    est = float(np.mean([prob_greater(a, b) for a, b in zip(xs, ys)])) if k else float("nan")

    def stat(s):
        return float(np.mean([prob_greater(s[i], s[k + i]) for i in range(k)]))

    if not k:
        return Interval(est, float("nan"), float("nan"), 0)
    ci = stratified_bootstrap(xs + ys, stat, n_resamples, level, seed)
    return Interval(est, ci.lo, ci.hi, ci.n)


def mcnemar(a, b) -> McNemar:
    """McNemar's test on paired binary outcomes ``a[i]``, ``b[i]`` (True: success)."""
    a, b = np.asarray(a, bool), np.asarray(b, bool)
    if a.shape != b.shape:
        raise ValueError(f"mcnemar: paired outcomes need equal lengths, got {a.shape} and {b.shape}")
    n10, n01 = int((a & ~b).sum()), int((~a & b).sum())
    n11, n00 = int((a & b).sum()), int((~a & ~b).sum())
    m = n10 + n01
    if m == 0:
        return McNemar(n10, n01, n11, n00, float("nan"), 1.0, 1.0)
    chi2 = (abs(n10 - n01) - 1) ** 2 / m
    return McNemar(n10, n01, n11, n00, float(chi2), float(stats.chi2.sf(chi2, 1)),
                   float(stats.binomtest(n10, m, 0.5).pvalue))


# ------------------------------------------------------------------ seeds as clusters (issue 30)
@dataclass(frozen=True)
class MantelHaenszel:
    strata: int
    statistic: float  # the continuity-corrected Cochran-Mantel-Haenszel χ² (1 df)
    p: float
    odds_ratio: float  # the Mantel-Haenszel common odds ratio (a's odds of success over b's)


def mantel_haenszel(tables: Sequence[tuple[int, int, int, int]]) -> MantelHaenszel:
    """Cochran-Mantel-Haenszel test over strata (seeds): each stratum's 2 × 2 table is
    (a successes, a failures, b successes, b failures). A stratum with one margin empty carries
    no information and is left out; none left gives p = 1."""
    num = var = orn = ord_ = 0.0
    k = 0
    for a1, a0, b1, b0 in tables:
        r1, r2, c1, c2 = a1 + a0, b1 + b0, a1 + b1, a0 + b0
        n = r1 + r2
        if n < 2 or 0 in (r1, r2, c1, c2):
            continue
        k += 1
        num += a1 - r1 * c1 / n
        var += r1 * r2 * c1 * c2 / (n * n * (n - 1))
        orn += a1 * b0 / n
        ord_ += a0 * b1 / n
    if not k or var == 0:
        return MantelHaenszel(k, float("nan"), 1.0, float("nan"))
    x2 = max(abs(num) - 0.5, 0.0) ** 2 / var
    return MantelHaenszel(k, float(x2), float(stats.chi2.sf(x2, 1)), float(orn / ord_) if ord_ else float("inf"))


def cluster_difference(a: Mapping, b: Mapping, level: float = LEVEL, n_resamples: int = N_RESAMPLES,
                       seed: int = DEFAULT_SEED, name: str = "difference") -> Interval:
    """Pooled success rate of a minus that of b, clusters (seeds, the keys both have) resampled
    with replacement; each value a 0/1 array of the cluster's runs. Percentile interval; an
    explicit Generator from psl_repro/seeding.py."""
    from psl_repro.seeding import bootstrap_rng

    keys = [k for k in a if k in b and len(a[k]) and len(b[k])]
    if not keys:
        return Interval(float("nan"), float("nan"), float("nan"), 0)
    ka = np.array([np.sum(a[k]) for k in keys], float)
    na = np.array([len(a[k]) for k in keys], float)
    kb = np.array([np.sum(b[k]) for k in keys], float)
    nb = np.array([len(b[k]) for k in keys], float)
    est = float(ka.sum() / na.sum() - kb.sum() / nb.sum())
    if len(keys) < 2:
        return Interval(est, float("nan"), float("nan"), int(na.sum()))
    idx = bootstrap_rng(seed, name).integers(0, len(keys), (n_resamples, len(keys)))
    boot = ka[idx].sum(1) / na[idx].sum(1) - kb[idx].sum(1) / nb[idx].sum(1)
    q = (1 - level) / 2
    lo, hi = np.quantile(boot, [q, 1 - q])
    return Interval(est, float(lo), float(hi), int(na.sum()))


def cluster_rate(a: Mapping, level: float = LEVEL, n_resamples: int = N_RESAMPLES, seed: int = DEFAULT_SEED,
                 name: str = "rate") -> Interval:
    """Pooled success rate of ``a`` (cluster -> 0/1 runs) with a cluster-bootstrap interval."""
    return _cluster_rate(a, level, n_resamples, seed, name)


def _cluster_rate(a, level, n_resamples, seed, name) -> Interval:
    from psl_repro.seeding import bootstrap_rng

    keys = [k for k in a if len(a[k])]
    if not keys:
        return Interval(float("nan"), float("nan"), float("nan"), 0)
    k_ = np.array([np.sum(a[k]) for k in keys], float)
    n_ = np.array([len(a[k]) for k in keys], float)
    est = float(k_.sum() / n_.sum())
    if len(keys) < 2:
        return Interval(est, float("nan"), float("nan"), int(n_.sum()))
    idx = bootstrap_rng(seed, name).integers(0, len(keys), (n_resamples, len(keys)))
    boot = k_[idx].sum(1) / n_[idx].sum(1)
    q = (1 - level) / 2
    lo, hi = np.quantile(boot, [q, 1 - q])
    return Interval(est, float(lo), float(hi), int(n_.sum()))


def holm(p) -> np.ndarray:
    """Holm's step-down adjustment over a study's levels (analysis.metrics.holm)."""
    from analysis.metrics import holm as _holm

    return _holm(p)
