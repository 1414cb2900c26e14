"""``run-all``: demonstrate -> train -> all trials -> analysis -> figures -> report.

This module composes the engine (demonstrations, training, trials, the log) with the
report step (``psl_repro/report.py``, which uses ``analysis/`` and ``paper_figures/``);
docs/architecture.md. The parent process alone opens the log for writing; trial workers
get a read-only context (plan, model, goal percepts) once, and return each trial's columns,
which the parent writes in one transaction per trial. Trial seeds come from the run seed
and the trial's identity, so ``--workers 1`` and ``--workers N`` give identical logs, and
``--resume`` completes an interrupted run without duplicating a trial.
"""

from __future__ import annotations

import concurrent.futures as cf
import datetime as dt
import functools
import json
import multiprocessing as mp
import os
import sys
import time
from pathlib import Path

import duckdb
from tqdm import tqdm

from psl_repro.provenance import code_version
from psl_repro import crash, eventlog
from psl_repro.config import (PSL_OVERRIDES, RunConfig, check_run_options, check_workers,  # noqa: F401 (re-exported)
                               psl_params, settings_differences)
from psl_repro.errors import UsageError
from psl_repro.learner import Learner
from psl_repro.learners import fit_learner, load_model, model_id_of, record_model, train_model  # noqa: F401 (re-exported)
from psl_repro.seeding import train_seed
from psl_repro.trials.conditions import Profile, TrialSpec, trial_list
from psl_repro.trials.from_demos import demo_classifier, demo_places, demo_start_poses, used_demos  # noqa: F401 (re-exported)
from psl_repro.trials.goals import SensoryClassifier
from psl_repro.trials.places import PlaceTable
from psl_repro.trials.perturb import check_plan_settings
from psl_repro.trials.runner import TrialContext, TrialResult, TrialSettings, run_trial

MODEL_FILE = "model.npz"


def progress_enabled() -> bool:
    """Progress bars on a terminal only; CI logs stay quiet."""
    return sys.stderr.isatty() and os.environ.get("PSL_REPRO_NO_PROGRESS") is None


def default_out(profile: str, seed: int) -> Path:
    return Path("runs") / f"{profile}-seed{seed}"


# ------------------------------------------------------------------ phases
def _phase(con, run_id: str, phase: str, event: str, seconds: float | None = None) -> None:
    with eventlog.transaction(con):
        eventlog.append(con, "run_phases", {
            "run_id": [run_id], "phase": [phase], "event": [event],
            "logged_at": [dt.datetime.now()], "seconds": [seconds],
        })


def ensure_verification(con, run_id: str, plan, demos, profile: Profile, config: "RunConfig", say,
                        pending=None) -> None:
    """The paper's demonstration check (Section 5), once per run; logged in demo_verifications.

    A behaviour under ``verification.required(runs)`` correct is a warning in the output and the report; with
    ``strict_verify`` (``--strict-verify``) it stops the run with an error naming it. ``pending``: the
    check already running beside training (``start_verification``), whose result is collected here.
    """
    from psl_repro import verification as V

    if profile.verify_runs < 1:
        say("demonstration check: skipped (--verify-runs 0 or --no-verify; the quick profile skips it)")
        return
    results = V.read_verifications(con, run_id)
    if not results:
        from psl_repro.progress import heartbeat

        t0 = time.perf_counter()
        with heartbeat("demonstration check"):  # off a terminal: a line every 10 s (docs/failure.md)
            if pending is not None:
                results, secs = pending.result()
            else:
                results = V.verify_demonstrations(plan, demos, profile.epochs, config.seed, profile.verify_runs,
                                                  config.settings, params=psl_params(config.psl_overrides))
                secs = time.perf_counter() - t0
        V.write_verifications(con, run_id, results, profile.epochs)
        beside = " (beside training and the trials)" if pending is not None else ""
        say(f"demonstration check (paper, Section 5): {secs:.1f} s{beside}")
    V.announce(results, config.strict_verify, say)


