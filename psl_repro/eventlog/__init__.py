"""The DuckDB event log: schema, one-transaction appends, and version checks.

Only one process opens a log for writing. Rows are buffered in columns (numpy arrays)
and written with one Arrow insert per table, never row by row.
"""

from __future__ import annotations

import os
import re
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator, Mapping, Sequence

import duckdb
import numpy as np
import pyarrow as pa

from psl_repro.errors import UsageError
from psl_repro.eventlog.schema import SCHEMA_VERSION, TABLES
from psl_repro.outcomes import STEP_SECONDS

__all__ = ["SCHEMA_VERSION", "TABLES", "open_log", "create_schema", "to_arrow", "append", "transaction", "write_trial", "write_trials", "completed_trials", "read_laser", "one", "logged_settings", "check_readable", "open_checked", "holds_nothing",
           "step_seconds", "columns"]


def _stamps() -> dict[str, str]:
    """The meta rows every log holds from its creation: what the code that writes it is."""
    return {"schema_version": str(SCHEMA_VERSION), "step_seconds": repr(STEP_SECONDS)}


def create_schema(con: duckdb.DuckDBPyConnection) -> None:
    """Create every table that is missing and stamp the schema version and the control step."""
    for name, cols in TABLES.items():
        con.execute(f"CREATE TABLE IF NOT EXISTS {name} ({cols})")
    for key, value in _stamps().items():
        con.execute("INSERT INTO meta VALUES (?, ?) ON CONFLICT (key) DO NOTHING", [key, value])


def step_seconds(con: duckdb.DuckDBPyConnection) -> float:
    """The control step (s) of the trials in the log, from its ``meta``. A log written before
    meta held the step (same schema version) was written at :data:`STEP_SECONDS`, the one
    step the code has had."""
    row = one(con, "SELECT value FROM meta WHERE key = 'step_seconds'")
    return STEP_SECONDS if row is None else float(row[0])


def _column_names(cols: str) -> tuple[str, ...]:
    names = []
    for line in cols.splitlines():
        line = line.split("--")[0].strip()
        if line:
            names.append(line.split()[0].strip('"'))
    return tuple(names)


_COLUMNS = {name: _column_names(cols) for name, cols in TABLES.items()}


def columns(table: str) -> tuple[str, ...]:
    """The columns of ``table`` in schema order."""
    return _COLUMNS[table]


def one(con: duckdb.DuckDBPyConnection, sql: str, params=None):
    """The first row of a query, or None. Fetches the whole result: DuckDB 2 refuses further
    work on a connection while a result is only partly fetched."""
    rows = con.execute(sql, params or []).fetchall()
    return rows[0] if rows else None


def _corrupt(path, exc: duckdb.Error) -> UsageError:
    first = str(exc).splitlines()[0]
    if "Could not read enough bytes" in first or "end of file" in first.lower():
        return UsageError(f"{path}: truncated log (the file ends before its last block); rerun the run that wrote it")
    return UsageError(f"{path}: corrupt log ({first}); rerun the run that wrote it")


def _damaged(exc: BaseException) -> bool:
    """A DuckDB error that says the file's bytes are wrong (a checksum, a block past its end)."""
    text = str(exc)
    return isinstance(exc, duckdb.Error) and any(w in text for w in (
        "Corrupt", "Could not read enough bytes", "checksum", "INTERNAL Error", "Serialization Error"))


def check_version(con: duckdb.DuckDBPyConnection, path: str | Path) -> None:
    try:
        row = one(con, "SELECT value FROM meta WHERE key = 'schema_version'")
    except duckdb.CatalogException:
        row = None
    except duckdb.Error as exc:
        if _damaged(exc) or isinstance(exc, duckdb.IOException):
            raise _corrupt(path, exc) from None
        raise
    if row is None or row[0] != str(SCHEMA_VERSION):
        found = "none" if row is None else row[0]
        raise UsageError(f"{path}: not a psl_repro log of schema version {SCHEMA_VERSION} (found {found})")


def _connect(path: Path, read_only: bool, config: dict | None = None) -> duckdb.DuckDBPyConnection:
    """duckdb.connect with its failures as one line: locked by another process, not writable, or not a log."""
    if not read_only and path.exists() and not os.access(path, os.W_OK):
        raise UsageError(f"{path}: not writable (check the file's permissions)")
    try:
        return duckdb.connect(str(path), read_only=read_only, config=config or {})
    except duckdb.Error as exc:
        first = str(exc).splitlines()[0]
        if "Could not set lock" in first:
            pid = re.search(r"PID (\d+)", first)
            who = f" (PID {pid.group(1)})" if pid else ""
            raise UsageError(f"{path}: locked by another process{who}; wait for it to finish") from None
        if "Permission denied" in first or "Read-only file system" in first:
            raise UsageError(f"{path}: not writable ({first})") from None
        if _damaged(exc):
            raise _corrupt(path, exc) from None
        if "not a valid DuckDB database file" in first:
            raise UsageError(f"{path}: not a DuckDB file (not a psl_repro log)") from None
        raise UsageError(f"{path}: cannot open as a DuckDB log ({first})") from None


