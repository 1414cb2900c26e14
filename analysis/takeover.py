"""Why overt runs of a demonstrated condition miss their goal: taken over, or lost on the route
(docs/world.md, "Overt control: the take-over").

Words used here:

- the *route* of a behaviour: every pose of its demonstrations;
- a hypothesis's *origin*: the behaviour of the demonstration its target was recorded in (its
  provenance, docs/psl.md). A drawn hypothesis of another origin drives the robot as that
  behaviour's demonstration drove, whatever its confidence records say;
- a run's *turn-away* step: the first step from which the robot stays farther than
  ``OFF_ROUTE_M`` from every pose of the route for ``OFF_ROUTE_STEPS`` steps (or to its end);
- the *window*: the ``WINDOW_STEPS`` steps before the turn-away, or before the end of a run
  that never left the route.

For each lost run of a behaviour's own condition (start → goal, every context trained) the log
gives the drawn hypotheses (``trial_events.source_demo_id``) and the fallback steps of the
window. What it does not hold, the matching set and the powers of the draw, is recomputed from
the model and the logged events through the engine's own rules: the history the runner built
(``trials/history.py``), the matching and power of ``PSL.powers`` (eq. 8, the weights of the
run's draw) under the logged λ; the recomputed number of matches is checked against the logged
one at every step. Along the route, the same is done for the history an overt robot driving
the route's first demonstration exactly would have. The demonstration check's runs (PSL trained
on the behaviour alone, where no other origin exists) are rerun through
``verification.check_trials`` with the log's seed and settings (deterministic); the rerun's
correct count is compared with the logged one.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from psl_repro.outcomes import Outcome

#: farther than this from every demonstrated pose of the route (m) ...
OFF_ROUTE_M = 0.5
#: ... for this many steps (1 s): the course has turned away from the route
OFF_ROUTE_STEPS = 20
#: the steps before the turn-away that are read (2 s)
WINDOW_STEPS = 40
#: a run is *taken over* when at least this share of the window's PSL steps drew another origin
TAKEN_OVER_SHARE = 0.5
#: verdicts, in the order the report lists them
VERDICTS = ("taken over", "left the route (own hypotheses)", "lost (fallback)", "stopped on the route")


def turn_away(dist: np.ndarray, off_m: float = OFF_ROUTE_M, dwell: int = OFF_ROUTE_STEPS) -> int | None:
    """First step t with ``dist[t : t + dwell] > off_m`` throughout (a shorter rest of the run
    counts when it reaches the end); None when the run never turns away."""
    off = np.asarray(dist, float) > off_m
    n = len(off)
    if not off.any():
        return None
    # length of the run of off-route steps starting at each step
    run = np.zeros(n + 1, dtype=np.int64)
    for t in range(n - 1, -1, -1):
        run[t] = run[t + 1] + 1 if off[t] else 0
    ok = (run[:n] >= dwell) | (off & (run[:n] == n - np.arange(n)))
    hits = np.flatnonzero(ok)
    return int(hits[0]) if hits.size else None


def takeover_onset(fallback: np.ndarray, source_demo: np.ndarray, origin_of_demo: dict, own: str, end: int,
                   span: int = OFF_ROUTE_STEPS) -> int | None:
    """Where the take-over began: the first step of the last stretch before ``end`` over which
    every trailing ``span`` steps drew mostly (>= TAKEN_OVER_SHARE of PSL's draws) targets of
    another origin than ``own``; None when the steps just before ``end`` were not such."""
    other = np.zeros(end)
    drew = np.zeros(end)
    for t in range(end):
        if not fallback[t] and pd.notna(source_demo[t]):
            drew[t] = 1.0
            other[t] = float(origin_of_demo.get(int(source_demo[t])) != own)
    if end == 0:
        return None
    c_o, c_d = np.r_[0.0, np.cumsum(other)], np.r_[0.0, np.cumsum(drew)]
    t = np.arange(end)
    lo = np.maximum(0, t + 1 - span)
    n_d = c_d[t + 1] - c_d[lo]
    mostly = (n_d > 0) & ((c_o[t + 1] - c_o[lo]) >= TAKEN_OVER_SHARE * np.maximum(n_d, 1))
    if not mostly[-1]:
        return None
    k = end - 1
    while k > 0 and mostly[k - 1]:
        k -= 1
    return int(max(0, k + 1 - span))


def verdict(turned: bool, other_share: float, fallback_share: float) -> str:
    """The cause named for a lost run (``VERDICTS``)."""
    if not turned:
        return VERDICTS[3]
    if fallback_share >= 0.5:
        return VERDICTS[2]
    if other_share >= TAKEN_OVER_SHARE:
        return VERDICTS[0]
    return VERDICTS[1]


@dataclass(frozen=True)
class Route:
    """Every demonstrated pose of one behaviour, and how far along its demonstration it lies."""

    behavior: str
    context: str
    xy: np.ndarray  # (N, 2)
    along: np.ndarray  # (N,) metres driven from the demonstration's start
    length: float  # median length of the behaviour's demonstrations (m)

    @classmethod
    def of(cls, demos, behavior: str) -> "Route":
        own = [d for d in demos if d.behavior == behavior]
        xy, along, lengths = [], [], []
        for d in own:
            p = np.column_stack([d.x, d.y]).astype(float)
            s = np.r_[0.0, np.cumsum(np.hypot(*np.diff(p, axis=0).T))]
            xy.append(p)
            along.append(s)
            lengths.append(s[-1])
        return cls(behavior, own[0].context, np.vstack(xy), np.concatenate(along), float(np.median(lengths)))

    def nearest(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """Distance to the route and the metres along it of the nearest demonstrated pose."""
        from scipy.spatial import cKDTree

        d, i = cKDTree(self.xy).query(np.column_stack([x, y]))
        return d, self.along[i]


class Model:
    """A log's model and what the diagnosis needs of it: the origin of every hypothesis."""

    def __init__(self, psl, demos, places):
        self.psl = psl
        self.contexts = tuple(psl.contexts)
        ctx_of_demo = {d.demo_id: d.context for d in demos}
        seq_ctx = np.array([self.contexts.index(ctx_of_demo[int(i)]) for i in places.demo_ids], dtype=np.int64)
        src = np.asarray(psl.sources(), dtype=np.int64).reshape(-1, 2)[:, 0]
        self.origin = np.where(src >= 0, seq_ctx[np.maximum(src, 0)], -1)
        # C_C(h) of every hypothesis, read once: elementwise, so each step's rows are the same bits
        self.confidence = psl.context_confidence(np.arange(len(self.origin)))

    def step(self, events: np.ndarray, t: int, lam: np.ndarray, split: bool = True
             ) -> tuple[np.ndarray, np.ndarray, dict | None]:
        """At step t: matching hypotheses per origin, their power per origin, and the power of
        each matching hypothesis (by id) with its split by record (None unless ``split``)."""
        from psl_repro.trials.history import history_window

        m, p = self.psl.powers(history_window(events, t, self.psl.history_length), lam)
        org = self.origin[m.ids]
        k = len(self.contexts)
        ok = org >= 0
        counts = np.bincount(org[ok], minlength=k)
        power = np.bincount(org[ok], weights=p[ok], minlength=k)
        if not split:
            return counts, power, None
        # each power split by the context whose record gave it (its share of eq. 8's sum)
        w = self.confidence[m.ids] * lam[None, :]
        tot = w.sum(axis=1, keepdims=True)
        part = p[:, None] * np.divide(w, tot, out=np.zeros_like(w), where=tot > 0)
        # one bincount over (origin, record) pairs: each bin sums its rows in the same order
        c = part.shape[1]
        by_record = np.bincount((org[ok][:, None] * c + np.arange(c)).ravel(), weights=part[ok].ravel(),
                                minlength=k * c).reshape(k, c)
        return counts, power, {"ids": m.ids, "power": p, "origin": org, "by_record": by_record}


def _db_path(con) -> Path:
    row = con.execute("SELECT path FROM duckdb_databases() WHERE database_name = current_database()").fetchone()
    return Path(row[0])


def learned_context(con, check: bool = True):
    """The trial context of the log's run, its model loaded from the log's model file, or None (no
    model, or its file is gone; the diagnosis then says so). With ``check``, None also for a log
    the diagnosis reads no model of (not PSL, or no goal-directed trials)."""
    from analysis import data
    from psl_repro.config import logged_trial_settings
    from psl_repro.errors import UsageError
    from psl_repro.single import context_from_connection
    from psl_repro.trials.runner import TrialSettings

    if check:
        n, goals = con.execute("SELECT count(*), count(goal_area) FROM trials").fetchone()
        if not n or not goals or data._learner(con) != "psl":
            return None
    try:  # through this connection: run-all's report holds the log open for writing
        return context_from_connection(con, _db_path(con).parent, TrialSettings(**logged_trial_settings(con)))
    except UsageError:
        return None


def _model(con, demos, learned=None):
    """The log's model with its origins, or None (no model file, or not PSL). ``learned``: the
    trial context the log's trials ran with (its ``psl`` and ``places``), when the caller holds it
    in memory (run-all): the model file is then not loaded again."""
    ctx = learned_context(con, check=False) if learned is None else learned
    if ctx is None:
        return None
    if not hasattr(ctx.psl, "powers") or ctx.places is None:
        return None
    return Model(ctx.psl, demos, ctx.places)


def _events(steps: pd.DataFrame, laser: np.ndarray, settings: dict) -> np.ndarray:
    from psl_repro.trials.history import overt_events_from_log

    return overt_events_from_log(steps["u_lin"].to_numpy(), steps["u_ang"].to_numpy(), laser,
                                 steps["fallback"].to_numpy().astype(bool), settings.get("overt_history", "events"),
                                 settings.get("overt_first_event", "no_command"))


def run_diagnosis(steps: pd.DataFrame, laser: np.ndarray, route: Route, origin_of_demo: dict, model: Model | None,
                  lam: np.ndarray | None, settings: dict) -> dict:
    """One overt run's diagnosis: where it turned away, who drove the window, and (with a
    model) the powers of its draws. ``steps``: one run's trial_events rows in step order."""
    dist, along = route.nearest(steps["x"].to_numpy(), steps["y"].to_numpy())
    n = len(steps)
    t_off = turn_away(dist)
    end = n if t_off is None else t_off
    lo = max(0, end - WINDOW_STEPS)
    win = steps.iloc[lo:end]
    fb = win["fallback"].to_numpy().astype(bool)
    src = win["source_demo_id"].to_numpy()
    drawn = [origin_of_demo.get(int(s)) for s, f in zip(src, fb) if not f and pd.notna(s)]
    n_drawn = len(drawn)
    share = {c: (sum(o == c for o in drawn) / n_drawn if n_drawn else float("nan")) for c in origin_of_demo.values()}
    other = 1.0 - share.get(route.context, float("nan")) if n_drawn else float("nan")
    onset = takeover_onset(steps["fallback"].to_numpy().astype(bool), steps["source_demo_id"].to_numpy(),
                           origin_of_demo, route.context, end)
    at = steps.iloc[min(end, n - 1)]
    row = {"turned_away": t_off is not None, "turn_step": end if t_off is not None else None,
           "turn_t": float(at["t"]), "turn_x": float(at["x"]), "turn_y": float(at["y"]),
           "turn_along_m": float(along[min(end, n - 1)]), "max_along_m": float(np.max(along[:end])) if end else 0.0,
           "onset_step": onset, "onset_along_m": float(along[onset]) if onset is not None else float("nan"),
           "onset_x": float(steps["x"].iloc[onset]) if onset is not None else float("nan"),
           "onset_y": float(steps["y"].iloc[onset]) if onset is not None else float("nan"),
           "end_x": float(steps["x"].iloc[-1]), "end_y": float(steps["y"].iloc[-1]),
           "window_steps": int(len(win)), "window_fallback": float(fb.mean()) if len(fb) else float("nan"),
           "drawn_other": other, **{f"drawn_{c}": v for c, v in share.items()}}
    row["verdict"] = verdict(t_off is not None, 0.0 if np.isnan(other) else other,
                             row["window_fallback"] if len(fb) else 0.0)
    if model is None or lam is None:
        return row
    ev = _events(steps, laser, settings)
    route_k = model.contexts.index(route.context)
    p_leave, ratio, none_route, mismatched = [], [], 0, 0
    other_power = np.zeros(len(model.contexts))  # other origins' power in the window, by record context
    hyp = steps["hypothesis_id"].to_numpy()
    logged_n = steps["n_matching"].to_numpy()
    fallback = steps["fallback"].to_numpy()
    for t in range(lo, end):
        counts, power, each = model.step(ev, t, lam)
        if len(each["ids"]) != int(logged_n[t]):
            mismatched += 1
        total = power.sum()
        if total > 0:
            p_leave.append(1.0 - power[route_k] / total)
            other_power += np.delete(each["by_record"], route_k, axis=0).sum(axis=0) / total
        h = hyp[t]
        if pd.isna(h) or bool(fallback[t]):
            continue
        pos = np.searchsorted(each["ids"], int(h))
        if pos >= len(each["ids"]) or each["ids"][pos] != int(h):
            mismatched += 1
            continue
        if each["origin"][pos] != route_k:
            own = each["power"][each["origin"] == route_k]
            if own.size == 0 or own.max() <= 0:
                none_route += 1
            else:
                ratio.append(each["power"][pos] / own.max())
    row.update({"p_leave": float(np.mean(p_leave)) if p_leave else float("nan"),
                "winner_vs_best_route": float(np.median(ratio)) if ratio else float("nan"),
                "steps_without_route_candidate": none_route, "recompute_mismatches": mismatched,
                "other_power_via_route_record": (float(other_power[route_k] / other_power.sum())
                                                 if other_power.sum() > 0 else float("nan"))})
    return row


def route_sharing(route_demo, route: Route, model: Model, lam: np.ndarray, settings: dict) -> pd.DataFrame:
    """Along one demonstration of the route: the matches per origin and the power share of
    the other origins, for the history an overt robot driving it exactly would build."""
    from psl_repro import events as E
    from psl_repro.trials.history import overt_events_from_log

    d = route_demo
    ev = overt_events_from_log(d.u_lin, d.u_ang, np.asarray(d.laser, float), np.zeros(len(d.x), bool),
                               settings.get("overt_history", "events"), settings.get("overt_first_event", "no_command"))
    assert ev.shape[1] == E.D
    along = np.r_[0.0, np.cumsum(np.hypot(np.diff(d.x), np.diff(d.y)))]
    k = model.contexts.index(route.context)
    rows = []
    for t in range(len(ev)):
        counts, power, _ = model.step(ev, t, lam, split=False)
        total = power.sum()
        rows.append({"step": t, "x": float(d.x[t]), "y": float(d.y[t]), "along_m": float(along[t]),
                     **{f"n_{c}": int(n) for c, n in zip(model.contexts, counts)},
                     "other_power_share": float(1.0 - power[k] / total) if total > 0 else float("nan")})
    return pd.DataFrame(rows)


def _lam(con, trial_id: int, contexts) -> np.ndarray | None:
    sig = con.execute('SELECT context, "lambda" FROM context_signals WHERE trial_id = ? AND step = 0',
                      [int(trial_id)]).fetchall()
    if not sig:
        return None
    got = dict(sig)
    return np.array([float(got[c]) for c in contexts]) if set(got) >= set(contexts) else None


def _check_runs(con, plan, behavior, demos, route: Route, settings: dict, origin_of_demo: dict) -> tuple[pd.DataFrame, str]:
    """The check's failed runs of ``behavior`` diagnosed, and a note: as the log holds them (logged
    since the check keeps its failed runs, ``verification.failed_run``), else rerun."""
    from psl_repro.verification import failed_runs_key

    has = con.execute("SELECT count(*) FROM information_schema.tables WHERE table_name = 'demo_verifications'").fetchone()
    v = con.execute("SELECT runs, correct, epochs, run_id FROM demo_verifications WHERE behavior = ? ORDER BY rowid "
                    "DESC LIMIT 1", [behavior.name]).fetchone() if has[0] else None
    if v is None:
        return pd.DataFrame(), "the log holds no demonstration check"
    runs, logged_correct, epochs = (int(x) for x in v[:3])
    if logged_correct >= runs:
        return pd.DataFrame(), f"the check drove {behavior.name} {logged_correct} of {runs} correct: nothing to diagnose"
    got = con.execute("SELECT value FROM meta WHERE key = ?", [failed_runs_key(v[3], behavior.name)]).fetchone()
    if got is not None:
        rows = []
        for run in json.loads(got[0]):
            st = logged_check_steps(run)
            r = run_diagnosis(st, np.zeros((len(st), 0)), route, origin_of_demo, None, None, settings)
            rows.append({"repetition": run["repetition"], "outcome": run["outcome"], "reached_goal": run["reached_goal"],
                         "end_reason": run["end_reason"], "n_collisions": run["n_collisions"], **r})
        return pd.DataFrame(rows), (f"{runs - logged_correct} failed run(s) of {runs}, as the check logged them "
                                    "(not rerun)")
    return _rerun_check(con, plan, behavior, demos, route, settings, origin_of_demo, runs, logged_correct, epochs)


def logged_check_steps(run: dict) -> pd.DataFrame:
    """A failed check run's steps as the check logged them (``verification.failed_run``)."""
    return pd.DataFrame({k: np.asarray(run["steps"][k], dtype=float) for k in run["steps"]})


def rerun_check_steps(res) -> pd.DataFrame:
    """A rerun check trial's steps (a ``TrialResult``), as :func:`run_diagnosis` reads them."""
    e = res.events
    st = pd.DataFrame({k: e[k] for k in ("t", "x", "y", "u_lin", "u_ang", "fallback")})
    st["source_demo_id"] = np.ma.filled(np.ma.asarray(e["source_demo_id"]).astype(float), np.nan)
    return st


def _rerun_check(con, plan, behavior, demos, route: Route, settings: dict, origin_of_demo: dict, runs: int,
                 logged_correct: int, epochs: int) -> tuple[pd.DataFrame, str]:
    """A log written before the check kept its failed runs: the check rerun from the log's seed."""
    from psl_repro.psl.params import PSLParams
    from psl_repro.trials.runner import TrialSettings
    from psl_repro.verification import check_trials

    seed = con.execute("SELECT value FROM meta WHERE key = 'config_json'").fetchone()
    seed = json.loads(seed[0])["seed"] if seed else 0
    pj = con.execute("SELECT params_json FROM models ORDER BY rowid DESC LIMIT 1").fetchone()
    params = PSLParams.from_json(pj[0])
    rows, correct = [], 0
    for rep, res in enumerate(check_trials(plan, behavior, demos, epochs, seed, runs, TrialSettings(**settings),
                                           params, places=True)):
        correct += res.row["outcome"] == Outcome.CORRECT
        if res.row["outcome"] == Outcome.CORRECT:
            continue
        st = rerun_check_steps(res)
        r = run_diagnosis(st, np.asarray(res.events["laser"], float), route, origin_of_demo, None, None, settings)
        rows.append({"repetition": rep, "outcome": res.row["outcome"], "reached_goal": res.row["reached_goal"],
                     "end_reason": res.row["end_reason"], "n_collisions": int(res.row["n_collisions"]), **r})
    note = (f"rerun of the check: {correct} of {runs} correct, as logged" if correct == logged_correct else
            f"rerun of the check: {correct} of {runs} correct, the log says {logged_correct}: the rerun differs")
    return pd.DataFrame(rows), note


def diagnose(con, behaviors: tuple[str, ...] | None = None, check: bool = True, learned=None) -> dict:
    """The diagnosis of a log: ``{"available", "why", "runs", "routes", "check", "check_notes"}``.

    ``runs``: one row per lost overt run of each behaviour's own condition; ``routes``: per
    behaviour, the route-sharing frame of its first demonstration; ``check``: one row per failed
    check run (rerun); ``check_notes``: per behaviour, what the rerun gave. ``learned``: the
    trial context the trials ran with, if the caller holds it (:func:`_model`).
    """
    from analysis import data
    from psl_repro.config import logged_trial_settings
    from psl_repro.demos.record import load_demos
    from psl_repro.trials.from_demos import used_demos

    out = {"available": False, "why": "", "runs": pd.DataFrame(), "routes": {}, "check": pd.DataFrame(),
           "check_notes": {}, "contexts": ()}
    tr = data.trials(con)
    if not len(tr) or data._learner(con) != "psl" or tr["goal_area"].isna().all():
        out["why"] = "needs a PSL log with goal-directed trials"
        return out
    plan = data.plan_from_log(con)
    meta = dict(con.execute("SELECT key, value FROM meta").fetchall())
    demos = used_demos(load_demos(con), json.loads(meta.get("config_json", "{}")).get("demos_per_behavior", 4))
    settings = logged_trial_settings(con)
    model = _model(con, demos, learned)
    origin_of_demo = {d.demo_id: d.context for d in demos}
    out["contexts"] = tuple(dict.fromkeys(d.context for d in demos))
    rows, checks = [], []
    for b in plan.behaviors:
        if behaviors is not None and b.name not in behaviors:
            continue
        if not any(d.behavior == b.name for d in demos):
            continue
        route = Route.of(demos, b.name)
        own = tr[(tr["mode"] == "overt") & (tr["start_area"] == b.start) & (tr["goal_area"] == b.goal)]
        lost = own[own["outcome"] != Outcome.CORRECT]
        lam = None
        if model is not None and len(lost):
            lam = _lam(con, int(own["trial_id"].iloc[0]), model.contexts)
            first = next(d for d in demos if d.behavior == b.name)
            if lam is not None:
                out["routes"][b.name] = route_sharing(first, route, model, lam, settings)
        if len(lost):
            st = con.execute(f"SELECT trial_id, step, t, x, y, u_lin, u_ang, fallback, n_matching, hypothesis_id, "
                             f"source_demo_id FROM trial_events WHERE trial_id IN {data._in(lost['trial_id'])} "
                             "ORDER BY trial_id, step").df()
            _, laser = data.lasers(con, lost["trial_id"])
            for tid, g in st.groupby("trial_id", sort=True):
                trow = lost[lost["trial_id"] == tid].iloc[0]
                r = run_diagnosis(g.reset_index(drop=True), laser[g.index.to_numpy()], route, origin_of_demo, model,
                                  lam, settings)
                rows.append({"behavior": b.name, "condition": trow["condition"], "trial_id": int(tid),
                             "repetition": int(trow["repetition"]), "outcome": trow["outcome"],
                             "reached_goal": trow["reached_goal"], "n_collisions": int(trow["n_collisions"]), **r})
        if check:
            c, note = _check_runs(con, plan, b, demos, route, settings, origin_of_demo)
            out["check_notes"][b.name] = note
            if len(c):
                checks.append(c.assign(behavior=b.name))
    out["runs"] = pd.DataFrame(rows)
    out["check"] = pd.concat(checks, ignore_index=True) if checks else pd.DataFrame()
    out["available"] = True
    out["model"] = model is not None
    return out


def diagnose_or_why(con, learned=None) -> dict:
    """:func:`diagnose`, or, when it fails, an unavailable diagnosis naming the error (a broken
    diagnosis must not lose the report; the traceback is printed)."""
    try:
        return diagnose(con, learned=learned)
    except Exception as exc:
        from psl_repro import crash

        if crash.disk_full(exc):
            raise
        import traceback

        traceback.print_exc()
        return {"available": False, "why": f"{type(exc).__name__}: {exc}".splitlines()[0], "runs": pd.DataFrame(),
                "routes": {}, "check": pd.DataFrame(), "check_notes": {}, "contexts": ()}


def verdict_counts(frame: pd.DataFrame) -> pd.DataFrame:
    """Runs per behaviour and verdict (columns in ``VERDICTS`` order)."""
    if not len(frame):
        return pd.DataFrame()
    t = frame.groupby(["behavior", "verdict"]).size().unstack(fill_value=0)
    return t.reindex(columns=[v for v in VERDICTS if v in t.columns]).reset_index()


def _where(x, y) -> str:
    return "–" if pd.isna(x) else f"({x:.1f}, {y:.1f})"


def behaviour_table(diag: dict) -> pd.DataFrame:
    """One row per behaviour with lost overt runs: their verdicts and, for the taken-over ones,
    medians of where and how (the report's table)."""
    runs = diag.get("runs")
    if runs is None or not len(runs):
        return pd.DataFrame()
    rows = []
    for b, g in runs.groupby("behavior", sort=False):
        t = g[g["verdict"] == VERDICTS[0]]
        row = {"behaviour": b, "lost runs": len(g), **{v: int((g["verdict"] == v).sum()) for v in VERDICTS}}
        med = (lambda c: float(t[c].median()) if len(t) and c in t and t[c].notna().any() else float("nan"))
        row.update({
            "take-over began (m along)": med("onset_along_m"),
            "began at": _where(med("onset_x"), med("onset_y")),
            "turned away (m along)": med("turn_along_m"),
            "turned away at": _where(med("turn_x"), med("turn_y")),
            "drawn other origins (2 s before)": med("drawn_other"),
            "other origins' power share": med("p_leave"),
            "other drawn, no route candidate": med("steps_without_route_candidate") / WINDOW_STEPS
            if len(t) and "steps_without_route_candidate" in t else float("nan"),
            "others' power via the route's record": med("other_power_via_route_record"),
        })
        rows.append(row)
    return pd.DataFrame(rows)


def shared_stretch(route: pd.DataFrame, share: float = 0.2) -> tuple[float, float, float] | None:
    """On an exact drive: the first and last metres along the route where the other origins hold
    at least ``share`` of the power, and the largest share; None when nowhere."""
    if route is None or not len(route):
        return None
    s = route["other_power_share"].to_numpy(float)
    hit = np.flatnonzero(np.nan_to_num(s) >= share)
    if not hit.size:
        return None
    a = route["along_m"].to_numpy(float)
    return float(a[hit[0]]), float(a[hit[-1]]), float(np.nanmax(s))


def control_table(diag: dict) -> pd.DataFrame:
    """The lost runs that were not taken over (all context trained) beside the check's failed runs
    (the behaviour alone), by verdict: how many, where they turned away and where they ended
    (medians). The same places in both say the control fails on the route, not the take-over."""
    parts = []
    runs, check = diag.get("runs"), diag.get("check")
    if runs is not None and len(runs):
        parts.append(runs[runs["verdict"] != VERDICTS[0]].assign(source="overt trials, every context"))
    if check is not None and len(check):
        parts.append(check.assign(source="the check, the behaviour alone"))
    if not parts:
        return pd.DataFrame()
    df = pd.concat(parts, ignore_index=True)
    if not len(df):
        return pd.DataFrame()
    rows = []
    for (b, src, v), g in df.groupby(["behavior", "source", "verdict"], sort=False):
        rows.append({"behaviour": b, "runs of": src, "verdict": v, "runs": len(g),
                     "turned away (m along)": float(g["turn_along_m"].median()),
                     "turned away at": _where(g["turn_x"].median(), g["turn_y"].median()),
                     "ended at": _where(g["end_x"].median(), g["end_y"].median()),
                     "fallback (2 s before)": float(g["window_fallback"].median())})
    return pd.DataFrame(rows)


def focus(diag: dict) -> str | None:
    """The behaviour the figure shows: the one with the most lost overt runs (ties: plan order)."""
    runs = diag.get("runs")
    if not diag.get("available") or runs is None or not len(runs):
        return next(iter(diag.get("routes") or {}), None)
    return str(runs.groupby("behavior", sort=False).size().idxmax())


def statement(diag: dict) -> str | None:
    """The take-over of the focus behaviour in one paragraph, from the numbers; None without one."""
    b = focus(diag)
    runs = diag.get("runs")
    if b is None or runs is None or not len(runs):
        return None
    g = runs[runs["behavior"] == b]
    t = g[g["verdict"] == VERDICTS[0]]
    pc = (lambda v: "–" if pd.isna(v) else f"{100 * v:.0f} %")
    text = (f"**The take-over ({b})**: {len(t)} of its {len(g)} lost overt runs "
            f"{'was' if len(t) == 1 else 'were'} taken over")
    if not len(t):
        return text + "; the others were lost on the route (below)."
    st = shared_stretch(diag.get("routes", {}).get(b))
    text += (f". The take-over began a median {t['onset_along_m'].median():.1f} m along the route, at "
             f"{_where(t['onset_x'].median(), t['onset_y'].median())}")
    if st is not None:
        text += (f", on the stretch where an exact drive along the route already gives the other behaviours' "
                 f"hypotheses up to {pc(st[2])} of the draw's power ({st[0]:.1f}-{st[1]:.1f} m along it)")
    text += (f"; the course turned away a median {t['turn_along_m'].median():.1f} m along, at "
             f"{_where(t['turn_x'].median(), t['turn_y'].median())}. In the 2 s before, {pc(t['drawn_other'].median())} "
             f"of the drawn targets came from other behaviours' demonstrations")
    if "p_leave" in t and t["p_leave"].notna().any():
        text += (f"; recomputed, the other origins held {pc(t['p_leave'].median())} of the draw's power, in "
                 f"{pc(t['steps_without_route_candidate'].median() / WINDOW_STEPS)} of the steps another origin's "
                 f"target was drawn while no hypothesis of {b}'s origin had any power, and {pc(t['other_power_via_route_record'].median())} of the others' "
                 f"power came through their {b} records (λ of the goal), the rest through their own contexts' "
                 f"records at the smaller λ. A drawn winner of another origin had a median "
                 f"{t['winner_vs_best_route'].median():.2f} times the power of the best {b} candidate: many weak "
                 "matches outweigh a few strong ones in the roulette draw")
    return text + "."
