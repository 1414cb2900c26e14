"""What makes a covert reenactment hold together (issue 37, docs/coherence.md): the start, the
aliasing of the first percept, the imagined place's jumps, the start-room exit and a route-shape
judgement, per start and per condition, from the log alone.

Per run (overt and covert; the imagined place of row t is where the percept of step t + 1 was
recorded, docs/psl.md):

- *start-room share*: of its first ``FIRST_STEPS`` imagined places, the share in the start room;
- *aliasing*: the demonstration events that match e_1 = (∅, y_1), the run's first percept, by
  PSL's matching rule (eqs. 3-6: a positive membership, the minimum over the laser sectors of
  ``1 - |y - y'| / ε``, with the run's ε; ``n_matching`` counts hypotheses the same way): how many,
  and the share of them recorded in the start room;
- *jumps*: moves of the imagined place longer than ``COHERENT_JUMP_M`` in one step (a teleport),
  and longer than ``JUMP_M`` (the measure of issue 16's table);
- *start-room exit* (s), by the path (true overt, dead-reckoned covert) and by the imagined place:
  the first step outside the start room; never (NaN) when the run ends in it. In the storage start
  this is the storage exit of Figure 10;
- *matching*: the mean number of matching hypotheses over the first ``START_S`` s, and while the
  path is in the start room;
- *route shape (ours)*: the dead-reckoned path moved rigidly so that its pose where the first
  imagined place is known coincides with that place's recorded pose (position and heading), then
  judged against the goal circles as the path is. A rigid start-heading error, which turns the
  whole dead-reckoned route, costs it nothing; a route of the wrong shape still misses. This is our
  judgement, not the paper's (the paper judged its plots by eye, Section 7).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from analysis import data, metrics
from analysis.distortions import COHERENT_JUMP_M, FIRST_STEPS, JUMP_M, START_S, STORAGE
from psl_repro.trials.goals import first_goal, outcome
from psl_repro.outcomes import STEP_SECONDS, Outcome
from psl_repro import kernels as _kernels
from psl_repro.psl.membership import membership

#: the paper's storage distortion (Section 7.1): covert storage exit 17.5 s against 4.0 s overt;
#: we call it a prolongation when the covert exit by the dead-reckoned path is at least this many
#: times the overt one (issue 37)
PROLONGATION_RATIO = 2.0


# ------------------------------------------------------------------ small pure functions
def start_room_share(inside) -> float:
    """Share of the first FIRST_STEPS entries of ``inside`` (bool, NaN-free) that are True; NaN if none."""
    a = np.asarray(inside, dtype=bool)[:FIRST_STEPS]
    return float(a.mean()) if len(a) else np.nan


def matching_events(y1, demo_laser, eps: float) -> np.ndarray:
    """Which demonstration events match e_1 = (∅, y_1): PSL's membership (eqs. 3-5,
    ``psl.membership``) over the laser sectors only (the motor part of e_1 is missing) positive."""
    d = np.asarray(demo_laser, dtype=float)
    if not len(d):
        return np.zeros(0, dtype=bool)
    return np.atleast_1d(membership(d, np.asarray(y1, dtype=float)[None, :], float(eps))) > 0.0


def matching_events_of(y1s, demo_laser, eps: float) -> np.ndarray:
    """:func:`matching_events` of each row of ``y1s`` (R, D) at once: an (R, N) mask, equal to
    calling it per row (``1 - max_d |a_d - b_d| / eps > 0`` is eq. 5's min over dimensions > 0,
    the same float: the membership falls as the distance grows). Rows or events with NaN take
    the per-row path, which skips a missing dimension."""
    Y = np.asarray(y1s, dtype=float).reshape(len(y1s), -1)
    d = np.asarray(demo_laser, dtype=float)
    if not len(d) or not len(Y):
        return np.zeros((len(Y), len(d)), dtype=bool)
    if not (np.isfinite(Y).all() and np.isfinite(d).all()):
        return np.array([matching_events(y, d, eps) for y in Y]).reshape(len(Y), len(d))
    kern = _kernels.loaded()  # the same float: best_membership's 1 - max_d |a_d - b_d| / ε
    if kern is not None:
        P = np.ascontiguousarray(d)
        return np.array([kern.best_membership(P, y[None, :], float(eps))[0] > 0.0 for y in Y])
    out = np.empty((len(Y), len(d)), dtype=bool)
    for i in range(0, len(Y), 256):  # at most 256 rows at a time, one sector at a time: no (R, N, D) array
        y = Y[i:i + 256]
        far = np.abs(y[:, 0, None] - d[None, :, 0])
        for k in range(1, d.shape[1]):
            np.maximum(far, np.abs(y[:, k, None] - d[None, :, k]), out=far)
        out[i:i + 256] = 1.0 - far / float(eps) > 0.0
    return out


def count_jumps(px, py, jump_m: float = COHERENT_JUMP_M) -> int:
    """Moves of the place track longer than ``jump_m`` between consecutive rows (NaN rows: no move)."""
    x, y = np.asarray(px, float), np.asarray(py, float)
    if len(x) < 2:
        return 0
    return int((np.hypot(np.diff(x), np.diff(y)) > jump_m).sum())


def exit_s(inside, step_seconds: float = STEP_SECONDS) -> float:
    """Seconds to the first step outside the room after starting in it (NaN: starts outside or never
    leaves); ``step_seconds``: the log's control step (data.step_seconds)."""
    k = metrics.room_exit_index(np.asarray(inside, dtype=bool))
    return float(k * step_seconds) if k is not None else np.nan


