"""Pure functions over DataFrames and arrays: rates with bootstrap intervals, t-tests, room
exits, percept similarity. No I/O here; every function is tested against hand-computed values.
"""

from __future__ import annotations

import functools
import warnings

import numpy as np
import pandas as pd

from psl_repro.outcomes import Outcome
from psl_repro.trials.goals import best_membership, first_dwell  # noqa: F401 (the classifier's rules, shared)

OUTCOMES = (Outcome.CORRECT, Outcome.WRONG_GOAL, Outcome.FAILED)
MODES = ("overt", "covert")
DEFAULT_SEED = 20160330  # the paper's publication date: any fixed seed would do
N_RESAMPLES = 2000
LEVEL = 0.95


# ------------------------------------------------------------------ rates
def proportion_ci(x, seed: int = DEFAULT_SEED, level: float = LEVEL, n_resamples: int = N_RESAMPLES) -> tuple[float, float]:
    """Percentile bootstrap interval of the mean of 0/1 data (scipy.stats.bootstrap, seeded).

    Fewer than two observations give (nan, nan); constant data give the constant twice (every
    resample is the same). The same data, seed and settings give the same interval, so it is
    computed once per process (the report asks for many of them twice).
    """
    x = np.asarray(x, dtype=float)
    if len(x) < 2:
        return float("nan"), float("nan")
    if np.all(x == x[0]):
        return float(x[0]), float(x[0])
    if isinstance(seed, (int, np.integer)):  # a Generator's draws differ from call to call: not kept
        return _mean_ci(x.tobytes(), int(seed), float(level), int(n_resamples))
    return _mean_ci.__wrapped__(x.tobytes(), seed, level, n_resamples)


@functools.lru_cache(maxsize=4096)
def _mean_ci(data: bytes, seed, level: float, n_resamples: int) -> tuple[float, float]:
    """proportion_ci's bootstrap of the float64 values in ``data``."""
    from scipy import stats  # here, not at the top: figure workers never load scipy

    x = np.frombuffer(data, dtype=float)
    res = stats.bootstrap((x,), np.mean, n_resamples=n_resamples, confidence_level=level, method="percentile",
                          vectorized=True, rng=np.random.default_rng(seed))
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


def _ordered_groups(df: pd.DataFrame, by: tuple[str, ...], columns=None):
    """Groups in a stable order: modes overt then covert, others by first appearance. ``columns``:
    the only columns the groups' frames need (default all: each group copies every column)."""
    sub = df if columns is None else df[list(columns)]
    if not by:
        yield (), sub
        return
    keys = df[list(by)].drop_duplicates()
    if "mode" in by:
        rank = {m: i for i, m in enumerate(MODES)}
        keys = keys.assign(_r=keys["mode"].map(lambda m: rank.get(m, len(rank)))).sort_values(
            "_r", kind="stable").drop(columns="_r")
    values = {col: df[col].to_numpy() for col in by}  # compared as plain arrays: missing equals nothing
    for _, k in keys.iterrows():
        mask = np.ones(len(df), dtype=bool)
        for col in by:
            mask &= values[col] == k[col]
        yield tuple(k[c] for c in by), sub[mask]


def goal_rates(trials: pd.DataFrame, by=("mode",), outcome: str = "outcome", seed: int = DEFAULT_SEED) -> pd.DataFrame:
    """Fraction of runs per outcome (correct / wrong_goal / failed) with 95 % bootstrap intervals.

    Columns: the ``by`` keys, n, then for each outcome o: o, o_lo, o_hi (fractions).
    """
    by = tuple(by)
    rows = []
    for key, g in _ordered_groups(trials, by, columns=[outcome]):
        row = dict(zip(by, key))
        row["n"] = len(g)
        for o in OUTCOMES:
            hit = (g[outcome] == o).to_numpy(dtype=float)
            row[o] = float(hit.mean()) if len(hit) else float("nan")
            row[f"{o}_lo"], row[f"{o}_hi"] = proportion_ci(hit, seed=seed)
        rows.append(row)
    cols = list(by) + ["n"] + [c for o in OUTCOMES for c in (o, f"{o}_lo", f"{o}_hi")]
    return pd.DataFrame(rows, columns=cols)