def open_log(path: str | Path, *, read_only: bool = False, config: dict | None = None) -> duckdb.DuckDBPyConnection:
    """Open (and for writing, create) a log. Read-only opens check that it is ours.

    ``config``: DuckDB settings for the connection (``query`` locks outside file access).
    """
    path = Path(path)
    if read_only:
        if not path.is_file():
            raise UsageError(f"{path}: no such log file")
        con = _connect(path, True, config)
        check_version(con, path)
        return con
    path.parent.mkdir(parents=True, exist_ok=True)
    existed = path.exists()
    con = _connect(path, False, config)
    if existed:
        check_version(con, path)
    create_schema(con)
    return con


#: what a reader may need a log to hold: the count that shows it, and the refusal's words
NEEDS = {
    "trials": ("SELECT count(*) FROM trials", "holds no trials (a demonstrate or import-demos log?)", "a run-all log"),
    "demonstrations": ("SELECT count(*) FROM demos", "holds no demonstrations",
                       "a log from run-all, demonstrate or import-demos"),
    "map": ("SELECT count(*) FROM maps", "holds no floor plan (import-demos without --map?)",
            "a log from run-all or demonstrate"),
}


def _is_sweep(path: Path, config: dict | None) -> bool:
    """A sweep's own database (``sweep.duckdb``: a ``sweep_meta`` table, docs/sweeps.md)."""
    if not path.is_file():
        return False
    try:
        con = _connect(path, True, config)
    except UsageError:
        return False
    try:
        return bool(one(con, "SELECT count(*) FROM information_schema.tables WHERE table_name = 'sweep_meta'")[0])
    except duckdb.Error:
        return False
    finally:
        con.close()


def open_checked(path: str | Path, command: str, needs: tuple[str, ...] = (),
                 config: dict | None = None, sweep_ok: bool = False) -> duckdb.DuckDBPyConnection:
    """The one way a reader opens a log (read-only): it exists, is a DuckDB file of this
    schema version, every block reads back (not truncated, not corrupt), and it holds what
    ``command`` ``needs`` (keys of :data:`NEEDS`). Anything else is one line naming the file
    (UsageError), before any work. ``sweep_ok`` (``query``): a sweep's ``sweep.duckdb`` is
    accepted too, checked block by block the same way."""
    path = Path(path)
    if sweep_ok and _is_sweep(path, config):
        con = _connect(path, True, config)
        try:
            _read_all(con, path, [r[0] for r in con.execute(
                "SELECT table_name FROM information_schema.tables WHERE table_type = 'BASE TABLE'").fetchall()])
        except BaseException:
            con.close()
            raise
        return con
    con = open_log(path, read_only=True, config=config)
    try:
        check_readable(con, path)
        for what in needs:
            sql, words, wanted = NEEDS[what]
            if one(con, sql)[0] == 0:
                raise UsageError(f"{path}: {words}; {command} needs {wanted}")
    except BaseException:
        con.close()
        raise
    return con


def holds_nothing(path: str | Path) -> bool:
    """True for a log that a run left before it wrote anything (a full disk or a kill at its very
    start): an empty file, or a DuckDB file whose tables, all of this schema, hold no row but
    the schema version. Removing it loses nothing, so run-all takes such a folder over."""
    path = Path(path)
    try:
        if path.stat().st_size == 0:
            wal = Path(f"{path}.wal")
            return not (wal.exists() and wal.stat().st_size > 0)
        con = duckdb.connect(str(path), read_only=True)
    except (OSError, duckdb.Error):
        return False
    try:
        names = {r[0] for r in con.execute("SELECT table_name FROM information_schema.tables").fetchall()}
        if names - set(TABLES):
            return False
        for t in names:
            if t == "meta":
                n = one(con, "SELECT count(*) FROM meta WHERE key NOT IN (SELECT unnest(?))", [list(_stamps())])[0]
            else:
                n = one(con, f"SELECT count(*) FROM {t}")[0]
            if n:
                return False
        if "meta" in names:  # a log of another schema version is refused by its version, not taken over
            versions = {r[0] for r in con.execute("SELECT value FROM meta WHERE key = 'schema_version'").fetchall()}
            if versions - {str(SCHEMA_VERSION)}:
                return False
        return True
    except duckdb.Error:
        return False
    finally:
        con.close()


def check_readable(con: duckdb.DuckDBPyConnection, path: str | Path) -> None:
    """Read every block of every table once (DuckDB checks each block's checksum), so that a
    corrupt log is one line before any work, not a traceback after minutes of drawing."""
    try:
        names = {r[0] for r in con.execute("SELECT table_name FROM information_schema.tables").fetchall()}
    except duckdb.Error as exc:
        raise _corrupt(path, exc) from None
    missing = sorted({"maps", "demos", "trials", "trial_events", "context_signals"} - names)
    if missing:
        raise UsageError(f"{path}: not a psl_repro log (missing tables: {', '.join(missing)})")
    _read_all(con, path, [t for t in TABLES if t in names])


