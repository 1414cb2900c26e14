"""What every report section reads: one typed :class:`ReportInputs`, gathered from the log
once (:func:`gather`), so that a section is a function of it alone."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import pandas as pd

#: a figure's PNG (None: not drawn) and, when it was not drawn, why
Figure = tuple[Path | None, str]


@dataclass
class ReportInputs:
    """Everything the sections of one report read.

    ``results`` is ``analysis.results.compute``'s (or any object with the attributes a section
    reads); ``timing`` holds the report's own steps in seconds (None: unknown), printed in the
    run-time line. The other fields are computed from the log by :func:`gather`; None means not
    computed (a section then computes it, or leaves itself out)."""

    results: Any = None
    plan: Any = None
    figures: dict[str, Figure] = field(default_factory=dict)
    timing: dict[str, float | None] = field(default_factory=dict)
    #: a log without goals (λ modes all, recognition; docs/recognition.md)
    goalless: bool = False
    #: demonstrated against novel conditions (analysis.verdicts.novelty_rates)
    novelty: pd.DataFrame | None = None
    #: the paper's δ windows of the storage room (analysis.results.window_table)
    windows: pd.DataFrame | None = None
    #: goal-free logs: how fast γ settles per trial (analysis.recognition.settling)
    settling: pd.DataFrame | None = None
    #: goal-free logs: does a start pick its own behaviour's goal (analysis.recognition.own_behaviour)
    own: pd.DataFrame | None = None
    #: recognize's newest runs and their streams (analysis.recognition.latest, .streams)
    recognition: tuple[pd.DataFrame, pd.DataFrame] | None = None
    #: early recognition per learner and σ (analysis.recognition.early_table)
    recognition_early: pd.DataFrame | None = None
    #: a gru run's covert reenactment row (analysis.reenactment.summary)
    reenactment: dict | None = None
    #: the covert runs rated by eye (analysis.ratings.summary), when the log's side file holds any
    ratings: dict | None = None
    #: the control step (s) the log records in its meta (analysis.data.step_seconds)
    step_seconds: float | None = None


def gather(con, results, plan=None, figures: dict | None = None, timing: dict | None = None,
           ratings: bool = True) -> ReportInputs:
    """The report's inputs from the log: the recognize results and, for a log without goals, how
    fast γ settles (docs/recognition.md); with the ``plan``, the goal sections' two slowest tables
    (bootstraps), computed while the figures are still being drawn (docs/performance.md, Report)."""
    from analysis import recognition as AR

    from analysis import data

    r = results
    x = ReportInputs(results=r, plan=plan, figures=dict(figures or {}), timing=dict(timing or {}),
                     step_seconds=data.step_seconds(con))
    has_trials = bool(getattr(r, "has_trials", True))
    if plan is not None and has_trials and not AR.goalless(r.trials):
        from analysis import results as R, verdicts

        x.novelty = verdicts.novelty_rates(r, plan)
        x.windows = R.window_table(r)
    if AR.goalless(r.trials):
        x.goalless = True
        sig = con.execute("SELECT trial_id, step, context, gamma FROM context_signals").df()
        x.settling = AR.settling(sig, x.step_seconds)
        x.own = AR.own_behaviour(con, data.plan_from_log(con))
    runs = AR.latest(con)
    if len(runs):
        x.recognition = (runs, AR.streams(con, runs["recognition_id"]))
        x.recognition_early = AR.early_table(con, runs)
    if plan is not None and has_trials and (getattr(r, "run", None) or {}).get("learner") == "gru":
        from analysis import reenactment

        x.reenactment = reenactment.summary(con, plan)
    if ratings:
        x.ratings = rated(con, r)
    return x


def rated(con, r) -> dict | None:
    """The ratings summary of the log's side file (``explore --rate``), or None (none, or no trials)."""
    if not getattr(r, "has_trials", False):
        return None
    got = con.execute("SELECT path FROM duckdb_databases() WHERE database_name = current_database()").fetchall()
    if not got or not got[0][0]:
        return None
    from analysis import ratings as AR

    return AR.summary(con, Path(got[0][0]), seed=r.seed)
