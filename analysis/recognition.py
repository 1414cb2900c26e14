"""λ modes and behaviour recognition, from the log alone (docs/recognition.md).

``destinations``: where the robot goes from each start under a λ mode without a goal (all,
recognition), overt and covert, under each judgement, with bootstrap intervals.
``settling``: how fast γ settles in those runs (the first step from which the most confident
context stays the one it ends on). ``latest`` and the table functions read what ``recognize``
wrote (tables ``recognitions``, ``recognition_streams``, ``recognition_signals``); the metric
rules are the engine's (``psl_repro/recognition.py``), so each has one implementation.
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd

from analysis import metrics
from psl_repro.recognition import EARLY, confusion, right_at, time_to_recognition, winners
from psl_repro.outcomes import STEP_SECONDS

#: judgement -> the trials column naming the goal it found (docs/psl.md, Goals)
JUDGED_GOAL = {"path": "reached_goal", "imagined place": "place_goal", "sensory": "sensory_goal"}
NONE = "none"


def lambda_modes(trials: pd.DataFrame) -> list[str]:
    """The λ modes of a log's trials (a log from before λ modes: goal)."""
    if not len(trials):
        return []
    col = trials["lambda_mode"] if "lambda_mode" in trials else pd.Series(["goal"] * len(trials))
    return list(dict.fromkeys(col.fillna("goal")))


def goalless(trials: pd.DataFrame) -> bool:
    """True when the log's trials have no goal (λ modes all and recognition)."""
    return bool(len(trials)) and bool(trials["goal_area"].isna().all())


def destinations(trials: pd.DataFrame, goals, seed: int = metrics.DEFAULT_SEED) -> pd.DataFrame:
    """Per λ mode, start, mode and judgement: runs, and for each goal (and none) the share of runs
    whose judgement found it first, with its 95 % bootstrap interval (``metrics.proportion_ci``)."""
    rows = []
    t = trials[trials["goal_area"].isna()]
    for (lam, start, mode), g in t.groupby(["lambda_mode", "start_area", "mode"], sort=False):
        for judgement, col in JUDGED_GOAL.items():
            found = g[col].fillna(NONE)
            row = {"λ mode": lam, "start": start, "mode": mode, "judgement": judgement, "runs": len(g)}
            for goal in [*goals, NONE]:
                x = (found == goal).to_numpy(float)
                lo, hi = metrics.proportion_ci(x, seed=seed)
                row[goal] = pct_ci(x.mean(), lo, hi)
            rows.append(row)
    df = pd.DataFrame(rows)
    if len(df):
        order = {m: i for i, m in enumerate(metrics.MODES)}
        df = df.sort_values(["λ mode", "mode", "start"], key=lambda s: s.map(order) if s.name == "mode" else s,
                            kind="stable").reset_index(drop=True)
    return df


def reached_shares(trials: pd.DataFrame, seed: int = metrics.DEFAULT_SEED) -> pd.DataFrame:
    """Per λ mode, mode and judgement: the share of runs reaching any goal, with its interval."""
    rows = []
    t = trials[trials["goal_area"].isna()]
    for (lam, mode), g in t.groupby(["lambda_mode", "mode"], sort=False):
        for judgement, col in JUDGED_GOAL.items():
            x = g[col].notna().to_numpy(float)
            lo, hi = metrics.proportion_ci(x, seed=seed)
            rows.append({"λ mode": lam, "mode": mode, "judgement": judgement, "runs": len(g),
                         "reached a goal": pct_ci(x.mean(), lo, hi)})
    return pd.DataFrame(rows)


def settling(signals: pd.DataFrame, step_seconds: float = STEP_SECONDS) -> pd.DataFrame:
    """Per trial (of ``context_signals`` rows): the context of the largest γ at the end, and the
    time from which the largest γ stays that context (NaN: a tie at the end). ``step_seconds``:
    the log's control step (data.step_seconds)."""
    rows = []
    for tid, g in signals.sort_values(["trial_id", "step", "context"]).groupby("trial_id", sort=True):
        ctx = sorted(g["context"].unique())
        gam = g["gamma"].to_numpy(float).reshape(-1, len(ctx))
        w = winners(gam)
        final = w[-1]
        k = time_to_recognition(w == final) if final >= 0 else None
        rows.append({"trial_id": int(tid), "final_context": ctx[final] if final >= 0 else None,
                     "settle_s": np.nan if k is None else k * step_seconds, "n_steps": len(w)})
    return pd.DataFrame(rows, columns=["trial_id", "final_context", "settle_s", "n_steps"])