def rigid_align(x, y, frm: tuple[float, float, float], to: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray]:
    """The path (x, y) moved by the rigid motion that takes pose ``frm`` onto pose ``to`` (x, y, θ)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    a = to[2] - frm[2]
    c, s = math.cos(a), math.sin(a)
    dx, dy = x - frm[0], y - frm[1]
    return to[0] + c * dx - s * dy, to[1] + s * dx + c * dy


def aligned_route(x, y, theta, src_pose_rows, goals) -> tuple[str | None, float, float]:
    """The route-shape judgement of one dead-reckoned path (module docstring): ``src_pose_rows`` holds
    per row the recorded pose (x, y, θ) of that row's imagined place (NaN where none). Row t's place
    is the percept of step t + 1, so the path's pose of row t + 1 is moved onto it. Returns the first
    goal the aligned path enters (None: none), the angle turned (rad) and the shift (m); (None, NaN,
    NaN) when no row has a place."""
    src = np.asarray(src_pose_rows, float)
    ok = np.flatnonzero(np.isfinite(src).all(axis=1)[:-1]) if len(src) > 1 else np.zeros(0, int)
    if not len(ok):
        return None, np.nan, np.nan
    t = int(ok[0])
    frm = (float(x[t + 1]), float(y[t + 1]), float(theta[t + 1]))
    to = tuple(float(v) for v in src[t])
    ax, ay = rigid_align(x, y, frm, to)
    g, _ = first_goal(ax, ay, goals)
    turn = (to[2] - frm[2] + math.pi) % (2 * math.pi) - math.pi
    return g, float(turn), float(math.hypot(to[0] - frm[0], to[1] - frm[1]))


def prolongation(covert_exit_s: float, overt_exit_s: float, ratio: float = PROLONGATION_RATIO) -> bool:
    """The prolongation (issue 37): the covert storage exit at least ``ratio`` times the overt one."""
    return bool(np.isfinite(covert_exit_s) and np.isfinite(overt_exit_s) and overt_exit_s > 0
                and covert_exit_s >= ratio * overt_exit_s)


# ------------------------------------------------------------------ the log
def _psl_resolution(con) -> tuple[float, float]:
    """The run's laser width ε and α̂ (config_json's PSL overrides over the paper's)."""
    from psl_repro.config import psl_params

    p = psl_params()
    eps, ahat = float(p.widths[-1]), float(p.alpha_hat)
    try:
        row = con.execute("SELECT value FROM meta WHERE key = 'config_json'").fetchall()
        o = dict(json.loads(row[0][0]).get("psl_overrides") or []) if row else {}
    except Exception:
        o = {}
    if o.get("laser_width") is not None:
        eps = float(o["laser_width"])
    if o.get("alpha_hat") is not None:
        ahat = float(o["alpha_hat"])
    return eps, ahat


@dataclass(frozen=True)
class Coherence:
    """The instruments of one log: ``runs`` one row per run; ``by_condition`` and ``by_start`` the
    summaries per (condition, mode) and (start area, mode); ``eps``, ``alpha_hat`` the run's."""

    runs: pd.DataFrame
    by_condition: pd.DataFrame
    by_start: pd.DataFrame
    eps: float
    alpha_hat: float
    note: str = ""
    storage: dict = field(default_factory=dict)


RUN_COLUMNS = ["trial_id", "mode", "condition", "start_area", "goal_area", "start_room", "outcome", "place_outcome",
               "start_room_share", "alias_matches", "alias_in_room", "jumps", "jumps_05", "exit_path_s",
               "exit_place_s", "matching_start", "matching_in_room", "aligned_goal", "aligned_outcome",
               "aligned_turn_deg", "aligned_shift_m"]


