"""Command-line registration of ``export`` and ``evaluate`` (issue 35), kept out of
psl_repro/cli.py so that file only calls :func:`add_parsers`, and outside psl_repro.envs so that
parsing a command line imports neither Gymnasium nor the trial runner (docs/gymnasium.md).

Bad input raises :class:`psl_repro.errors.UsageError` (one line, exit 2, by cli.main),
including a missing optional dependency (gymnasium, minari), which names what to install.
"""

from __future__ import annotations


from psl_repro import paths
from psl_repro.paths import arg as path_arg
from psl_repro.errors import UsageError

FORMATS = ("minari", "csv", "parquet")


def _option(p, name: str, default=None, help: str | None = None, **kw):
    """The option of setting ``name`` from its one definition (psl_repro/config.py)."""
    from psl_repro.config import find
    from psl_repro.settings import add_option

    s = find(name)
    return add_option(p, s, default=default, help=help or s.help, **kw)


#: the file export writes into --out DIR for csv and parquet
EXPORT_STEM = "demonstrations"


def add_export(sub) -> None:
    p = sub.add_parser(
        "export", help="write a log's demonstrations (and overt trials) as a Minari dataset, CSV or Parquet",
        description="Write the demonstrations of a log as a local Minari dataset (psl_repro/demos-v0 under the "
                    "datasets root DIR; with --trials also its overt trials, psl_repro/trials-v0), or as a CSV or "
                    "Parquet file in the import format. import-demos reads either back. docs/gymnasium.md.")
    p.add_argument("--db", type=path_arg, required=True, help="a log holding demonstrations (opened read-only)")
    p.add_argument("--format", choices=FORMATS, default="minari",
                   help="minari (default: needs the gymnasium extra), csv or parquet (docs/importing.md)")
    p.add_argument("--out", type=paths.folder_arg("export", {f".{f}" for f in FORMATS if f != "minari"},
                                                  f"the file is DIR/{EXPORT_STEM}.csv or DIR/{EXPORT_STEM}.parquet"),
                   required=True, metavar="DIR",
                   help="minari: the datasets root folder (MINARI_DATASETS_PATH); csv, parquet: the folder for "
                        "DIR/demonstrations.csv or .parquet")
    p.add_argument("--trials", action="store_true", help="minari: the overt trials too, as psl_repro/trials-v0")

    def run(args) -> int:
        if not args.db.is_file():
            raise UsageError(f"--db {args.db}: no such file")
        if args.format == "minari":
            from psl_repro.envs.dataset import export_minari

            paths.out_dir(args.out)
            export_minari(args.db, args.out, trials=args.trials)
            return 0
        if args.trials:
            raise UsageError("--trials: only with --format minari (the import format holds demonstrations)")
        from psl_repro import atomic, eventlog
        from psl_repro.demos.importer import export_demos
        from psl_repro.demos.record import load_demos

        target = paths.new_file(paths.out_dir(args.out) / f"{EXPORT_STEM}.{args.format}")
        con = eventlog.open_log(args.db, read_only=True)
        try:
            demos = load_demos(con)
        finally:
            con.close()
        if not demos:
            raise UsageError(f"{args.db}: holds no demonstrations to export")
        target.parent.mkdir(parents=True, exist_ok=True)
        with atomic.replacing(target) as tmp:
            export_demos(demos, tmp)
        print(f"{target}: {len(demos)} demonstrations ({sum(d.n_steps for d in demos)} steps)")
        return 0

    p.set_defaults(func=run)


def add_evaluate(sub) -> None:
    p = sub.add_parser(
        "evaluate", help="run the paper's overt conditions with any policy (module:callable), judged like PSL",
        description="Drive the overt trials of the paper's conditions with a policy loaded from module:callable "
                    "(policy(observation_history, context) -> (u_lin, u_ang)) and write them to DIR/log.duckdb, "
                    "judged by the trial runner's rules, so analyze, figures and explore read it. Trial ids and "
                    "seeds are run-all's for --seed. docs/gymnasium.md.")
    p.add_argument("--policy", required=True, metavar="MODULE:CALLABLE",
                   help="the policy: module:callable (importable) or path/to/file.py:callable")
    p.add_argument("--out", type=path_arg, required=True, metavar="DIR", help="run folder (the log is DIR/log.duckdb)")
    p.add_argument("--conditions", nargs="+", metavar="CONDITION", default=None,
                   help="conditions to run, e.g. bed-kitchen (default: all nine)")
    _option(p, "repetitions", help="repetitions per condition (default 20, the paper's)")
    _option(p, "seed", default=0, help="run seed: the demonstrations and run-all's trial seeds (default 0)")
    p.add_argument("--demos", type=path_arg, default=None, metavar="LOG",
                   help="a log whose demonstrations and map judge the trials (default: record them with --seed)")
    p.add_argument("--map", type=path_arg, default=None, help="a floor-plan TOML file (without --demos)")
    _option(p, "max_steps")

    def run(args) -> int:
        from psl_repro.envs.evaluate import DEFAULT_REPETITIONS, evaluate, load_policy
        from psl_repro.progress import heartbeat
        from psl_repro.trials.runner import TrialSettings

        if args.demos is not None and args.map is not None:
            raise UsageError("--map: not with --demos (the demonstrations' log holds their map)")
        out = paths.out_dir(args.out)
        log = paths.new_file(out / "log.duckdb")
        policy = load_policy(args.policy)
        settings = TrialSettings() if args.max_steps is None else TrialSettings(max_steps=args.max_steps)
        with heartbeat("evaluate"):
            evaluate(policy, log, conditions=args.conditions,
                     repetitions=DEFAULT_REPETITIONS if args.repetitions is None else args.repetitions,
                     seed=args.seed, settings=settings, demos=args.demos, map_path=args.map, name=args.policy)
        return 0

    p.set_defaults(func=run)


def add_parsers(sub) -> None:
    """Register ``export`` and ``evaluate`` on the command line's subparsers."""
    add_export(sub)
    add_evaluate(sub)
