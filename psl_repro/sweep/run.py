"""Run a sweep: every point of a grid is one full ``run-all`` into ``DIR/points/<point_id>/``.

The parent alone writes ``DIR/sweep.duckdb``; each point's worker alone writes its own log
(one writer per file). Trials inside a point run serially; the points run in parallel on the
executor. A failed point is recorded with its error and the sweep goes on; ``--resume`` skips
finished points and completes unfinished ones without duplicating a trial.
"""

from __future__ import annotations

import datetime as dt
import json
import os
import time
import traceback
from pathlib import Path

import duckdb
from tqdm import tqdm

from psl_repro.provenance import code_version
from psl_repro.config import check_workers
from psl_repro.errors import UsageError
from psl_repro.sweep.grid import GRID_KEYS, Grid, Point, load_grid, point_config

SWEEP_DB = "sweep.duckdb"
# seeds are 64-bit everywhere (docs/failure.md): BIGINT, like runs.seed and trials.seed
SQL_TYPES = {"seed": "BIGINT", "epochs": "BIGINT", "repetitions": "BIGINT", "train_skip": "BIGINT", "lam_other": "DOUBLE",
             "laser_width": "DOUBLE", "alpha_hat": "DOUBLE"}


def _sql_type(key: str) -> str:
    """A later grid key's column type, from its setting's kind."""
    from psl_repro.config import find

    return {int: "BIGINT", float: "DOUBLE"}.get(find(key).kind, "VARCHAR")


def point_dir(out: Path, point: Point) -> Path:
    return Path(out) / "points" / point.point_id


def run_point(config, out_dir: str, report: bool) -> dict:
    """One point in a worker: run-all at 1 worker into ``out_dir``; never raises."""
    from psl_repro.experiment import run_all

    os.environ["PSL_REPRO_NO_PROGRESS"] = "1"  # one bar over points, in the parent
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    with open(out / "run.txt", "a", encoding="utf-8") as fh:
        def say(line):
            print(line, file=fh, flush=True)
        try:
            run_all(config, out=out, workers=1, resume=True, say=say, report=report)
            con = duckdb.connect(str(out / "log.duckdb"), read_only=True)
            try:
                n = con.execute("SELECT count(*) FROM trials").fetchone()[0]
                claims = _claims_of(con, out, report, fh)
            finally:
                con.close()
            return {"status": "finished", "error": None, "wall_seconds": time.perf_counter() - t0, "n_trials": n,
                    "claims_json": claims}
        except Exception as exc:  # recorded in sweep_points; the sweep goes on
            traceback.print_exc(file=fh)
            msg = f"{type(exc).__name__}: {exc}".splitlines()[0]
            return {"status": "failed", "error": msg, "wall_seconds": time.perf_counter() - t0, "n_trials": None}


def _claims_of(con, out: Path, report: bool, fh) -> str | None:
    """The point's claims as JSON (analysis.claims.to_json), for the sweep report: those its run
    report just wrote (``claims.json``), or computed here from its log when it wrote none (a
    sweep without point reports), in this worker rather than in the sweep's last minute. None when
    they cannot be had (the sweep report then computes them from the log, and shows that error)."""
    try:
        from psl_repro.report import CLAIMS_FILE

        if report and (out / CLAIMS_FILE).exists():
            return (out / CLAIMS_FILE).read_text(encoding="utf-8")
        from analysis import claims

        return claims.to_json(claims.from_log(con))
    except Exception:  # the point itself finished: recorded in its run.txt, judged by the report
        traceback.print_exc(file=fh)
        return None


# ------------------------------------------------------------------ sweep.duckdb
POINT_CLAIMS = "CREATE TABLE IF NOT EXISTS point_claims (point_id VARCHAR, claims_json VARCHAR)"