# ------------------------------------------------------------------ times
def execution_times(trials: pd.DataFrame, by=("mode", "condition")) -> pd.DataFrame:
    """Execution time (goal_time_s) of the runs that reached a goal: n, mean, sd, median, min, max."""
    by = tuple(by)
    rows = []
    for key, g in _ordered_groups(trials, by, columns=["goal_time_s"]):
        t = g["goal_time_s"].dropna().to_numpy(dtype=float)
        rows.append({**dict(zip(by, key)), "runs": len(g), "n": len(t),
                     "mean": t.mean() if len(t) else np.nan, "sd": t.std(ddof=1) if len(t) > 1 else np.nan,
                     "median": np.median(t) if len(t) else np.nan,
                     "min": t.min() if len(t) else np.nan, "max": t.max() if len(t) else np.nan})
    return pd.DataFrame(rows, columns=list(by) + ["runs", "n", "mean", "sd", "median", "min", "max"])


def ttests(a, b) -> dict:
    """Two-tailed two-sample t-tests of a against b: Student's (pooled variance) and Welch's.

    Returns n, mean and sd of each sample and t, df, p of both tests (nan when a sample has
    fewer than two values).
    """
    from scipy import stats  # here, not at the top: figure workers never load scipy
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    a, b = a[np.isfinite(a)], b[np.isfinite(b)]
    out = {"n_a": len(a), "n_b": len(b), "mean_a": a.mean() if len(a) else np.nan,
           "mean_b": b.mean() if len(b) else np.nan, "sd_a": a.std(ddof=1) if len(a) > 1 else np.nan,
           "sd_b": b.std(ddof=1) if len(b) > 1 else np.nan}
    for name, equal in (("student", True), ("welch", False)):
        if len(a) < 2 or len(b) < 2:
            out.update({f"{name}_t": np.nan, f"{name}_df": np.nan, f"{name}_p": np.nan})
            continue
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # zero variance gives nan, reported as such
            r = stats.ttest_ind(a, b, equal_var=equal)
        out.update({f"{name}_t": float(r.statistic), f"{name}_df": float(r.df), f"{name}_p": float(r.pvalue)})
    return out


#: The three judgements of a covert run: (outcome column, time column). Overt runs are always
#: judged by their true path (``outcome``, ``goal_time_s``).
JUDGEMENTS: dict[str, tuple[str, str]] = {
    "path": ("outcome", "goal_time_s"),  # the dead-reckoned path enters a goal circle
    "place": ("place_outcome", "place_time_s"),  # the imagined place enters a goal circle
    "sensory": ("sensory_outcome", "sensory_time_s"),  # the percepts dwell on a goal's percepts
}


def time_tests(trials: pd.DataFrame, outcomes=(Outcome.CORRECT, Outcome.WRONG_GOAL), judgement: str = "path") -> dict:
    """Overt against covert execution times over every run whose outcome is in ``outcomes``;
    covert runs judged by ``judgement`` (its outcome and time), overt runs by their path."""
    oc, tc = JUDGEMENTS[judgement]
    ov = trials[(trials["mode"] == "overt") & trials["outcome"].isin(outcomes)]
    cv = trials[(trials["mode"] == "covert") & trials[oc].isin(outcomes)]
    return ttests(ov["goal_time_s"], cv[tc])


def judged_rates(trials: pd.DataFrame, by=("mode",), seed: int = DEFAULT_SEED) -> dict[str, pd.DataFrame]:
    """goal_rates under every judgement. Overt rows are judged by their true path; their place
    and sensory rates show how well those judgements agree with it where the pose is known."""
    return {name: goal_rates(trials, by, outcome=oc, seed=seed) for name, (oc, _) in JUDGEMENTS.items()}


def distance_to(rates: dict[str, float], reference: dict[str, float]) -> float:
    """Sum over outcomes of |ours - reference| (fractions): 0 is the same split."""
    return float(sum(abs(rates[o] - reference[o]) for o in OUTCOMES))


