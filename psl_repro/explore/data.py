"""What the explorer serves, read from the DuckDB log only (docs/explore.md).

Every function takes a read-only connection and returns plain JSON-ready values: lists of
numbers as columns ("compact arrays"), ``None`` for SQL NULL or NaN. Nothing here accepts SQL
or a path from the browser; trial and demonstration ids are integers checked against the log.

Per-step data the log does not hold is derived from what it does (README, "Outputs"):

- the imagined place of step t is ``place_x/place_y`` of row t-1 (the pose at which the
  demonstration recorded the percept predicted for step t, docs/psl.md "Imagined place");
- its heading is the demonstration's ``theta`` at ``(source_demo_id, source_step)`` of row t-1;
- the imagined scan of a covert step is that step's logged laser (PSL's predicted percept);
- walls, rooms and goal circles come from the ``maps`` table's TOML source.
"""

from __future__ import annotations

import base64
import math

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from psl_repro import eventlog
from psl_repro.events import LASER_RANGE, N_SECTORS

#: columns of the trial list, in the order the page shows them
TRIAL_COLUMNS = ("trial_id", "condition", "start_area", "goal_area", "context", "mode", "repetition", "seed",
                 "outcome", "reached_goal", "goal_time_s", "place_outcome", "place_goal", "place_time_s",
                 "sensory_outcome", "sensory_goal", "sensory_time_s", "n_steps", "end_reason", "fallback_steps",
                 "n_collisions")
DECIMALS = 4  # metres, seconds, rad: 0.1 mm is far below anything the page draws


class NotFound(LookupError):
    """An id the log does not hold (the server answers 404 with this message)."""


def _col(table: pa.Table, name: str, decimals: int | None = DECIMALS) -> list:
    """One Arrow column as a list, floats rounded, NaN and NULL as None (JSON has no NaN)."""
    c = table.column(name).combine_chunks()
    if pa.types.is_floating(c.type):
        if decimals is not None:
            c = pc.round(c, decimals)
        out = c.to_pylist()
        return [None if v is None or math.isnan(v) else v for v in out]
    if pa.types.is_boolean(c.type):
        return [None if v is None else int(v) for v in c.to_pylist()]
    return c.to_pylist()


def _columns(table: pa.Table, names=None) -> dict:
    return {n: _col(table, n) for n in (names or table.column_names)}


def plan_json(con) -> dict:
    """The floor plan of the log's demonstrations, rebuilt from maps.source (and its rooms)."""
    from analysis import data

    plan, rooms_from = data.rooms_plan(data.plan_from_log(con))
    r = lambda a: np.round(np.asarray(a, float), 3).tolist()  # noqa: E731
    goals = {b.goal for b in plan.behaviors}
    return {
        "name": plan.name,
        "bounds": [float(v) for v in plan.bounds],
        "walls": [r(w) for w in plan.walls],
        "furniture": [{"name": f.name, "polygon": r(f.polygon)} for f in plan.furniture],
        "rooms": [{"name": n, "polygon": r(room.polygon)} for n, room in plan.rooms.items()],
        "rooms_from": rooms_from,
        "areas": [{"name": a.name, "x": a.x, "y": a.y, "radius": a.radius, "label": a.label, "goal": a.name in goals}
                  for a in plan.areas.values()],
        "goal_radius": plan.goal_radius,
        "behaviors": [{"name": b.name, "context": b.context, "start": b.start, "goal": b.goal} for b in plan.behaviors],
    }