def _create(con, grid: Grid, points: list[Point]) -> None:
    """The whole plan in one transaction, before any work: a sweep.duckdb holds all of it or none."""
    cols = ", ".join(f"{k} {SQL_TYPES.get(k) or _sql_type(k)}" for k in grid.keys)
    with _transaction(con):
        con.execute("CREATE TABLE sweep_meta (key VARCHAR, value VARCHAR)")
        con.execute(f"CREATE TABLE sweep_points (point_id VARCHAR, {cols}, status VARCHAR, error VARCHAR, "
                    "wall_seconds DOUBLE, n_trials INTEGER, log_path VARCHAR, finished_at TIMESTAMP)")
        con.executemany("INSERT INTO sweep_meta VALUES (?, ?)", [
            ("grid_json", json.dumps(grid.to_dict(), sort_keys=True)), ("started_at", dt.datetime.now().isoformat()),
            ("code_version", code_version()), ("description", grid.description)])
        _insert_points(con, grid, points)
        con.execute(POINT_CLAIMS)


def _insert_points(con, grid: Grid, points: list[Point]) -> None:
    """``points``' plan rows, 'pending', in one insert (a 5,000-point plan is one statement, not 5,000)."""
    if not points:
        return
    import pyarrow as pa

    cols = {"point_id": [p.point_id for p in points]}
    for i, k in enumerate(grid.keys):
        cols[k] = [p.values[i][1] for p in points]
    cols["log_path"] = [f"points/{p.point_id}/log.duckdb" for p in points]
    con.register("_plan", pa.table(cols))
    try:
        names = ", ".join(cols)
        con.execute(f"INSERT INTO sweep_points ({names}, status) SELECT {names}, 'pending' FROM _plan")
    finally:
        con.unregister("_plan")


def _restore_plan(con, grid: Grid, points: list[Point]) -> int:
    """On --resume: rebuild plan rows that are missing (a sweep.duckdb from before plans were
    written in one transaction); returns how many."""
    have = {r[0] for r in con.execute("SELECT point_id FROM sweep_points").fetchall()}
    missing = [p for p in points if p.point_id not in have]
    with _transaction(con):
        _insert_points(con, grid, missing)
    return len(missing)


def _transaction(con):
    from psl_repro.eventlog import transaction

    return transaction(con)


def _record(con, point_id: str, res: dict) -> None:
    """The point's result into its plan row, and its claims (``point_claims``), in one
    transaction; a point is never reported finished without its row."""
    con.execute(POINT_CLAIMS)  # a sweep.duckdb from before point_claims: made on resume
    with _transaction(con):
        hit = con.execute("UPDATE sweep_points SET status = ?, error = ?, wall_seconds = ?, n_trials = ?, "
                          "finished_at = ? WHERE point_id = ? RETURNING point_id",
                          [res["status"], res["error"], res["wall_seconds"], res["n_trials"], dt.datetime.now(),
                           point_id]).fetchall()
        if len(hit) != 1:
            raise RuntimeError(f"sweep_points: {len(hit)} plan rows for point {point_id!r}, expected 1")
        con.execute("DELETE FROM point_claims WHERE point_id = ?", [point_id])
        if res.get("claims_json") is not None:
            con.execute("INSERT INTO point_claims VALUES (?, ?)", [point_id, res["claims_json"]])


