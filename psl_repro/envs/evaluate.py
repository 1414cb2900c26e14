"""Any policy, judged like PSL: the paper's overt conditions driven by a callable, into a trial log.

``evaluate(policy, log=...)`` runs the overt trials of run-all's trial list (the same trial
ids and seeds for a run seed) with ``policy`` driving instead of PSL, through the trial
runner itself (``trials.runner.run_trial(..., policy=...)``), and writes them to a new DuckDB
log with the demonstrations whose goal percepts judge them. So the judgements are the same
code as run-all's, and ``analyze``, ``figures --report`` and ``explore`` read the log unchanged.

The policy protocol (docs/gymnasium.md):

- ``policy(observation_history, context) -> (u_lin, u_ang)``: ``observation_history`` is a
  read-only (t+1, 20) float array of the laser sectors seen so far (metres, row t the
  current scan), ``context`` the goal's PSL context (for example ``"ToKitchen"``); the
  command is clipped to the robot's limits (NaN counts as 0);
- optional ``policy.reset(*, seed, context, condition)`` before each trial (``seed`` is the
  trial's seed: a stochastic policy drawing from ``numpy.random.default_rng(seed)`` is
  reproducible);
- optional ``needs_scan = True``: the policy is called with ``scan=`` the 271 raw beams too.

Trials run one after another in this process (a policy need not be picklable).
"""

from __future__ import annotations

import datetime as dt
import importlib
import importlib.util
import json
import sys
import time
from pathlib import Path

from psl_repro import __version__, eventlog, paths
from psl_repro.config import RunConfig
from psl_repro.errors import UsageError
from psl_repro.trials.conditions import Profile, get_condition, trial_list
from psl_repro.trials.from_demos import demo_classifier, demo_places, used_demos
from psl_repro.trials.runner import PSLPolicy, TrialContext, TrialSettings, run_trial

PROFILE = "evaluate"
DEFAULT_REPETITIONS = 20  # the paper's runs per condition and mode (Section 5)


def policy_name(policy) -> str:
    if isinstance(policy, PSLPolicy):
        return "psl"
    f = getattr(policy, "__wrapped__", policy)
    mod = getattr(f, "__module__", None) or type(f).__module__
    name = getattr(f, "__qualname__", None) or type(f).__qualname__
    return f"{mod}:{name}"


def load_policy(spec: str):
    """The callable named by ``module:callable`` or ``path/to/file.py:callable`` (UsageError otherwise)."""
    mod_name, sep, attr = str(spec).rpartition(":")
    if not sep or not mod_name or not attr:
        raise UsageError(f"--policy {spec}: expected module:callable (for example mypkg.policies:bc)")
    try:
        if mod_name.endswith(".py"):
            path = Path(mod_name)
            if not path.is_file():
                raise UsageError(f"--policy {spec}: no such file {path}")
            loader = importlib.util.spec_from_file_location(path.stem, path)
            module = importlib.util.module_from_spec(loader)
            sys.modules.setdefault(path.stem, module)
            loader.loader.exec_module(module)
        else:
            module = importlib.import_module(mod_name)
    except UsageError:
        raise
    except ImportError as exc:
        raise UsageError(f"--policy {spec}: cannot import {mod_name} ({exc})") from None
    obj = module
    for part in attr.split("."):
        if not hasattr(obj, part):
            raise UsageError(f"--policy {spec}: {mod_name} has no attribute {attr!r}")
        obj = getattr(obj, part)
    if not callable(obj):
        raise UsageError(f"--policy {spec}: {attr} is not callable")
    return obj


def _plan_and_demos(demos_log, map_path, seed: int, say):
    from psl_repro.demos.record import load_demos, record_demonstrations
    from psl_repro.world.floorplan import load_map, load_map_from_source

    if demos_log is None:
        plan = load_map(map_path)
        t0 = time.perf_counter()
        demos = record_demonstrations(plan, seed=seed)
        say(f"demonstrations: recorded {len(demos)} (seed {seed}) in {time.perf_counter() - t0:.1f} s")
        return plan, demos
    db = Path(demos_log)
    if not db.is_file():
        raise UsageError(f"--demos {db}: no such file")
    con = eventlog.open_log(db, read_only=True)
    try:
        maps = con.execute("SELECT name, source FROM maps").fetchall()
        demos = load_demos(con)
    finally:
        con.close()
    if len(maps) != 1:
        raise UsageError(f"--demos {db}: expected one floor plan in the log, found {len(maps)}")
    if not demos:
        raise UsageError(f"--demos {db}: holds no demonstrations")
    return load_map_from_source(maps[0][1], maps[0][0]), demos


