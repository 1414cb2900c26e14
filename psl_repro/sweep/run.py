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

from psl_repro import __version__
from psl_repro.config import check_workers
from psl_repro.errors import UsageError
from psl_repro.sweep.grid import GRID_KEYS, Grid, Point, load_grid, point_config

SWEEP_DB = "sweep.duckdb"
SQL_TYPES = {"seed": "INTEGER", "epochs": "INTEGER", "repetitions": "INTEGER", "train_skip": "INTEGER", "lam_other": "DOUBLE",
             "laser_width": "DOUBLE", "alpha_hat": "DOUBLE"}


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
            finally:
                con.close()
            return {"status": "finished", "error": None, "wall_seconds": time.perf_counter() - t0, "n_trials": n}
        except Exception as exc:  # recorded in sweep_points; the sweep goes on
            traceback.print_exc(file=fh)
            msg = f"{type(exc).__name__}: {exc}".splitlines()[0]
            return {"status": "failed", "error": msg, "wall_seconds": time.perf_counter() - t0, "n_trials": None}


# ------------------------------------------------------------------ sweep.duckdb
def _create(con, grid: Grid, points: list[Point]) -> None:
    cols = ", ".join(f"{k} {SQL_TYPES.get(k, 'VARCHAR')}" for k in grid.keys)
    con.execute("CREATE TABLE sweep_meta (key VARCHAR, value VARCHAR)")
    con.execute(f"CREATE TABLE sweep_points (point_id VARCHAR, {cols}, status VARCHAR, error VARCHAR, "
                "wall_seconds DOUBLE, n_trials INTEGER, log_path VARCHAR, finished_at TIMESTAMP)")
    con.executemany("INSERT INTO sweep_meta VALUES (?, ?)", [
        ("grid_json", json.dumps(grid.to_dict(), sort_keys=True)), ("started_at", dt.datetime.now().isoformat()),
        ("code_version", __version__), ("description", grid.description)])
    ph = ", ".join("?" for _ in grid.keys)
    con.executemany(f"INSERT INTO sweep_points (point_id, {', '.join(grid.keys)}, status, log_path) "
                    f"VALUES (?, {ph}, 'pending', ?)",
                    [(p.point_id, *(v for _, v in p.values), f"points/{p.point_id}/log.duckdb") for p in points])


def _record(con, point_id: str, res: dict) -> None:
    con.execute("UPDATE sweep_points SET status = ?, error = ?, wall_seconds = ?, n_trials = ?, finished_at = ? "
                "WHERE point_id = ?", [res["status"], res["error"], res["wall_seconds"], res["n_trials"],
                                       dt.datetime.now(), point_id])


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
    """True when ``out`` already holds this sweep (resume); UsageError when it must not be used."""
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out {out}: exists and is not a directory")
    db = out / SWEEP_DB
    if not db.exists():
        return False
    if not resume:
        raise UsageError(f"--out {out}: already holds a sweep; add --resume to complete it, or choose another --out")
    con = duckdb.connect(str(db), read_only=True)
    try:
        old = dict(con.execute("SELECT key, value FROM sweep_meta").fetchall()).get("grid_json")
    except duckdb.Error:
        old = None
    finally:
        con.close()
    if old is None:
        raise UsageError(f"--resume: {db} is not a psl_repro sweep; choose another --out")
    if json.loads(old) != grid.to_dict():
        raise UsageError(f"--resume: {db} was started with a different grid; choose another --out")
    return True


def progress_enabled() -> bool:
    from psl_repro.experiment import progress_enabled as enabled

    return enabled()


def run_sweep(grid_path, out, executor: str = "processes", scheduler: str | None = None, workers: int | None = None,
              resume: bool = False, say=print, map_path: str | None = None, report: bool = True) -> Path:
    from psl_repro.sweep.executors import make_executor

    grid = load_grid(grid_path)
    out = Path(out)
    workers = (os.cpu_count() or 1) if workers is None else check_workers(workers)
    points = grid.points()
    configs = {p.point_id: point_config(grid, p, map_path) for p in points}  # bad values fail here, before writing
    exe = make_executor(executor, workers, scheduler)
    resuming = _check_out(out, grid, resume)
    out.mkdir(parents=True, exist_ok=True)
    con = duckdb.connect(str(out / SWEEP_DB))
    t0 = time.perf_counter()
    try:
        if not resuming:
            _create(con, grid, points)
        status = dict(con.execute("SELECT point_id, status FROM sweep_points").fetchall())
        todo = [p for p in points if status.get(p.point_id) != "finished"]
        say(f"sweep {grid_path} -> {out}: {len(points)} points, {len(points) - len(todo)} finished already, "
            f"{len(todo)} to run on {exe.describe() if todo else 'no executor'}")
        bar = tqdm(total=len(points), initial=len(points) - len(todo), desc="points", unit="point",
                   disable=not progress_enabled())
        try:
            if todo:
                with exe:
                    futures = {}
                    for p in todo:
                        con.execute("UPDATE sweep_points SET status = 'running' WHERE point_id = ?", [p.point_id])
                        futures[exe.submit(run_point, configs[p.point_id], str(point_dir(out, p)), grid.point_reports)] = p
                    for fut in exe.as_completed(list(futures)):
                        p = futures[fut]
                        try:
                            res = fut.result()
                        except Exception as exc:  # the worker itself died
                            res = {"status": "failed", "error": f"{type(exc).__name__}: {exc}".splitlines()[0],
                                   "wall_seconds": None, "n_trials": None}
                        _record(con, p.point_id, res)
                        bar.update(1)
                        tail = f"{res['n_trials']} trials" if res["status"] == "finished" else res["error"]
                        say(f"point {p.point_id}: {res['status']} ({tail}; {res['wall_seconds'] or 0:.1f} s)")
        finally:
            bar.close()
        n = collect_trials(con, out)
        failed = con.execute("SELECT count(*) FROM sweep_points WHERE status <> 'finished'").fetchone()[0]
        say(f"sweep_trials: {n} trials from {len(points) - failed} points" + (f"; {failed} point(s) failed" if failed else ""))
        con.execute("CHECKPOINT")
    finally:
        con.close()
    if report:
        from psl_repro.sweep.report import write_sweep_report

        md, htm = write_sweep_report(out)
        say(f"report: {md} and {htm}")
    say(f"sweep done in {time.perf_counter() - t0:.1f} s: {out / SWEEP_DB}")
    return out