# ------------------------------------------------------------------ classifier agreement
def classifier_agreement(trials: pd.DataFrame, seed: int = DEFAULT_SEED) -> pd.DataFrame:
    """Per mode: how often the path-based goal (reached_goal) equals the sensory goal.

    Two runs that reach no goal by either classifier agree. Columns: mode, n, agree, fraction,
    fraction_lo, fraction_hi, and path_only / sensory_only: the runs where only one classifier
    found a goal.
    """
    rows = []
    for (mode,), g in _ordered_groups(trials, ("mode",)):
        path, sens = g["reached_goal"], g["sensory_goal"]
        same = np.array([(pd.isna(p) and pd.isna(s)) or (not pd.isna(p) and p == s) for p, s in zip(path, sens)],
                        dtype=float)
        lo, hi = proportion_ci(same, seed=seed)
        rows.append({"mode": mode, "n": len(g), "agree": int(same.sum()),
                     "fraction": same.mean() if len(same) else np.nan, "fraction_lo": lo, "fraction_hi": hi,
                     "path_only": int(((path.notna()) & (sens.isna())).sum()),
                     "sensory_only": int(((path.isna()) & (sens.notna())).sum())})
    return pd.DataFrame(rows, columns=["mode", "n", "agree", "fraction", "fraction_lo", "fraction_hi",
                                       "path_only", "sensory_only"])


def outcome_crosstab(trials: pd.DataFrame, mode: str) -> pd.DataFrame:
    """Path-based outcome (rows) against sensory outcome (columns) for one mode, all outcomes shown."""
    g = trials[trials["mode"] == mode]
    seen = set(g["outcome"].dropna()) | set(g["sensory_outcome"].dropna())
    cats = list(OUTCOMES) + sorted(seen - set(OUTCOMES))  # goal-free logs judge 'reached' (docs/recognition.md)
    tab = pd.crosstab(pd.Categorical(g["outcome"], cats), pd.Categorical(g["sensory_outcome"], cats),
                      dropna=False)
    tab.index.name, tab.columns.name = "path", "sensory"
    return tab


# ------------------------------------------------------------------ rooms and prediction errors
def room_exit_index(inside) -> int | None:
    """Index of the first step outside the room after starting in it; None if it starts
    outside or never leaves."""
    inside = np.asarray(inside, dtype=bool)
    if len(inside) == 0 or not inside[0]:
        return None
    out = np.flatnonzero(~inside)
    return int(out[0]) if out.size else None


def room_error_tests(steps: pd.DataFrame) -> pd.DataFrame:
    """Prediction error δ in a room against the rest of the path, per mode.

    ``steps`` has columns mode, trial_id, in_room (bool) and delta (NaN rows are dropped).
    Two two-tailed tests per mode: Welch's t-test over all steps (the steps are not
    independent, so its p is optimistic), and a paired t-test over runs of each run's mean δ
    in the room against its mean δ elsewhere (runs with steps on both sides only).
    """
    from scipy import stats  # here, not at the top: figure workers never load scipy
    rows = []
    for (mode,), g in _ordered_groups(steps.dropna(subset=["delta"]), ("mode",)):
        ins, outs = g.loc[g["in_room"], "delta"].to_numpy(float), g.loc[~g["in_room"], "delta"].to_numpy(float)
        w = ttests(ins, outs)
        per = g.groupby(["trial_id", "in_room"])["delta"].mean().unstack()
        per = per.dropna() if {True, False} <= set(per.columns) else per.iloc[0:0]
        if len(per) >= 2:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                r = stats.ttest_rel(per[True], per[False])
            pt, pp, pdf = float(r.statistic), float(r.pvalue), float(r.df)
        else:
            pt = pp = pdf = np.nan
        rows.append({"mode": mode, "steps_in": len(ins), "steps_out": len(outs),
                     "delta_in": w["mean_a"], "delta_out": w["mean_b"],
                     "welch_t": w["welch_t"], "welch_df": w["welch_df"], "welch_p": w["welch_p"],
                     "runs_paired": len(per), "paired_t": pt, "paired_df": pdf, "paired_p": pp})
    return pd.DataFrame(rows, columns=["mode", "steps_in", "steps_out", "delta_in", "delta_out", "welch_t",
                                       "welch_df", "welch_p", "runs_paired", "paired_t", "paired_df", "paired_p"])


# ------------------------------------------------------------------ percept similarity
def path_length_to_end(x, y) -> np.ndarray:
    """Remaining path length from each point of a path to its last point."""
    seg = np.hypot(np.diff(x), np.diff(y))
    return np.concatenate([np.cumsum(seg[::-1])[::-1], [0.0]])


