"""Reading the DuckDB log into DataFrames and arrays (the analysis reads nothing else).

Every query orders its rows, so the same log (or a copy of it) gives the same frames.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from psl_repro.errors import UsageError
from psl_repro.events import N_SECTORS
from psl_repro.world.floorplan import FloorPlan, default_map_source, load_map_from_source

STEP_COLUMNS = ("trial_id, step, t, x, y, theta, u_lin, u_ang, n_matching, fallback, "
                "source_demo_id, source_step, place_x, place_y")


def check_log(con) -> None:
    """Refuse a connection that is not a psl_repro log with trials (one line, UsageError)."""
    names = {r[0] for r in con.execute("SELECT table_name FROM information_schema.tables").fetchall()}
    missing = {"trials", "trial_events", "context_signals", "demos", "maps"} - names
    if missing:
        raise UsageError(f"not a psl_repro run log (missing tables: {', '.join(sorted(missing))})")


def _in(ids) -> str:
    ids = [int(i) for i in ids]
    return "(" + (", ".join(map(str, ids)) if ids else "NULL") + ")"


def laser_from_arrow(table, column: str = "laser") -> np.ndarray:
    """A FLOAT[20] column of an Arrow table as an (N, 20) float array."""
    col = table.column(column).combine_chunks()
    if len(col) == 0:
        return np.zeros((0, N_SECTORS))
    return np.asarray(col.flatten(), dtype=float).reshape(len(col), -1)


def step_seconds(con) -> float:
    """The control step (s) of the log's trials, from its meta (eventlog.step_seconds)."""
    from psl_repro import eventlog  # here: a process that only renders never loads duckdb

    return eventlog.step_seconds(con)


def trials(con) -> pd.DataFrame:
    return con.execute("SELECT * FROM trials ORDER BY trial_id").df()


def steps(con, trial_ids) -> pd.DataFrame:
    """Per-step columns (no laser) of the given trials, ordered by trial and step."""
    return con.execute(f"SELECT {STEP_COLUMNS} FROM trial_events WHERE trial_id IN {_in(trial_ids)} "
                       "ORDER BY trial_id, step").df()


def all_steps(con, columns: str = STEP_COLUMNS) -> pd.DataFrame:
    """Per-step columns (no laser) of every trial, ordered by trial and step."""
    return con.execute(f"SELECT {columns} FROM trial_events ORDER BY trial_id, step").df()


def laser(con, trial_id: int) -> np.ndarray:
    """(T, 20) sectors of one trial: real scans (overt) or PSL's generated ones (covert)."""
    tb = con.sql("SELECT laser FROM trial_events WHERE trial_id = ? ORDER BY step", params=[int(trial_id)]).to_arrow_table()
    return laser_from_arrow(tb)


def lasers(con, trial_ids) -> tuple[pd.DataFrame, np.ndarray]:
    """(trial_id, step) keys and the (N, 20) sectors of several trials."""
    tb = con.sql(f"SELECT trial_id, step, laser FROM trial_events WHERE trial_id IN {_in(trial_ids)} "
                 "ORDER BY trial_id, step").to_arrow_table()
    keys = pd.DataFrame({"trial_id": tb.column("trial_id").to_numpy(), "step": tb.column("step").to_numpy()})
    return keys, laser_from_arrow(tb)


def signals(con, trial_ids) -> pd.DataFrame:
    """context_signals of the given trials: one row per step and context."""
    return con.execute(f'SELECT trial_id, step, context, "lambda" AS lam, delta, gamma FROM context_signals '
                       f"WHERE trial_id IN {_in(trial_ids)} ORDER BY trial_id, step, context").df()


def goal_context_signals(con, trial_ids) -> pd.DataFrame:
    """δ and γ of each trial's goal context (the one with the largest λ) per step."""
    return con.execute(f"""
        SELECT s.trial_id, s.step, s.context, s.delta, s.gamma
        FROM context_signals s JOIN trials t USING (trial_id)
        WHERE s.context = t.context AND s.trial_id IN {_in(trial_ids)}
        ORDER BY s.trial_id, s.step""").df()


def top_context_signals(con, trial_ids) -> pd.DataFrame:
    """Per step: the most confident context, its δ, and the goal context's δ."""
    from analysis import ensure_views

    ensure_views(con)
    return con.execute(f"SELECT * FROM top_context_signals WHERE trial_id IN {_in(trial_ids)} "
                       "ORDER BY trial_id, step").df()


def demo_steps(con) -> tuple[pd.DataFrame, np.ndarray]:
    """Every demonstration step (with its behaviour and context) and its (N, 20) sectors."""
    tb = con.sql("""SELECT e.demo_id, d.behavior, d.context, e.step, e.t, e.x, e.y, e.theta, e.u_lin, e.u_ang, e.laser
                    FROM demo_events e JOIN demos d USING (demo_id) ORDER BY e.demo_id, e.step""").to_arrow_table()
    df = tb.drop_columns(["laser"]).to_pandas()
    return df, laser_from_arrow(tb)


