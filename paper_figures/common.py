"""Helpers shared by the figure scripts: connections, what several figures read from a log, the
script entry point, rays, notes.

Each figure module has ``frames(log)``, which reads what the figure shows from the log, and
``render(frames, out_dir)``, which draws it from those frames alone (so the report can draw in
worker processes while it holds the log: docs/performance.md, Report); ``draw`` does both.
"""

from __future__ import annotations

import argparse
import sys
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from paper_figures import style
from psl_repro.errors import UsageError
from psl_repro.events import N_SECTORS
from psl_repro.outcomes import Outcome

SECTOR_CENTRES = np.deg2rad(-135.0 + 13.5 * (np.arange(N_SECTORS) + 0.5))  # relative to the heading
RAY_COLOR = "#7f7f7f"


@contextmanager
def connection(con_or_db_path):
    """The open connection given, or a read-only one to the path given (closed afterwards)."""
    if isinstance(con_or_db_path, (str, Path)):
        from psl_repro.eventlog import open_log  # here: a process that only renders never loads duckdb

        con = open_log(con_or_db_path, read_only=True)
        try:
            yield con
        finally:
            con.close()
    else:
        yield con_or_db_path


class Log:
    """A log's connection and what several figures read from it, each read or computed once per
    instance (nothing outlives it). With the report's ``results`` (analysis.results.compute on the
    same log), the frames they hold are used instead of being computed again."""

    def __init__(self, con, results=None):
        self.con = con
        self.results = results
        self._memo: dict = {}

    def add(self, **frames) -> None:
        """Frames computed elsewhere from this log (the report's analysis.results.figure_parts)."""
        self._memo.update(frames)

    def _once(self, key: str, compute):
        if key not in self._memo:
            self._memo[key] = compute()
        return self._memo[key]

    def plan(self):
        """The floor plan of the log's demonstrations (analysis.data.plan_from_log)."""
        from analysis import data

        return self._once("plan", lambda: data.plan_from_log(self.con))

    def trials(self):
        """The trials table (a copy each time: figures may add columns)."""
        if self.results is not None:
            return self.results.trials.copy()
        from analysis import data

        return self._once("trials", lambda: data.trials(self.con)).copy()

    def step_seconds(self) -> float:
        """The log's control step, s (analysis.data.step_seconds: its meta)."""
        from analysis import data

        return self._once("step_seconds", lambda: data.step_seconds(self.con))

    def storage(self) -> dict:
        """analysis.distortions.storage_room (Figure 10)."""
        if self.results is not None:
            return self.results.storage
        from analysis import distortions

        return self._once("storage", lambda: distortions.storage_room(self.con))

    def abbreviation(self) -> dict:
        """analysis.distortions.abbreviation (Figure 11)."""
        if self.results is not None:
            return self.results.abbreviation
        from analysis import distortions

        return self._once("abbreviation", lambda: distortions.abbreviation(self.con))

    def takeover(self) -> dict:
        """analysis.takeover.diagnose_or_why: the lost runs of the demonstrated conditions."""
        if self.results is not None and self.results.takeover:
            return self.results.takeover
        from analysis import takeover

        return self._once("takeover", lambda: takeover.diagnose_or_why(self.con))

    def coherence(self):
        """analysis.coherence.compute: the covert-coherence instruments (docs/coherence.md)."""
        if self.results is not None and self.results.coherence is not None:
            return self.results.coherence
        from analysis import coherence

        return self._once("coherence", lambda: coherence.compute(self.con, self.plan()))

    def judged(self) -> dict | None:
        """The report's goal rates under every judgement (``{"seed", "judged", "judged_condition"}``:
        metrics.judged_rates per mode and per mode and condition), handed over by the report as soon
        as they are done, or from its ``results``; None when neither holds them."""
        if "judged" in self._memo:
            return self._memo["judged"]
        r = self.results
        if r is not None and r.judged:
            return {"seed": r.seed, "judged": r.judged, "judged_condition": r.judged_condition}
        return None

    def losses(self):
        """analysis.lost_match.from_log: the first loss of each overt run (the diagnostic)."""
        if self.results is not None:
            return self.results.losses
        from analysis import lost_match

        return self._once("losses", lambda: lost_match.from_log(self.con))