def difference_ci(a, b=None, statistic: str = "median", seed: int = DEFAULT_SEED, level: float = LEVEL,
                  n_resamples: int = N_RESAMPLES) -> tuple[float, float, float]:
    """``statistic`` (median or mean) of a minus that of b, with a percentile bootstrap interval
    (the samples resampled independently); with b None, the statistic of a alone.

    NaNs are dropped; fewer than two values on a side give (estimate or nan, nan, nan)."""
    from scipy import stats  # here, not at the top: figure workers never load scipy
    f = np.median if statistic == "median" else np.mean
    a = np.asarray(a, dtype=float)
    a = a[np.isfinite(a)]
    if b is None:
        est = float(f(a)) if len(a) else np.nan
        if len(a) < 2 or np.all(a == a[0]):
            return est, (est if len(a) >= 2 else np.nan), (est if len(a) >= 2 else np.nan)
        res = stats.bootstrap((a,), lambda x, axis=-1: f(x, axis=axis), n_resamples=n_resamples,
                              confidence_level=level, method="percentile", vectorized=True,
                              rng=np.random.default_rng(seed))
        return est, float(res.confidence_interval.low), float(res.confidence_interval.high)
    b = np.asarray(b, dtype=float)
    b = b[np.isfinite(b)]
    est = float(f(a) - f(b)) if len(a) and len(b) else np.nan
    if len(a) < 2 or len(b) < 2:
        return est, np.nan, np.nan
    if np.all(a == a[0]) and np.all(b == b[0]):
        return est, est, est
    res = stats.bootstrap((a, b), lambda x, y, axis=-1: f(x, axis=axis) - f(y, axis=axis), n_resamples=n_resamples,
                          confidence_level=level, method="percentile", vectorized=True, paired=False,
                          rng=np.random.default_rng(seed))
    return est, float(res.confidence_interval.low), float(res.confidence_interval.high)


def paired_test(a, b) -> dict:
    """Two-tailed paired t-test of a against b (pairs with a NaN dropped): mean difference a - b,
    n, t, p (nan with fewer than two pairs)."""
    from scipy import stats  # here, not at the top: figure workers never load scipy
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    ok = np.isfinite(a) & np.isfinite(b)
    a, b = a[ok], b[ok]
    out = {"n": int(len(a)), "diff": float((a - b).mean()) if len(a) else np.nan, "t": np.nan, "p": np.nan}
    if len(a) >= 2:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            r = stats.ttest_rel(a, b)
        out.update(t=float(r.statistic), p=float(r.pvalue))
    return out


def duration_tests(trials: pd.DataFrame, step_seconds: float) -> dict:
    """Overt (a) against covert (b) durations of every run (n_steps · ``step_seconds``, the
    log's step: eventlog.step_seconds): the paper's "two-tailed t-test over all runs"
    (Section 7.1), which needs no judgement of the goal."""
    d = trials["n_steps"].astype(float) * step_seconds
    return ttests(d[trials["mode"] == "overt"], d[trials["mode"] == "covert"])


# ------------------------------------------------------------------ the paper as a second sample (issue 30)
def share_difference(k, n, paper_share: float, paper_n: int, rng: np.random.Generator, level: float = LEVEL,
                     n_resamples: int = N_RESAMPLES) -> tuple[float, float, float]:
    """Our share minus the paper's, the paper's share taken as a second sample of ``paper_n`` runs.

    ``k``, ``n``: successes and runs per cluster (within one run every trial is a cluster of
    one; over a sweep every seed is one). Our side: the clusters resampled with replacement and
    pooled (Σk / Σn); the paper's side: Binomial(paper_n, paper_share) / paper_n. Percentile
    interval of the difference. Fewer than one run on our side gives nans."""
    k, n = np.asarray(k, float), np.asarray(n, float)
    if not len(n) or n.sum() == 0:
        return float("nan"), float("nan"), float("nan")
    est = float(k.sum() / n.sum() - paper_share)
    if np.all(n == 1):  # one run a cluster: resampling the runs is a binomial draw
        ours = rng.binomial(len(n), k.sum() / len(n), n_resamples) / len(n)
    else:
        idx = rng.integers(0, len(n), (n_resamples, len(n)))
        ours = k[idx].sum(axis=1) / np.maximum(n[idx].sum(axis=1), 1)
    theirs = rng.binomial(int(paper_n), paper_share, n_resamples) / paper_n
    a = (1 - level) / 2
    lo, hi = np.quantile(ours - theirs, [a, 1 - a])
    return est, float(lo), float(hi)


