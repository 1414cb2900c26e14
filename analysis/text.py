"""How the analysis writes numbers: percentages, intervals, p-values, judgement names."""

from __future__ import annotations

import pandas as pd


def pct(x) -> str:
    return "–" if pd.isna(x) else f"{100 * x:.0f} %"


def pct_ci(x, lo, hi) -> str:
    if pd.isna(x):
        return "–"
    if pd.isna(lo):
        return f"{100 * x:.0f} %"
    return f"{100 * x:.0f} % [{100 * lo:.0f}, {100 * hi:.0f}]"


def p_text(p) -> str:
    if pd.isna(p):
        return "n/a"
    if p < 1e-300:  # below what a double separates from 0 in a t distribution's tail
        return "< 1e-300"
    return f"{p:.2g}" if p >= 1e-4 else f"{p:.1e}"


JUDGEMENT_LABELS = {"path": "dead-reckoned path", "place": "imagined place", "sensory": "sensory classifier"}
