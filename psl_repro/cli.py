"""Command line: ``python -m psl_repro <command>``.

Every command has ``--help``. Bad input raises :class:`psl_repro.errors.UsageError`,
which is printed as one line with exit status 2 (no traceback).
"""

from __future__ import annotations

import argparse
import errno
import os
import signal
import sys
import threading
import warnings
from pathlib import Path

import numpy as np

from psl_repro import __version__
from psl_repro.errors import UsageError
from psl_repro.paths import arg as path_arg
from psl_repro.settings import MAX_COUNT, SEED_MAX, Setting, add_option, parse_int  # noqa: F401 (SEED_MAX)


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # argparse's own errors: one line, exit 2
        raise UsageError(f"{self.prog}: {message}")


def _add_bench(sub) -> None:
    p = _add_parser(sub, "bench", "run the performance benchmarks and print their figures",
                    "Run the performance benchmarks and print their figures against their targets "
                    "(a missed target is marked MISSED). The default is a quick bench of under a "
                    "minute; --full runs the full sizes (about 10 minutes on 2 cores).")
    p.add_argument("what", nargs="*", default=[], help="benchmarks to run (default: all); e.g. psl")
    option(p, "seed", default=0, help="seed for synthetic data and draws")
    size = p.add_mutually_exclusive_group()
    size.add_argument("--full", action="store_true", help="the full sizes (about 10 minutes)")
    size.add_argument("--quick", action="store_true", help="the quick sizes (the default; kept for old scripts)")
    option(p, "learner", default="psl", help="with trial: knn times the nearest-neighbour baseline's steps beside PSL's, gru the "
           "recurrent baseline's training and steps")
    # a bench flag, not the run's --profile setting (tests/test_settings.py knows this one)
    p.add_argument("--profile", action="store_true", dest="profile_steps",
                   help="with trial: where an overt and a covert step spend their time (cProfile)")

    def run(args) -> int:
        from psl_repro import benches

        return benches.main(args.what, seed=args.seed, quick=not args.full, learner=args.learner,
                            profile=args.profile_steps)

    p.set_defaults(func=run)


TRIAL_ID_MAX = 2**31 - 1  # trials.trial_id is INTEGER


def _int_option(name: str, minimum: int, maximum: int):
    """An argparse type for an option that is not a setting (an id, a frame count)."""
    return parse_int(Setting(name, int, None, "", lo=minimum, hi=maximum), name)


def option(p, name: str, default=None, help: str | None = None, show_default: bool = True, **kw):
    """The command-line option of setting ``name``, generated from its definition
    (psl_repro/config.py, docs/settings.md); ``help`` replaces the definition's help. A required
    option, or one with ``show_default=False``, names no default in its help."""
    from psl_repro.config import find

    s = find(name)
    text = help or s.help
    shown = default if default is not None else s.default
    if show_default and not kw.get("required") and s.kind is not bool and shown is not None and "default" not in text:
        text += f" (default {shown})"
    return add_option(p, s, default=default, help=text, **kw)


def _out_file(text: str) -> Path:
    """An argparse type for an output file: ``newdir/`` names a folder (Path would drop the slash)."""
    if text.endswith(("/", os.sep)) or (os.altsep and text.endswith(os.altsep)):
        raise UsageError(f"--out {text}: names a folder (it ends in a slash); give a file name")
    return path_arg(text)


def _add_parser(sub, name: str, help: str, description: str | None = None):
    """A subcommand whose --help starts with a description line (its one-line help by default)."""
    return sub.add_parser(name, help=help, description=description or help[0].upper() + help[1:] + ".")


def _settings(args, logged: dict | None = None):
    """Trial settings: the options given, else those ``logged`` by the run (``trial``), else the defaults."""
    from psl_repro.config import SETTINGS
    from psl_repro.trials.runner import TrialSettings

    known = {s.name for s in SETTINGS["trial"]}
    values = {k: v for k, v in (logged or {}).items() if k in known}
    for s in SETTINGS["trial"]:
        if s.cli and getattr(args, s.name) is not None:
            values[s.name] = getattr(args, s.name)
    try:
        return TrialSettings(**values)
    except (TypeError, ValueError) as exc:
        raise UsageError(str(exc)) from None


def _add_trial_options(p) -> None:
    """Every trial setting with an option (default: the logged run's for ``trial``, else the definition's)."""
    from psl_repro.config import SETTINGS

    for s in SETTINGS["trial"]:
        if s.cli:
            option(p, s.name)


