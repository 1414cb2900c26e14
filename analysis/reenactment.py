"""Can a learner reenact a route covertly? One instrument for PSL, kNN and the GRU
(docs/baselines.md, "Covert reenactment: three learners").

The imagined place of a covert step is measured here the same way for every learner: the
*sensory place estimate* of the percept the step predicted (``trials.places.sensory_places``,
the sensory classifier's membership to the recorded demonstration percepts). Row t's place is
that of the percept of step t + 1, the laser logged on row t + 1 (the last row has none). For
the GRU this is what its run logged in ``place_x``, ``place_y``; for PSL and kNN, whose logged
place is the recorded source of the drawn hypothesis, it is a second estimate beside it.

Per covert run: the outcome by the dead-reckoned path (the log's ``outcome``) and by the
sensory place; *coherent reenactment*: correct by the sensory place and no move of it longer
than ``COHERENT_JUMP_M`` in one step before it enters the goal; the share of its first
``FIRST_STEPS`` places in the start room; its jumps (moves longer than ``distortions.JUMP_M``);
the share of its percepts that resemble a recorded one (membership >= ``RESEMBLES``: where they
do not, the place is only the least unlike, PSL's and kNN's always do, being recorded ones);
and, in the storage-room condition (Figure 10), when the path and the place leave the room.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from analysis import data, metrics
from analysis.distortions import COHERENT_JUMP_M, FIRST_STEPS, JUMP_M, STORAGE
from psl_repro.outcomes import Outcome
from psl_repro.trials.goals import SensoryClassifier, outcome
from psl_repro.trials.places import sensory_places
from psl_repro.trials.runner import place_reach

#: A percept resembles a recorded one at this membership: the sensory classifier's threshold.
RESEMBLES = SensoryClassifier.threshold


def sensory_track(laser: np.ndarray, demo_laser, demo_x, demo_y, membership: bool = False) -> tuple[np.ndarray, ...]:
    """Row t: the sensory place of the percept of row t + 1 (NaN on the last row); with
    ``membership``, also that percept's membership to its nearest recorded percept."""
    out = tuple(np.full(len(laser), np.nan) for _ in range(3))
    if len(laser) > 1:
        for a, b in zip(out, sensory_places(laser[1:], demo_laser, demo_x, demo_y, membership=True)):
            a[:-1] = b
    return out if membership else out[:2]


def coherent_before(px, py, step: int | None, jump_m: float = COHERENT_JUMP_M) -> bool:
    """No move of the place track longer than ``jump_m`` between consecutive rows up to the row
    at which it entered the goal (``step``, the row index + 1 as ``place_reach`` gives it)."""
    if step is None:
        return False
    x, y = np.asarray(px, float)[:step], np.asarray(py, float)[:step]
    move = np.hypot(np.diff(x), np.diff(y))
    return not bool((move > jump_m).any())  # NaN moves compare False