def evaluate(policy, log, conditions=None, repetitions: int = DEFAULT_REPETITIONS, seed: int = 0,
             settings: TrialSettings | None = None, demos=None, map_path=None, demos_per_behavior: int = 4,
             name: str | None = None, say=print) -> Path:
    """Run the overt trials of ``conditions`` (default: all the map's, the paper's nine) ×
    ``repetitions`` with ``policy`` and write them to the new log ``log`` (a .duckdb path).

    The trial ids and seeds are run-all's for run seed ``seed`` (``trial_list``), so PSL's
    policy (``PSLPolicy``) gives the overt trials of ``run-all --seed seed``. ``demos``: a log
    whose demonstrations (and map) judge the trials; default: record them with ``seed`` as
    run-all does. Returns the log's path; the log is written whole or not at all.
    """
    if not callable(policy):
        raise UsageError(f"policy {policy!r}: not callable")
    if settings is None:
        settings = policy.settings if isinstance(policy, PSLPolicy) else TrialSettings()
    cfg = RunConfig(profile="paper", seed=seed, map_path=None if map_path is None else str(map_path),
                    settings=settings, repetitions=repetitions, demos_per_behavior=demos_per_behavior)
    log = paths.new_file(Path(log), "--out")
    if log.suffix != ".duckdb":
        raise UsageError(f"log {log}: must end in .duckdb")
    plan, all_demos = _plan_and_demos(demos, map_path, seed, say)
    from psl_repro.trials.perturb import check_plan_settings

    check_plan_settings(plan, settings)
    names = None
    if conditions is not None:
        names = [get_condition(plan, c, settings.lambda_mode).name for c in ([conditions] if isinstance(conditions, str) else conditions)]
    specs = [s for s in trial_list(plan, Profile(PROFILE, 0, repetitions), seed, settings.lambda_mode)
             if s.mode == "overt" and (names is None or s.condition.name in names)]
    used = used_demos(all_demos, demos_per_behavior, say)
    learner = policy.psl if isinstance(policy, PSLPolicy) else None
    pname = name or policy_name(policy)
    run_id = f"{PROFILE}-seed{seed}-{plan.map_id[:8]}"
    ctx = TrialContext(plan, learner, demo_classifier(used, plan), settings, run_id, "",
                       demo_places(used) if learner is not None else None)
    config = json.loads(cfg.to_json(plan.map_id))
    config.update(profile=PROFILE, learner=pname, policy=pname, epochs=None, verify_runs=0,
                  conditions=sorted({s.condition.name for s in specs}))
    config_json = json.dumps(config, sort_keys=True)
    from psl_repro import atomic
    from psl_repro.demos.record import write_demos
    from psl_repro.progress import Lines

    started = dt.datetime.now()
    t0 = time.perf_counter()
    log.parent.mkdir(parents=True, exist_ok=True)
    with atomic.replacing(log) as tmp:
        con = eventlog.open_log(tmp)
        try:
            with eventlog.transaction(con):
                eventlog.append(con, "meta", {"key": ["run_id", "config_json", "started_at"],
                                              "value": [run_id, config_json, started.isoformat()]})
            write_demos(con, plan, all_demos)
            lines = Lines("trials", len(specs))
            for spec in specs:
                r = run_trial(spec, ctx, policy=policy)
                eventlog.write_trial(con, r.row, r.events, r.signals)
                lines.tick()
            with eventlog.transaction(con):
                eventlog.append(con, "runs", {
                    "run_id": [run_id], "started_at": [started], "finished_at": [dt.datetime.now()],
                    "profile": [PROFILE], "seed": [seed], "config_json": [config_json],
                    "code_version": [__version__]})
        finally:
            con.close()
        Path(f"{tmp}.wal").unlink(missing_ok=True)
    say(f"evaluated {pname}: {len(specs)} overt trials in {time.perf_counter() - t0:.1f} s -> {log}")
    return log