def collect_trials(con, out: Path) -> int:
    """(Re)build ``point_trials`` (every finished point's trials rows with its point_id) and the
    view ``sweep_trials`` (those rows with the point's grid values). Returns the row count."""
    con.execute("DROP VIEW IF EXISTS sweep_trials")
    con.execute("DROP TABLE IF EXISTS point_trials")
    rows = con.execute("SELECT point_id, log_path FROM sweep_points WHERE status = 'finished' ORDER BY point_id").fetchall()
    made = False
    for pid, rel in rows:
        path = str((Path(out) / rel).resolve()).replace("'", "''")
        con.execute(f"ATTACH '{path}' AS pt (READ_ONLY)")
        try:
            if not made:
                con.execute("CREATE TABLE point_trials AS SELECT ''::VARCHAR AS point_id, * FROM pt.trials LIMIT 0")
                made = True
            con.execute("INSERT INTO point_trials SELECT ? AS point_id, * FROM pt.trials ORDER BY trial_id", [pid])
        finally:
            con.execute("DETACH pt")
    if not made:
        return 0
    keys = [c for c in GRID_KEYS if c in _point_columns(con)]
    sel = ", ".join(f"p.{k}" for k in keys)
    con.execute(f"CREATE VIEW sweep_trials AS SELECT {sel + ', ' if sel else ''}t.* "
                "FROM point_trials t JOIN sweep_points p USING (point_id)")
    return con.execute("SELECT count(*) FROM point_trials").fetchone()[0]


def _point_columns(con) -> set[str]:
    return {r[0] for r in con.execute("SELECT column_name FROM information_schema.columns "
                                      "WHERE table_name = 'sweep_points'").fetchall()}


def _check_out(out: Path, grid: Grid, resume: bool) -> bool:
    """True when ``out`` already holds this sweep (resume); UsageError when it must not be used.

    A sweep.duckdb without any table (a sweep stopped while its plan was being written, which
    is one transaction) is taken over, like run-all's folder before its first trial."""
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out {out}: exists and is not a directory")
    db = out / SWEEP_DB
    if not db.exists():
        return False
    from psl_repro.eventlog import _connect

    con = _connect(db, read_only=True)  # a locked file or one that is not DuckDB: one line
    try:
        tables = {r[0] for r in con.execute("SELECT table_name FROM information_schema.tables").fetchall()}
        old = (dict(con.execute("SELECT key, value FROM sweep_meta").fetchall()).get("grid_json")
               if "sweep_meta" in tables else None)
    except duckdb.Error:
        tables, old = {"?"}, None
    finally:
        con.close()
    if not tables:
        for name in (SWEEP_DB, SWEEP_DB + ".wal"):
            (out / name).unlink(missing_ok=True)
        return False
    if old is None:
        raise UsageError(f"--out {out}: {db} is not a psl_repro sweep; choose another --out")
    if not resume:
        raise UsageError(f"--out {out}: already holds a sweep; add --resume to complete it, or choose another --out")
    if json.loads(old) != grid.to_dict():
        raise UsageError(f"--resume: {db} was started with a different grid; choose another --out")
    return True


def progress_enabled() -> bool:
    from psl_repro.experiment import progress_enabled as enabled

    return enabled()


def _plan_points(grid: Grid, points: list[Point], plan, map_path: str | None) -> dict:
    """Every point's RunConfig, checked against the map, with progress (a bar on a terminal,
    else a line every 10 s): a large grid takes a while to plan."""
    from psl_repro.progress import Lines
    from psl_repro.trials.perturb import check_plan_settings

    lines = Lines("planning points", len(points))
    configs = {}
    with tqdm(total=len(points), desc="planning points", unit="point", leave=False,
              disable=not progress_enabled() or len(points) < 100) as bar:
        for p in points:
            configs[p.point_id] = c = point_config(grid, p, map_path)
            check_plan_settings(plan, c.settings)
            bar.update(1)
            lines.tick()
    return configs


