"""What each command does, callable from Python (a notebook, a script): the command line
(``psl_repro/cli.py``) parses options and calls these. Bad input raises
:class:`psl_repro.errors.UsageError`, a failed check asked to be enforced
:class:`psl_repro.errors.CheckFailed`.

    >>> from psl_repro import api
    >>> out = api.run_all(api.RunConfig(profile="quick"), "runs/quick")    # doctest: +SKIP
    >>> api.report(out / "log.duckdb", "report-again")                       # doctest: +SKIP

Each function imports what its step needs only, so that importing this module (and starting
the command line) stays fast.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from psl_repro.config import PSLOverrides, RunConfig
from psl_repro.errors import UsageError

__all__ = ["RunConfig", "Trained", "analyze", "bench", "demonstrate", "digest", "figures", "import_demos",
           "recognize", "replay", "report", "run_all", "sweep", "train", "trial"]

#: the model file ``train`` writes into its folder (as run-all does)
MODEL_FILE = "model.npz"


def run_all(config: RunConfig, out: str | os.PathLike | None = None, workers: int | None = None,
            resume: bool = False, verbose: bool = False, report: bool = True, say=None) -> Path:
    """The whole experiment (``run-all``) into the folder ``out`` (default ``runs/<profile>-seed<seed>``);
    the folder."""
    from psl_repro import paths
    from psl_repro.experiment import default_out, run_all as run
    from psl_repro.trials.conditions import get_profile

    get_profile(config.profile)
    out = paths.out_dir(Path(out) if out is not None else default_out(config.profile, config.seed))
    run(config, out=out, workers=workers, resume=resume, verbose=verbose, report=report, say=say)
    return out


@dataclass(frozen=True)
class Trained:
    """What :func:`train` made: the model, its id in the log, its file, the epoch records and the seconds."""

    model: object
    model_id: str
    path: Path
    records: list
    seconds: float


def train(log: str | os.PathLike, out: str | os.PathLike | None = None, *, model_file: str | os.PathLike | None = None,
          learner: str = "psl", epochs: int | None = None, seed: int = 0, knn_k: int = 1,
          overrides=None, show: bool | None = None) -> Trained:
    """Train the learner on the demonstrations of ``log`` and save it into the folder ``out``
    (``out/model.npz``; default: the log's folder) or to ``model_file``, recorded in the log's
    ``models`` table. The learner's parameters are built as run-all builds them
    (``learners.fit_learner``): ``epochs`` (default: the paper profile's for PSL; the GRU's early
    stopping otherwise), ``overrides`` (a ``config.PSLOverrides``; default none), ``knn_k``.

    Refused before training, with nothing created: a missing, corrupt or locked log, or one
    without demonstrations."""
    from psl_repro import eventlog, paths
    from psl_repro.demos.record import load_demos
    from psl_repro.experiment import progress_enabled
    from psl_repro.learners import check_learner, fit_learner, record_model
    from psl_repro.seeding import train_seed
    from psl_repro.trials.conditions import PROFILES

    log = Path(log)
    try:
        check_learner(learner)
    except ValueError as exc:
        raise UsageError(f"--learner: {exc}") from None
    if model_file is not None:
        target = paths.new_file(Path(model_file), "--model-file")
    else:
        folder = paths.out_dir(Path(out)) if out is not None else log.parent
        target = paths.new_file(folder / MODEL_FILE, "--out")
    if target.suffix != ".npz":
        raise UsageError(f"--model-file {target}: must end in .npz")
    # missing, truncated, corrupt, not a log, no demonstrations: refused before training, nothing created
    con = eventlog.open_checked(log, "train", ("demonstrations",))
    try:
        demos = load_demos(con)
    finally:
        con.close()
    eventlog.open_log(log).close()  # refuses a locked or unwritable log before training
    config = RunConfig(epochs=epochs, learner=learner, knn_k=knn_k, psl_overrides=overrides if overrides is not None else PSLOverrides())
    model, records, secs = fit_learner(config, demos, epochs or PROFILES["paper"].epochs, seed,
                                       show=progress_enabled() if show is None else show)
    with removed_on_failure(target, target.parent):  # a full disk leaves no model, half-written or unlogged (docs/failure.md)
        target.parent.mkdir(parents=True, exist_ok=True)
        model.save(target)
        con = eventlog.open_log(log)
        try:
            model_id = record_model(con, None, model, records, secs, target, train_seed(seed), log.parent)
        finally:
            con.close()
    return Trained(model, model_id, target, list(records), secs)


class removed_on_failure:
    """New output files (and folders) that did not exist before are removed again if the block fails
    (a full disk, Ctrl-C): nothing half-written is left, and rerunning the command works."""

    def __init__(self, *paths):
        self.paths = [Path(p) for p in paths if p]
        self.new = [p for p in self.paths if not p.exists()]

    def __enter__(self):
        return self

    def __exit__(self, exc_type, *exc):
        if exc_type is not None:
            for p in self.new:  # files first, then their folders if they were made and are empty
                if p.is_dir():
                    try:
                        p.rmdir()
                    except OSError:
                        pass
                else:
                    p.unlink(missing_ok=True)
        return False


def trial(log: str | os.PathLike, trial_id: int | None = None, condition: str | None = None, mode: str | None = None,
          seed: int | None = None, settings=None, model: str | os.PathLike | None = None,
          out: str | os.PathLike | None = None):
    """Rerun one trial of a log: ``trial_id`` (its condition, mode and seed from the log), or
    ``condition``, ``mode`` and ``seed`` (written as trial 0); with ``out`` also into the new log
    ``out/log.duckdb``. ``settings``: TrialSettings, or a function of the logged settings (dict)
    that gives them (default: the logged ones)."""
    from psl_repro import eventlog, paths
    from psl_repro.single import logged_settings, run_single, trial_of
    from psl_repro.trials.runner import TrialSettings

    log = Path(log)
    log_out = None if out is None else paths.new_file(paths.out_dir(Path(out)) / "log.duckdb")
    # missing, truncated, corrupt, not a log, no demonstrations or map: one line, before the trial
    eventlog.open_checked(log, "trial", ("demonstrations", "map")).close()
    if trial_id is not None:
        if condition is not None or mode is not None:
            raise UsageError("--trial-id: takes the trial's condition and mode from the log; drop --condition/--mode")
        condition, mode, seed = trial_of(log, trial_id)
    else:
        missing = [o for o, v in (("--condition", condition), ("--mode", mode)) if v is None]
        if missing:
            raise UsageError(f"--seed: needs {' and '.join(missing)} (or give --trial-id instead)")
        trial_id = 0
    if settings is None or callable(settings):
        logged = logged_settings(log)
        settings = settings(logged) if callable(settings) else TrialSettings(
            **{k: v for k, v in logged.items() if k in TrialSettings.__dataclass_fields__})
    with removed_on_failure(log_out, log_out and Path(f"{log_out}.wal"), log_out and log_out.parent):
        if log_out is not None:
            log_out.parent.mkdir(parents=True, exist_ok=True)
        return run_single(log, condition, mode, seed, settings, model=model, trial_id=trial_id, out=log_out)


def replay(log: str | os.PathLike, trial_id: int, out: str | os.PathLike | None = None, *,
           gif: str | os.PathLike | None = None, frames: int | None = None) -> tuple[Path, int]:
    """An animated GIF of one trial into ``out/trial-<id>.gif`` (or the file ``gif``); (path, frames)."""
    from psl_repro import eventlog, paths
    from psl_repro.progress import heartbeat
    from psl_repro.replay import replay as draw

    if gif is not None and Path(gif).suffix.lower() != ".gif":
        raise UsageError(f"--gif {gif}: must end in .gif")
    if gif is None and out is None:
        raise UsageError("replay: give --out DIR or --gif FILE")
    target = Path(gif) if gif is not None else paths.out_dir(Path(out)) / f"trial-{trial_id}.gif"
    paths.new_file(target, "--gif" if gif is not None else "--out", replace=True)
    con = eventlog.open_checked(Path(log), "replay", ("trials",))
    try:
        with heartbeat("replay"), removed_on_failure(target.parent):  # off a terminal: a line every 10 s
            target.parent.mkdir(parents=True, exist_ok=True)
            return draw(con, trial_id, target, frames)
    finally:
        con.close()


def report(log: str | os.PathLike, out: str | os.PathLike) -> tuple[Path, Path]:
    """Analysis, figures (``out/figures``) and ``out/report.md``, ``out/report.html`` of a log
    (opened read-only), as run-all writes them; the two report files."""
    from psl_repro import eventlog, paths
    from psl_repro.progress import heartbeat
    from psl_repro.report import write_report

    out = paths.out_dir(Path(out))
    con = eventlog.open_checked(Path(log), "figures", ("trials",))
    try:
        with heartbeat("figures"):
            return write_report(con, out)
    finally:
        con.close()


def figures(log: str | os.PathLike, out: str | os.PathLike) -> dict[str, tuple[Path | None, str]]:
    """Every figure a log can show into the folder ``out``: name -> (PNG or None, why not drawn)."""
    from psl_repro import eventlog, paths
    from psl_repro.progress import heartbeat
    from psl_repro.report import draw_figures

    out = paths.out_dir(Path(out))
    con = eventlog.open_checked(Path(log), "figures", ("trials",))
    try:
        with heartbeat("figures"):
            return draw_figures(con, out)
    finally:
        con.close()


def analyze(log: str | os.PathLike, seed: int | None = None, say: Callable[[str], None] = print):
    """The key tables of a log (printed through ``say``); ``analysis.results.Results``."""
    from analysis import metrics, ratings, results
    from psl_repro import eventlog
    from psl_repro.progress import heartbeat

    con = eventlog.open_checked(Path(log), "analyze", ("trials",))
    try:
        seed = metrics.DEFAULT_SEED if seed is None else seed
        with heartbeat("analyze"):  # off a terminal: a line every 10 s (docs/failure.md)
            r = results.compute(con, seed=seed)
        results.print_tables(r, say)
        if getattr(r, "coherence", None) is not None:  # issue 37's instruments (docs/coherence.md)
            from analysis import coherence

            say("\n" + coherence.text(r.coherence))
        if (got := ratings.summary(con, Path(log), seed=seed)) is not None:  # the runs rated by eye
            ratings.print_tables(got)
    finally:
        con.close()
    return r


def digest(log: str | os.PathLike) -> dict[str, str]:
    """The SHA-256 digest of each trial table of a log (docs/performance.md)."""
    from psl_repro import eventlog
    from psl_repro.eventlog.digest import log_digest

    con = eventlog.open_checked(Path(log), "digest")
    try:
        return log_digest(con)
    finally:
        con.close()


def demonstrate(out: str | os.PathLike, map_path: str | os.PathLike | None = None, seed: int = 0,
                verify_runs: int | None = None, strict_verify: bool = False, say: Callable[[str], None] = print,
                warn: Callable[[str], None] | None = None) -> Path:
    """Record 4 verified demonstrations per behaviour into ``out/log.duckdb``, draw Figure 4 and run
    the paper's demonstration check (``verify_runs`` per behaviour; 0 skips it); the log."""
    from paper_figures import fig04_environment
    from psl_repro import paths, verification as V
    from psl_repro.demos.record import behavior_overlaps, record_demonstrations, route_spread, write_demos
    from psl_repro.eventlog import open_log
    from psl_repro.progress import heartbeat
    from psl_repro.world.floorplan import load_map

    plan = load_map(map_path)
    out = paths.out_dir(Path(out))
    log_path = out / "log.duckdb"
    refuse_if_demos(log_path)
    with _bar(len(plan.behaviors) * 4, "demonstrations") as bar, heartbeat("demonstrations"):
        demos = record_demonstrations(plan, seed=seed, progress=lambda d: bar.update(1))
    con = open_log(log_path)
    try:
        write_demos(con, plan, demos)
        fig = fig04_environment.draw(con, out / "figures")
    finally:
        con.close()
    say(f"recorded {len(demos)} verified demonstrations on map {plan.name!r} ({plan.map_id}), seed {seed}")
    for b in plan.behaviors:
        ds = [d.duration_s for d in demos if d.behavior == b.name]
        say(f"  {b.name:<12} {b.start} -> {b.goal}: {len(ds)} demos, {min(ds):.1f}-{max(ds):.1f} s")
    for (a, b), (lo, med) in behavior_overlaps(demos).items():
        flag = "" if lo >= 2.0 else "   (warning: under 2 m, recombining these routes will be hard)"
        say(f"  shared stretch {a}/{b}: {lo:.1f} m (smallest over demo pairs), median {med:.1f} m{flag}")
    for name, sp in route_spread(plan, demos).items():
        say(f"  spread of {name}'s demonstrations across the route: median {sp['median']:.2f} m, "
            f"90th percentile {sp['p90']:.2f} m, at doors {sp['doors']:.2f} m ({sp['stations']} stations)")
    runs = V.DEFAULT_RUNS if verify_runs is None else verify_runs
    if runs:
        with _bar(len(plan.behaviors), "demonstration check") as bar, heartbeat("demonstration check"):
            results = V.verify_demonstrations(plan, demos, V.PAPER_EPOCHS, seed, runs, progress=lambda v: bar.update(1))
        con = open_log(log_path)
        try:
            V.write_verifications(con, "demonstrate", results, V.PAPER_EPOCHS)
        finally:
            con.close()
        say(f"demonstration check (paper, Section 5: PSL trained on one behaviour drives it, {V.PAPER_EPOCHS} epochs):")
        V.announce(results, strict_verify, say, warn)
    say(f"log: {log_path}")
    say(f"figure: {fig}")
    return log_path


def import_demos(file: str | os.PathLike, out: str | os.PathLike, map_path: str | os.PathLike | None = None,
                 say: Callable[[str], None] = print) -> Path:
    """Outside demonstrations (CSV, Parquet, a Minari dataset folder) into ``out/log.duckdb``; the log."""
    import numpy as np

    from psl_repro import paths
    from psl_repro.demos.importer import import_demos as read
    from psl_repro.demos.record import write_demos
    from psl_repro.eventlog import open_log
    from psl_repro.world.floorplan import load_map

    file = Path(file)
    plan = load_map(map_path) if map_path else None
    out = paths.out_dir(Path(out))
    log_path = out / "log.duckdb"
    refuse_if_demos(log_path)
    if file.is_dir():  # a Minari dataset (docs/gymnasium.md); without a map, its own map
        from psl_repro.envs.dataset import read_minari

        demos, plan = read_minari(file, plan)
    else:
        demos = read(file, plan)
    con = open_log(log_path)
    try:
        write_demos(con, plan, demos)
        fig = None
        if plan is not None and any(np.isfinite(d.x).any() for d in demos):
            from paper_figures import fig04_environment

            fig = fig04_environment.draw(con, out / "figures")
    finally:
        con.close()
    say(f"imported {len(demos)} demonstrations ({sum(d.n_steps for d in demos)} steps) from {file} into {log_path}")
    for d in demos:
        say(f"  demo {d.demo_id}: {d.behavior} (context {d.context}), {d.n_steps} steps, {d.duration_s:.1f} s")
    if fig is not None:
        say(f"figure: {fig}")
    return log_path


def sweep(grid: str | os.PathLike, out: str | os.PathLike, executor: str = "processes", scheduler: str | None = None,
          workers: int | None = None, resume: bool = False, map_path: str | os.PathLike | None = None) -> Path:
    """Every point of a grid file as one run-all under ``out/points/``, and the sweep report; the
    folder. A sweep with a failed point raises :class:`~psl_repro.errors.CheckFailed` once it is
    written (docs/sweeps.md)."""
    from psl_repro.errors import CheckFailed
    from psl_repro.sweep.run import failed_points, run_sweep

    out = run_sweep(grid, out, executor=executor, scheduler=scheduler, workers=workers, resume=resume,
                    map_path=None if map_path is None else str(map_path))
    if n := failed_points(out):
        raise CheckFailed(f"sweep: {n} point(s) did not finish (see {Path(out) / 'sweep.md'})")
    return Path(out)


def recognize(log: str | os.PathLike, holdout: str = "leave-one-out", sigmas: tuple | None = None,
              nested: bool = False, learner: str | None = None, knn_k: int | None = None, epochs: int = 8,
              seed: int = 0, workers: int | None = None, novel: bool = True,
              routes: str | os.PathLike | None = None) -> None:
    """Recognise each demonstration of a log while it is shown (leave-one-out), over σ; the results
    go to the log's recognition tables (docs/recognition.md)."""
    from psl_repro.config import RECOGNITION_SIGMAS, RecognitionSettings, check_workers
    from psl_repro.progress import heartbeat
    from psl_repro.recognition import recognize as run

    settings = RecognitionSettings(holdout, tuple(sigmas or RECOGNITION_SIGMAS), nested)
    workers = (os.cpu_count() or 1) if workers is None else check_workers(workers)
    with heartbeat("recognize"):
        run(Path(log), settings, learner=learner, knn_k=knn_k, epochs=epochs, seed=seed, workers=workers,
            novel=novel, routes=routes)


def bench(names=(), seed: int = 0, full: bool = False, learner: str = "psl", cprofile: bool = False,
          enforce: bool = False) -> int:
    """The performance benchmarks (printed); with ``enforce`` a missed target raises
    :class:`~psl_repro.errors.CheckFailed`."""
    from psl_repro import benches

    return benches.main(list(names), seed=seed, quick=not full, learner=learner, profile=cprofile, enforce=enforce)


def refuse_if_demos(log_path: Path) -> None:
    """Refuse (before anything is written) when the log already holds demonstrations."""
    if not log_path.exists():
        return
    from psl_repro.demos.record import count_demos
    from psl_repro.eventlog import open_log

    con = open_log(log_path, read_only=True)
    try:
        n = count_demos(con)
    finally:
        con.close()
    if n:
        raise UsageError(f"{log_path} already holds {n} demonstrations; choose another --out")


def _bar(total: int, desc: str):
    """A tqdm bar on a terminal only (quiet in CI logs)."""
    import sys

    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="demo", disable=not sys.stderr.isatty(), leave=False)