def _add_learner_options(p) -> None:
    option(p, "learner", default="psl")
    option(p, "knn_k", default=1)


def _add_verify_options(p) -> None:
    g = p.add_mutually_exclusive_group()
    option(g, "verify_runs", metavar="N", help=None)
    g.add_argument("--no-verify", action="store_true", help="skip the demonstration check")
    option(p, "strict_verify")


def _verify_runs(args) -> int | None:
    return 0 if args.no_verify else args.verify_runs


def _add_run_all(sub) -> None:
    p = _add_parser(sub, "run-all", "the whole experiment: demonstrate, train, 360 trials, analysis, figures, report",
                    description="Demonstrate, train, run every trial, analyse, draw the figures and write the report.")
    option(p, "profile", default="paper")
    p.add_argument("--out", type=path_arg, default=None, help="output directory (default runs/<profile>-seed<seed>)")
    option(p, "seed", default=0)
    option(p, "workers")
    p.add_argument("--map", type=path_arg, default=None, help="a floor-plan TOML file (default: the built-in apartment)")
    p.add_argument("--resume", action="store_true", help="complete an interrupted run in --out without duplicating trials")
    option(p, "repetitions")
    option(p, "epochs")
    option(p, "demos_per_behavior", default=4)
    _add_training_options(p)
    p.add_argument("-v", "--verbose", action="store_true", help="print one line per finished trial")
    option(p, "no_report")
    _add_trial_options(p)
    _add_learner_options(p)
    _add_verify_options(p)

    def run(args) -> int:
        from psl_repro.experiment import RunConfig, run_all
        from psl_repro.trials.conditions import get_profile

        from psl_repro import paths
        from psl_repro.experiment import default_out

        get_profile(args.profile)
        paths.out_dir(args.out or default_out(args.profile, args.seed))
        cfg = RunConfig(profile=args.profile, seed=args.seed, map_path=None if args.map is None else str(args.map),
                        settings=_settings(args), epochs=args.epochs, repetitions=args.repetitions,
                        learner=args.learner, knn_k=args.knn_k, verify_runs=_verify_runs(args),
                        demos_per_behavior=args.demos_per_behavior,
                        strict_verify=args.strict_verify,
                        psl_overrides=_train_overrides(args))
        run_all(cfg, out=args.out, workers=args.workers, resume=args.resume, verbose=args.verbose,
                report=not args.no_report)
        return 0

    p.set_defaults(func=run)


def _add_training_options(p) -> None:
    option(p, "train_skip")
    option(p, "train_order")
    option(p, "parent_choice")


def _train_overrides(args) -> tuple:
    o = [("parent_choice", args.parent_choice), ("train_order", args.train_order), ("train_skip", args.train_skip)]
    return tuple((k, v) for k, v in o if v is not None)


def _add_train(sub) -> None:
    p = _add_parser(sub, "train", "train and save a PSL model from a log's demonstrations")
    p.add_argument("--db", type=path_arg, required=True, help="a log holding demonstrations (from demonstrate or run-all)")
    p.add_argument("--out", type=_out_file, default=None, help="model file to write (default: model.npz beside the log)")
    from psl_repro.trials.conditions import PROFILES

    option(p, "epochs", default=PROFILES["paper"].epochs, help="training epochs")
    option(p, "seed", default=0, help="seed")
    _add_training_options(p)

    def run(args) -> int:
        from dataclasses import replace

        from psl_repro import eventlog
        from psl_repro.demos.record import load_demos
        from psl_repro.experiment import progress_enabled
        from psl_repro.config import psl_params
        from psl_repro.learners import record_model, train_model
        from psl_repro.seeding import train_seed

        from psl_repro import paths

        out = paths.new_file(args.out or args.db.parent / "model.npz")
        if out.suffix != ".npz":
            raise UsageError(f"--out {out}: must end in .npz")
        # missing, truncated, corrupt, not a log, no demonstrations: refused before training, nothing created
        con = eventlog.open_checked(args.db, "train", ("demonstrations",))
        try:
            demos = load_demos(con)
        finally:
            con.close()
        eventlog.open_log(args.db).close()  # refuses a locked or unwritable log before training
        params = replace(psl_params(), **dict(_train_overrides(args)))
        psl, records, secs = train_model(demos, args.epochs, args.seed, params=params, show=progress_enabled())
        with _removed_on_failure(out):  # a full disk leaves no model, half-written or unlogged (docs/failure.md)
            psl.save(out)
            con = eventlog.open_log(args.db)
            try:
                model_id = record_model(con, None, psl, records, secs, out, train_seed(args.seed), args.db.parent)
            finally:
                con.close()
        s = psl.summary()
        print(f"{model_id}: {len(psl)} hypotheses, {s['n_roots']} roots, lengths {s['length_histogram']}; "
              f"{len(records)} epochs in {secs:.1f} s -> {out}")
        for r in records:
            print(f"  epoch {r.epoch}: {r.n_hypotheses} hypotheses, {r.correct_fraction:.1%} correct, {r.seconds:.1f} s")
        return 0

    p.set_defaults(func=run)


