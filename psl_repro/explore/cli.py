"""Command-line registration of ``explore`` and ``simulate`` (issue 22), kept out of
psl_repro/cli.py so that file only calls :func:`add_parsers`.

Bad input raises :class:`psl_repro.errors.UsageError` (one line, exit 2, by cli.main); Ctrl-C
ends ``explore`` with exit 130 and no traceback (cli.main's KeyboardInterrupt branch).
"""

from __future__ import annotations

from psl_repro.errors import UsageError
from psl_repro.explore.options import int_option
from psl_repro import paths
from psl_repro.paths import arg as path_arg


def add_explore(sub) -> None:
    p = sub.add_parser(
        "explore", help="browse a log's trials and demonstrations step by step in a web browser",
        description="Serve a local web page that shows any trial of a log step by step: the map with the true or "
                    "dead-reckoned path, the imagined places and scans, lambda, delta and gamma per context, the "
                    "matching hypotheses, and two trials side by side (of one log, or of two: --db A --db B). "
                    "With --rate NAME, a blinded page on which NAME judges the covert runs by eye, one at a time, as "
                    "the paper did (answers go to a side file beside the log, never into it). Reads the log "
                    "read-only; Ctrl-C stops. docs/explore.md.")
    p.add_argument("--db", type=path_arg, required=True, action="append",
                   help="a run's log.duckdb (opened read-only); give a second --db to compare two logs run beside run")
    p.add_argument("--rate", metavar="RATER", default=None,
                   help="serve the blinded rating page of the log's covert runs to this rater instead of the explorer")
    p.add_argument("--rate-seed", type=int_option("--rate-seed", 0, 2**63 - 1), default=0,
                   help="with --rate: the deck seed; with the rater's name it fixes the order of the runs (default 0)")
    p.add_argument("--ratings", type=path_arg, default=None,
                   help="the ratings side file (default: beside the log, log.duckdb -> log.ratings.jsonl)")
    p.add_argument("--port", type=int_option("--port", 0, 65535), default=8765, help="TCP port (default 8765; 0 picks a free one)")
    p.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1, this machine only)")
    p.add_argument("--allow-remote", action="store_true",
                   help="allow a --host other than loopback (anyone who reaches it can read the whole log)")
    p.add_argument("-v", "--verbose", action="store_true", help="print a line per request")

    def run(args) -> int:
        from psl_repro.explore.workbench import serve

        serve(args.db, host=args.host, port=args.port, allow_remote=args.allow_remote, verbose=args.verbose,
              rate=args.rate, rate_seed=args.rate_seed, ratings=args.ratings)
        return 0

    p.set_defaults(func=run)


def add_ratings(sub) -> None:
    p = sub.add_parser(
        "ratings", help="export the ratings of a log's covert runs (explore --rate) as CSV",
        description="Print every answer given on the rating page (rater, round, trial, answer, time, and the run's "
                    "condition, goal and the answer's outcome; 'counts' marks the answer that counts) as CSV, to "
                    "stdout or DIR/ratings.csv (--out DIR). docs/explore.md, Rating.")
    p.add_argument("--db", type=path_arg, required=True, help="the rated log (opened read-only)")
    p.add_argument("--ratings", type=path_arg, default=None, help="the side file (default: beside the log)")
    p.add_argument("--out", type=paths.folder_arg("ratings", {".csv"}, "the CSV is DIR/ratings.csv"), default=None,
                   metavar="DIR",
                   help="write the CSV to DIR/ratings.csv (a new file) instead of stdout")

    def run(args) -> int:
        import sys

        from analysis import ratings as AR
        from psl_repro import atomic, paths
        from psl_repro.explore.server import open_log

        side = args.ratings or AR.ratings_path(args.db)
        target = None
        if args.out is not None:
            target = paths.new_file(paths.out_dir(args.out) / "ratings.csv")
        con = open_log(args.db)
        try:
            if not side.is_file():
                raise UsageError(f"--ratings {side}: no such file (nobody has rated this log yet: explore --rate RATER)")
            text = AR.csv_rows(con, args.db, side).to_csv(index=False)
        finally:
            con.close()
        if target is None:
            sys.stdout.write(text)
        else:
            target.parent.mkdir(parents=True, exist_ok=True)
            atomic.write_text(target, text)
            print(f"ratings: {text.count(chr(10)) - 1} answers to {target}")
        return 0

    p.set_defaults(func=run)


def add_parsers(sub) -> None:
    """Register ``explore`` and ``simulate`` on the command line's subparsers."""
    from psl_repro import simulate

    add_explore(sub)
    add_ratings(sub)
    simulate.add_parser(sub)