def pct_ci(p, lo, hi) -> str:
    if p != p:
        return "–"
    if lo != lo:
        return f"{100 * p:.0f} %"
    return f"{100 * p:.0f} % [{100 * lo:.0f}, {100 * hi:.0f}]"


# ------------------------------------------------------------------ recognize's tables
def has_results(con) -> bool:
    names = {r[0] for r in con.execute("SELECT table_name FROM information_schema.tables").fetchall()}
    return "recognitions" in names and con.execute("SELECT count(*) FROM recognitions").fetchone()[0] > 0


def latest(con) -> pd.DataFrame:
    """The newest recognize run of each learner (``recognitions`` rows)."""
    if not has_results(con):
        return pd.DataFrame()
    return con.execute("""SELECT * FROM recognitions QUALIFY row_number() OVER (PARTITION BY learner
                          ORDER BY created_at DESC, recognition_id DESC) = 1 ORDER BY learner DESC""").df()


def streams(con, recognition_ids) -> pd.DataFrame:
    ids = list(recognition_ids)
    if not ids:
        return pd.DataFrame()
    return con.execute(f"SELECT * FROM recognition_streams WHERE recognition_id IN ({', '.join('?' * len(ids))}) "
                       "ORDER BY recognition_id, sigma, stream_id", ids).df()


def signals(con, recognition_id: str, sigma: float, stream_ids) -> pd.DataFrame:
    ids = [int(i) for i in stream_ids]
    return con.execute(f"SELECT stream_id, step, context, delta, gamma FROM recognition_signals WHERE recognition_id = ? "
                       f"AND sigma = ? AND stream_id IN ({', '.join(map(str, ids)) or 'NULL'}) ORDER BY stream_id, step, "
                       "context", [recognition_id, float(sigma)]).df()


def sigma_table(runs: pd.DataFrame, st: pd.DataFrame, kind: str = "holdout") -> pd.DataFrame:
    """Per learner and σ over the streams of ``kind``: final accuracy (k of n), mean share of steps
    right, median time to recognition as a share of the stream (never recognised: 100 %)."""
    rows = []
    for _, run in runs.iterrows():
        g = st[(st["recognition_id"] == run["recognition_id"]) & (st["kind"] == kind)]
        for sigma, s in g.groupby("sigma", sort=True):
            frac = s["recognition_fraction"].fillna(1.0)
            rows.append({"learner": run["learner"], "σ": float(sigma), "streams": len(s),
                         "final right": int(s["final_correct"].sum()),
                         "final accuracy": float(s["final_correct"].mean()),
                         "steps right": float(s["fraction_right"].mean()),
                         "median time to recognition": float(frac.median()),
                         "median time to recognition (s)": round(float(s["recognition_s"].fillna(s["duration_s"]).median()), 2),
                         "recognised": int(s["recognition_step"].notna().sum()),
                         "best": bool(np.isclose(sigma, run["best_sigma"]))})
    return pd.DataFrame(rows)


def early_table(con, runs: pd.DataFrame) -> pd.DataFrame:
    """Early recognition (issue 30): per learner and σ, how many held-out demonstrations have the
    true behaviour's γ largest at each share of EARLY of the stream (``recognition_signals``)."""
    rows = []
    for _, run in runs.iterrows():
        sig = con.execute("SELECT s.sigma, s.stream_id, s.step, s.context, s.gamma, r.truth FROM recognition_signals s "
                          "JOIN recognition_streams r ON r.recognition_id = s.recognition_id AND r.stream_id = s.stream_id "
                          "AND r.sigma = s.sigma WHERE s.recognition_id = ? ORDER BY s.sigma, s.stream_id, s.step, "
                          "s.context", [run["recognition_id"]]).df()
        for sigma, g in sig.groupby("sigma", sort=True):
            hits = {f: 0 for f in EARLY}
            n = 0
            for _, h in g.groupby("stream_id", sort=True):
                ctx = sorted(h["context"].unique())
                r = right_at(h["gamma"].to_numpy(float).reshape(-1, len(ctx)), ctx, h["truth"].iloc[0])
                n += 1
                for f in EARLY:
                    hits[f] += r[f]
            rows.append({"learner": run["learner"], "σ": float(sigma),
                         **{f"right at {f:.0%}": f"{hits[f]} of {n}" for f in EARLY}})
    return pd.DataFrame(rows)