def covert_runs(con, plan=None, condition: str | None = None) -> pd.DataFrame:
    """One row per covert run: trial_id, condition, start_area, path outcome, the sensory place's
    goal, outcome and coherence, the start-room share of its first places, its jumps, and (in the
    storage condition) exit times of the path and of the place (NaN elsewhere or when it never
    leaves); ``demonstrated``: a route of the demonstrations (the others are recombined).
    ``condition``: that condition's runs only."""
    plan, _ = data.rooms_plan(data.plan_from_log(con) if plan is None else plan)
    tr = data.trials(con)
    cv = tr[(tr["mode"] == "covert") & ((tr["condition"] == condition) if condition else True)]
    cols = ["trial_id", "condition", "start_area", "goal_area", "demonstrated", "outcome", "sensory_place_goal",
            "sensory_place_outcome", "coherent", "start_room_share", "jumps", "recorded_like", "exit_path_s",
            "exit_place_s"]
    if not len(cv):
        return pd.DataFrame(columns=cols)
    ddf, dlaser = data.demo_steps(con)
    step = data.step_seconds(con)
    dx, dy = ddf["x"].to_numpy(), ddf["y"].to_numpy()
    goals = {g: plan.goal_circle(g) for g in plan.goal_areas}
    keys, las = data.lasers(con, cv["trial_id"].tolist())
    st = data.steps(con, cv["trial_id"].tolist())
    tid = keys["trial_id"].to_numpy()
    starts = np.flatnonzero(np.r_[True, tid[1:] != tid[:-1]])
    bounds = dict(zip(tid[starts], zip(starts, np.r_[starts[1:], len(tid)])))
    room_of_start = {a: plan.room_of([[plan.areas[a].x, plan.areas[a].y]])[0] for a in set(cv["start_area"])}
    storage_cond, storage_room = f"{STORAGE[0]}-{STORAGE[1]}", STORAGE[2]
    shown = {(b.start, b.goal) for b in plan.behaviors}  # the demonstrated routes
    rows = []
    for _, r in cv.iterrows():
        a, b = bounds[r["trial_id"]]
        px, py, memb = sensory_track(las[a:b], dlaser, dx, dy, membership=True)
        g, k = place_reach(px, py, goals)
        res = outcome(r["goal_area"], g)
        room = room_of_start[r["start_area"]]
        first = np.column_stack([px[:FIRST_STEPS], py[:FIRST_STEPS]])
        ok = np.isfinite(first).all(axis=1)
        share = float(plan.in_room(room, first[ok]).sum() / max(ok.sum(), 1)) if room is not None and ok.any() else np.nan
        move = np.hypot(np.diff(px), np.diff(py))
        row = {"trial_id": r["trial_id"], "condition": r["condition"], "start_area": r["start_area"],
               "goal_area": r["goal_area"], "demonstrated": (r["start_area"], r["goal_area"]) in shown,
               "outcome": r["outcome"], "sensory_place_goal": g,
               "sensory_place_outcome": res, "coherent": res == Outcome.CORRECT and coherent_before(px, py, k),
               "start_room_share": share, "jumps": int((move > JUMP_M).sum()),
               "recorded_like": float(np.mean(memb[np.isfinite(memb)] >= RESEMBLES)) if np.isfinite(memb).any() else np.nan,
               "exit_path_s": np.nan,
               "exit_place_s": np.nan}
        if r["condition"] == storage_cond and storage_room in plan.rooms:
            s = st.iloc[a:b]
            row["exit_path_s"] = _exit_s(plan, storage_room, s["x"].to_numpy(), s["y"].to_numpy(), step)
            row["exit_place_s"] = _exit_s(plan, storage_room, px, py, step)
        rows.append(row)
    return pd.DataFrame(rows, columns=cols)


def _exit_s(plan, room: str, x, y, step_seconds: float) -> float:
    """The time of the first step outside ``room`` after starting in it (NaN: never, or not in it)."""
    xy = np.column_stack([x, y])
    ok = np.isfinite(xy).all(axis=1)
    inside = np.zeros(len(xy), dtype=bool)
    if ok.any():
        inside[ok] = plan.in_room(room, xy[ok])
    k = metrics.room_exit_index(inside[ok])
    return float(np.flatnonzero(ok)[k] * step_seconds) if k is not None else np.nan


def overt_exits(con, plan=None) -> np.ndarray:
    """Storage-room exit times (s) of the overt runs of the storage condition, by the true path."""
    plan, _ = data.rooms_plan(data.plan_from_log(con) if plan is None else plan)
    tr = data.trials(con)
    sel = tr[(tr["mode"] == "overt") & (tr["condition"] == f"{STORAGE[0]}-{STORAGE[1]}")]
    if not len(sel) or STORAGE[2] not in plan.rooms:
        return np.zeros(0)
    st = data.steps(con, sel["trial_id"].tolist())
    step = data.step_seconds(con)
    return np.array([_exit_s(plan, STORAGE[2], g["x"].to_numpy(), g["y"].to_numpy(), step)
                     for _, g in st.groupby("trial_id", sort=True)])


def summary(con, plan=None) -> dict:
    """One log's row of the comparison: learner, seed, overt shares, covert shares by path, by
    sensory place and coherent, start-room share, jumps per run (median) and storage exits
    (medians). Shares are fractions of the mode's runs."""
    plan = data.plan_from_log(con) if plan is None else plan
    tr = data.trials(con)
    ov = tr[tr["mode"] == "overt"]
    runs = covert_runs(con, plan)
    facts = data.run_facts(con)
    share = (lambda s, v: float((s == v).mean()) if len(s) else np.nan)
    med = (lambda a: float(np.nanmedian(a)) if np.isfinite(np.asarray(a, float)).any() else np.nan)
    ex = overt_exits(con, plan)
    return {"learner": facts.get("learner"), "seed": facts.get("seed"), "overt runs": len(ov),
            "overt correct": share(ov["outcome"], Outcome.CORRECT),
            "overt other goal": share(ov["outcome"], Outcome.WRONG_GOAL),
            "overt failed": share(ov["outcome"], Outcome.FAILED), "covert runs": len(runs),
            "covert path correct": share(runs["outcome"], Outcome.CORRECT),
            "covert sensory place correct": share(runs["sensory_place_outcome"], Outcome.CORRECT),
            "covert coherent": float(runs["coherent"].mean()) if len(runs) else np.nan,
            "start room, first 10 covert steps": float(runs["start_room_share"].mean()) if len(runs) else np.nan,
            "jumps per covert run (median)": med(runs["jumps"]),
            "covert percepts like a recorded one": float(runs["recorded_like"].mean()) if len(runs) else np.nan,
            "storage exit overt (s, median)": med(ex),
            "storage exit covert, path (s, median)": med(runs["exit_path_s"]),
            "storage exit covert, place (s, median)": med(runs["exit_place_s"])}