def _add_trial(sub) -> None:
    p = _add_parser(sub, "trial", "rerun one trial of a log, by its trial id or by condition, mode and seed, and print "
                                  "its outcome")
    p.add_argument("--db", type=path_arg, required=True, help="a run's log (its map, demonstrations and model are used)")
    which = p.add_mutually_exclusive_group(required=True)
    which.add_argument("--trial-id", type=_int_option("--trial-id", 0, TRIAL_ID_MAX), default=None,
                       help="rerun this trial of the log (its condition, mode and trials.seed); with --out it is "
                            "written under the same id")
    option(which, "seed", show_default=False,
           help="the trial seed (trials.seed in a log); needs --condition and --mode; with --out the trial is "
                "written as trial_id 0")
    p.add_argument("--condition", default=None, help="with --seed: start-goal, e.g. bed-kitchen")
    p.add_argument("--mode", default=None, choices=("overt", "covert"), help="with --seed: overt or covert")
    p.add_argument("--model", type=path_arg, default=None, help="model file (default: the log's newest model)")
    p.add_argument("--out", type=_out_file, default=None, help="also write the trial to this new log file")
    _add_trial_options(p)

    def run(args) -> int:
        from psl_repro import paths
        from psl_repro import eventlog
        from psl_repro.single import logged_settings, run_single, trial_of

        if args.out is not None:
            paths.new_file(args.out)
        # missing, truncated, corrupt, not a log, no demonstrations or map: one line, before the trial
        eventlog.open_checked(args.db, "trial", ("demonstrations", "map")).close()
        if args.trial_id is not None:
            if args.condition is not None or args.mode is not None:
                raise UsageError("--trial-id: takes the trial's condition and mode from the log; drop --condition/--mode")
            condition, mode, seed = trial_of(args.db, args.trial_id)
            trial_id = args.trial_id
        else:
            missing = [o for o, v in (("--condition", args.condition), ("--mode", args.mode)) if v is None]
            if missing:
                raise UsageError(f"--seed: needs {' and '.join(missing)} (or give --trial-id instead)")
            condition, mode, seed, trial_id = args.condition, args.mode, args.seed, 0
        settings = _settings(args, logged_settings(args.db))
        with _removed_on_failure(args.out, args.out and Path(f"{args.out}.wal")):
            run_single(args.db, condition, mode, seed, settings, model=args.model, trial_id=trial_id, out=args.out)
        return 0

    p.set_defaults(func=run)


class _removed_on_failure:
    """New output files that did not exist before are removed again if the command fails
    (a full disk, Ctrl-C): nothing half-written is left, and rerunning the command works."""

    def __init__(self, *paths):
        self.paths = [Path(p) for p in paths if p]
        self.new = [p for p in self.paths if not p.exists()]

    def __enter__(self):
        return self

    def __exit__(self, exc_type, *exc):
        if exc_type is not None:
            for p in self.new:
                p.unlink(missing_ok=True)
        return False