def nested_of(run) -> dict | None:
    """recognize --nested's result of a run (its ``config_json``), or None."""
    try:
        return json.loads(run["config_json"]).get("nested")
    except (TypeError, ValueError):
        return None


def confusion_table(st: pd.DataFrame, recognition_id: str, sigma: float, kind: str = "holdout") -> pd.DataFrame:
    """Final guess (columns) against the true behaviour (rows) at one σ."""
    g = st[(st["recognition_id"] == recognition_id) & np.isclose(st["sigma"], sigma) & (st["kind"] == kind)]
    labels = sorted(set(g["truth"]) | set(g["final_guess"].dropna()))
    c = confusion(list(g["truth"]), [None if v is None or v != v else v for v in g["final_guess"]], labels)
    df = pd.DataFrame(c, index=labels, columns=[*labels, "tie"])
    df.index.name = "true \\ final"
    return df


def route_table(st: pd.DataFrame, recognition_id: str, sigma: float, kind: str = "novel_teleop") -> pd.DataFrame:
    """Per stream of ``kind`` at one σ (the drives along novel routes: one per route): its route
    (``condition``), truth, final guess, steps right and time to recognition (s; share)."""
    g = st[(st["recognition_id"] == recognition_id) & np.isclose(st["sigma"], sigma) & (st["kind"] == kind)]
    rows = [{"route": r["condition"], "truth": r["truth"], "duration (s)": round(float(r["duration_s"]), 2),
             "final guess": r["final_guess"] if isinstance(r["final_guess"], str) else "tie",
             "final right": bool(r["final_correct"]), "steps right": float(r["fraction_right"]),
             "time to recognition (s)": float(r["recognition_s"]) if pd.notna(r["recognition_s"]) else np.nan,
             "time to recognition": float(r["recognition_fraction"]) if pd.notna(r["recognition_fraction"]) else np.nan}
            for _, r in g.sort_values("stream_id").iterrows()]
    return pd.DataFrame(rows, columns=["route", "truth", "duration (s)", "final guess", "final right", "steps right",
                                       "time to recognition (s)", "time to recognition"])


def sigmas_of(run) -> list[float]:
    return [float(x) for x in json.loads(run["sigmas_json"])]


#: seconds after which a run counts as past its start (``own_behaviour``)
EARLY_S = 3.0


def own_behaviour(con, plan) -> pd.DataFrame:
    """Per mode and start of a goal-free log: runs, how many reached the goal the start's own
    demonstrated behaviour leads to (overt by the path, covert by the imagined place), and the
    share of steps driven by hypotheses from that behaviour's demonstrations (their provenance,
    ``trial_events.source_demo_id``) in the first ``EARLY_S`` s and after."""
    own = {b.start: b for b in plan.behaviors}
    tr = con.execute("SELECT trial_id, mode, start_area, CASE mode WHEN 'covert' THEN place_goal ELSE reached_goal "
                     "END AS goal FROM trials WHERE goal_area IS NULL").df()
    drv = con.execute(f"""SELECT e.trial_id, e.t >= {EARLY_S} AS late, d.behavior, count(*) AS n FROM trial_events e
                         JOIN demos d ON d.demo_id = e.source_demo_id JOIN trials t USING (trial_id)
                         WHERE t.goal_area IS NULL GROUP BY ALL""").df()
    drv = drv.merge(tr[["trial_id", "mode", "start_area"]], on="trial_id")
    rows = []
    for (mode, start), g in tr.groupby(["mode", "start_area"], sort=False):
        b = own.get(start)
        if b is None:
            continue
        d = drv[(drv["mode"] == mode) & (drv["start_area"] == start)]
        share = {late: (d.loc[(d["late"] == late) & (d["behavior"] == b.name), "n"].sum()
                        / max(1, d.loc[d["late"] == late, "n"].sum())) for late in (False, True)}
        rows.append({"mode": mode, "start": start, "own behaviour": b.name, "its goal": b.goal, "runs": len(g),
                     "reached its goal": int((g["goal"] == b.goal).sum()),
                     f"steps it drove, first {EARLY_S:g} s": pct_ci(share[False], np.nan, np.nan),
                     f"after {EARLY_S:g} s": pct_ci(share[True], np.nan, np.nan)})
    return pd.DataFrame(rows)