def main(draw, doc: str, argv=None) -> int:
    """``--db FILE --out DIR``: draw one figure; bad input gets one line and exit 2."""
    p = argparse.ArgumentParser(description=doc.splitlines()[0])
    p.add_argument("--db", required=True, help="the run's log.duckdb")
    p.add_argument("--out", required=True, help="folder for the PNG")
    args = p.parse_args(argv)
    try:
        print(draw(args.db, args.out))
    except UsageError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


def rays(x: float, y: float, theta: float, sectors: np.ndarray, max_len: float = 16.0) -> np.ndarray:
    """Line segments (20, 2, 2) from the pose along each sector's centre, as long as the sector."""
    a = theta + SECTOR_CENTRES
    r = np.minimum(np.asarray(sectors, float), max_len)
    ends = np.column_stack([x + r * np.cos(a), y + r * np.sin(a)])
    starts = np.tile([x, y], (len(a), 1))
    return np.stack([starts, ends], axis=1)


def note(ax, text: str, **kw) -> None:
    """A visible note in the middle of an axes (used when the data for a panel is missing)."""
    ax.text(0.5, 0.5, text, transform=ax.transAxes, ha="center", va="center", wrap=True,
            fontsize=style.FONT_SIZE, color="#9b1c1c",
            bbox=dict(boxstyle="round,pad=0.4", fc="white", ec="#9b1c1c", lw=0.8), zorder=20, **kw)


def empty(ax, text: str) -> None:
    """A panel without its data: the note, and no 0-1 scales (in a fixed layout their tick labels could
    reach over the figure's edge)."""
    note(ax, text)
    ax.set_xticks([])
    ax.set_yticks([])


PLACE_MARKER = dict(ls="none", marker=".", ms=2.2, alpha=0.6)


def place_track(ax, steps, color, label=None, zorder=6, **kw):
    """The imagined-place track of one run (place_x, place_y: where each predicted percept was
    recorded) as points; a line would draw every jump of the track as a path segment."""
    g = steps.dropna(subset=["place_x"])
    return ax.plot(g["place_x"], g["place_y"], color=color, label=label, zorder=zorder, **{**PLACE_MARKER, **kw})


def map_axes(ax, plan, pad: float = 0.5) -> None:
    xmin, ymin, xmax, ymax = plan.bounds
    ax.set_xlim(xmin - pad, xmax + pad)
    ax.set_ylim(ymin - pad, ymax + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def pick(trials, condition: str, mode: str, prefer=(Outcome.CORRECT,), by="outcome"):
    """The first run (by trial_id) of a condition and mode whose ``by`` column is in the first
    possible group of ``prefer``; falls back to any run. Returns (row or None, how)."""
    g = trials[(trials["condition"] == condition) & (trials["mode"] == mode)].sort_values("trial_id")
    for want in prefer:
        h = g[g[by] == want]
        if len(h):
            return h.iloc[0], want
    if len(g):
        long = g.sort_values(["n_steps", "trial_id"], ascending=[False, True])
        return long.iloc[0], "none " + "/".join(prefer)
    return None, "no run"


#: The headline judgement of each mode (outcome, time): overt by the true path, covert by the
#: imagined place (the report's judgement closest to the paper's by-eye method, Section 7).
HEADLINE = {"overt": ("outcome", "goal_time_s"), "covert": ("place_outcome", "place_time_s")}


def typical(trials, condition: str, mode: str):
    """The example run of a condition and mode, by a stated rule: among the runs the headline
    judgement calls correct, the one whose goal time is nearest their median (ties: lowest
    trial_id); with none correct, the run of median duration. Returns (row or None, rule text,
    correct runs, runs)."""
    oc, tc = HEADLINE[mode]
    g = trials[(trials["condition"] == condition) & (trials["mode"] == mode)].sort_values("trial_id")
    if not len(g):
        return None, "no run", 0, 0
    if oc not in g:
        oc, tc = "outcome", "goal_time_s"
    ok = g[(g[oc] == Outcome.CORRECT) & g[tc].notna()]
    if len(ok):
        d = (ok[tc] - ok[tc].median()).abs()
        row = ok.assign(_d=d).sort_values(["_d", "trial_id"]).iloc[0]
        return row, f"median-time correct run ({len(ok)} of {len(g)} correct)", len(ok), len(g)
    d = (g["n_steps"] - g["n_steps"].median()).abs()
    row = g.assign(_d=d).sort_values(["_d", "trial_id"]).iloc[0]
    return row, f"median-duration run (none of {len(g)} correct)", 0, len(g)
