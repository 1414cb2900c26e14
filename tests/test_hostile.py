"""The holes of issue 19 (hostile testing), one test per class (docs/failure.md).

Disk-full and read-only cases use small tmpfs mounts when the tests run as root and
``mount`` works; otherwise they are skipped, and the monkeypatched cases still run.
"""

from __future__ import annotations

import errno
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import duckdb
import pytest

from psl_repro import eventlog
from psl_repro.cli import main
from psl_repro.errors import MapError, UsageError
from psl_repro.sweep import run as sweep_run
from psl_repro.sweep.grid import parse_grid
from psl_repro.world.floorplan import default_map_source, load_map_from_source
from tests.conftest import ROOT, run_cli

GRID = 'profile = "quick"\nmax_steps = 100\npoint_reports = false\n[grid]\n'


@pytest.fixture(autouse=True)
def no_progress(monkeypatch):
    """As the CLI tests run (tests/conftest.py run_cli); the progress tests switch it back on."""
    monkeypatch.setenv("PSL_REPRO_NO_PROGRESS", "1")


def one_line(capsys, argv: list[str], code: int = 2) -> str:
    """``main(argv)`` in this process: exit ``code``, one line on stderr, no traceback."""
    rc = main([str(a) for a in argv])
    err = capsys.readouterr().err
    lines = [l for l in err.splitlines() if l.strip()]
    assert rc == code, (rc, err)
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


# ---------------------------------------------------------------- a sweep without real runs
class InlineExecutor:
    """The executor seam, run in this process (so that run_point can be monkeypatched)."""

    def __init__(self, *a, **k):
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def submit(self, fn, *args):
        from concurrent.futures import Future

        f = Future()
        f.set_result(fn(*args))
        return f

    @staticmethod
    def as_completed(futures):
        return list(futures)

    def describe(self):
        return "inline"