def table(rows: list[dict]) -> pd.DataFrame:
    """The comparison as printed (docs/baselines.md, the report): percentages, seconds."""
    df = pd.DataFrame(rows)
    if not len(df):
        return df
    pct = (lambda v: "–" if pd.isna(v) else f"{100 * v:.0f}")
    sec = (lambda v: "never" if pd.isna(v) else f"{v:.1f}")
    return pd.DataFrame({
        "learner": df["learner"], "seed": df["seed"],
        "overt c / o / f (%)": [f"{pct(a)} / {pct(b)} / {pct(c)}" for a, b, c in
                                zip(df["overt correct"], df["overt other goal"], df["overt failed"])],
        "covert correct: path (%)": df["covert path correct"].map(pct),
        "sensory place (%)": df["covert sensory place correct"].map(pct),
        "coherent (%)": df["covert coherent"].map(pct),
        "start room, first 10 (%)": df["start room, first 10 covert steps"].map(pct),
        "jumps per run": df["jumps per covert run (median)"].map(lambda v: "–" if pd.isna(v) else f"{v:.0f}"),
        "covert percepts like a recorded one (%)": df["covert percepts like a recorded one"].map(pct),
        "storage exit s: overt / covert path / covert place": [
            f"{sec(a)} / {sec(b)} / {sec(c)}" for a, b, c in zip(df["storage exit overt (s, median)"],
                                                                df["storage exit covert, path (s, median)"],
                                                                df["storage exit covert, place (s, median)"])]})


def main(argv=None) -> int:
    """``python -m analysis.reenactment LOG [LOG ...] [--by-route]``: the comparison table of the
    logs (a row each, a mean row per learner), as markdown; ``--by-route`` adds the covert shares
    of demonstrated and novel routes apart."""
    import argparse
    import sys

    from psl_repro import eventlog
    from psl_repro.errors import UsageError

    p = argparse.ArgumentParser(description="covert reenactment by one instrument, a row per log (docs/baselines.md)")
    p.add_argument("logs", nargs="+", help="run logs (log.duckdb)")
    p.add_argument("--by-route", action="store_true", help="covert shares per log, demonstrated and novel routes apart")
    args = p.parse_args(argv)
    rows, routes = [], []
    try:
        for path in args.logs:
            con = eventlog.open_log(path, read_only=True)
            try:
                data.check_log(con)
                rows.append(summary(con))
                if args.by_route:
                    for shown, g in covert_runs(con).groupby("demonstrated", sort=False):
                        routes.append({"learner": rows[-1]["learner"], "seed": rows[-1]["seed"],
                                       "routes": "demonstrated" if shown else "novel", "runs": len(g),
                                       "path (%)": round(100 * (g["outcome"] == Outcome.CORRECT).mean()),
                                       "sensory place (%)": round(100 * (g["sensory_place_outcome"]
                                                                         == Outcome.CORRECT).mean()),
                                       "coherent (%)": round(100 * g["coherent"].mean()),
                                       "jumps (median)": float(g["jumps"].median())})
            finally:
                con.close()
            print(f"{path}: done", file=sys.stderr, flush=True)
    except (UsageError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    df = pd.DataFrame(rows)
    pooled = []
    for learner, g in df.groupby("learner", sort=False):
        if len(g) > 1:
            w = {c: g[c].mean() for c in g.columns if c not in ("learner", "seed") and not c.startswith(("jumps", "storage"))}
            w.update({c: g[c].median() for c in g.columns if c.startswith(("jumps", "storage"))})
            pooled.append({"learner": learner, "seed": "mean", **w})
    for t in [table(rows + pooled)] + ([pd.DataFrame(routes)] if routes else []):
        print("| " + " | ".join(t.columns) + " |\n|" + "---|" * len(t.columns))
        for _, r in t.iterrows():
            print("| " + " | ".join(str(v) for v in r) + " |")
        print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
