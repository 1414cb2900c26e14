"""The two distortions of Section 7.1: the storage room (Figure 10) and the bed->elevator
abbreviation (Figure 11). Both read only the log.

Similarity measure (Figure 11). A percept (20 sectors) resembles a recorded one by PSL's
event membership with the paper's width ε = 1.6 m: ``max(0, 1 - max_s |p_s - q_s| / 1.6)``.

* *Elevator-approach resemblance* of a step: its best membership to the percepts the
  demonstrations of the goal's behaviour recorded on their last ``APPROACH_M`` metres before
  the goal circle (and inside it). Its *onset* is the first step where it stays at or above
  ``THRESHOLD`` for ``DWELL`` steps (the sensory classifier's rule).
* *Percept localisation*: each percept is placed where a demonstration recorded it. When
  the log holds imagined places (the provenance of each drawn hypothesis, see
  ``docs/psl.md``), that is exact: the percept of step t+1 is the recorded percept of the
  source step of row t. Otherwise (the first percept, which comes from the sensors, and older
  logs) it is the demonstration pose whose recorded percept it resembles most. Along a faithful simulation that place moves at the robot's
  speed (≤ 0.05 m a step); a *skip* is a step where it jumps forward along the goal
  behaviour's route by more than ``SKIP_M`` and stays ahead for ``DWELL`` steps. The skipped
  segment begins at the place localised just before the jump.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from analysis import data, metrics
from psl_repro import kernels as _kernels
from psl_repro.events import WIDTH_LASER
from psl_repro.outcomes import STEP_SECONDS

STORAGE = ("storage", "tv", "storage")  # start area, goal area, room (Figure 10)
ABBREVIATION = ("bed", "elevator")  # Figure 11
APPROACH_M = 3.0
THRESHOLD = 0.8
DWELL = 5
SKIP_M = 1.5
WIDTH = WIDTH_LASER  # the sensory classifier's membership width (psl_repro/trials/goals.py)
NEAR_ROUTE_M = 0.75  # a demonstration pose this close to the goal behaviour's route inherits its progress


# ------------------------------------------------------------------ storage room
def storage_room(con, start: str = STORAGE[0], goal: str = STORAGE[1], room: str = STORAGE[2], plan=None) -> dict:
    """Matching hypotheses over time, storage exit times and the δ test, per mode.

    Returns ``available`` (bool) and ``note``; when available also ``condition``, ``exits``
    (one row per run: trial_id, mode, exit_s), ``tests`` (metrics.room_error_tests on the
    condition's runs, with δ of the most confident context, i.e. the largest γ, at each step:
    the context that explains the current percepts), ``tests_goal_context`` (δ of the goal
    context instead, which never saw the storage room), ``tests_all_starts`` (the same over every run starting in ``start``),
    ``matching`` (per mode and 0.5 s bin: mean and quartiles of n_matching, runs), and
    ``steps`` (the condition's per-step frame with in_room and δ of the goal context). ``plan``: the
    log's floor plan (data.plan_from_log), when already read.
    """
    plan, rooms_src = data.rooms_plan(data.plan_from_log(con) if plan is None else plan)
    cond = f"{start}-{goal}"
    tr = data.trials(con)
    out = {"available": False, "condition": cond, "room": room, "rooms_source": rooms_src}
    if room not in plan.rooms:
        out["note"] = f"the floor plan defines no room {room!r} (rooms: {rooms_src})"
        return out
    starts = tr[tr["start_area"] == start]
    if not len(starts):
        out["note"] = f"the log holds no runs starting in {start!r}"
        return out
    ids = starts["trial_id"].tolist()
    sig = data.top_context_signals(con, ids).rename(columns={"top_delta": "delta"})
    st = data.steps(con, ids).merge(sig[["trial_id", "step", "delta", "goal_delta", "top_context"]],
                                    on=["trial_id", "step"], how="left")
    st = st.merge(starts[["trial_id", "mode", "condition"]], on="trial_id")
    st["in_room"] = plan.in_room(room, st[["x", "y"]].to_numpy())
    sel = st[st["condition"] == cond]
    exits = []
    for tid, g in sel.groupby("trial_id", sort=True):
        k = metrics.room_exit_index(g["in_room"].to_numpy())
        exits.append({"trial_id": tid, "mode": g["mode"].iloc[0], "n_steps": len(g),
                      "exit_s": float(g["t"].iloc[k]) if k is not None else np.nan})
    exits = pd.DataFrame(exits, columns=["trial_id", "mode", "n_steps", "exit_s"])
    bins = (sel["t"] // 0.5) * 0.5
    q = sel.assign(bin=bins).groupby(["mode", "bin"])["n_matching"]
    matching = pd.DataFrame({"mean": q.mean(), "q25": q.quantile(0.25), "q75": q.quantile(0.75),
                             "runs": sel.assign(bin=bins).groupby(["mode", "bin"])["trial_id"].nunique()}).reset_index()
    goal_delta = sel.drop(columns="delta").rename(columns={"goal_delta": "delta"})
    place_xy = sel[["place_x", "place_y"]].to_numpy(dtype=float)
    place_in = np.zeros(len(sel), dtype=bool)
    ok = np.isfinite(place_xy).all(axis=1)
    if ok.any():
        place_in[ok] = plan.in_room(room, place_xy[ok])
    out.update(available=len(sel) > 0, note="" if len(sel) else f"the log holds no {cond} runs", exits=exits,
               tests=metrics.room_error_tests(sel), tests_all_starts=metrics.room_error_tests(st),
               tests_goal_context=metrics.room_error_tests(goal_delta),
               matching=matching, steps=sel.reset_index(drop=True),
               percepts=start_percepts(sel.reset_index(drop=True), place_in, step_seconds=data.step_seconds(con)), n_runs=sel.groupby("mode")["trial_id"].nunique().to_dict())
    return out


# ------------------------------------------------------------------ bed -> elevator
def route_progress(demo_df: pd.DataFrame, behavior: str, goal_xyr) -> np.ndarray:
    """For every demonstration step: the remaining route length (m) to the goal circle along
    the nearest step of a ``behavior`` demonstration within NEAR_ROUTE_M, else NaN."""
    gx, gy, gr = goal_xyr
    ref_xy, ref_rem = [], []
    for _, g in demo_df[demo_df["behavior"] == behavior].groupby("demo_id", sort=True):
        x, y = g["x"].to_numpy(), g["y"].to_numpy()
        inside = np.flatnonzero(np.hypot(x - gx, y - gy) <= gr)
        k = int(inside[0]) if inside.size else len(x) - 1
        rem = np.zeros(len(x))
        rem[:k + 1] = metrics.path_length_to_end(x[:k + 1], y[:k + 1])
        ref_xy.append(np.column_stack([x, y]))
        ref_rem.append(rem)
    if not ref_xy:
        return np.full(len(demo_df), np.nan)
    ref_xy, ref_rem = np.vstack(ref_xy), np.concatenate(ref_rem)
    xy = demo_df[["x", "y"]].to_numpy(dtype=float)
    out = np.full(len(xy), np.nan)
    if not np.isfinite(ref_xy).all():  # a NaN is every row's argmin, whose distance fails the test
        return out
    q = np.flatnonzero(np.isfinite(xy).all(axis=1))
    j, d = _nearest_within(xy[q], ref_xy, NEAR_ROUTE_M)
    ok = d <= NEAR_ROUTE_M
    out[q[ok]] = ref_rem[j[ok]]
    return out


def _nearest_within(xy: np.ndarray, ref_xy: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Per point: the first (lowest-index) nearest of ``ref_xy`` by ``np.hypot`` and its distance,
    for points with a neighbour within ``radius`` (others: index 0, distance inf). The same index
    and distance as an argmin over all of ``ref_xy``; a k-d tree picks the few candidates to measure
    (docs/performance.md, Report)."""
    from scipy.spatial import cKDTree

    j, d = np.zeros(len(xy), dtype=np.int64), np.full(len(xy), np.inf)
    if not len(xy) or not len(ref_xy):
        return j, d
    tree = cKDTree(ref_xy)
    near, _ = tree.query(xy, distance_upper_bound=radius + 1e-9)
    has = np.flatnonzero(np.isfinite(near))
    if not len(has):
        return j, d
    # every point as near as the nearest (a margin far above rounding), so hypot's ties are all there
    cand = tree.query_ball_point(xy[has], r=near[has] + 1e-9)
    n = np.fromiter((len(c) for c in cand), dtype=np.int64, count=len(cand))
    qi = np.repeat(has, n)
    k = np.concatenate([np.asarray(c, dtype=np.int64) for c in cand if len(c)])
    dist = np.hypot(xy[qi, 0] - ref_xy[k, 0], xy[qi, 1] - ref_xy[k, 1])  # the full loop's arithmetic
    order = np.lexsort((k, dist, qi))  # per point: the smallest distance, ties the lowest index
    first = order[np.r_[True, qi[order][1:] != qi[order][:-1]]]
    j[qi[first]], d[qi[first]] = k[first], dist[first]
    return j, d


def find_skip(progress: np.ndarray, skip_m: float = SKIP_M, dwell: int = DWELL) -> int | None:
    """First step t where the localised route progress drops (remaining length shrinks) by
    more than ``skip_m`` from step t-1 and stays that far ahead for ``dwell`` steps."""
    p = np.asarray(progress, dtype=float)
    if dwell < 0:
        raise ValueError(f"dwell {dwell}: expected a step count >= 0")
    n = len(p) - dwell  # candidates t = 1 .. n
    if n < 1:
        return None
    fin = np.isfinite(p)
    ok = fin[:n].copy()  # p[t - 1] known
    with np.errstate(invalid="ignore"):
        for k in range(dwell):  # p[t + k] known and that far ahead
            ahead = p[1 + k:1 + k + n]
            ok &= fin[1 + k:1 + k + n] & (p[:n] - ahead > skip_m)
    hits = np.flatnonzero(ok)
    return int(hits[0]) + 1 if hits.size else None


def abbreviation(con, start: str = ABBREVIATION[0], goal: str = ABBREVIATION[1], localise: bool = True,
                 plan=None) -> dict:
    """Per bed->elevator run: elevator-approach resemblance, its onset, and the first skip.

    Returns ``available``, ``note``; when available ``runs`` (one row per run), ``series``
    (trial_id -> per-step frame: t, x, y, resemblance, and when localised src_x, src_y,
    src_behavior, progress) and ``approach`` (the prototype poses).
    """
    plan, _ = data.rooms_plan(data.plan_from_log(con) if plan is None else plan)
    cond = f"{start}-{goal}"
    out = {"available": False, "condition": cond}
    tr = data.trials(con)
    sel = tr[tr["condition"] == cond]
    if goal not in plan.areas or not len(sel):
        out["note"] = f"the log holds no {cond} runs"
        return out
    try:
        beh = plan.behavior_for_goal(goal)
    except Exception:
        out["note"] = f"no behaviour of the floor plan has goal {goal!r}"
        return out
    goal_xyr = plan.goal_circle(goal)
    ddf, dlaser = data.demo_steps(con)
    if not len(ddf):
        out["note"] = "the log holds no demonstrations"
        return out
    prog = route_progress(ddf, beh.name, goal_xyr)
    approach = (ddf["behavior"] == beh.name).to_numpy() & (prog <= APPROACH_M)
    protos = dlaser[approach]
    loc_idx = np.arange(0, len(ddf), 2)  # every second demonstration step is enough to localise
    row_of = pd.Series(np.arange(len(ddf)), index=pd.MultiIndex.from_frame(ddf[["demo_id", "step"]]))
    rows, series = [], {}
    keys, las = data.lasers(con, sel["trial_id"].tolist())
    st_all = data.steps(con, sel["trial_id"].tolist())
    gx, gy, gr = goal_xyr
    kern = _kernels.loaded()  # the same bits either way (docs/performance.md, Report)
    for _, r in sel.iterrows():
        m = (keys["trial_id"] == r["trial_id"]).to_numpy()
        L = las[m]
        st = st_all[st_all["trial_id"] == r["trial_id"]].reset_index(drop=True)
        res, _ = metrics.best_membership(L, protos, WIDTH, kernels=kern)
        onset = metrics.first_dwell(res >= THRESHOLD, DWELL)
        s = pd.DataFrame({"t": st["t"], "x": st["x"], "y": st["y"], "resemblance": res})
        row = {"trial_id": r["trial_id"], "mode": r["mode"], "outcome": r["outcome"], "sensory_goal": r["sensory_goal"],
               "n_steps": len(L), "max_resemblance": float(res.max()) if len(res) else np.nan,
               "onset_s": np.nan, "onset_x": np.nan, "onset_y": np.nan, "onset_goal_dist": np.nan,
               "skip_s": np.nan, "skip_from_x": np.nan, "skip_from_y": np.nan, "skip_to_x": np.nan,
               "skip_to_y": np.nan, "skip_m": np.nan, "skip_from_room": None}
        if onset is not None:
            row.update(onset_s=float(st["t"][onset]), onset_x=float(st["x"][onset]), onset_y=float(st["y"][onset]),
                       onset_goal_dist=float(np.hypot(st["x"][onset] - gx, st["y"][onset] - gy)))
        if localise and len(L):
            ok = np.zeros(len(L), dtype=bool)
            if st["source_demo_id"].notna().any():  # exact: row t's source is the percept of step t + 1
                k_src = pd.MultiIndex.from_arrays([st["source_demo_id"].fillna(-1).astype(int),
                                                   st["source_step"].fillna(-1).astype(int)])
                exact = row_of.reindex(k_src).to_numpy()
                shifted = np.full(len(st), np.nan)
                shifted[1:] = exact[:-1]
                ok = np.isfinite(shifted)
            # the nearest recorded percept only where no source is logged (each row on its own, so
            # the same as over every row; docs/performance.md, Report)
            near, j = metrics.best_membership(L[~ok], dlaser[loc_idx], WIDTH, kernels=kern)
            src, best = np.zeros(len(L), dtype=np.int64), np.ones(len(L))
            src[~ok], best[~ok] = loc_idx[j], near
            if ok.any():
                src[ok] = shifted[ok].astype(int)
            s["src_x"], s["src_y"] = ddf["x"].to_numpy()[src], ddf["y"].to_numpy()[src]
            s["src_behavior"], s["src_membership"] = ddf["behavior"].to_numpy()[src], best
            s["progress"] = prog[src]
            k = find_skip(s["progress"].to_numpy())
            if k is not None:
                fx, fy = s["src_x"][k - 1], s["src_y"][k - 1]
                row.update(skip_s=float(s["t"][k]), skip_from_x=float(fx), skip_from_y=float(fy),
                           skip_to_x=float(s["src_x"][k]), skip_to_y=float(s["src_y"][k]),
                           skip_m=float(s["progress"][k - 1] - s["progress"][k]),
                           skip_from_room=plan.room_of([[fx, fy]])[0] if plan.rooms else None)
        rows.append(row)
        series[int(r["trial_id"])] = s
    out.update(available=True, note="", runs=pd.DataFrame(rows), series=series,
               approach=ddf.loc[approach, ["x", "y"]].reset_index(drop=True), behavior=beh.name,
               goal=goal_xyr)
    return out


# ------------------------------------------------------------------ the imagined-place track
JUMP_M = 0.5  # a place move this long in one 50 ms step is a jump (the robot moves <= 0.03 m)
#: Coherent reenactment (issues 30, 31, 34; ours): correct by the imagined place, and no move of
#: the imagined place longer than this between two steps before the goal time (a teleport, not a
#: route; a room is 3-4 m across). analysis.claims, analysis.agreement and analysis.reenactment read it.
COHERENT_JUMP_M = 2.0
PART_M = 1.0  # the dead-reckoned path and the place track have parted when this far apart ...
PART_DWELL = 20  # ... for this many consecutive steps (1 s)


def place_jumps(place_x, place_y, remaining, jump_m: float = JUMP_M) -> np.ndarray:
    """Per step t >= 1: +1 a forward jump, -1 a back-jump, 0 a jump of unknown direction,
    NaN no jump. A jump is a place move longer than ``jump_m``; its direction is the change
    of the remaining route length to the goal (``remaining``, NaN off the route): shorter is
    forward, longer is back, and a change under half the move (or off the route) is unknown.
    Index 0 is NaN (nothing before it)."""
    x, y, rem = (np.asarray(a, dtype=float) for a in (place_x, place_y, remaining))
    out = np.full(len(x), np.nan)
    if len(x) < 2:
        return out
    move = np.hypot(np.diff(x), np.diff(y))
    d = np.diff(rem)
    jump = move > jump_m  # NaN places compare False: no jump
    known = np.isfinite(d) & (np.abs(d) >= move / 2)
    out[1:] = np.where(jump, np.where(known, -np.sign(d), 0.0), np.nan)
    return out


def part_ways_index(gap, threshold: float = PART_M, dwell: int = PART_DWELL) -> int | None:
    """First index from which ``gap`` stays above ``threshold`` for ``dwell`` steps, or None."""
    g = np.asarray(gap, dtype=float)
    return metrics.first_dwell(np.nan_to_num(g, nan=0.0) > threshold, dwell)


def place_gap(x, y, place_x, place_y) -> np.ndarray:
    """Distance between the place on row t (where the percept of step t+1 was recorded) and
    the pose of row t+1 (true overt, dead-reckoned covert); the last row has none (NaN)."""
    x, y, px, py = (np.asarray(a, dtype=float) for a in (x, y, place_x, place_y))
    out = np.full(len(x), np.nan)
    if len(x) > 1:
        out[:-1] = np.hypot(px[:-1] - x[1:], py[:-1] - y[1:])
    return out


def place_diagnostics(con, plan=None) -> dict:
    """Per run: jumps of the imagined place along the goal's route, their relation to the
    number of matching hypotheses, and the gap between the pose track and the place track.

    Returns ``available``, ``note``; when available ``runs`` (one row per run), ``steps``
    (per-step jump and gap, for the figures) and ``pooled`` (per mode: step-level gap
    quantiles, n_matching at jump steps against other steps, Spearman rho between a run's
    back-jump rate and its mean n_matching).
    """
    from scipy import stats

    out = {"available": False}
    tr = data.trials(con)
    st = data.all_steps(con)
    if not len(st) or st["place_x"].notna().sum() == 0:
        out["note"] = "the log holds no imagined places (no place table when the trials ran)"
        return out
    plan = data.plan_from_log(con) if plan is None else plan
    ddf, _ = data.demo_steps(con)
    key = pd.MultiIndex.from_frame(ddf[["demo_id", "step"]])
    remaining = {}
    for goal in sorted(set(tr["goal_area"])):
        try:
            beh = plan.behavior_for_goal(goal)
        except Exception:
            continue
        remaining[goal] = pd.Series(route_progress(ddf, beh.name, plan.goal_circle(goal)), index=key)
    st = st.merge(tr[["trial_id", "mode", "condition", "goal_area"]], on="trial_id")
    st = st.sort_values("trial_id", kind="stable", ignore_index=True)  # each run's rows in a block, in step order
    # the remaining route length of every row's source at once; then per run, slices of plain arrays
    # (the same numbers as per-run frames, a tenth of the time: docs/performance.md, Report)
    src = pd.MultiIndex.from_arrays([st["source_demo_id"].fillna(-1).astype(int), st["source_step"].fillna(-1).astype(int)])
    rem_all = np.full(len(st), np.nan)
    step = data.step_seconds(con)
    goals = st["goal_area"].to_numpy()
    for goal, rem_goal in remaining.items():
        m = goals == goal
        rem_all[m] = rem_goal.reindex(src[m]).to_numpy()
    tid_all = st["trial_id"].to_numpy()
    x, y, px, py, t_all = (st[c].to_numpy() for c in ("x", "y", "place_x", "place_y", "t"))
    modes, conds, n_matching = st["mode"], st["condition"], st["n_matching"]
    starts = np.flatnonzero(np.r_[True, tid_all[1:] != tid_all[:-1]]) if len(st) else np.zeros(0, dtype=int)
    rows, jumps, gaps = [], [], []
    for a, b in zip(starts, np.r_[starts[1:], len(st)]):
        j = place_jumps(px[a:b], py[a:b], rem_all[a:b])
        gap = place_gap(x[a:b], y[a:b], px[a:b], py[a:b])
        k = part_ways_index(gap)
        t = t_all[a:b]
        n = b - a
        dur = max(n, 1) * step
        rows.append({"trial_id": int(tid_all[a]), "mode": modes.iloc[a], "condition": conds.iloc[a],
                     "n_steps": n, "forward_jumps": int((j == 1).sum()), "back_jumps": int((j == -1).sum()),
                     "other_jumps": int((j == 0).sum()), "back_jumps_per_s": float((j == -1).sum() / dur),
                     "mean_n_matching": float(n_matching.iloc[a:b].mean()),
                     "gap_median": float(np.nanmedian(gap)) if np.isfinite(gap).any() else np.nan,
                     "gap_end": float(gap[np.isfinite(gap)][-1]) if np.isfinite(gap).any() else np.nan,
                     "part_ways_s": float(t[k]) if k is not None else np.nan})
        jumps.append(j)
        gaps.append(gap)
    runs = pd.DataFrame(rows)
    steps = pd.DataFrame({"trial_id": tid_all.astype(np.int64), "mode": modes.to_numpy(), "t": t_all,
                          "jump": np.concatenate(jumps) if jumps else np.zeros(0),
                          "gap": np.concatenate(gaps) if gaps else np.zeros(0), "n_matching": n_matching.to_numpy()})
    pooled = []
    for (mode,), g in metrics._ordered_groups(steps, ("mode",)):
        r = runs[runs["mode"] == mode]
        gap = g["gap"].dropna()
        back = g["jump"] == -1
        rho = p = np.nan
        if len(r) >= 3 and r["back_jumps_per_s"].nunique() > 1 and r["mean_n_matching"].nunique() > 1:
            res = stats.spearmanr(r["back_jumps_per_s"], r["mean_n_matching"])
            rho, p = float(res.statistic), float(res.pvalue)
        pooled.append({"mode": mode, "runs": len(r), "steps": len(g),
                       "gap_median": float(gap.median()) if len(gap) else np.nan,
                       "gap_p90": float(gap.quantile(0.9)) if len(gap) else np.nan,
                       "back_jumps_median": float(r["back_jumps"].median()),
                       "forward_jumps_median": float(r["forward_jumps"].median()),
                       "runs_with_forward_skip": int((r["forward_jumps"] > 0).sum()),
                       "n_matching_at_back_jumps": float(g.loc[back, "n_matching"].mean()) if back.any() else np.nan,
                       "n_matching_elsewhere": float(g.loc[~back, "n_matching"].mean()),
                       "rho_back_jumps_matching": rho, "rho_p": p,
                       "part_ways_runs": int(r["part_ways_s"].notna().sum()),
                       "part_ways_s_median": float(r["part_ways_s"].median()) if r["part_ways_s"].notna().any() else np.nan})
    out.update(available=True, note="", runs=runs, steps=steps, pooled=pd.DataFrame(pooled))
    return out


# ------------------------------------------------------------------ storage room: the paper's windows
def _runs(steps: pd.DataFrame) -> list[tuple[tuple, np.ndarray]]:
    """``steps.groupby(["trial_id", "mode"], sort=True)``'s groups as (key, row positions), each
    in the rows' order: one grouping, then plain arrays per run instead of a frame per run."""
    if not len(steps):
        return []
    idx = steps.groupby(["trial_id", "mode"], sort=True).indices
    return [(k, idx[k]) for k in sorted(idx)]


def _mean(x: np.ndarray) -> float:
    """``Series.mean`` of NaN-free float64 values (the same sum and count): NaN when empty."""
    return float(x.sum() / len(x)) if len(x) else np.nan


def window_means(steps: pd.DataFrame, windows: dict[str, float], column: str = "delta") -> pd.DataFrame:
    """Per run: the mean of ``column`` over its steps with 0 < t < windows[mode] (Section 7.1:
    δ over 0 < t < 4 s overt and 0 < t < 7.5 s covert). Columns trial_id, mode, mean, steps."""
    rows = []
    t, v = steps["t"].to_numpy(float), steps[column].to_numpy(float)
    for (tid, mode), pos in _runs(steps):
        w = windows.get(mode)
        if w is None:
            continue
        x = v[pos][(t[pos] > 0) & (t[pos] < w)]
        x = x[~np.isnan(x)]
        rows.append({"trial_id": tid, "mode": mode, "mean": _mean(x), "steps": len(x)})
    return pd.DataFrame(rows, columns=["trial_id", "mode", "mean", "steps"])


def room_means(steps: pd.DataFrame, column: str) -> pd.DataFrame:
    """Per run: the mean of ``column`` over its steps in the room and elsewhere (``in_room``).
    Columns trial_id, mode, in_room, elsewhere (NaN when a run has no steps on a side)."""
    rows = []
    v, inside = steps[column].to_numpy(float), steps["in_room"].to_numpy(bool)
    for (tid, mode), pos in _runs(steps):
        x, i = v[pos], inside[pos]
        ok = ~np.isnan(x)
        rows.append({"trial_id": tid, "mode": mode, "in_room": _mean(x[ok & i]), "elsewhere": _mean(x[ok & ~i])})
    return pd.DataFrame(rows, columns=["trial_id", "mode", "in_room", "elsewhere"])


FIRST_STEPS = 10  # the imagined place over a run's first steps (issue 16: does it start where it is?)
START_S = 2.0  # the start phase over which matching hypotheses are counted (issue 16, the harness table)


def start_percepts(steps: pd.DataFrame, place_in_room, pose_in_room=None,
                   step_seconds: float = STEP_SECONDS) -> pd.DataFrame:
    """Per run, what its percepts did at the start (issue 16, item 4: what differs from the
    paper's storage room, Section 7.1): the share of its first FIRST_STEPS steps whose imagined
    place lies in the room, the last time the imagined place is in the room (0 when never), the
    mean number of matching hypotheses over its first START_S seconds and while its pose is in
    the room, and the imagined place's jumps per second over the first START_S seconds.

    ``place_in_room`` holds, per row of ``steps``, whether the imagined place is in the room
    (False where there is none); ``pose_in_room`` defaults to ``steps['in_room']``; ``step_seconds``:
    the log's control step (data.step_seconds)."""
    s = steps.assign(_place_in=np.asarray(place_in_room, dtype=bool),
                     _pose_in=np.asarray(steps["in_room"] if pose_in_room is None else pose_in_room, dtype=bool))
    rows = []
    for (tid, mode), g in s.groupby(["trial_id", "mode"], sort=True):
        g = g.sort_values("step")
        first = g.head(FIRST_STEPS)
        t = g["t"].to_numpy()
        inside = g["_place_in"].to_numpy()
        start = g[g["t"] < START_S]
        jumps = place_jumps(start["place_x"], start["place_y"], np.full(len(start), np.nan))
        rows.append({"trial_id": tid, "mode": mode,
                     "place_in_room_first": float(first["_place_in"].mean()) if len(first) else np.nan,
                     "place_last_in_room_s": float(t[inside][-1]) if inside.any() else 0.0,
                     "matching_start": float(start["n_matching"].mean()) if len(start) else np.nan,
                     "matching_in_room": float(g.loc[g["_pose_in"], "n_matching"].mean()) if g["_pose_in"].any() else np.nan,
                     "jumps_per_s_start": float(np.isfinite(jumps).sum() / (max(len(start), 1) * step_seconds))})
    return pd.DataFrame(rows, columns=["trial_id", "mode", "place_in_room_first", "place_last_in_room_s",
                                       "matching_start", "matching_in_room", "jumps_per_s_start"])
