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


from psl_repro import __version__, api, crash, paths
from psl_repro.config import SETTINGS, find
from psl_repro.envs_cli import add_parsers as add_env_parsers  # export, evaluate (issue 35)
from psl_repro.errors import CheckFailed, UsageError
from psl_repro.explore.cli import add_parsers  # explore, simulate (issue 22)
from psl_repro.paths import arg as path_arg
from psl_repro.progress import Lines
from psl_repro.report.figures import DIAGNOSTICS, FIGURES, RECOGNITION_FIGURES
from psl_repro.settings import MAX_COUNT, SEED_MAX, Setting, add_option, parse_int  # noqa: F401 (SEED_MAX)
from psl_repro.trials.conditions import PROFILES
from psl_repro.trials.runner import TrialSettings

# Imported where a command needs them, not here, so that starting the command line (and --help)
# stays fast: duckdb and psl_repro.eventlog (query, trial, replay), pandas (query --csv), the trial
# runner's kernels (psl_repro.single), matplotlib and Pillow (psl_repro.replay); api imports each
# step's own modules the same way.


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
    p.add_argument("--cprofile", action="store_true",
                   help="with trial: where an overt and a covert step spend their time (cProfile)")
    p.add_argument("--enforce", action="store_true", help="exit 1 when any target is MISSED (default: 0, the "
                   "figures are printed)")
    # --profile names a run profile (run-all); bench's profiler flag was renamed --cprofile
    p.add_argument("--profile", nargs="?", const="", default=None, help=argparse.SUPPRESS)

    def run(args) -> int:
        if args.profile is not None:
            raise UsageError("bench --profile: renamed --cprofile (--profile names a run profile, as in run-all)")
        return api.bench(args.what, seed=args.seed, full=args.full, learner=args.learner, cprofile=args.cprofile,
                         enforce=args.enforce)

    p.set_defaults(func=run)


TRIAL_ID_MAX = 2**31 - 1  # trials.trial_id is INTEGER


def _int_option(name: str, minimum: int, maximum: int):
    """An argparse type for an option that is not a setting (an id, a frame count)."""
    return parse_int(Setting(name, int, None, "", lo=minimum, hi=maximum), name)


def option(p, name: str, default=None, help: str | None = None, show_default: bool = True, **kw):
    """The command-line option of setting ``name``, generated from its definition
    (psl_repro/config.py, docs/settings.md); ``help`` replaces the definition's help. A required
    option, or one with ``show_default=False``, names no default in its help."""
    s = find(name)
    text = help or s.help
    shown = default if default is not None else s.default
    if show_default and not kw.get("required") and s.kind is not bool and shown is not None and "default" not in text:
        text += f" (default {shown})"
    return add_option(p, s, default=default, help=text, **kw)


def _out_file(text: str) -> Path:
    """An argparse type for an output file: ``newdir/`` names a folder (Path would drop the slash)."""
    if text.endswith(("/", os.sep)) or (os.altsep and text.endswith(os.altsep)):
        raise UsageError(f"{text}: names a folder (it ends in a slash); give a file name")
    return path_arg(text)


def _add_parser(sub, name: str, help: str, description: str | None = None):
    """A subcommand whose --help starts with a description line (its one-line help by default)."""
    return sub.add_parser(name, help=help, description=description or help[0].upper() + help[1:] + ".")


def _settings(args, logged: dict | None = None):
    """Trial settings: the options given, else those ``logged`` by the run (``trial``), else the defaults."""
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
        cfg = api.RunConfig(profile=args.profile, seed=args.seed, map_path=None if args.map is None else str(args.map),
                        settings=_settings(args), epochs=args.epochs, repetitions=args.repetitions,
                        learner=args.learner, knn_k=args.knn_k, verify_runs=_verify_runs(args),
                        demos_per_behavior=args.demos_per_behavior,
                        strict_verify=args.strict_verify,
                        psl_overrides=_train_overrides(args))
        api.run_all(cfg, args.out, workers=args.workers, resume=args.resume, verbose=args.verbose,
                    report=not args.no_report)
        return 0

    p.set_defaults(func=run)


def _add_training_options(p) -> None:
    option(p, "train_skip")
    option(p, "train_order")
    option(p, "parent_choice")


def _train_overrides(args):
    from psl_repro.config import PSLOverrides

    return PSLOverrides(parent_choice=args.parent_choice, train_order=args.train_order, train_skip=args.train_skip)


def _add_train(sub) -> None:
    p = _add_parser(sub, "train", "train and save a model (PSL, or a baseline) from a log's demonstrations")
    p.add_argument("--db", type=path_arg, required=True, help="a log holding demonstrations (from demonstrate or run-all)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--out", type=paths.folder_arg("train", {".npz"}, "name the model file with --model-file FILE"),
                       default=None, metavar="DIR", help="folder for DIR/model.npz (default: the log's folder)")
    where.add_argument("--model-file", type=_out_file, default=None, metavar="FILE",
                       help="the model file to write instead (a new .npz)")
    option(p, "learner", default="psl")
    option(p, "knn_k", default=1)
    option(p, "epochs", help=f"training epochs (default: the paper profile's {PROFILES['paper'].epochs} for psl; "
                              "for gru a cap on early stopping)")
    option(p, "seed", default=0, help="seed")
    _add_training_options(p)

    def run(args) -> int:
        got = api.train(args.db, args.out, model_file=args.model_file, learner=args.learner, epochs=args.epochs,
                        seed=args.seed, knn_k=args.knn_k, overrides=_train_overrides(args))
        s = got.model.summary()
        roots = f", {s['n_roots']} roots" if "n_roots" in s else ""
        lengths = f", lengths {s['length_histogram']}" if "length_histogram" in s else ""
        print(f"{got.model_id}: {len(got.model)} {'hypotheses' if args.learner == 'psl' else 'entries'}{roots}{lengths}; "
              f"{len(got.records)} epochs in {got.seconds:.1f} s -> {got.path}")
        for r in got.records:
            if hasattr(r, "n_hypotheses"):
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
    p.add_argument("--out", type=paths.folder_arg("trial", {".duckdb", ".db"}, "give a folder: the trial is written "
                                             "to DIR/log.duckdb"),
                   default=None, metavar="DIR", help="also write the trial to DIR/log.duckdb (a new log)")
    _add_trial_options(p)

    def run(args) -> int:
        api.trial(args.db, trial_id=args.trial_id, condition=args.condition, mode=args.mode, seed=args.seed,
                  settings=lambda logged: _settings(args, logged), model=args.model, out=args.out)
        return 0

    p.set_defaults(func=run)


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


