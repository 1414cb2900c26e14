"""Where overt runs lose their match, and why (docs/world.md, "Overt control").

A step is *lost* when no hypothesis matches its event (eq. 6: α = 0 for every hypothesis), so
the fallback drives. For the first lost step of each overt run we find the nearest
demonstrated event in the scaled Chebyshev distance that matching implies: an event matches a
stored event only if ``|e_d - s_d| < w_d`` on every dimension present in both, so
``max_d |e_d - s_d| / w_d < 1``. The dimensions of the nearest demonstrated event with
``|e_d - s_d| / w_d >= 1`` are the ones that miss.

Where PSL "thought" the robot was just before the loss is the imagined place of the last step
PSL drove (``place_x``, ``place_y``: the recorded pose of the drawn hypothesis's target, and
that demonstration step's heading). ``place_lag_m`` and ``heading_lag_deg`` compare it with
the robot's true pose at the loss. Reads only the log.
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd

from psl_repro import events as E
from psl_repro.outcomes import Outcome
from psl_repro.trials.history import overt_events_from_log


def scaled_gaps(event: np.ndarray, stored: np.ndarray, widths: np.ndarray) -> np.ndarray:
    """(N, D) ``|event - stored| / width``; NaN where the event (or a stored event) lacks a dimension."""
    return np.abs(np.asarray(stored, float) - np.asarray(event, float)[None, :]) / np.asarray(widths, float)[None, :]


def nearest(event: np.ndarray, stored: np.ndarray, widths: np.ndarray) -> tuple[int, float, np.ndarray]:
    """Index of the stored event nearest to ``event`` (scaled Chebyshev over present dims),
    that distance, and its per-dimension scaled gaps (NaN where missing)."""
    g = scaled_gaps(event, stored, widths)
    dist = np.nanmax(np.where(np.isnan(g), -np.inf, g), axis=1)
    i = int(np.argmin(dist))
    return i, float(dist[i]), g[i]


def trial_events_as_psl(u_lin, u_ang, laser, fallback, sensors_only: bool = False,
                        first_at_rest: bool = False) -> np.ndarray:
    """The PSL events an overt runner built from its logged columns (the runner's own rules:
    psl_repro/trials/history.py)."""
    return overt_events_from_log(u_lin, u_ang, laser, fallback, "sensors" if sensors_only else "events",
                                 "at_rest" if first_at_rest else "no_command")


def first_losses(steps: pd.DataFrame, laser: np.ndarray, demo_events: np.ndarray, demo_keys: pd.DataFrame,
                 widths: np.ndarray, sensors_only: bool = False, first_at_rest: bool = False) -> pd.DataFrame:
    """One row per overt run that lost its match: where, when, and which dimensions missed.

    ``steps`` holds trial_id, step, t, x, y, theta, u_lin, u_ang, fallback (ordered by trial and
    step) with ``laser`` its (N, 20) sectors; ``demo_events`` the (M, D) PSL events of every
    demonstration step and ``demo_keys`` their demo_id, step, x, y, theta. With the optional
    columns place_x, place_y, source_demo_id, source_step the rows also give the lag of the
    imagined place behind the robot at the loss (NaN when the run lost its match at once).
    """
    rows = []
    if not len(steps):
        return pd.DataFrame(rows)
    heading = {(int(d), int(k)): float(th) for d, k, th in
               zip(demo_keys["demo_id"], demo_keys["step"], demo_keys["theta"])}
    has_place = {"place_x", "place_y", "source_demo_id", "source_step"} <= set(steps.columns)
    ids = steps["trial_id"].to_numpy()
    bounds = np.flatnonzero(np.r_[True, ids[1:] != ids[:-1], True])
    for lo, hi in zip(bounds[:-1], bounds[1:]):
        fb = steps["fallback"].to_numpy()[lo:hi].astype(bool)
        if not fb.any():
            continue
        ev = trial_events_as_psl(steps["u_lin"].to_numpy()[lo:hi], steps["u_ang"].to_numpy()[lo:hi],
                                 laser[lo:hi], fb, sensors_only, first_at_rest)
        t = int(np.flatnonzero(fb)[0])
        j, dist, gaps = nearest(ev[t], demo_events, widths)
        miss = [E.DIMS[d] for d in np.flatnonzero(np.nan_to_num(gaps, nan=0.0) >= 1.0)]
        r = steps.iloc[lo + t]
        lag = heading_lag = float("nan")
        if has_place and t > 0:
            p = steps.iloc[lo + t - 1]
            if pd.notna(p["place_x"]) and pd.notna(p["source_demo_id"]):
                lag = float(np.hypot(r["x"] - p["place_x"], r["y"] - p["place_y"]))
                th = heading.get((int(p["source_demo_id"]), int(p["source_step"])))
                if th is not None:
                    heading_lag = float(np.degrees(np.angle(np.exp(1j * (r["theta"] - th)))))
        rows.append({
            "trial_id": int(ids[lo]), "step": int(r["step"]), "t": float(r["t"]),
            "x": float(r["x"]), "y": float(r["y"]), "theta_deg": float(np.degrees(r["theta"])),
            "nearest_demo_id": int(demo_keys["demo_id"].iloc[j]), "nearest_step": int(demo_keys["step"].iloc[j]),
            "nearest_x": float(demo_keys["x"].iloc[j]), "nearest_y": float(demo_keys["y"].iloc[j]),
            "nearest_distance": dist, "missed_dims": ",".join(miss), "n_missed": len(miss),
            "motor_missed": any(m in ("u_lin", "u_ang") for m in miss),
            "worst_excess": float(np.nanmax(gaps) - 1.0),
            "lost_steps": int(fb.sum()), "steps": int(hi - lo),
            "place_lag_m": lag, "heading_lag_deg": heading_lag,
        })
    return pd.DataFrame(rows)


def control_by_condition(trials: pd.DataFrame, losses: pd.DataFrame, room_of=None) -> pd.DataFrame:
    """Per overt condition: runs, correct share, fallback share, runs with collisions, runs that
    lost their match, and where the first losses were (median place, and the commonest room)."""
    ov = trials[trials["mode"] == "overt"]
    out = []
    for cond, g in ov.groupby("condition", sort=False):
        lo = losses[losses["trial_id"].isin(g["trial_id"])] if len(losses) else losses
        row = {"condition": cond, "runs": len(g), Outcome.CORRECT: float((g["outcome"] == Outcome.CORRECT).mean()),
               "fallback_share": g["fallback_steps"].sum() / max(1, g["n_steps"].sum()),
               "runs_with_collisions": int((g["n_collisions"] > 0).sum()),
               "runs_losing_match": len(lo),
               "place_lag_m": float(lo["place_lag_m"].median()) if len(lo) and "place_lag_m" in lo else float("nan"),
               "first_loss_x": float(lo["x"].median()) if len(lo) else float("nan"),
               "first_loss_y": float(lo["y"].median()) if len(lo) else float("nan")}
        if room_of is not None and len(lo):
            rooms = pd.Series(room_of(lo[["x", "y"]].to_numpy())).fillna("-")
            row["first_loss_room"] = rooms.value_counts().index[0]
        out.append(row)
    return pd.DataFrame(out)


def from_log(con) -> pd.DataFrame:
    """First losses of every overt run in a log (empty when none lost its match)."""
    from analysis import data

    tr = data.trials(con)
    overt = tr.loc[tr["mode"] == "overt", "trial_id"].tolist()
    if not overt:
        return pd.DataFrame()
    keys, laser = data.lasers(con, overt)
    cols = data.steps(con, overt)
    demos, dlaser = data.demo_steps(con)
    dev = np.vstack([trial_events_as_psl(g["u_lin"].to_numpy(), g["u_ang"].to_numpy(), dlaser[g.index.to_numpy()],
                                         np.zeros(len(g), bool))
                     for _, g in demos.groupby("demo_id", sort=True)])
    dev[np.isnan(dev)] = 0.0  # a demonstration's first event starts from a stick at rest
    widths = _widths(con)
    sensors_only = _setting(con, "overt_history", "events") == "sensors"
    first_at_rest = _setting(con, "overt_first_event", "no_command") == "at_rest"
    return first_losses(cols, laser, dev, demos[["demo_id", "step", "x", "y", "theta"]].reset_index(drop=True),
                        widths, sensors_only, first_at_rest)


def _widths(con) -> np.ndarray:
    row = con.execute("SELECT params_json FROM models ORDER BY model_id LIMIT 1").fetchall()
    if row and row[0][0]:
        w = json.loads(row[0][0]).get("widths")
        if w is not None and len(w) == E.D:
            return np.asarray(w, float)
    return E.default_widths()


def _setting(con, key: str, default: str) -> str:
    """A trial setting of the run that wrote the log (psl_repro.config.logged_trial_settings)."""
    from psl_repro.config import logged_trial_settings

    return logged_trial_settings(con).get(key, default)