def _add_query(sub) -> None:
    p = _add_parser(sub, "query", "run SQL against a log and print a table (or CSV)",
                    "Run SQL against a log and print a table (or CSV). The log is opened read-only and "
                    "DuckDB's access to every other file is switched off (COPY ... TO, ATTACH, read_csv, "
                    "INSTALL/LOAD are refused); --export-dir DIR lets COPY ... TO write files under DIR.")
    p.add_argument("--db", type=path_arg, required=True, help="the log file")
    p.add_argument("sql", help='the query, e.g. "SELECT mode, outcome, count(*) FROM trials GROUP BY ALL"')
    p.add_argument("--csv", action="store_true", help="print CSV instead of a table (NULL as an empty field)")
    p.add_argument("--export-dir", type=path_arg, default=None, metavar="DIR",
                   help="an existing folder that COPY ... TO may write into (files there can be overwritten); "
                        "no other file can be touched")

    def run(args) -> int:
        import duckdb

        if args.export_dir is not None and not args.export_dir.is_dir():
            raise UsageError(f"--export-dir {args.export_dir}: not an existing folder")
        con = query_connection(args.db, args.export_dir)
        cwd = os.getcwd()
        try:
            if args.export_dir is not None:  # relative paths in COPY ... TO land in DIR (docs/failure.md)
                os.chdir(args.export_dir)
            if args.csv and (rel := con.sql(args.sql)) is not None:
                return _stream_csv(rel)  # a relation streams; an execute() result is materialised first
            res = con.execute(args.sql)
            with warnings.catch_warnings():  # DuckDB notes the extra copy; a query result is small
                warnings.simplefilter("ignore")
                table = None if res is None or res.description is None else res.to_arrow_table()
        except duckdb.Error as exc:
            from psl_repro import crash

            if (words := crash.disk_full(exc)) is not None:  # COPY ... TO a full disk (--export-dir)
                raise UsageError(crash.disk_full_line("query", words)) from None
            raise UsageError(f"query: {str(exc).splitlines()[0]}") from None
        finally:
            os.chdir(cwd)
            con.close()
        if table is None:
            if not args.sql.strip().strip(";").strip() or res is None:
                raise UsageError(f"query: no statement to run in {args.sql!r}")
            print("(no result)")
            return 0
        df = table.to_pandas()
        print(_show_nulls(df, table).to_string(index=False) if len(df) else "(no rows)")
        return 0

    p.set_defaults(func=run)


#: rows per batch when --csv streams a result (memory stays bounded for any result size)
CSV_BATCH_ROWS = 100_000


def _stream_csv(rel) -> int:
    """A result as CSV on stdout, batch by batch (NULL as an empty field); with stdout
    redirected and stderr a terminal, a progress line every 10 s."""
    import pandas as pd

    from psl_repro.progress import Lines

    lines = Lines("query rows written", enabled=sys.stderr.isatty() and not sys.stdout.isatty())
    header = True
    for batch in rel.to_arrow_reader(CSV_BATCH_ROWS):
        batch.to_pandas().to_csv(sys.stdout, index=False, header=header)
        header = False
        lines.tick(batch.num_rows)
    if header:  # no rows: the header alone, as before
        pd.DataFrame(columns=rel.columns).to_csv(sys.stdout, index=False)
    return 0


def query_connection(db: Path, export_dir: Path | None = None):
    """A read-only connection to a log that cannot touch any other file.

    DuckDB's own switches do the work (no SQL parsing here): ``enable_external_access =
    false`` refuses COPY ... TO, ATTACH, read_csv/read_parquet/glob of files, EXPORT and
    extension INSTALL/LOAD; ``allowed_directories`` reopens exactly ``export_dir``; and
    ``lock_configuration`` stops the query from switching any of it back.
    """
    import duckdb

    from psl_repro import eventlog

    con = eventlog.open_checked(db, "query", config={"autoinstall_known_extensions": False,
                                                     "autoload_known_extensions": False}, sweep_ok=True)
    try:
        if export_dir is not None:
            con.execute("SET allowed_directories = ?", [[str(export_dir.resolve()) + "/"]])
        con.execute("SET enable_external_access = false")
        con.execute("SET lock_configuration = true")
    except duckdb.Error as exc:
        con.close()
        raise UsageError(f"query: cannot lock DuckDB's file access ({str(exc).splitlines()[0]})") from None
    return con


def _show_nulls(df, table):
    """``df`` for printing, with SQL NULL shown as NULL (pandas would show NaN or None)."""
    out = df.copy()
    for i, name in enumerate(table.column_names):
        nulls = table.column(i).is_null().to_numpy(zero_copy_only=False)
        if nulls.any():
            col = out.iloc[:, i]
            shown = col.map(lambda v: f"{v:.6g}" if isinstance(v, float) else v).astype(object)
            shown[nulls] = "NULL"
            out.isetitem(i, shown)
    return out