def run_table(con, plan=None, repetitions: int | None = None) -> tuple[pd.DataFrame, float, float]:
    """One row per run of the log (RUN_COLUMNS), and the ε and α̂ used for the aliasing;
    ``repetitions``: only the runs of the first that many repetitions (a trial's seed comes from its
    identity, so they are the runs of a log made with that many)."""
    plan, _ = data.rooms_plan(data.plan_from_log(con) if plan is None else plan)
    eps, ahat = _psl_resolution(con)
    tr = data.trials(con)
    if repetitions is not None:
        tr = tr[tr["repetition"] < repetitions]
    if not len(tr):
        return pd.DataFrame(columns=RUN_COLUMNS), eps, ahat
    goals = {g: plan.goal_circle(g) for g in plan.goal_areas}
    step = data.step_seconds(con)
    ddf, dlaser = data.demo_steps(con)
    demo_pose = pd.DataFrame({"x": ddf["x"].to_numpy(), "y": ddf["y"].to_numpy(), "theta": ddf["theta"].to_numpy()},
                             index=pd.MultiIndex.from_frame(ddf[["demo_id", "step"]]))
    st = data.all_steps(con)
    first = con.sql("SELECT trial_id, laser FROM trial_events WHERE step = 0 ORDER BY trial_id").to_arrow_table()
    first_ids, first_laser = first.column("trial_id").to_pylist(), data.laser_from_arrow(first)
    alias = dict(zip(first_ids, matching_events_of(first_laser, dlaser, eps)))  # each run's e_1 matches
    room_of = {a: plan.room_of([[plan.areas[a].x, plan.areas[a].y]])[0] for a in set(tr["start_area"])} if plan.rooms else {}
    demo_room = {}
    if plan.rooms and len(ddf):
        xy = ddf[["x", "y"]].to_numpy()
        demo_room = {r: plan.in_room(r, xy) for r in set(v for v in room_of.values() if v is not None)}
    tid = st["trial_id"].to_numpy()
    starts = np.flatnonzero(np.r_[True, tid[1:] != tid[:-1]]) if len(tid) else np.zeros(0, int)
    bounds = dict(zip(tid[starts], zip(starts, np.r_[starts[1:], len(tid)])))
    src = pd.MultiIndex.from_arrays([st["source_demo_id"].fillna(-1).astype(int), st["source_step"].fillna(-1).astype(int)])
    src_pose = demo_pose.reindex(src).to_numpy()
    X, Y, TH, PX, PY, NM = (st[c].to_numpy(dtype=float) for c in ("x", "y", "theta", "place_x", "place_y", "n_matching"))
    T = st["t"].to_numpy(dtype=float)
    rows = []
    for _, r in tr.iterrows():
        if r["trial_id"] not in bounds:
            continue
        a, b = bounds[r["trial_id"]]
        room = room_of.get(r["start_area"])
        x, y, px, py = X[a:b], Y[a:b], PX[a:b], PY[a:b]
        row = {c: np.nan for c in RUN_COLUMNS}
        row.update(trial_id=int(r["trial_id"]), mode=r["mode"], condition=r["condition"], start_area=r["start_area"],
                   goal_area=r["goal_area"], start_room=room, outcome=r["outcome"], place_outcome=r.get("place_outcome"),
                   jumps=count_jumps(px, py, COHERENT_JUMP_M), jumps_05=count_jumps(px, py, JUMP_M),
                   matching_start=float(np.nanmean(NM[a:b][T[a:b] < START_S])) if (T[a:b] < START_S).any() else np.nan,
                   aligned_goal=None, aligned_outcome=None)
        if r["trial_id"] in alias and len(dlaser):
            m = alias[r["trial_id"]]
            row["alias_matches"] = int(m.sum())
            if room is not None and m.any():
                row["alias_in_room"] = float(demo_room[room][m].mean())
        if room is not None:
            pok = np.isfinite(px) & np.isfinite(py)
            pin = np.zeros(len(px), dtype=bool)
            if pok.any():
                pin[pok] = plan.in_room(room, np.column_stack([px[pok], py[pok]]))
            if pok[:FIRST_STEPS].any():
                row["start_room_share"] = start_room_share(pin[:FIRST_STEPS][pok[:FIRST_STEPS]])
            xin = plan.in_room(room, np.column_stack([x, y]))
            row["exit_path_s"] = exit_s(xin, step)
            row["exit_place_s"] = exit_s(pin[pok], step) if pok.any() else np.nan
            if pok.any() and not np.isnan(row["exit_place_s"]):  # the time of that row, not its index among places
                row["exit_place_s"] = float(np.flatnonzero(pok)[metrics.room_exit_index(pin[pok])] * step)
            row["matching_in_room"] = float(np.nanmean(NM[a:b][xin])) if xin.any() else np.nan
        if r["mode"] == "covert" and isinstance(r["goal_area"], str):
            g, turn, shift = aligned_route(x, y, TH[a:b], src_pose[a:b], goals)
            row.update(aligned_goal=g, aligned_outcome=outcome(r["goal_area"], g), aligned_turn_deg=math.degrees(turn),
                       aligned_shift_m=shift)
        rows.append(row)
    return pd.DataFrame(rows, columns=RUN_COLUMNS), eps, ahat