def _check_in_worker(map_source: str, map_name: str, demos, epochs: int, seed: int, runs: int, settings,
                     params) -> tuple[list, float]:
    from psl_repro import verification as V
    from psl_repro.workers import exit_with_parent
    from psl_repro.world.floorplan import load_map_from_source

    exit_with_parent()
    t0 = time.perf_counter()
    plan = load_map_from_source(map_source, map_name)
    return V.verify_demonstrations(plan, demos, epochs, seed, runs, settings, params=params), time.perf_counter() - t0


def start_verification(con, run_id: str, plan, demos, profile: Profile, config: "RunConfig", workers: int):
    """``(pool, future)`` of the demonstration check started in its own process, so that it runs
    while the main process trains; None when it is not needed, already logged, or must come
    first (``--strict-verify`` stops the run before training) or there is only one worker.
    The check's seeds do not depend on where it runs, so its result is the same."""
    from psl_repro import verification as V

    if (workers < 2 or profile.verify_runs < 1 or config.strict_verify or V.read_verifications(con, run_id)
            or eventlog.one(con, "SELECT model_id FROM models WHERE run_id = ?", [run_id]) is not None):
        return None
    from psl_repro.workers import exit_with_parent, signals_deferred

    # like every pool worker: Ctrl-C left to the parent, gone with it, no semaphore to leak
    pool = cf.ProcessPoolExecutor(max_workers=1, mp_context=mp.get_context("spawn"), initializer=exit_with_parent)
    with signals_deferred():
        fut = pool.submit(_check_in_worker, plan.source, plan.name, list(demos), profile.epochs, config.seed,
                          profile.verify_runs, config.settings, psl_params(config.psl_overrides))
    return pool, fut


def ensure_demos(con, plan, seed: int, say, config: RunConfig | None = None) -> list:
    from psl_repro.demos.record import count_demos, load_demos, record_demonstrations, write_demos

    if count_demos(con):
        demos = load_demos(con)
        say(f"demonstrations: {len(demos)} in the log, reused")
        return demos
    t0 = time.perf_counter()
    from psl_repro.progress import Lines

    lines = Lines("demonstrations", 4 * len(plan.behaviors))  # off a terminal: a line every 10 s
    c = config or RunConfig()
    demos = record_demonstrations(plan, seed=seed, progress=lambda d: lines.tick(), laser_noise=c.demo_laser_noise,
                                  standing=c.demo_standing)
    write_demos(con, plan, demos)
    say(f"demonstrations: recorded {len(demos)} in {time.perf_counter() - t0:.1f} s "
        f"({', '.join(f'{d.behavior} {d.duration_s:.1f} s' for d in demos[:3])}, ...)")
    return demos


def ensure_model(con, run_id: str, demos, profile: Profile, seed: int, out: Path, say, show: bool,
                 config: RunConfig | None = None) -> tuple[Learner, str, Path]:
    path = out / MODEL_FILE
    row = eventlog.one(con, "SELECT model_id FROM models WHERE run_id = ?", [run_id])
    if row is not None and path.is_file() and model_id_of(path) == row[0]:
        say(f"model: {row[0]} in the log, reused")
        return load_model(path), row[0], path
    psl, records, secs = fit_learner(config or RunConfig(profile.name, seed), demos, profile.epochs, seed, show=show)
    psl.save(path)
    if row is not None:
        if model_id_of(path) != row[0]:
            raise UsageError(f"{path}: retrained model differs from the logged {row[0]}; start a new run")
        return psl, row[0], path
    model_id = record_model(con, run_id, psl, records, secs, path, train_seed(seed), out)
    s = psl.summary()
    roots = f"{s['n_roots']} roots, " if "n_roots" in s else ""
    say(f"model: {model_id}, {len(psl)} hypotheses ({roots}mean length {s['mean_length']:.2f}) "
        f"after {len(records)} epochs in {secs:.1f} s")
    return psl, model_id, path