def _open_log_ro(path: Path, command: str, needs: tuple[str, ...] = ()):
    """A read-only connection to a psl_repro run log, checked whole (eventlog.open_checked)."""
    from psl_repro import eventlog

    return eventlog.open_checked(path, command, needs)


def _add_analyze(sub) -> None:
    p = _add_parser(sub, "analyze", "print the key tables of a run's log (goal rates, t-tests, agreement, distortions)")
    p.add_argument("--db", type=path_arg, required=True, help="the run's log.duckdb (opened read-only)")
    option(p, "seed", help="bootstrap seed (default: the analysis' fixed seed)")

    def run(args) -> int:
        from analysis import metrics, results

        con = _open_log_ro(args.db, "analyze", ("trials",))
        try:
            from psl_repro.progress import heartbeat

            seed = metrics.DEFAULT_SEED if args.seed is None else args.seed
            with heartbeat("analyze"):  # off a terminal: a line every 10 s (docs/failure.md)
                r = results.compute(con, seed=seed)
            results.print_tables(r)
            from analysis import coherence, ratings  # coherence: issue 37's instruments (docs/coherence.md)

            print("\n" + coherence.text(coherence.compute(con)))
            from analysis import ratings  # the runs rated by eye (explore --rate), when anyone has

            if (got := ratings.summary(con, args.db, seed=seed)) is not None:
                ratings.print_tables(got)
        finally:
            con.close()
        return 0

    p.set_defaults(func=run)


def _add_digest(sub) -> None:
    p = _add_parser(sub, "digest", "print SHA-256 digests of a log's trial tables, to show two runs logged the same",
                    "Print the SHA-256 digest of each trial table (trials, trial_events, context_signals): its "
                    "rows in key order, the wall-clock column left out. Two runs of one configuration print "
                    "the same digests, whatever their worker counts (docs/performance.md).")
    p.add_argument("--db", type=path_arg, required=True, help="the log (opened read-only)")

    def run(args) -> int:
        from psl_repro.eventlog.digest import log_digest

        con = _open_log_ro(args.db, "digest")
        try:
            for table, digest in log_digest(con).items():
                print(f"{table:<16} {digest}")
        finally:
            con.close()
        return 0

    p.set_defaults(func=run)


def _add_figures(sub) -> None:
    p = _add_parser(sub, "figures", "draw every figure (4-11) of a run's log into a folder")
    p.add_argument("--db", type=path_arg, required=True, help="the run's log.duckdb (opened read-only)")
    p.add_argument("--out", type=path_arg, required=True, metavar="DIR",
                   help="folder for the PNGs; with --report, the folder for report.md and report.html, "
                        "with the PNGs in DIR/figures (as run-all writes them)")
    p.add_argument("--report", action="store_true", help="also write DIR/report.md and DIR/report.html")

    def run(args) -> int:
        from psl_repro import paths
        from psl_repro.report import draw_figures, write_report

        paths.out_dir(args.out)
        con = _open_log_ro(args.db, "figures", ("trials",))
        try:
            from psl_repro.progress import heartbeat

            if args.report:
                with heartbeat("figures"):
                    md, htm = write_report(con, args.out)
                figs = {p.name: (p, "") for p in sorted((args.out / "figures").glob("fig*.png"))}
                print(f"report: {md}, {htm}")
            else:
                with heartbeat("figures"):
                    figs = draw_figures(con, args.out)
        finally:
            con.close()
        bad = 0
        for name, (path, err) in figs.items():
            print(path if path is not None else f"{name}: not drawn ({err})")
            bad += path is None
        return 1 if bad else 0

    p.set_defaults(func=run)


def _add_replay(sub) -> None:
    p = _add_parser(sub, "replay", "draw an animated GIF of one trial (robot or imagined robot, laser rays, matching hypotheses)")
    p.add_argument("--db", type=path_arg, required=True, help="the run's log.duckdb (opened read-only)")
    p.add_argument("--trial", type=_int_option("--trial", 0, TRIAL_ID_MAX), required=True, help="trial_id (see: query --db FILE \"SELECT * FROM trials\")")
    p.add_argument("--out", type=_out_file, required=True, help="the GIF to write, e.g. trial.gif")
    p.add_argument("--frames", type=_int_option("--frames", 1, MAX_COUNT), default=None, help="at most this many frames, spread evenly at real time (default: every step, 20 per second)")

    def run(args) -> int:
        from psl_repro.replay import replay

        from psl_repro import paths

        if args.out.suffix.lower() != ".gif":
            raise UsageError(f"--out {args.out}: must end in .gif")
        paths.new_file(args.out, replace=True)
        con = _open_log_ro(args.db, "replay", ("trials",))
        try:
            from psl_repro.progress import heartbeat

            with heartbeat("replay"):  # off a terminal: a line every 10 s (docs/failure.md)
                path, n = replay(con, args.trial, args.out, args.frames)
        finally:
            con.close()
        print(f"{path}: {n} frames")
        return 0

    p.set_defaults(func=run)