def fake_point(config, out_dir: str, report: bool) -> dict:
    """A point that 'runs' three trials: a log with a trials table, like run_point's."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    con = duckdb.connect(str(out / "log.duckdb"))
    con.execute("CREATE TABLE IF NOT EXISTS trials (trial_id INTEGER, seed BIGINT)")
    con.execute("DELETE FROM trials")
    con.execute("INSERT INTO trials SELECT i, ? FROM range(3) t(i)", [config.seed])
    con.close()
    return {"status": "finished", "error": None, "wall_seconds": 0.0, "n_trials": 3}


@pytest.fixture()
def inline_sweep(monkeypatch):
    import psl_repro.sweep.executors as ex

    monkeypatch.setattr(ex, "make_executor", lambda kind, workers, scheduler=None: InlineExecutor())
    monkeypatch.setattr(sweep_run, "run_point", fake_point)

    def run(grid_text: str, out: Path, **kw):
        grid = out.parent / f"{out.name}.toml"
        grid.write_text(GRID + grid_text)
        return sweep_run.run_sweep(grid, out, say=lambda *_: None, report=False, **kw)

    return run


def sweep_rows(out: Path, sql: str):
    con = duckdb.connect(str(out / "sweep.duckdb"), read_only=True)
    try:
        return con.execute(sql).fetchall()
    finally:
        con.close()


# ---------------------------------------------------------------- 1. point ids collide
@pytest.mark.parametrize("key,values", [
    ("lam_other", [0.1, 0.1000001]),
    ("laser_width", [1.6, 1.6000000000000003]),
    ("alpha_hat", [0.9, 0.90000001]),
])
def test_point_ids_are_distinct_for_distinct_values(key, values):
    pts = parse_grid({"profile": "quick", "grid": {key: values}}).points()
    assert len({p.point_id for p in pts}) == len(values)
    for p, v in zip(pts, values):
        assert float(p.point_id.split("=")[1]) == v  # the id reads back as its value


def test_point_ids_of_short_values_are_unchanged():
    pts = parse_grid({"profile": "quick", "grid": {"lam_other": [0, 0.1, 1, 1e-5]}}).points()
    assert [p.point_id for p in pts] == ["lam_other=0", "lam_other=0.1", "lam_other=1", "lam_other=1e-05"]


def test_point_ids_collide_no_more_in_a_sweep(inline_sweep, tmp_path):
    out = tmp_path / "s"
    inline_sweep("lam_other = [0.1, 0.1000001]\n", out)
    pts = sweep_rows(out, "SELECT point_id, lam_other FROM sweep_points ORDER BY lam_other")
    assert [p[1] for p in pts] == [0.1, 0.1000001] and len({p[0] for p in pts}) == 2
    assert sweep_rows(out, "SELECT count(*), count(DISTINCT (point_id, trial_id)) FROM point_trials") == [(6, 6)]
    assert sorted(p.name for p in (out / "points").iterdir()) == sorted(p[0] for p in pts)


# ---------------------------------------------------------------- 2. the sweep plan is lost
def test_sweep_plan_interrupted_while_written_is_all_or_nothing(inline_sweep, tmp_path, monkeypatch):
    out = tmp_path / "s"

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(sweep_run, "_insert_points", interrupted)
    with pytest.raises(KeyboardInterrupt):
        inline_sweep("seed = [0, 1, 2]\n", out)
    monkeypatch.undo()
    import psl_repro.sweep.executors as ex

    monkeypatch.setattr(ex, "make_executor", lambda kind, workers, scheduler=None: InlineExecutor())
    monkeypatch.setattr(sweep_run, "run_point", fake_point)
    # the plan went in whole or not at all; nothing of it: the folder is taken over, no --resume needed
    inline_sweep("seed = [0, 1, 2]\n", out)
    assert sweep_rows(out, "SELECT count(*) FROM sweep_points WHERE status = 'finished'") == [(3,)]


def test_sweep_plan_rows_missing_on_resume_are_rebuilt(inline_sweep, tmp_path):
    out = tmp_path / "s"
    inline_sweep("seed = [0, 1, 2]\n", out)
    con = duckdb.connect(str(out / "sweep.duckdb"))
    con.execute("DELETE FROM sweep_points WHERE seed = 1")  # what an interrupted plan insert left before
    con.close()
    inline_sweep("seed = [0, 1, 2]\n", out, resume=True)
    assert sweep_rows(out, "SELECT seed, status, n_trials FROM sweep_points ORDER BY seed") == [
        (0, "finished", 3), (1, "finished", 3), (2, "finished", 3)]
    assert sweep_rows(out, "SELECT seed, count(*) FROM sweep_trials GROUP BY ALL ORDER BY ALL") == [
        (0, 3), (1, 3), (2, 3)]


# ---------------------------------------------------------------- 3. a missing log is created
@pytest.mark.parametrize("argv", [
    ["train", "--db", "{db}"],
    ["train", "--db", "{db}", "--model-file", "{dir}/m.npz"],
    ["trial", "--db", "{db}", "--condition", "bed-tv", "--mode", "overt", "--seed", "1"],
    ["query", "--db", "{db}", "SELECT 1"],
    ["analyze", "--db", "{db}"],
    ["figures", "--db", "{db}", "--out", "{dir}/figs"],
    ["replay", "--db", "{db}", "--trial", "0", "--gif", "{dir}/t.gif"],
])
def test_a_missing_log_is_refused_and_not_created(capsys, tmp_path, argv):
    d = tmp_path / "nowhere"
    db = d / "log.duckdb"
    line = one_line(capsys, [a.format(db=db, dir=tmp_path) for a in argv])
    assert str(db) in line and "no such" in line
    assert not d.exists() and not (tmp_path / "figs").exists()


# ---------------------------------------------------------------- 4. disk full
def _tmpfs(path: Path, size: str, ro: bool = False) -> Path:
    if not (hasattr(os, "geteuid") and os.geteuid() == 0):
        pytest.skip("needs root to mount a tmpfs")
    path.mkdir(parents=True, exist_ok=True)
    opts = f"size={size}" + (",ro" if ro else "")
    if subprocess.run(["mount", "-t", "tmpfs", "-o", opts, "tmpfs", str(path)], capture_output=True).returncode:
        pytest.skip("cannot mount a tmpfs here")
    return path


@pytest.fixture()
def small_disk(tmp_path):
    mounts = []

    def make(size: str, ro: bool = False) -> Path:
        p = _tmpfs(tmp_path / f"disk{len(mounts)}", size, ro)
        mounts.append(p)
        return p

    yield make
    for p in mounts:
        subprocess.run(["umount", "-l", str(p)], capture_output=True)


def test_disk_full_while_drawing_figures_is_one_line(capsys, quick_log, small_disk):
    disk = small_disk("96k")
    line = one_line(capsys, ["figures", "--db", quick_log, "--out", disk / "figs", "--report"])
    assert "disk full" in line and "run the same command again" in line
    left = [p for p in disk.rglob("*") if p.is_file()]
    assert not [p for p in left if ".partial-" in p.name or p.name.startswith("report.")], left
    for png in left:  # every figure that is there is whole
        assert png.read_bytes().endswith(b"IEND\xaeB`\x82"), png


@pytest.mark.slow
def test_disk_full_while_writing_the_report_leaves_no_truncated_report(capsys, quick_log, tmp_path, monkeypatch):
    """Simulated at the write boundary: the write gets half of the text out, then ENOSPC."""
    import psl_repro.report as report

    monkeypatch.setattr(report, "draw_figures", lambda con, out, results=None: {})
    real = Path.write_text

    def half_then_full(self, text, *a, **k):
        if self.suffix == ".html":
            real(self, text[: len(text) // 2], *a, **k)
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(self, text, *a, **k)

    monkeypatch.setattr(Path, "write_text", half_then_full)
    out = tmp_path / "rep"
    line = one_line(capsys, ["figures", "--db", quick_log, "--out", out, "--report"])
    assert "disk full (No space left on device)" in line
    assert not (out / "report.html").exists()
    assert not [p for p in out.rglob("*") if ".partial-" in p.name]


def test_disk_full_while_writing_a_trial_is_one_line(capsys, quick_log, small_disk):
    disk = small_disk("1m")
    (disk / "filler").write_bytes(b"\0" * (1024 * 1024 - 64 * 1024))
    line = one_line(capsys, ["trial", "--db", quick_log, "--condition", "bed-tv", "--mode", "covert", "--seed", "1",
                             "--out", disk / "one"])
    assert "disk full" in line and "run the same command again" in line
    assert sorted(p.name for p in disk.iterdir()) == ["filler"]  # no half-made log blocks that advice


def test_disk_full_in_duckdb_during_run_all_says_resume(capsys, monkeypatch, tmp_path):
    """DuckDB's own exception for a full disk (as a trial insert raises it), simulated."""
    import psl_repro.experiment as experiment

    def full(*a, **k):
        raise duckdb.TransactionException("TransactionContext Error: Failed to commit: "
                                          "could not write file \"log.duckdb.wal\": No space left on device")

    monkeypatch.setattr(experiment, "run_all", full)
    line = one_line(capsys, ["run-all", "--profile", "quick", "--out", tmp_path / "r"])
    assert "disk full (No space left on device)" in line and "--resume" in line