def _add_analyze(sub) -> None:
    p = _add_parser(sub, "analyze", "print the key tables of a run's log (goal rates, t-tests, agreement, distortions)")
    p.add_argument("--db", type=path_arg, required=True, help="the run's log.duckdb (opened read-only)")
    option(p, "seed", help="bootstrap seed (default: the analysis' fixed seed)")

    def run(args) -> int:
        api.analyze(args.db, seed=args.seed)
        return 0

    p.set_defaults(func=run)


def _add_digest(sub) -> None:
    p = _add_parser(sub, "digest", "print SHA-256 digests of a log's trial tables, to show two runs logged the same",
                    "Print the SHA-256 digest of each trial table (trials, trial_events, context_signals): its "
                    "rows in key order, the wall-clock column left out. Two runs of one configuration print "
                    "the same digests, whatever their worker counts (docs/performance.md).")
    p.add_argument("--db", type=path_arg, required=True, help="the log (opened read-only)")

    def run(args) -> int:
        for table, digest in api.digest(args.db).items():
            print(f"{table:<16} {digest}")
        return 0

    p.set_defaults(func=run)


def _figures_help() -> str:
    """The figures that exist, named from the report's list (psl_repro/report/figures.py)."""
    def numbers(names):
        return ", ".join(str(int(n[3:5])) for n in names)

    return (f"draw every figure of a run's log into a folder: Figures {numbers(FIGURES)}, the "
            f"{' and '.join(n.removeprefix('diag_').replace('_', ' ') for n in DIAGNOSTICS)} diagnostics, and "
            f"{numbers(RECOGNITION_FIGURES)} when the log holds recognize results (a log without goals: Figure 4)")


def _add_figures(sub) -> None:
    p = _add_parser(sub, "figures", _figures_help())
    p.add_argument("--db", type=path_arg, required=True, help="the run's log.duckdb (opened read-only)")
    p.add_argument("--out", type=path_arg, required=True, metavar="DIR",
                   help="folder for the PNGs; with --report, the folder for report.md and report.html, "
                        "with the PNGs in DIR/figures (as run-all writes them)")
    p.add_argument("--report", action="store_true", help="also write DIR/report.md and DIR/report.html")

    def run(args) -> int:
        if args.report:
            md, htm = api.report(args.db, args.out)
            figs = {p.name: (p, "") for p in sorted((args.out / "figures").glob("fig*.png"))}
            print(f"report: {md}, {htm}")
        else:
            figs = api.figures(args.db, args.out)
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
    where = p.add_mutually_exclusive_group(required=True)
    where.add_argument("--out", type=paths.folder_arg("replay", {".gif"}, "name the GIF with --gif FILE"), metavar="DIR",
                       help="folder for DIR/trial-<trial>.gif")
    where.add_argument("--gif", type=_out_file, metavar="FILE", help="the GIF to write instead, e.g. trial.gif")
    p.add_argument("--frames", type=_int_option("--frames", 1, MAX_COUNT), default=None, help="at most this many frames, spread evenly at real time (default: every step, 20 per second)")

    def run(args) -> int:
        path, n = api.replay(args.db, args.trial, args.out, gif=args.gif, frames=args.frames)
        print(f"{path}: {n} frames")
        return 0

    p.set_defaults(func=run)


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
        api.demonstrate(args.out, args.map, seed=args.seed, verify_runs=_verify_runs(args),
                        strict_verify=args.strict_verify, warn=lambda line: print(line, file=sys.stderr))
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
        api.import_demos(args.file, args.out, args.map)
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
        api.sweep(args.grid, args.out, executor=args.executor, scheduler=args.scheduler, workers=args.workers,
                  resume=args.resume, map_path=args.map)  # a failed point: CheckFailed, exit 1 (docs/sweeps.md)
        return 0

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
        api.recognize(args.db, args.holdout, tuple(args.sigmas or ()), args.nested, learner=args.learner,
                      knn_k=args.knn_k, epochs=args.epochs, seed=args.seed, workers=args.workers,
                      novel=not args.no_novel, routes=args.routes)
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
    add_parsers(sub)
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
        except (UsageError, CheckFailed, KeyboardInterrupt, BrokenPipeError):
            raise
        except Exception as exc:  # a full disk or a signal inside DuckDB: one line (docs/failure.md)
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
    except CheckFailed as exc:  # a check the user asked to enforce failed: not a usage error
        print(f"error: {exc}", file=sys.stderr)
        return 1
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
