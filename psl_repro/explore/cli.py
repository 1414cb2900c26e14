"""Command-line registration of ``explore`` and ``simulate`` (issue 22), kept out of
psl_repro/cli.py so that file only calls :func:`add_parsers`.

Bad input raises :class:`psl_repro.errors.UsageError` (one line, exit 2, by cli.main); Ctrl-C
ends ``explore`` with exit 130 and no traceback (cli.main's KeyboardInterrupt branch).
"""

from __future__ import annotations

from psl_repro.errors import UsageError
from psl_repro.explore.options import int_option
from psl_repro.paths import arg as path_arg


def add_explore(sub) -> None:
    p = sub.add_parser(
        "explore", help="browse a log's trials and demonstrations step by step in a web browser",
        description="Serve a local web page that shows any trial of a log step by step: the map with the true or "
                    "dead-reckoned path, the imagined places and scans, lambda, delta and gamma per context, the "
                    "matching hypotheses, and two trials side by side. Reads the log read-only; Ctrl-C stops. "
                    "docs/explore.md.")
    p.add_argument("--db", type=path_arg, required=True, help="a run's log.duckdb (opened read-only)")
    p.add_argument("--port", type=int_option("--port", 0, 65535), default=8765, help="TCP port (default 8765; 0 picks a free one)")
    p.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1, this machine only)")
    p.add_argument("--allow-remote", action="store_true",
                   help="allow a --host other than loopback (anyone who reaches it can read the whole log)")
    p.add_argument("-v", "--verbose", action="store_true", help="print a line per request")

    def run(args) -> int:
        from psl_repro.explore.server import serve

        serve(args.db, host=args.host, port=args.port, allow_remote=args.allow_remote, verbose=args.verbose)
        return 0

    p.set_defaults(func=run)


def add_parsers(sub) -> None:
    """Register ``explore`` and ``simulate`` on the command line's subparsers."""
    from psl_repro import simulate

    add_explore(sub)
    simulate.add_parser(sub)
