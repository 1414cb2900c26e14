"""Agreement between two judgements of the same runs: Cohen's κ with a bootstrap interval, and
the coherent-reenactment judgement of a covert run (docs/explore.md, "Rating").

Pure functions over arrays and DataFrames, no I/O; tested against hand computations.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from analysis.distortions import COHERENT_JUMP_M
from analysis.metrics import DEFAULT_SEED, LEVEL, N_RESAMPLES
from psl_repro.outcomes import STEP_SECONDS, Outcome


@dataclass(frozen=True)
class Kappa:
    """Cohen's κ = (p_o - p_e) / (1 - p_e) of two judgements of ``n`` items, with its interval
    (percentile bootstrap over the items; NaN without one)."""

    kappa: float
    observed: float  # p_o: share of items both judged alike
    expected: float  # p_e: chance agreement from the two margins
    n: int
    lo: float = float("nan")
    hi: float = float("nan")


def _codes(a, b) -> tuple[np.ndarray, np.ndarray, int]:
    a, b = np.asarray(a, dtype=object), np.asarray(b, dtype=object)
    if a.shape != b.shape or a.ndim != 1:
        raise ValueError(f"two judgements of the same items expected, got shapes {a.shape} and {b.shape}")
    labels = {v: i for i, v in enumerate(sorted(set(a.tolist()) | set(b.tolist()), key=str))}
    return (np.array([labels[v] for v in a], dtype=np.int64), np.array([labels[v] for v in b], dtype=np.int64),
            len(labels))


def _kappa_rows(ca: np.ndarray, cb: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """κ, p_o, p_e per row of (R, n) code arrays."""
    po = (ca == cb).mean(axis=1)
    pe = np.zeros(len(ca))
    for c in range(k):
        pe += (ca == c).mean(axis=1) * (cb == c).mean(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        kappa = np.where(pe < 1.0, (po - pe) / (1.0 - pe), np.nan)  # both constant and alike: undefined
    return kappa, po, pe


def cohen_kappa(a, b, seed: int | None = DEFAULT_SEED, level: float = LEVEL,
                n_resamples: int = N_RESAMPLES) -> Kappa:
    """Cohen's κ of judgements ``a`` and ``b`` (any hashable labels) of the same items.

    ``seed=None`` skips the interval. The interval resamples items with replacement and takes
    the percentiles of κ (resamples where κ is undefined are dropped); fewer than two items give
    NaN throughout.
    """
    ca, cb, k = _codes(a, b)
    n = len(ca)
    if n == 0:
        return Kappa(float("nan"), float("nan"), float("nan"), 0)
    kappa, po, pe = (float(x[0]) for x in _kappa_rows(ca[None], cb[None], k))
    lo = hi = float("nan")
    if seed is not None and n >= 2:
        idx = np.random.default_rng(seed).integers(0, n, size=(n_resamples, n))
        ks = _kappa_rows(ca[idx], cb[idx], k)[0]
        ks = ks[np.isfinite(ks)]
        if len(ks):
            lo, hi = (float(v) for v in np.percentile(ks, [50 * (1 - level), 50 * (1 + level)]))
    return Kappa(kappa, po, pe, n, lo, hi)


def coherent_correct(trials: pd.DataFrame, places: pd.DataFrame, jump_m: float = COHERENT_JUMP_M,
                     dt: float = STEP_SECONDS) -> pd.Series:
    """Per covert trial (index trial_id): True when the run is correct by the imagined place and
    its imagined place makes no move longer than ``jump_m`` before the place's goal time.

    ``places``: trial_id, step, place_x, place_y (trial_events). The imagined place of step t is
    row t-1's place (docs/explore.md); steps without one are skipped, so a move is measured
    between consecutive known places, and it happens at the time of the later one.
    """
    cov = trials[trials["mode"] == "covert"].set_index("trial_id")
    out = pd.Series(False, index=cov.index, name="coherent")
    p = places[places["trial_id"].isin(cov.index)].dropna(subset=["place_x", "place_y"])
    p = p.sort_values(["trial_id", "step"])
    tid = p["trial_id"].to_numpy()
    x, y = p["place_x"].to_numpy(float), p["place_y"].to_numpy(float)
    t = (p["step"].to_numpy(float) + 1.0) * dt  # the place of row s is the imagined place of step s + 1
    same = np.r_[False, tid[1:] == tid[:-1]]
    move = np.r_[0.0, np.hypot(np.diff(x), np.diff(y))]
    jumps = pd.DataFrame({"trial_id": tid[same & (move > jump_m)], "t": t[same & (move > jump_m)]})
    first_jump = jumps.groupby("trial_id")["t"].min()
    for i, row in cov.iterrows():
        if row.get("place_outcome") != Outcome.CORRECT:
            continue
        j = first_jump.get(i)
        out[i] = j is None or not (j <= float(row["place_time_s"]))
    return out