def cluster_mean_ci(values, rng: np.random.Generator, level: float = LEVEL,
                    n_resamples: int = N_RESAMPLES) -> tuple[float, float, float]:
    """Mean of per-cluster (per-seed) values with a percentile cluster-bootstrap interval; nan
    values dropped; fewer than two clusters give (mean or nan, nan, nan)."""
    x = np.asarray(values, float)
    x = x[np.isfinite(x)]
    est = float(x.mean()) if len(x) else float("nan")
    if len(x) < 2:
        return est, float("nan"), float("nan")
    boot = x[rng.integers(0, len(x), (n_resamples, len(x)))].mean(axis=1)
    a = (1 - level) / 2
    lo, hi = np.quantile(boot, [a, 1 - a])
    return est, float(lo), float(hi)


def tost(a, b=None, margin_sd: float = 0.5, alpha: float = 0.05) -> dict:
    """Two one-sided t-tests (TOST) of equivalence within ± ``margin_sd`` standard deviations.

    Two samples (Welch) when ``b`` is given, else one sample of paired differences ``a``. The
    margin is standardised: ``margin_sd`` times the pooled sd (two samples) or the sd of the
    differences (paired), so it is Cohen's d (d_z). Returns n_a, n_b, diff (a − b), sd, margin
    (raw units), d (diff / sd), p_diff (the two-sided test), p_tost (the larger one-sided p),
    eq_lo / eq_hi (the 1 − 2α interval, inside ± margin exactly when p_tost < α) and lo / hi
    (the 1 − α interval). nan with fewer than two values on a side or no spread."""
    from scipy import stats  # here, not at the top: figure workers never load scipy

    a = np.asarray(a, float)
    a = a[np.isfinite(a)]
    bb = None if b is None else np.asarray(b, float)
    if bb is not None:
        bb = bb[np.isfinite(bb)]
    out = {"n_a": len(a), "n_b": 0 if bb is None else len(bb)}
    nan = dict.fromkeys(("diff", "sd", "margin", "d", "p_diff", "p_tost", "eq_lo", "eq_hi", "lo", "hi"), float("nan"))
    if len(a) < 2 or (bb is not None and len(bb) < 2):
        return {**out, **nan}
    if bb is None:
        diff, sd = float(a.mean()), float(a.std(ddof=1))
    else:
        diff, sd = float(a.mean() - bb.mean()), float(np.sqrt((a.var(ddof=1) + bb.var(ddof=1)) / 2))
    if not sd > 0:
        return {**out, **nan, "diff": diff}
    m = margin_sd * sd
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        if bb is None:
            two = stats.ttest_1samp(a, 0.0)
            up, down = stats.ttest_1samp(a, -m, alternative="greater"), stats.ttest_1samp(a, m, alternative="less")
        else:
            two = stats.ttest_ind(a, bb, equal_var=False)
            up = stats.ttest_ind(a + m, bb, equal_var=False, alternative="greater")
            down = stats.ttest_ind(a - m, bb, equal_var=False, alternative="less")
    eq = two.confidence_interval(1 - 2 * alpha)
    ci = two.confidence_interval(1 - alpha)
    return {**out, "diff": diff, "sd": sd, "margin": m, "d": diff / sd, "p_diff": float(two.pvalue),
            "p_tost": float(max(up.pvalue, down.pvalue)), "eq_lo": float(eq.low), "eq_hi": float(eq.high),
            "lo": float(ci.low), "hi": float(ci.high)}


def holm(p) -> np.ndarray:
    """Holm's step-down adjustment of a family of p-values (nan left out of the family, kept nan)."""
    p = np.asarray(p, float)
    out = np.full(p.shape, np.nan)
    ok = np.flatnonzero(np.isfinite(p))
    if not len(ok):
        return out
    order = ok[np.argsort(p[ok], kind="stable")]
    m = len(order)
    adj = np.maximum.accumulate(np.minimum(1.0, (m - np.arange(m)) * p[order]))
    out[order] = adj
    return out
