"""``trial``: one trial from a run's log, by condition, mode and seed.

It reads the log (eventlog), its demonstrations (demos) and the model, and runs the trial
with the trial runner: engine layer (docs/architecture.md)."""

from __future__ import annotations

from pathlib import Path

from psl_repro import eventlog
from psl_repro.config import with_legacy
from psl_repro.errors import UsageError
from psl_repro.trials.conditions import TrialSpec, get_condition
from psl_repro.trials.runner import TrialContext, TrialSettings, run_trial


def logged_settings(db: Path) -> dict:
    """The trial settings of the run that wrote the log, with each setting's legacy value
    for the keys it predates (``psl_repro.config.with_legacy``)."""
    con = eventlog.open_log(Path(db), read_only=True)
    try:
        return with_legacy(eventlog.logged_settings(con))
    finally:
        con.close()


def context_from_log(db: Path, settings: TrialSettings, model: Path | None = None) -> TrialContext:
    """The map, goal percepts and model a log's run used, as a trial context."""
    con = eventlog.open_log(db, read_only=True)
    try:
        return context_from_connection(con, Path(db).parent, settings, model, what=str(db))
    finally:
        con.close()


def context_from_connection(con, log_dir: Path, settings: TrialSettings, model: Path | None = None,
                            what: str = "the log") -> TrialContext:
    """:func:`context_from_log` on an open connection to the log (``log_dir``: its folder, where a
    relative model file lies)."""
    import json

    from psl_repro.demos.record import load_demos
    from psl_repro.learners import load_model, model_id_of
    from psl_repro.trials.from_demos import demo_classifier, demo_places, demo_start_poses, used_demos
    from psl_repro.world.floorplan import load_map_from_source

    maps = con.execute("SELECT name, source FROM maps").fetchall()
    if len(maps) != 1:
        raise UsageError(f"{what}: expected one floor plan in the log, found {len(maps)}")
    plan = load_map_from_source(maps[0][1], maps[0][0])
    demos = load_demos(con)
    if model is None:
        row = eventlog.one(con, "SELECT model_file FROM models ORDER BY rowid DESC LIMIT 1")
        if row is None:
            raise UsageError(f"{what}: holds no model; pass --model")
        model = Path(row[0]) if Path(row[0]).is_absolute() else Path(log_dir) / row[0]
    meta = dict(con.execute("SELECT key, value FROM meta").fetchall())
    if not Path(model).is_file():
        raise UsageError(f"--model {model}: no such file")
    try:
        psl = load_model(model)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    demos = used_demos(demos, json.loads(meta.get("config_json", "{}")).get("demos_per_behavior", 4))
    return TrialContext(plan, psl, demo_classifier(demos, plan), settings, meta.get("run_id", ""), model_id_of(Path(model)),
                        demo_places(demos), demo_start_poses(demos, plan))


def trial_of(db: Path, trial_id: int) -> tuple[str, str, int]:
    """(condition, mode, seed) of trial ``trial_id`` of a log; UsageError when the log has no such trial."""
    con = eventlog.open_log(Path(db), read_only=True)
    try:
        row = eventlog.one(con, "SELECT condition, mode, seed FROM trials WHERE trial_id = ?", [int(trial_id)])
    finally:
        con.close()
    if row is None:
        raise UsageError(f"--trial-id {trial_id}: no such trial in {db}")
    return str(row[0]), str(row[1]), int(row[2])


def outcome_line(row: dict, seed: int) -> str:
    """One line on a trial's outcome under the three judgements (docs/psl.md, "Goals"): by the path first, e.g.
    ``bed-kitchen overt seed 3: correct (reached kitchen at 21.35 s; imagined place: correct (kitchen at
    21.10 s); sensory: correct (kitchen at 20.95 s); 441 steps, ended by goal; 2.10 s)``."""
    reached = "reached no goal" if row["reached_goal"] is None else \
        f"reached {row['reached_goal']} at {row['goal_time_s']:.2f} s"
    judged = []  # the three judgements (docs/psl.md, "Goals"): path, imagined place, sensory classifier
    for name, key in (("imagined place", "place"), ("sensory", "sensory")):
        goal, t = row.get(f"{key}_goal"), row.get(f"{key}_time_s")
        judged.append(f"{name}: {row.get(f'{key}_outcome') or '?'} ({goal or 'no goal'}"
                      f"{'' if goal is None or t is None else f' at {t:.2f} s'})")
    return (f"{row['condition']} {row['mode']} seed {seed}: {row['outcome']} ({reached}; {'; '.join(judged)}; "
            f"{row['n_steps']} steps, ended by {row['end_reason']}; {row['wall_seconds']:.2f} s)")


def run_single(db: Path, condition: str, mode: str, seed: int, settings: TrialSettings, model: Path | None = None,
               trial_id: int = 0, out: Path | None = None, say=print):
    if out is not None and Path(out).exists():
        raise UsageError(f"--out {out}: exists; choose a new file")
    ctx = context_from_log(Path(db), settings, model)
    cond = get_condition(ctx.plan, condition, settings.lambda_mode)
    r = run_trial(TrialSpec(trial_id, cond, mode, 0, seed), ctx)
    row = r.row
    say(outcome_line(row, seed))
    if out is not None:
        con = eventlog.open_log(out)
        try:
            eventlog.write_trial(con, row, r.events, r.signals)
        finally:
            con.close()
        say(f"written to {out}")
    return r