# ------------------------------------------------------------------ trial execution
_WORKER: TrialContext | None = None  # set once per worker process by _init_worker, read-only after


def _init_worker(model_path: str, map_source: str, map_name: str, prototypes: dict, settings: TrialSettings,
                 run_id: str, model_id: str, places: PlaceTable | None = None, start_poses: dict | None = None) -> None:
    global _WORKER
    from psl_repro.workers import exit_with_parent
    from psl_repro.world.floorplan import load_map_from_source

    exit_with_parent()
    _WORKER = TrialContext(load_map_from_source(map_source, map_name), load_model(model_path),
                           SensoryClassifier(prototypes), settings, run_id, model_id, places, start_poses)


def _run_in_worker(spec: TrialSpec) -> TrialResult:
    return run_trial(spec, _WORKER)


#: finished trials are written together, in one transaction, once the first of them has waited
#: this long or this many wait (an insert's fixed cost is most of a short trial's write;
#: docs/performance.md, docs/failure.md)
WRITE_EVERY_S = 1.0
WRITE_BATCH = 16


def run_trials(con, specs: list[TrialSpec], ctx: TrialContext, model_path: Path, workers: int, show: bool,
               say=None, written=None) -> None:
    """Run ``specs`` and write the trials as they finish, each trial whole: those finished
    within ``WRITE_EVERY_S`` of each other (at most ``WRITE_BATCH``) in one transaction. When
    the run stops on an error or a signal, the finished trials still waiting are written first.

    ``say``, when given, gets one line per written trial (``--verbose``); ``written``, when given,
    the trial ids of each batch once it is in the log (report.Early).
    """
    from psl_repro.progress import Lines

    bar = tqdm(total=len(specs), desc="trials", unit="trial", disable=not show)
    lines = Lines("trials", len(specs), enabled=None if not show else False)  # off a terminal: a line every 10 s
    done = 0
    waiting: list[TrialResult] = []
    since = 0.0  # when the oldest waiting trial finished

    def flush(notify: bool = True) -> None:
        nonlocal done
        batch = sorted(waiting, key=lambda r: r.row["trial_id"])
        eventlog.write_trials(con, [(r.row, r.events, r.signals) for r in batch])
        waiting.clear()
        for r in batch:
            done += 1
            bar.update(1)
            lines.tick()
            if say is not None:
                row = r.row
                say(f"trial {done}/{len(specs)}: #{row['trial_id']} {row['condition']} {row['mode']} -> "
                    f"{row['outcome']} ({row['end_reason']}, {row['n_steps']} steps)")
        if written is not None and notify:
            written([r.row["trial_id"] for r in batch])

    def finished(r: TrialResult) -> None:
        nonlocal since
        if not waiting:
            since = time.monotonic()
        waiting.append(r)

    def due(last_one: bool) -> bool:
        return bool(waiting) and (last_one or len(waiting) >= WRITE_BATCH
                                  or time.monotonic() - since >= WRITE_EVERY_S)

    def flush_on_stop(exc: BaseException) -> None:
        """The finished trials of a run that stops: written, unless writing is what failed."""
        if waiting and not isinstance(exc, duckdb.Error) and not crash.disk_full(exc):
            try:
                flush(notify=False)
            except Exception:  # the stop's own error is the one to report
                pass

    try:
        if workers == 1 or len(specs) <= 1:
            try:
                for i, spec in enumerate(specs):
                    finished(run_trial(spec, ctx))
                    if due(i == len(specs) - 1):
                        flush()
            except BaseException as exc:
                flush_on_stop(exc)
                raise
            return
        args = (str(model_path), ctx.plan.source, ctx.plan.name, dict(ctx.classifier.prototypes), ctx.settings,
                ctx.run_id, ctx.model_id, ctx.places, ctx.start_poses)
        with cf.ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"),
                                    initializer=_init_worker, initargs=args) as pool:
            from psl_repro.workers import signals_deferred, stop_pool

            try:
                with signals_deferred():  # a Ctrl-C while the workers start lands after it (docs/failure.md)
                    futures = [pool.submit(_run_in_worker, s) for s in specs]
                pending = set(futures)
                while pending:
                    wait = None if not waiting else max(0.0, WRITE_EVERY_S - (time.monotonic() - since))
                    ready, pending = cf.wait(pending, timeout=wait, return_when=cf.FIRST_COMPLETED)
                    for fut in ready:  # flush() writes them in trial order
                        finished(fut.result())
                    if due(not pending):
                        flush()
            except BaseException as exc:
                stop_pool(pool)  # Ctrl-C, SIGTERM or an error: no worker outlives the run
                flush_on_stop(exc)
                raise
    finally:
        bar.close()