def _progress(total: int, desc: str):
    """A tqdm bar on a terminal only (quiet in CI logs)."""
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="demo", disable=not sys.stderr.isatty(), leave=False)


def _refuse_if_demos(log_path: Path) -> None:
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


def _add_demonstrate(sub) -> None:
    p = _add_parser(sub, "demonstrate", "record the teleoperated demonstrations and draw Figure 4",
                       description="Record 4 verified demonstrations per behaviour with the simulated "
                                   "joystick teleoperator into DIR/log.duckdb, and draw "
                                   "DIR/figures/fig04_environment.png.")
    p.add_argument("--out", type=path_arg, required=True, metavar="DIR", help="run folder (the log is DIR/log.duckdb)")
    p.add_argument("--map", type=path_arg, metavar="FILE", help="floor plan TOML (default: the packaged apartment)")
    option(p, "seed", default=0)
    _add_verify_options(p)

    def run(args) -> int:
        from paper_figures import fig04_environment
        from psl_repro import verification as V
        from psl_repro.demos.record import behavior_overlaps, record_demonstrations, route_spread, write_demos
        from psl_repro.eventlog import open_log
        from psl_repro.world.floorplan import load_map

        from psl_repro import paths

        seed = args.seed
        plan = load_map(args.map)
        out = paths.out_dir(args.out)
        log_path = out / "log.duckdb"
        _refuse_if_demos(log_path)
        n = len(plan.behaviors) * 4
        from psl_repro.progress import heartbeat

        with _progress(n, "demonstrations") as bar, heartbeat("demonstrations"):  # off a terminal: a line every 10 s
            demos = record_demonstrations(plan, seed=seed, progress=lambda d: bar.update(1))
        con = open_log(log_path)
        try:
            write_demos(con, plan, demos)
            fig = fig04_environment.draw(con, out / "figures")
        finally:
            con.close()
        print(f"recorded {len(demos)} verified demonstrations on map {plan.name!r} ({plan.map_id}), seed {seed}")
        for b in plan.behaviors:
            ds = [d.duration_s for d in demos if d.behavior == b.name]
            print(f"  {b.name:<12} {b.start} -> {b.goal}: {len(ds)} demos, {min(ds):.1f}-{max(ds):.1f} s")
        for (a, b), (lo, med) in behavior_overlaps(demos).items():
            flag = "" if lo >= 2.0 else "   (warning: under 2 m, recombining these routes will be hard)"
            print(f"  shared stretch {a}/{b}: {lo:.1f} m (smallest over demo pairs), median {med:.1f} m{flag}")
        for name, sp in route_spread(plan, demos).items():
            print(f"  spread of {name}'s demonstrations across the route: median {sp['median']:.2f} m, "
                  f"90th percentile {sp['p90']:.2f} m, at doors {sp['doors']:.2f} m ({sp['stations']} stations)")
        runs = _verify_runs(args)
        runs = V.DEFAULT_RUNS if runs is None else runs
        if runs:
            with _progress(len(plan.behaviors), "demonstration check") as bar, heartbeat("demonstration check"):
                results = V.verify_demonstrations(plan, demos, V.PAPER_EPOCHS, seed, runs, progress=lambda v: bar.update(1))
            con = open_log(log_path)
            try:
                V.write_verifications(con, "demonstrate", results, V.PAPER_EPOCHS)
            finally:
                con.close()
            print(f"demonstration check (paper, Section 5: PSL trained on one behaviour drives it, {V.PAPER_EPOCHS} epochs):")
            V.announce(results, args.strict_verify, print, lambda line: print(line, file=sys.stderr))
        print(f"log: {log_path}")
        print(f"figure: {fig}")
        return 0

    p.set_defaults(func=run)