# ---------------------------------------------------------------- 5. Ctrl-C inside a DuckDB insert
@pytest.mark.parametrize("term,code,word", [(False, 130, "interrupted"), (True, 143, "terminated")])
def test_signal_during_a_trial_insert_is_an_interrupt(capsys, quick_log, tmp_path, monkeypatch, term, code, word):
    """DuckDB turns the signal's exception into RuntimeError('Query interrupted') (duckdb 2.0)."""
    import psl_repro.cli as cli

    def insert(con, row, events, signals):
        if term:
            cli._signalled["term"] = True
        raise RuntimeError("Query interrupted")

    monkeypatch.setattr(eventlog, "write_trial", insert)
    out = tmp_path / "one"
    line = one_line(capsys, ["trial", "--db", quick_log, "--condition", "bed-tv", "--mode", "covert", "--seed", "1",
                             "--out", out], code=code)
    assert line == word


# ---------------------------------------------------------------- 6. a corrupt log
def _corrupted(src: Path, dst: Path, at: float, n: int) -> Path:
    shutil.copy(src, dst)
    with open(dst, "r+b") as fh:
        fh.seek(int(src.stat().st_size * at))
        fh.write(bytes(range(256)) * (n // 256))
    return dst


def _opens(log: Path) -> bool:
    try:
        con = duckdb.connect(str(log), read_only=True)
        con.execute("SELECT * FROM meta").fetchall()
        con.close()
        return True
    except duckdb.Error:
        return False


@pytest.fixture(scope="module", params=["catalog", "data"])
def corrupt_log(request, quick_log, tmp_path_factory) -> Path:
    """A copy of the quick log with garbage over some of it: where DuckDB notices when it opens
    the file, or only when a query reads the damaged data blocks."""
    d = tmp_path_factory.mktemp("corrupt")
    if request.param == "catalog":
        # where the catalog lies depends on what the session wrote into the file before (other
        # tests' views): the first third of the file, from there on, that DuckDB refuses to open
        size = quick_log.stat().st_size // 3 // 256 * 256
        for at in (1 / 3, 1 / 6, 1 / 2, 0.0, 2 / 3):
            log = _corrupted(quick_log, d / "log.duckdb", at, size)
            if not _opens(log):
                return log
        pytest.fail("found no place whose damage DuckDB notices when it opens the quick log")
    for i in range(1, 40):  # the first place whose damage shows only when the data are read
        log = _corrupted(quick_log, d / "log.duckdb", i / 40, 65536)
        if _opens(log):
            con = duckdb.connect(str(log), read_only=True)
            try:
                for t in eventlog.TABLES:
                    con.execute(f"SELECT max(hash(COLUMNS(*))) FROM {t}").fetchall()
            except duckdb.Error:
                return log
            finally:
                con.close()
    pytest.fail("found no place to damage only the data of the quick log")


@pytest.mark.parametrize("argv", [
    ["analyze", "--db", "{log}"],
    ["figures", "--db", "{log}", "--out", "{dir}/figs"],
    ["figures", "--db", "{log}", "--out", "{dir}/figs", "--report"],
    ["replay", "--db", "{log}", "--trial", "3", "--gif", "{dir}/t.gif"],
])
def test_a_corrupt_log_is_one_line_up_front(capsys, corrupt_log, tmp_path, argv):
    line = one_line(capsys, [a.format(log=corrupt_log, dir=tmp_path) for a in argv])
    assert str(corrupt_log) in line and "corrupt" in line
    assert not (tmp_path / "figs").exists() and not (tmp_path / "t.gif").exists()


# ---------------------------------------------------------------- 8. sweep --map checked up front
def test_sweep_map_is_checked_before_anything_is_written(capsys, tmp_path):
    grid = tmp_path / "g.toml"
    grid.write_text(GRID + "seed = [0]\n")
    bad = tmp_path / "bad.toml"
    bad.write_text(default_map_source().replace('start = "bed"', 'start = "bedd"', 1))
    out = tmp_path / "s"
    assert "bedd" in one_line(capsys, ["sweep", "--grid", grid, "--out", out, "--map", bad])
    assert "missing.toml" in one_line(capsys, ["sweep", "--grid", grid, "--out", out, "--map", tmp_path / "missing.toml"])
    assert not out.exists()


def test_sweep_with_a_failed_point_exits_1(capsys, tmp_path, monkeypatch):
    import psl_repro.sweep.executors as ex

    monkeypatch.setattr(ex, "make_executor", lambda kind, workers, scheduler=None: InlineExecutor())
    monkeypatch.setattr(sweep_run, "run_point", lambda c, o, r: {"status": "failed", "error": "boom",
                                                                 "wall_seconds": 0.0, "n_trials": None})
    grid = tmp_path / "g.toml"
    grid.write_text(GRID + "seed = [0]\n")
    assert main(["sweep", "--grid", str(grid), "--out", str(tmp_path / "s")]) == 1
    assert "1 point(s) failed" in capsys.readouterr().out


# ---------------------------------------------------------------- 9. half-made sweep folders
@pytest.mark.parametrize("address,message", [
    ("tcp://host:port", "not a scheduler address"),
    ("tcp://nonsense:::", "not a scheduler address"),
    ("tcp://127.0.0.1:1", "cannot connect"),
])
def test_sweep_scheduler_is_checked_before_anything_is_written(tmp_path, monkeypatch, address, message):
    pytest.importorskip("distributed")
    import psl_repro.sweep.executors as ex

    monkeypatch.setattr(ex, "CONNECT_TIMEOUT_S", 0.5)
    grid = tmp_path / "g.toml"
    grid.write_text(GRID + "seed = [0]\n")
    out = tmp_path / "s"
    with pytest.raises(UsageError, match=message) as exc:
        sweep_run.run_sweep(grid, out, executor="dask", scheduler=address, say=lambda *_: None)
    assert address in str(exc.value) and "\n" not in str(exc.value)
    assert not out.exists()


@pytest.mark.parametrize("seed", [2**31, 2**63 - 1])
def test_sweep_grid_seeds_are_64_bit(inline_sweep, tmp_path, seed):
    out = tmp_path / "s"
    inline_sweep(f"seed = [0, {seed}]\n", out)
    assert sweep_rows(out, "SELECT seed, status FROM sweep_points ORDER BY seed") == [(0, "finished"), (seed, "finished")]
    assert sweep_rows(out, "SELECT DISTINCT seed FROM sweep_trials ORDER BY seed") == [(0,), (seed,)]


# ---------------------------------------------------------------- 10. tracebacks in sweep
def test_sweep_out_under_a_file_is_one_line(capsys, tmp_path):
    grid = tmp_path / "g.toml"
    grid.write_text(GRID + "seed = [0]\n")
    f = tmp_path / "file"
    f.write_text("keep")
    assert "is a file, not a folder" in one_line(capsys, ["sweep", "--grid", grid, "--out", f / "s"])
    assert "exists and is not a folder" in one_line(capsys, ["sweep", "--grid", grid, "--out", f])
    assert f.read_text() == "keep"


@pytest.mark.parametrize("command", ["sweep", "run-all", "demonstrate"])
def test_out_on_a_read_only_file_system_is_one_line(capsys, tmp_path, small_disk, command):
    ro = small_disk("64k", ro=True)
    grid = tmp_path / "g.toml"
    grid.write_text(GRID + "seed = [0]\n")
    argv = {"sweep": ["sweep", "--grid", grid], "run-all": ["run-all", "--profile", "quick"],
            "demonstrate": ["demonstrate"]}[command]
    assert "not writable" in one_line(capsys, [*argv, "--out", ro / "s"])


@pytest.mark.parametrize("content", [b"a text file, not a sweep\n", b""])
def test_sweep_resume_on_a_file_that_is_not_a_sweep_is_one_line(capsys, tmp_path, content):
    grid = tmp_path / "g.toml"
    grid.write_text(GRID + "seed = [0]\n")
    out = tmp_path / "s"
    out.mkdir()
    (out / "sweep.duckdb").write_bytes(content + b"x" * 5000)
    line = one_line(capsys, ["sweep", "--grid", grid, "--out", out, "--resume"])
    assert "sweep.duckdb" in line
    assert (out / "sweep.duckdb").read_bytes() == content + b"x" * 5000


DEEP = "a = " + "[" * 100_000 + "]" * 100_000 + "\n"


def test_deeply_nested_toml_is_one_line(capsys, tmp_path):
    with pytest.raises(MapError, match="nested too deeply"):
        load_map_from_source(DEEP, "deep.toml")
    p = tmp_path / "deep.toml"
    p.write_text(DEEP)
    assert "nested too deeply" in one_line(capsys, ["sweep", "--grid", p, "--out", tmp_path / "s"])
    assert "nested too deeply" in one_line(capsys, ["run-all", "--map", p, "--out", tmp_path / "r"])
    assert not (tmp_path / "s").exists() and not (tmp_path / "r").exists()


# ---------------------------------------------------------------- 11. a goal circle must hold the robot
@pytest.mark.parametrize("old,new,key", [
    ("goal_radius = 0.7", "goal_radius = 1e-300", "goal_radius"),
    ("goal_radius = 0.7", "goal_radius = 0.29", "goal_radius"),
    ("[areas.tv]", "[areas.tv]\nradius = 0.1", "areas.tv.radius"),
])
def test_a_goal_circle_that_cannot_hold_the_robot_is_refused(old, new, key):
    src = default_map_source()
    assert old in src
    with pytest.raises(MapError) as exc:
        load_map_from_source(src.replace(old, new, 1), "m.toml")
    assert str(exc.value).startswith(f"m.toml: {key}: must be >= 0.3 m (the robot's radius")


# ---------------------------------------------------------------- minor
def test_replay_on_a_log_without_trials_says_so(capsys, tmp_path):
    log = tmp_path / "imp" / "log.duckdb"
    eventlog.open_log(log).close()
    line = one_line(capsys, ["replay", "--db", log, "--trial", "0", "--gif", tmp_path / "t.gif"])
    assert "holds no trials" in line and "None" not in line


def test_import_of_a_folder_says_it_is_a_folder(capsys, tmp_path):
    (tmp_path / "demos.csv").mkdir()
    line = one_line(capsys, ["import-demos", tmp_path / "demos.csv", "--out", tmp_path / "o"])
    assert "is a folder" in line and "no such file" not in line


@pytest.mark.parametrize("argv", [
    ["train", "--db", "x.duckdb", "--model-file", "{d}/newdir/"],
    ["replay", "--db", "x.duckdb", "--trial", "0", "--gif", "{d}/newdir/"],
])
def test_an_out_file_ending_in_a_slash_is_a_folder(capsys, tmp_path, argv):
    line = one_line(capsys, [a.format(d=tmp_path) for a in argv])
    assert "names a folder" in line
    assert not (tmp_path / "newdir").exists()


def test_top_level_help_has_no_rst_backticks():
    from psl_repro.cli import build_parser

    text = build_parser().format_help()
    assert "``" not in text and "run-all" in text


# ---------------------------------------------------------------- tried as a new user would
def test_demonstrate_no_verify_skips_the_check(capsys, tmp_path, monkeypatch, default_demos):
    import psl_repro.demos.record as record
    import psl_repro.verification as V

    monkeypatch.setattr(record, "record_demonstrations", lambda plan, seed, progress=None: list(default_demos))

    def no_check(*a, **k):
        raise AssertionError("the demonstration check ran despite --no-verify")

    monkeypatch.setattr(V, "verify_demonstrations", no_check)
    assert main(["demonstrate", "--out", str(tmp_path / "d"), "--no-verify"]) == 0
    assert "demonstration check" not in capsys.readouterr().out


def test_analyze_refuses_a_log_without_trials(capsys, tmp_path):
    log = tmp_path / "imp" / "log.duckdb"
    eventlog.open_log(log).close()
    line = one_line(capsys, ["analyze", "--db", log])
    assert "holds no trials" in line and "analyze" in line


def test_quick_grid_step_limit_can_reach_a_goal(default_demos):
    from psl_repro.sweep.grid import load_grid
    from psl_repro.world.kinematics import DT

    g = load_grid(ROOT / "docs" / "sweeps" / "quick.toml")
    assert g.max_steps * DT >= max(d.duration_s for d in default_demos)


@pytest.mark.parametrize("max_steps,longest,warns", [(150, [19.1, 18.0], True), (1000, [19.1], False),
                                                     (150, [None], False), (380, [19.1], True)])
def test_sweep_report_warns_of_a_step_limit_below_the_demonstrations(max_steps, longest, warns):
    from psl_repro.sweep.report import step_limit_warning

    w = step_limit_warning(max_steps, longest)
    assert (w is not None) == warns
    if warns:
        assert f"{max_steps} steps" in w and "19.1 s" in w


def test_query_export_dir_resolves_relative_paths_under_it(capsys, tmp_path, monkeypatch):
    log = tmp_path / "a" / "log.duckdb"
    eventlog.open_log(log).close()
    exports = tmp_path / "exports"
    exports.mkdir()
    elsewhere = tmp_path / "cwd"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    assert main(["query", "--db", str(log), "--export-dir", str(exports), "COPY meta TO 'meta.csv'"]) == 0
    assert (exports / "meta.csv").read_text().startswith("key,value")
    assert list(elsewhere.iterdir()) == [] and Path.cwd() == elsewhere
    one_line(capsys, ["query", "--db", log, "--export-dir", exports, "COPY meta TO '../meta.csv'"])
    assert not (tmp_path / "meta.csv").exists()


def test_query_csv_streams_in_batches(capsys, tmp_path, monkeypatch):
    import psl_repro.cli as cli

    log = tmp_path / "a" / "log.duckdb"
    eventlog.open_log(log).close()
    monkeypatch.setattr(cli, "CSV_BATCH_ROWS", 1000)
    import pandas as pd

    calls = []
    real = pd.DataFrame.to_csv
    monkeypatch.setattr(pd.DataFrame, "to_csv", lambda self, *a, **k: calls.append(len(self)) or real(self, *a, **k))
    assert main(["query", "--db", str(log), "--csv", "SELECT i, NULL::INTEGER AS n FROM range(2500) t(i)"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0] == "i,n" and out[1] == "0," and out[-1] == "2499," and len(out) == 2501
    assert max(calls) <= 1024 and sum(calls) == 2500  # never the whole result at once


def test_progress_lines_when_stderr_is_not_a_terminal(capsys, monkeypatch):
    import psl_repro.experiment as experiment
    import psl_repro.progress as progress

    monkeypatch.delenv("PSL_REPRO_NO_PROGRESS", raising=False)
    monkeypatch.setattr(progress, "EVERY_S", 0.0)

    class R:
        row = {"trial_id": 0}
        events = signals = None

    monkeypatch.setattr(experiment, "run_trial", lambda spec, ctx: R())
    monkeypatch.setattr(eventlog, "write_trials", lambda *a: None)
    experiment.run_trials(None, [1, 2, 3], None, None, workers=1, show=False)
    err = capsys.readouterr().err
    assert "trials: 3/3 (100 %)" in err


@pytest.mark.parametrize("command", ["analyze", "figures"])
def test_progress_lines_of_analyze_and_figures(capsys, monkeypatch, quick_log, tmp_path, command):
    import threading

    import analysis.results as results
    import psl_repro.progress as progress
    import psl_repro.report as report

    monkeypatch.delenv("PSL_REPRO_NO_PROGRESS", raising=False)
    monkeypatch.setattr(progress, "EVERY_S", 0.01)
    beat = threading.Event()
    real = progress.Lines.say

    def say(self, text):
        real(self, text)
        beat.set()

    monkeypatch.setattr(progress.Lines, "say", say)

    def slow(*a, **k):  # work that lasts until a progress line has been printed
        assert beat.wait(60)
        return {}

    monkeypatch.setattr(results, "compute", slow)
    monkeypatch.setattr(results, "print_tables", lambda r, *a: None)
    monkeypatch.setattr(report, "draw_figures", slow)
    argv = ["analyze", "--db", str(quick_log)] if command == "analyze" else \
        ["figures", "--db", str(quick_log), "--out", str(tmp_path / "f")]
    assert main(argv) == 0
    assert f"{command}: working" in capsys.readouterr().err