def run_sweep(grid_path, out, executor: str = "processes", scheduler: str | None = None, workers: int | None = None,
              resume: bool = False, say=print, map_path: str | None = None, report: bool = True) -> Path:
    """Everything is checked, and a --scheduler connected to, before anything is written
    (docs/failure.md); then the plan goes into sweep.duckdb in one transaction."""
    from contextlib import ExitStack

    from psl_repro import paths
    from psl_repro.sweep.executors import make_executor
    from psl_repro.world.floorplan import load_map

    grid = load_grid(grid_path)
    out = paths.out_dir(Path(out))
    workers = (os.cpu_count() or 1) if workers is None else check_workers(workers)
    plan = load_map(map_path)  # a bad map is one line now, not a failure at every point
    points = grid.points()
    limit = paths.name_max(out)
    for p in points:  # a point's id names its folder
        if (n := len(os.fsencode(p.point_id))) > limit:
            raise UsageError(f"grid: the point id {p.point_id[:60]}... is {n} bytes, longer than a folder name "
                             f"may be here ({limit}); give fewer keys or shorter values")
    configs = _plan_points(grid, points, plan, map_path)  # bad values fail here, before writing
    exe = make_executor(executor, workers, scheduler)
    resuming = _check_out(out, grid, resume)
    with ExitStack() as stack:
        if resuming:
            con = duckdb.connect(str(out / SWEEP_DB), read_only=True)
            try:
                status = dict(con.execute("SELECT point_id, status FROM sweep_points").fetchall())
            finally:
                con.close()
        else:
            status = {}
        todo = [p for p in points if status.get(p.point_id) != "finished"]
        if todo:
            stack.enter_context(exe)  # connects to a --scheduler: an unreachable one is refused here
        out.mkdir(parents=True, exist_ok=True)
        con = duckdb.connect(str(out / SWEEP_DB))
        stack.callback(con.close)
        t0 = time.perf_counter()
        if not resuming:
            _create(con, grid, points)
        elif (n := _restore_plan(con, grid, points)):
            say(f"sweep_points: restored {n} missing plan row(s) from the grid")
        say(f"sweep {grid_path} -> {out}: {len(points)} points, {len(points) - len(todo)} finished already, "
            f"{len(todo)} to run on {exe.describe() if todo else 'no executor'}")
        bar = tqdm(total=len(points), initial=len(points) - len(todo), desc="points", unit="point",
                   disable=not progress_enabled())
        from psl_repro.progress import Lines

        lines = Lines("points", len(todo))  # off a terminal: a line every 10 s (docs/failure.md)
        try:
            futures = {}
            from psl_repro.workers import signals_deferred

            for p in todo:
                con.execute("UPDATE sweep_points SET status = 'running' WHERE point_id = ?", [p.point_id])
                with signals_deferred():  # a Ctrl-C while a worker starts lands after, not inside its start
                    futures[exe.submit(run_point, configs[p.point_id], str(point_dir(out, p)), grid.point_reports)] = p
            for fut in exe.as_completed(list(futures)) if futures else ():
                p = futures[fut]
                try:
                    res = fut.result()
                except Exception as exc:  # the worker itself died
                    res = {"status": "failed", "error": f"{type(exc).__name__}: {exc}".splitlines()[0],
                           "wall_seconds": None, "n_trials": None}
                _record(con, p.point_id, res)
                bar.update(1)
                lines.tick()
                tail = f"{res['n_trials']} trials" if res["status"] == "finished" else res["error"]
                say(f"point {p.point_id}: {res['status']} ({tail}; {res['wall_seconds'] or 0:.1f} s)")
        finally:
            bar.close()
        n = collect_trials(con, out)
        failed = con.execute("SELECT count(*) FROM sweep_points WHERE status <> 'finished'").fetchone()[0]
        say(f"sweep_trials: {n} trials from {len(points) - failed} points" + (f"; {failed} point(s) failed" if failed else ""))
        con.execute("CHECKPOINT")
    if report:
        from psl_repro.sweep.report import write_sweep_report

        md, htm = write_sweep_report(out)
        say(f"report: {md} and {htm}")
    say(f"sweep done in {time.perf_counter() - t0:.1f} s: {out / SWEEP_DB}")
    return out


def failed_points(out: Path) -> int:
    """How many points of the sweep in ``out`` did not finish."""
    con = duckdb.connect(str(Path(out) / SWEEP_DB), read_only=True)
    try:
        return con.execute("SELECT count(*) FROM sweep_points WHERE status <> 'finished'").fetchone()[0]
    finally:
        con.close()