def _add_import_demos(sub) -> None:
    p = _add_parser(sub, "import-demos", "import demonstrations from a CSV or Parquet file or a Minari dataset",
                       description="Import outside demonstrations (for example from a real robot) into "
                                   "DIR/log.duckdb. Format: docs/importing.md; a Minari dataset: docs/gymnasium.md.")
    p.add_argument("file", type=path_arg, metavar="FILE", help="a .csv or .parquet file, or a Minari dataset folder (docs/gymnasium.md)")
    p.add_argument("--out", type=path_arg, required=True, metavar="DIR", help="run folder (the log is DIR/log.duckdb)")
    p.add_argument("--map", type=path_arg, metavar="FILE",
                   help="floor plan the demonstrations belong to (stored in the log; enables Figure 4)")

    def run(args) -> int:
        from psl_repro.demos.importer import import_demos
        from psl_repro.demos.record import write_demos
        from psl_repro.eventlog import open_log
        from psl_repro.world.floorplan import load_map

        from psl_repro import paths

        plan = load_map(args.map) if args.map else None
        out = paths.out_dir(args.out)
        log_path = out / "log.duckdb"
        _refuse_if_demos(log_path)
        if Path(args.file).is_dir():  # a Minari dataset (docs/gymnasium.md); without --map, its own map
            from psl_repro.envs.dataset import read_minari

            demos, plan = read_minari(args.file, plan)
        else:
            demos = import_demos(args.file, plan)
        con = open_log(log_path)
        try:
            write_demos(con, plan, demos)
            fig = None
            if plan is not None and any(np.isfinite(d.x).any() for d in demos):
                from paper_figures import fig04_environment

                fig = fig04_environment.draw(con, out / "figures")
        finally:
            con.close()
        n_steps = sum(d.n_steps for d in demos)
        print(f"imported {len(demos)} demonstrations ({n_steps} steps) from {args.file} into {log_path}")
        for d in demos:
            print(f"  demo {d.demo_id}: {d.behavior} (context {d.context}), {d.n_steps} steps, {d.duration_s:.1f} s")
        if fig is not None:
            print(f"figure: {fig}")
        return 0

    p.set_defaults(func=run)