def _share(s, v) -> float:
    s = s.dropna()
    return float((s == v).mean()) if len(s) else np.nan


def _med(s) -> float:
    s = pd.to_numeric(s, errors="coerce").dropna()
    return float(s.median()) if len(s) else np.nan


def _mean(s) -> float:
    s = pd.to_numeric(s, errors="coerce").dropna()
    return float(s.mean()) if len(s) else np.nan


def summarise(runs: pd.DataFrame, by: str) -> pd.DataFrame:
    """Per (``by``, mode): runs, path / imagined place / aligned correct shares, the mean start-room
    share, aliasing (median matches, mean in-room share), median jumps, start-room exits (median over
    the runs that leave, and the share that never leave), mean matching."""
    out = []
    for (key, mode), g in runs.groupby([by, "mode"], sort=True):
        out.append({by: key, "mode": mode, "runs": len(g),
                    "path correct": _share(g["outcome"], Outcome.CORRECT),
                    "place correct": _share(g["place_outcome"], Outcome.CORRECT),
                    "aligned correct": _share(g["aligned_outcome"], Outcome.CORRECT) if mode == "covert" else np.nan,
                    "start room share": _mean(g["start_room_share"]),
                    "alias matches": _med(g["alias_matches"]), "alias in room": _mean(g["alias_in_room"]),
                    "jumps": _med(g["jumps"]), "jumps > 0.5 m": _med(g["jumps_05"]),
                    "exit path s": _med(g["exit_path_s"]), "exit place s": _med(g["exit_place_s"]),
                    "never leave (path)": float(g["exit_path_s"].isna().mean()) if g["start_room"].notna().any() else np.nan,
                    "matching start": _mean(g["matching_start"]), "matching in room": _mean(g["matching_in_room"])})
    return pd.DataFrame(out)


def compute(con, plan=None, repetitions: int | None = None) -> Coherence:
    """The instruments of a log (module docstring); ``storage``: the storage → TV numbers of
    Figure 10 (covert exits by path and by place beside the overt one, and the prolongation test);
    ``repetitions``: the first that many repetitions only (``run_table``)."""
    runs, eps, ahat = run_table(con, plan, repetitions)
    cond = f"{STORAGE[0]}-{STORAGE[1]}"
    sto = runs[runs["condition"] == cond]
    ov, cv = sto[sto["mode"] == "overt"], sto[sto["mode"] == "covert"]
    storage = {"condition": cond, "overt path s": _med(ov["exit_path_s"]), "covert path s": _med(cv["exit_path_s"]),
               "covert place s": _med(cv["exit_place_s"]), "overt place s": _med(ov["exit_place_s"])}
    storage["prolongation"] = prolongation(storage["covert path s"], storage["overt path s"])
    note = "" if len(runs) else "the log holds no trials"
    return Coherence(runs, summarise(runs, "condition"), summarise(runs, "start_area"), eps, ahat, note, storage)


# ------------------------------------------------------------------ one row per log (the study)
def point_row(c: Coherence) -> dict:
    """The study's numbers of one log (docs/coherence.md): per start the covert start-room share,
    aliasing and exits; overall covert jumps, path / place / aligned correct; the storage → TV exits."""
    out = {}
    cv = c.runs[c.runs["mode"] == "covert"]
    ov = c.runs[c.runs["mode"] == "overt"]
    out["overt correct"] = _share(ov["outcome"], Outcome.CORRECT)
    out["covert path correct"] = _share(cv["outcome"], Outcome.CORRECT)
    out["covert place correct"] = _share(cv["place_outcome"], Outcome.CORRECT)
    out["covert aligned correct"] = _share(cv["aligned_outcome"], Outcome.CORRECT)
    out["covert jumps"] = _med(cv["jumps"])
    out["covert jumps > 0.5 m"] = _med(cv["jumps_05"])
    for start, g in cv.groupby("start_area", sort=True):
        out[f"{start}: start room share"] = _mean(g["start_room_share"])
        out[f"{start}: alias matches"] = _med(g["alias_matches"])
        out[f"{start}: alias in room"] = _mean(g["alias_in_room"])
        out[f"{start}: matching start"] = _mean(g["matching_start"])
        out[f"{start}: exit place s"] = _med(g["exit_place_s"])
    for k, v in c.storage.items():
        if k != "condition":
            out[f"storage-tv {k}"] = v
    return out