def meta_json(con) -> dict:
    """Run identity, contexts, the floor plan and the laser's geometry: everything the page needs once."""
    from psl_repro.world.laser import SECTOR_WIDTH_DEG

    # each sector's centre direction relative to the heading (the 270° scan, Section 5)
    centres = np.deg2rad(-135.0 + SECTOR_WIDTH_DEG * (np.arange(N_SECTORS) + 0.5))
    meta = dict(con.execute("SELECT key, value FROM meta").fetchall())
    run = con.execute("SELECT run_id, profile, seed FROM runs ORDER BY started_at DESC LIMIT 1").fetchall()
    contexts = [r[0] for r in con.execute("SELECT DISTINCT context FROM context_signals ORDER BY context").fetchall()]
    if not contexts:
        contexts = [r[0] for r in con.execute("SELECT DISTINCT context FROM demos ORDER BY context").fetchall()]
    dt = con.execute("SELECT t FROM demo_events ORDER BY demo_id, step LIMIT 2").fetchall()
    return {
        "run_id": run[0][0] if run else meta.get("run_id"),
        "profile": run[0][1] if run else None,
        "seed": run[0][2] if run else None,
        "schema_version": meta.get("schema_version"),
        "contexts": contexts,
        "dt": round(dt[1][0] - dt[0][0], 6) if len(dt) == 2 else eventlog.step_seconds(con),
        "sector_centres": np.round(centres, 5).tolist(),
        "n_sectors": N_SECTORS,
        "laser_range": LASER_RANGE,
        "plan": plan_json(con),
    }


def trials_json(con) -> dict:
    """The trial list as columns, with each trial's λ mode (its goal signal, e.g. ``1/0.1``)."""
    have = {r[0] for r in con.execute("SELECT column_name FROM information_schema.columns "
                                      "WHERE table_name = 'trials'").fetchall()}
    cols = [c for c in TRIAL_COLUMNS if c in have]
    tb = con.sql(f"SELECT {', '.join(cols)} FROM trials ORDER BY trial_id").to_arrow_table()
    out = _columns(tb)
    if "seed" in out:  # 63-bit seeds: as text, since JavaScript's numbers are exact only below 2**53
        out["seed"] = [None if v is None else str(v) for v in out["seed"]]
    # λ mode: the distinct responsibilities of a trial's first step, largest first (Section 4.3:
    # 1.0 for the goal's context, 0.1 for the others); one value for every trial of the paper's design
    lam = dict(con.execute("""
        SELECT trial_id, string_agg(DISTINCT CAST(round("lambda", 3) AS VARCHAR), '/' ORDER BY CAST(round("lambda", 3) AS VARCHAR) DESC)
        FROM context_signals WHERE step = 0 GROUP BY trial_id""").fetchall())
    out["lambda_mode"] = [lam.get(i) for i in out["trial_id"]]
    return out


def demos_json(con) -> dict:
    tb = con.sql("SELECT demo_id, behavior, context, seed, n_steps, duration_s, origin FROM demos "
                     "ORDER BY demo_id").to_arrow_table()
    return _columns(tb)


def imagined_poses(x, y, theta, place_x, place_y, place_theta) -> np.ndarray:
    """(T, 3) pose of the imagined robot per step, NaN where no hypothesis drove the step before.

    Step 0 is the true start pose (its percept is the real first scan, Section 4.3); step t > 0
    is where the percept predicted for t was recorded: row t-1's place and the demonstration's
    heading there (docs/psl.md, "Imagined place"). In a covert run this is where the step's
    laser (the imagined scan) belongs.
    """
    f = lambda a: np.asarray([np.nan if v is None else v for v in a], dtype=float)  # noqa: E731
    x, y, theta, px, py, pt = map(f, (x, y, theta, place_x, place_y, place_theta))
    out = np.full((len(x), 3), np.nan)
    if len(x):
        out[0] = x[0], y[0], theta[0]
        out[1:, 0], out[1:, 1], out[1:, 2] = px[:-1], py[:-1], pt[:-1]
        out[np.isnan(out).any(axis=1)] = np.nan
    return out


def _numeric(table: pa.Table, name: str) -> np.ndarray:
    """A numeric or boolean Arrow column as float64, NULL as NaN."""
    c = pc.cast(table.column(name), pa.float64())
    return pc.fill_null(c, float("nan")).to_numpy()


def packed(a: np.ndarray, dtype: str = "<f4") -> str:
    """An array as base64 of its little-endian float32 bytes, NaN for NULL: a 1000-step trial is
    ~210 kB and costs no float formatting; integers (steps, ids) are exact below 2**24
    (docs/explore.md, "Wire format")."""
    return base64.b64encode(np.ascontiguousarray(a, dtype=dtype).tobytes()).decode("ascii")