def _add_sweep(sub) -> None:
    p = sub.add_parser("sweep", help="many full runs over a parameter grid (seeds, parameters, learners), with a sweep report",
                       description="Run every point of a grid file as one run-all into DIR/points/<point_id>/, on a "
                                   "process pool or Dask, then write DIR/sweep.duckdb, DIR/sweep.md and DIR/sweep.html. "
                                   "Grid format and examples: docs/sweeps.md, docs/sweeps/*.toml.")
    p.add_argument("--grid", type=path_arg, required=True, help="the grid TOML file")
    p.add_argument("--out", type=path_arg, required=True, metavar="DIR", help="sweep folder")
    p.add_argument("--executor", choices=("processes", "dask"), default="processes",
                   help="processes (default: a local process pool) or dask (needs the [dask] extra)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="with --executor dask: an existing scheduler, e.g. tcp://host:8786 (default: a LocalCluster)")
    option(p, "workers", help="parallel points (default: all CPUs); each point runs its trials serially")
    p.add_argument("--resume", action="store_true", help="complete an interrupted sweep: finished points are skipped")
    p.add_argument("--map", type=path_arg, default=None, help="a floor-plan TOML file (default: the built-in apartment)")

    def run(args) -> int:
        from psl_repro.sweep.run import run_sweep

        from psl_repro.sweep.run import failed_points

        out = run_sweep(args.grid, args.out, executor=args.executor, scheduler=args.scheduler, workers=args.workers,
                        resume=args.resume, map_path=None if args.map is None else str(args.map))
        return 1 if failed_points(out) else 0  # a sweep with a failed point is no success (docs/sweeps.md)

    p.set_defaults(func=run)


def _add_recognize(sub) -> None:
    p = _add_parser(sub, "recognize", "recognise each demonstration while it is shown (leave-one-out), over σ",
                    "For each demonstration of a log, train on the others, feed the held-out events in order and "
                    "follow the context confidence γ (eq. 15) at every σ; also the overt trials of the novel "
                    "conditions and the teleoperator's drives along novel routes. Results go to the log's "
                    "recognition tables (docs/recognition.md).")
    p.add_argument("--db", type=path_arg, required=True, help="a log holding demonstrations (run-all or demonstrate)")
    option(p, "holdout", default="leave-one-out")
    option(p, "sigmas", nargs="+", metavar="SIGMA")
    option(p, "nested")
    option(p, "learner", help="psl or knn (default: the log's run's learner, else psl)")
    option(p, "knn_k", help="with knn: neighbours per context (default: the log's, else 1)")
    option(p, "epochs", default=8, help="training epochs of each held-out model (psl)")
    option(p, "seed", default=0, help="seed of the held-out trainings (seeding.recognition_seed) and of the drives "
                                      "along novel routes (seeding.novel_drive_seed)")
    option(p, "workers", help="worker processes, one held-out model each (default: all CPUs, as run-all)")
    p.add_argument("--routes", type=path_arg, metavar="FILE",
                   help="novel routes to drive ([routes.<name>] tables, checked against the log's map; default: "
                        "the map's own, and for the default apartment psl_repro/data/apartment-novel-routes.toml)")
    p.add_argument("--no-novel", action="store_true",
                   help="only the held-out demonstrations: no novel overt trials, no drives along novel routes")

    def run(args) -> int:
        from psl_repro.config import RECOGNITION_SIGMAS, RecognitionSettings, check_workers
        from psl_repro.progress import heartbeat
        from psl_repro.recognition import recognize

        settings = RecognitionSettings(args.holdout, tuple(args.sigmas or RECOGNITION_SIGMAS), args.nested)
        workers = (os.cpu_count() or 1) if args.workers is None else check_workers(args.workers)
        with heartbeat("recognize"):
            recognize(args.db, settings, learner=args.learner, knn_k=args.knn_k, epochs=args.epochs, seed=args.seed,
                      workers=workers, novel=not args.no_novel, routes=args.routes)
        return 0

    p.set_defaults(func=run)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="python -m psl_repro",
                     description="Reproduce Billing, Svensson, Lowe & Ziemke (2016): python -m psl_repro run-all "
                                 "runs the whole experiment. Every command has --help.")
    parser.add_argument("--version", action="version", version=f"psl_repro {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="<command>", parser_class=_Parser)
    sub.required = True
    _add_run_all(sub)
    _add_train(sub)
    _add_trial(sub)
    _add_query(sub)
    _add_analyze(sub)
    _add_digest(sub)
    _add_figures(sub)
    _add_replay(sub)
    _add_bench(sub)
    _add_demonstrate(sub)
    _add_import_demos(sub)
    _add_sweep(sub)
    _add_recognize(sub)
    from psl_repro.explore.cli import add_parsers  # explore, simulate (issue 22)
    add_parsers(sub)
    from psl_repro.envs_cli import add_parsers as add_env_parsers  # export, evaluate (issue 35)
    add_env_parsers(sub)
    return parser


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread so that it unwinds like Ctrl-C (workers stopped, log closed)."""


_signalled: dict = {}  # "term": a SIGTERM arrived (DuckDB may turn its exception into "Query interrupted")


def _on_sigterm(signum, frame):
    _signalled["term"] = True
    raise Terminated()


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    in_main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _on_sigterm) if in_main else None
    args = None
    _signalled.clear()
    try:
        try:
            args = parser.parse_args(argv)
            return int(args.func(args) or 0)
        except (UsageError, KeyboardInterrupt, BrokenPipeError):
            raise
        except Exception as exc:  # a full disk or a signal inside DuckDB: one line (docs/failure.md)
            from psl_repro import crash

            if isinstance(exc, OSError) and exc.errno == errno.ENAMETOOLONG:  # one a check did not see first
                raise UsageError(f"{exc.filename}: a name in this path is longer than the file system allows") from None
            if (words := crash.disk_full(exc)) is not None:
                raise UsageError(crash.disk_full_line(getattr(args, "command", None), words)) from None
            if crash.interrupted(exc):  # DuckDB swallowed the signal's exception; which one was it?
                raise (Terminated() if _signalled.get("term") else KeyboardInterrupt()) from None
            raise
    except UsageError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # e.g. `query ... --csv | head`: the reader left; stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 128 + signal.SIGPIPE
    except Terminated:
        print("terminated", file=sys.stderr)
        return 128 + signal.SIGTERM
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    finally:
        if in_main:
            signal.signal(signal.SIGTERM, previous)