# ------------------------------------------------------------------ run-all
def check_out(out: Path, resume: bool, config_json: str) -> str:
    """Refuse an out directory that would mix runs; returns 'new' or 'resume' or 'finished'."""
    log = out / "log.duckdb"
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out {out}: exists and is not a directory")
    if not log.exists():
        return "new"
    if eventlog.holds_nothing(log):  # a run stopped before it wrote its schema or a row (docs/failure.md)
        for name in ("log.duckdb", "log.duckdb.wal"):
            (out / name).unlink(missing_ok=True)
        return "new"
    con = eventlog.open_log(log, read_only=True)
    try:
        meta = dict(con.execute("SELECT key, value FROM meta").fetchall())
        finished = eventlog.one(con, "SELECT count(*) FROM runs")[0] > 0
        n_trials = eventlog.one(con, "SELECT count(*) FROM trials")[0]
    finally:
        con.close()
    if "config_json" not in meta:
        raise UsageError(f"{log}: holds no run-all run (demonstrations only?); choose another --out")
    diff = settings_differences(meta["config_json"], config_json)
    if not finished and n_trials == 0:
        return take_over(out, not diff)
    if not resume:
        state = "a finished run" if finished else "an unfinished run"
        raise UsageError(f"--out {out}: already holds {state}; add --resume to complete it, or choose another --out")
    if diff:
        raise UsageError(f"--resume: {log} was started with different settings ({', '.join(diff)})")
    return "finished" if finished else "resume"


def take_over(out: Path, same_config: bool) -> str:
    """A run that stopped before its first trial (a bad map found while demonstrating, a crash
    while training) is taken over by the next run-all into the same folder, with or without
    --resume: with the same settings it continues (reusing its demonstrations and model), with
    other settings its log and model are discarded and the run starts anew (docs/failure.md)."""
    if same_config:
        return "resume"
    for name in ("log.duckdb", "log.duckdb.wal", MODEL_FILE):
        (out / name).unlink(missing_ok=True)
    return "new"