# ------------------------------------------------------------------ text and the report
def _fmt(v, kind: str) -> str:
    if v is None or (isinstance(v, float) and not np.isfinite(v)):
        return "–"
    if kind == "pct":
        return f"{100 * v:.0f}"
    if kind == "s":
        return f"{v:.2f}"
    return f"{v:.0f}" if float(v).is_integer() else f"{v:.1f}"


TABLE_KINDS = {"runs": "n", "path correct": "pct", "place correct": "pct", "aligned correct": "pct",
               "start room share": "pct", "alias matches": "n", "alias in room": "pct", "jumps": "n",
               "jumps > 0.5 m": "n", "exit path s": "s", "exit place s": "s", "never leave (path)": "pct",
               "matching start": "n", "matching in room": "n"}


def printable(df: pd.DataFrame) -> pd.DataFrame:
    """A summary table with shares in % and times in s, as printed."""
    out = df.copy()
    for c, k in TABLE_KINDS.items():
        if c in out:
            out[c] = [_fmt(v, k) for v in out[c]]
    return out.rename(columns={c: c + (" %" if k == "pct" else "") for c, k in TABLE_KINDS.items()})


def describe(c: Coherence) -> list[str]:
    """The definitions, one line each (the analyze output and the report)."""
    return [f"start room %: the share of the first {FIRST_STEPS} imagined places in the start room",
            f"alias matches / in room %: the demonstration events matching e_1 = (∅, y_1) (positive membership, "
            f"ε = {c.eps:g} m; median) and the share of them recorded in the start room",
            f"jumps: imagined-place moves over {COHERENT_JUMP_M:g} m in one step (median per run); "
            f"jumps > 0.5 m as in issue 16's table",
            "exit path / place s: the first step outside the start room by the path (true overt, dead-reckoned "
            "covert) and by the imagined place (median over runs that leave); never leave: share ending in it",
            f"matching start / in room: mean matching hypotheses over the first {START_S:g} s / while the path is "
            "in the start room",
            "aligned correct % (ours): the dead-reckoned path moved rigidly onto the recorded pose of its first "
            "imagined place, judged against the goal circles (a rigid start-heading error costs nothing)"]


def storage_line(c: Coherence) -> str:
    s = c.storage
    return (f"{s['condition']}: storage exit overt {_fmt(s['overt path s'], 's')} s (path); covert "
            f"{_fmt(s['covert path s'], 's')} s by the dead-reckoned path, {_fmt(s['covert place s'], 's')} s by the "
            f"imagined place (paper: 4.0 s overt, 17.5 s covert); prolongation (covert path ≥ "
            f"{PROLONGATION_RATIO:g}× overt): {'yes' if s['prolongation'] else 'no'}")


def text(c: Coherence) -> str:
    """What ``analyze`` prints."""
    if c.note:
        return f"covert coherence: not available: {c.note}"
    lines = ["covert coherence (analysis/coherence.py, docs/coherence.md):"]
    lines += ["  " + x for x in describe(c)]
    lines.append("per start:")
    lines.append(printable(c.by_start).to_string(index=False))
    lines.append("per condition:")
    lines.append(printable(c.by_condition).to_string(index=False))
    lines.append(storage_line(c))
    return "\n".join(lines)


def _md_table(df: pd.DataFrame) -> str:
    cols = [str(c) for c in df.columns]
    rows = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    rows += ["| " + " | ".join(str(v) for v in r) + " |" for r in df.itertuples(index=False)]
    return "\n".join(rows)


def markdown(c: Coherence) -> str:
    """The report section as Markdown (for a report built outside psl_repro/report.py)."""
    if c.note:
        return f"## Covert coherence\n\nNot available: {c.note}\n"
    parts = ["## Covert coherence (ours; docs/coherence.md)", "\n".join(f"- {x}" for x in describe(c)),
             "Per start:", _md_table(printable(c.by_start)), "Per condition:", _md_table(printable(c.by_condition)),
             storage_line(c)]
    return "\n\n".join(parts) + "\n"