def _packed_laser(table: pa.Table, name: str = "laser") -> str:
    col = table.column(name).combine_chunks()
    flat = np.asarray(col.flatten(), dtype=np.float32) if len(col) else np.zeros(0, np.float32)
    return packed(np.nan_to_num(flat, nan=LASER_RANGE), "<f4")


STEP_SQL = """
    SELECT e.step, e.t, e.x, e.y, e.theta, e.u_lin, e.u_ang, e.n_matching, e.fallback, e.collided,
           e.hypothesis_id, e.hypothesis_length, e.source_demo_id, e.source_step, e.place_x, e.place_y,
           d.theta AS place_theta, e.laser
    FROM trial_events e
    LEFT JOIN demo_events d ON d.demo_id = e.source_demo_id AND d.step = e.source_step
    WHERE e.trial_id = ? ORDER BY e.step"""


def _row(con, table: str, key: str, ident: int, what: str) -> dict:
    """The one row of ``table`` whose INTEGER ``key`` is ``ident``, else NotFound."""
    if not -2**31 <= ident < 2**31:
        raise NotFound(f"no {what} {ident} in this log")
    tb = con.sql(f"SELECT * FROM {table} WHERE {key} = ?", params=[ident]).to_arrow_table()
    if not tb.num_rows:
        raise NotFound(f"no {what} {ident} in this log")
    row = {k: v[0] for k, v in _columns(tb).items()}
    if row.get("seed") is not None:  # as text: exact in JavaScript too (trials_json)
        row["seed"] = str(row["seed"])
    return row


def trial_json(con, trial_id: int) -> dict:
    """One trial: its trials row, packed per-step columns and scans, and λ, δ, γ per context."""
    row = _row(con, "trials", "trial_id", trial_id, "trial")
    tb = con.sql(STEP_SQL, params=[trial_id]).to_arrow_table()
    cols = {n: _numeric(tb, n) for n in tb.column_names if n != "laser"}
    imag = imagined_poses(cols["x"], cols["y"], cols["theta"], cols["place_x"], cols["place_y"], cols["place_theta"])
    cols["imag_x"], cols["imag_y"], cols["imag_theta"] = imag[:, 0], imag[:, 1], imag[:, 2]
    sig = con.sql("""SELECT context, step, "lambda" AS lam, delta, gamma FROM context_signals
                     WHERE trial_id = ? ORDER BY context, step""", params=[trial_id]).to_arrow_table()
    n = len(cols["step"])
    signals = {}
    ctx = np.asarray(sig.column("context").to_pylist(), dtype=object)
    steps = _numeric(sig, "step").astype(int)
    for c in dict.fromkeys(ctx.tolist()):
        m = ctx == c
        out = {}
        for k in ("lam", "delta", "gamma"):
            a = np.full(n, np.nan)  # aligned to the trial's steps
            ok = m & (steps < n)
            a[steps[ok]] = _numeric(sig, k)[ok]
            out[k] = packed(a)
        signals[c] = out
    return {"kind": "trial", "id": trial_id, "n": n, "row": row, "steps": {k: packed(v) for k, v in cols.items()},
            "laser": _packed_laser(tb), "signals": signals}


def demo_json(con, demo_id: int) -> dict:
    """One demonstration, in the same shape as a trial (no signals, no provenance)."""
    row = _row(con, "demos", "demo_id", demo_id, "demonstration")
    tb = con.sql("SELECT step, t, x, y, theta, u_lin, u_ang, laser FROM demo_events WHERE demo_id = ? "
                 "ORDER BY step", params=[demo_id]).to_arrow_table()
    cols = {n: _numeric(tb, n) for n in tb.column_names if n != "laser"}
    return {"kind": "demo", "id": demo_id, "n": len(cols["step"]), "row": row,
            "steps": {k: packed(v) for k, v in cols.items()}, "laser": _packed_laser(tb), "signals": {}}


def unpack(text: str, dtype: str = "<f4") -> np.ndarray:
    """The inverse of :func:`packed` (for tests and scripts reading the API)."""
    return np.frombuffer(base64.b64decode(text), dtype=dtype)