def run_all(config: RunConfig, out: Path | None = None, workers: int | None = None, resume: bool = False,
            say=None, verbose: bool = False, report: bool = True) -> Path:
    """``report=False`` skips the printed tables, figures and report (the log is complete without them)."""
    from psl_repro.world.floorplan import load_map

    say = say or functools.partial(print, flush=True)
    workers = (os.cpu_count() or 1) if workers is None else check_workers(workers)
    profile = config.resolved_profile()
    plan = load_map(config.map_path)
    check_plan_settings(plan, config.settings)
    out = default_out(profile.name, config.seed) if out is None else Path(out)
    config_json = config.to_json(plan.map_id)
    state = check_out(out, resume, config_json)
    run_id = f"{profile.name}-seed{config.seed}-{plan.map_id[:8]}"
    show = progress_enabled()
    out.mkdir(parents=True, exist_ok=True)
    con = eventlog.open_log(out / "log.duckdb")
    t_run = time.perf_counter()
    try:
        if state == "new":
            with eventlog.transaction(con):
                eventlog.append(con, "meta", {"key": ["run_id", "config_json", "started_at"],
                                              "value": [run_id, config_json, dt.datetime.now().isoformat()]})
        say(f"run {run_id} -> {out} ({'resuming' if state != 'new' else 'new'}; {workers} worker(s))")
        _phase(con, run_id, "run", "start")
        demos = used_demos(ensure_demos(con, plan, config.seed, say, config), config.demos_per_behavior, say)
        beside = start_verification(con, run_id, plan, demos, profile, config, workers)
        if beside is None:
            ensure_verification(con, run_id, plan, demos, profile, config, say)
            psl, model_id, model_path = ensure_model(con, run_id, demos, profile, config.seed, out, say, show, config)
        else:
            # the check in its own process while this one trains, and on while the trials run: it
            # outlasts training, and without --strict-verify (which runs it first) its verdict is a
            # warning that only the report reads (its take-over part waits for it; docs/performance.md)
            from psl_repro.workers import stop_pool

            try:
                psl, model_id, model_path = ensure_model(con, run_id, demos, profile, config.seed, out, say, show,
                                                         config)
            except BaseException:
                stop_pool(beside[0])
                raise
        early = None  # the report's start beside the trials (report.start_early)
        try:
            ctx = TrialContext(plan, psl, demo_classifier(demos, plan), config.settings, run_id, model_id,
                               demo_places(demos), demo_start_poses(demos, plan))
            specs = trial_list(plan, profile, config.seed, config.settings.lambda_mode)
            done = eventlog.completed_trials(con)
            todo = [s for s in specs if s.trial_id not in done]
            if done:
                say(f"trials: {len(done)} of {len(specs)} already in the log")
            check_lines: list[str] | None = None  # the check beside, logged during the trials: its lines
            if report and workers > 1 and todo:  # the report's start beside the trials (report.start_early)
                from psl_repro.report import start_early

                early = start_early(con, out, specs, done, learned=ctx, checked=beside is None)
                todo = early.order(todo)

            def wrote(ids) -> None:  # after each batch: the check's result once it is in, then report.Early
                nonlocal check_lines
                if check_lines is None and beside is not None and beside[1].done() and beside[1].exception() is None:
                    check_lines = []  # logged now, for the take-over; said after the trials' progress
                    ensure_verification(con, run_id, plan, demos, profile, config, check_lines.append,
                                        pending=beside[1])
                    early.check_logged()
                early.wrote(ids)

            t0 = time.perf_counter()
            if todo:
                _phase(con, run_id, "trials", "start")
                run_trials(con, todo, ctx, model_path, workers, show, say if verbose else None,
                           written=wrote if early is not None else None)
                _phase(con, run_id, "trials", "finish", time.perf_counter() - t0)
                say(f"trials: ran {len(todo)} in {time.perf_counter() - t0:.1f} s")
            if check_lines is not None:
                for line in check_lines:
                    say(line)
            elif beside is not None:
                ensure_verification(con, run_id, plan, demos, profile, config, say, pending=beside[1])
                if early is not None:
                    early.check_logged()
        except BaseException:
            if early is not None:  # no figure worker outlives the run
                early.drawing.__exit__(*sys.exc_info())
            if beside is not None:
                stop_pool(beside[0])
            raise
        if beside is not None:
            beside[0].shutdown()
        from psl_repro.report import finish_run

        if report:  # with one worker (a sweep point) the figures are drawn in this process, as the trials ran
            finish_run(con, out, say, workers=None if workers > 1 else 0, learned=ctx,  # its model: not reloaded
                       early=early)
        if state != "finished":
            started = dict(con.execute("SELECT key, value FROM meta").fetchall())["started_at"]
            with eventlog.transaction(con):
                eventlog.append(con, "runs", {
                    "run_id": [run_id], "started_at": [dt.datetime.fromisoformat(started)],
                    "finished_at": [dt.datetime.now()], "profile": [profile.name], "seed": [config.seed],
                    "config_json": [config_json], "code_version": [code_version()],
                })
        _phase(con, run_id, "run", "finish", time.perf_counter() - t_run)
    finally:
        con.close()
    say(f"done in {time.perf_counter() - t_run:.1f} s: {out / 'log.duckdb'}")
    return out