def _read_all(con: duckdb.DuckDBPyConnection, path: str | Path, tables) -> None:
    for table in tables:
        try:
            con.execute(f'SELECT count(*), max(hash(COLUMNS(*))) FROM "{table}"').fetchall()
        except duckdb.Error as exc:
            raise _corrupt(path, exc) from None


def to_arrow(columns: Mapping[str, object]) -> pa.Table:
    """Columns to an Arrow table.

    A 2-D ``laser`` becomes FLOAT[20]; NaN in a float column and masked entries of a numpy
    masked array become NULL; a scalar is one row's value (for single-row tables).
    """
    arrays = {}
    for name, values in columns.items():
        if name == "laser":
            lz = np.ascontiguousarray(values, dtype=np.float32)
            arrays[name] = pa.FixedSizeListArray.from_arrays(pa.array(lz.reshape(-1)), lz.shape[1])
        elif isinstance(values, np.ma.MaskedArray):
            arrays[name] = pa.array(values.data, mask=np.ma.getmaskarray(values))
        elif isinstance(values, np.ndarray):
            arrays[name] = pa.array(values, from_pandas=values.dtype.kind == "f")
        else:
            arrays[name] = pa.array(values if isinstance(values, (list, tuple)) else [values], from_pandas=True)
    return pa.table(arrays)


def append(con: duckdb.DuckDBPyConnection, table: str, data: Mapping[str, object] | pa.Table) -> None:
    """Append columns to ``table`` by name, in one insert (call inside a transaction).

    Every column of the table must be given (None, NaN or a masked entry for NULL): a column a
    writer forgets is an error naming it, not a silent NULL."""
    if table not in TABLES:
        raise KeyError(table)
    given = data.column_names if isinstance(data, pa.Table) else list(data)
    missing = [c for c in _COLUMNS[table] if c not in given]
    unknown = [c for c in given if c not in _COLUMNS[table]]
    if missing or unknown:
        raise ValueError(f"append to {table}: " + "; ".join(
            f"{what} column(s) {', '.join(cols)}" for what, cols in (("missing", missing), ("unknown", unknown)) if cols))
    data = data if isinstance(data, pa.Table) else to_arrow(data)
    names = ", ".join(f'"{n}"' for n in data.column_names)
    con.register("_psl_append", data)
    try:
        con.execute(f"INSERT INTO {table} ({names}) SELECT {names} FROM _psl_append")
    finally:
        try:
            con.unregister("_psl_append")
        except duckdb.Error:  # the transaction is aborted: keep the insert's own error; the next register replaces it
            pass


def read_laser(values) -> np.ndarray:
    """A fetched FLOAT[20] column (a sequence of arrays) as an (N, 20) float array."""
    return np.asarray([np.asarray(v, dtype=float) for v in values]).reshape(len(values), -1)


@contextmanager
def transaction(con: duckdb.DuckDBPyConnection) -> Iterator[duckdb.DuckDBPyConnection]:
    """BEGIN ... COMMIT, rolled back on any error: all of it lands or none of it."""
    con.execute("BEGIN TRANSACTION")
    try:
        yield con
    except BaseException:
        con.execute("ROLLBACK")
        raise
    con.execute("COMMIT")


def write_trial(con: duckdb.DuckDBPyConnection, row: Mapping, events: Mapping, signals: Mapping) -> None:
    """A trial's events, context signals and its ``trials`` row, in one transaction."""
    write_trials(con, [(row, events, signals)])


def write_trials(con: duckdb.DuckDBPyConnection, trials: Sequence[tuple[Mapping, Mapping, Mapping]]) -> None:
    """Several trials, each ``(row, events, signals)``, in one transaction: one insert per table
    for all of them (an insert's fixed cost is most of a short trial's write;
    docs/performance.md). All of them land or none."""
    if not trials:
        return
    with transaction(con):
        for table, k in (("trial_events", 1), ("context_signals", 2), ("trials", 0)):
            parts = [to_arrow(t[k]) for t in trials]
            # a column that is NULL in one trial (Arrow type null) takes the others' type
            append(con, table, parts[0] if len(parts) == 1 else pa.concat_tables(parts, promote_options="permissive"))


def completed_trials(con: duckdb.DuckDBPyConnection) -> set[int]:
    return {r[0] for r in con.execute("SELECT trial_id FROM trials").fetchall()}


def logged_settings(con: duckdb.DuckDBPyConnection) -> dict:
    """The trial settings in the run's ``config_json`` (meta), or {} for a log without one."""
    import json

    row = one(con, "SELECT value FROM meta WHERE key = 'config_json'")
    try:
        return (json.loads(row[0]).get("settings") or {}) if row else {}
    except (ValueError, AttributeError):
        return {}