def plan_from_log(con) -> FloorPlan:
    """The floor plan of the log's demonstrations, rebuilt from maps.source."""
    row = con.execute("SELECT map_id FROM demos WHERE map_id IS NOT NULL GROUP BY map_id "
                      "ORDER BY count(*) DESC, map_id LIMIT 1").fetchall()
    if not row:
        row = con.execute("SELECT map_id FROM maps ORDER BY map_id").fetchall()
        if len(row) != 1:
            raise UsageError(f"the log holds no floor plan for its demonstrations (maps table: {len(row)} rows)")
    found = con.execute("SELECT name, source FROM maps WHERE map_id = ?", [row[0][0]]).fetchall()
    if not found:
        raise UsageError(f"the log's demonstrations refer to map {row[0][0]!r}, which is not in its maps table")
    return load_map_from_source(found[0][1], f"log map {found[0][0]!r} ({row[0][0]})")


def rooms_plan(plan: FloorPlan) -> tuple[FloorPlan, str]:
    """A plan with room polygons, and where they came from.

    Logs written before floor plans had rooms hold a map without them. When that map has the
    packaged apartment's areas (same names, centres and radii), the packaged apartment's rooms
    are used and the note says so; otherwise the plan is returned as it is.
    """
    if plan.rooms:
        return plan, "the log's floor plan"
    default = load_map_from_source(default_map_source(), "apartment.toml")
    same = set(plan.areas) == set(default.areas) and all(
        np.allclose([a.x, a.y, a.radius], [default.areas[n].x, default.areas[n].y, default.areas[n].radius])
        for n, a in plan.areas.items())
    if same:
        return default, "the packaged apartment (the log's floor plan predates rooms; its areas match)"
    return plan, "none (the log's floor plan defines no rooms)"


def run_facts(con) -> dict:
    """Run identity and timings from runs, run_phases, models and trials."""
    out: dict = {}
    r = con.execute("SELECT run_id, started_at, finished_at, profile, seed, code_version FROM runs ORDER BY started_at").df()
    if len(r):
        out.update(r.iloc[-1].to_dict())
    else:
        # the run is still being written (run-all reports before appending its runs row)
        import json

        meta = dict(con.execute("SELECT key, value FROM meta").fetchall())
        cfg = json.loads(meta["config_json"]) if "config_json" in meta else {}
        out.update(run_id=meta.get("run_id"), started_at=meta.get("started_at"), finished_at=None,
                   profile=cfg.get("profile"), seed=cfg.get("seed"))
    out["learner"] = _learner(con)
    from psl_repro.config import logged_trial_settings

    out["settings"] = logged_trial_settings(con)
    ph = con.execute("SELECT phase, event, seconds FROM run_phases WHERE event = 'finish' ORDER BY logged_at").df()
    for _, p in ph.iterrows():
        out[f"{p['phase']}_seconds"] = p["seconds"]
    tw = con.execute("SELECT count(*) AS n, sum(wall_seconds) AS w, sum(n_steps) AS steps FROM trials").fetchall()[0]
    out["n_trials"], out["trial_wall_seconds"], out["trial_steps"] = tw
    return out


def _learner(con) -> str:
    """The learner named by the run's config_json (runs, else meta); runs before it existed used PSL."""
    import json

    row = con.execute("SELECT config_json FROM runs ORDER BY started_at DESC LIMIT 1").fetchone()
    if row is None:
        row = con.execute("SELECT value FROM meta WHERE key = 'config_json'").fetchone()
    return json.loads(row[0]).get("learner", "psl") if row and row[0] else "psl"


def model_facts(con) -> dict:
    """The newest model's size, hypotheses per context, length histogram and training curve."""
    import json

    m = con.execute("SELECT * FROM models ORDER BY model_id").df()
    used = con.execute("SELECT model_id, count(*) AS n FROM trials GROUP BY model_id ORDER BY n DESC, model_id").fetchall()
    if not len(m):
        return {}
    row = m[m.model_id == used[0][0]].iloc[0] if used and (m.model_id == used[0][0]).any() else m.iloc[-1]
    summary = json.loads(row["summary_json"]) if isinstance(row.get("summary_json"), str) else {}
    params = json.loads(row["params_json"]) if isinstance(row.get("params_json"), str) else {}
    curve = con.execute("SELECT epoch, n_hypotheses, correct_fraction, seconds FROM training_epochs "
                        "WHERE model_id = ? ORDER BY epoch", [row["model_id"]]).df()
    hist = {int(k): int(v) for k, v in summary.get("length_histogram", {}).items()}
    return {"model_id": row["model_id"], "n_hypotheses": int(row["n_hypotheses"]), "epochs": int(row["epochs"]),
            "train_seconds": float(row["train_seconds"]), "n_roots": summary.get("n_roots"),
            "mean_length": summary.get("mean_length"), "max_length": summary.get("max_length"),
            "hypotheses_per_context": summary.get("hypotheses_per_context", {}),
            "length_histogram": dict(sorted(hist.items())), "params": params, "training_curve": curve}
