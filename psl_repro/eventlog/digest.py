"""Content digests of a log's trial tables, to show that two runs logged the same thing.

A digest is the SHA-256 of the table's rows in key order, each row cast to text by DuckDB
(doubles print in their shortest round-trip form, so equal text means equal bits). The
wall-clock column ``trials.wall_seconds`` is left out: it is the one column that differs
between two runs of the same configuration.
"""

from __future__ import annotations

import hashlib

import duckdb

#: the tables a digest covers, each with its key order
KEYS: dict[str, tuple[str, ...]] = {
    "trials": ("trial_id",),
    "trial_events": ("trial_id", "step"),
    "context_signals": ("trial_id", "step", "context"),
}
WALL_CLOCK = {"trials": ("wall_seconds",)}


def _columns(con: duckdb.DuckDBPyConnection, table: str) -> list[str]:
    rows = con.execute("SELECT column_name FROM information_schema.columns WHERE table_name = ? "
                       "ORDER BY ordinal_position", [table]).fetchall()
    return [r[0] for r in rows]


def table_digest(con: duckdb.DuckDBPyConnection, table: str, columns: list[str] | None = None) -> str:
    """SHA-256 (hex) of ``table``'s ``columns`` (default: all but the wall clock), rows in key order."""
    if table not in KEYS:
        raise ValueError(f"no digest for table {table!r} (known: {', '.join(KEYS)})")
    cols = columns or [c for c in _columns(con, table) if c not in WALL_CLOCK.get(table, ())]
    if not cols:
        raise ValueError(f"table {table!r} is missing from this log")
    sel = ", ".join(f'"{c}"' for c in cols)
    order = ", ".join(KEYS[table])
    h = hashlib.sha256(("|".join(cols) + "\n").encode())
    cur = con.execute(f"SELECT CAST(ROW({sel}) AS VARCHAR) FROM {table} ORDER BY {order}")
    while True:
        rows = cur.fetchmany(50_000)
        if not rows:
            break
        h.update("\n".join(r[0] for r in rows).encode())
        h.update(b"\n")
    return h.hexdigest()


def log_digest(con: duckdb.DuckDBPyConnection, columns: dict[str, list[str]] | None = None) -> dict[str, str]:
    """``{table: digest}`` for ``trials``, ``trial_events`` and ``context_signals``."""
    return {t: table_digest(con, t, (columns or {}).get(t)) for t in KEYS}
