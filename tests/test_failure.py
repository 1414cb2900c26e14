"""Failure behaviour (docs/failure.md, issue 12): nothing lost, nothing orphaned, no tracebacks.

One section per class of hostile input; each is parametrised, so a new case is one line.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import duckdb
import numpy as np
import pandas as pd
import pytest

from psl_repro import eventlog
from psl_repro.cli import SEED_MAX, build_parser
from psl_repro.errors import DemoError, MapError, plain
from psl_repro.world.floorplan import default_map_source, load_map_from_source
from tests.conftest import ROOT, cli, copy_run, default_signals
from tests.world_helpers import GOOD, bad_csv as _bad_csv

IS_ROOT = hasattr(os, "geteuid") and os.geteuid() == 0


def one_line_exit_2(*args) -> str:
    """Run the CLI (in this process); assert exit 2 with one ``error:`` line on stderr and no traceback; return it."""
    proc = cli(*args, check=False)
    lines = [l for l in proc.stderr.splitlines() if l.strip()]
    assert proc.returncode == 2, (proc.returncode, proc.stdout, proc.stderr)
    assert len(lines) == 1 and lines[0].startswith("error: "), proc.stderr
    return lines[0]


def snapshot(folder: Path) -> dict:
    return {p.relative_to(folder): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.fixture()
def tiny_log(tmp_path) -> Path:
    """A psl_repro log (schema only, one row in a few tables), made without running anything."""
    path = tmp_path / "a" / "log.duckdb"
    con = eventlog.open_log(path)
    with eventlog.transaction(con):
        eventlog.append(con, "run_phases", {"run_id": ["r"], "phase": ["run"], "event": ["start"],
                                            "logged_at": [pd.Timestamp("2024-01-01")], "seconds": [None]})
    con.close()
    return path


# ---------------------------------------------------------------- 1. query touches nothing else
REFUSED_SQL = [
    "COPY (SELECT 1 AS x) TO '{victim}' (FORMAT csv)",
    "COPY trials TO '{victim}'",
    "EXPORT DATABASE '{dir}/export'",
    "ATTACH '{victim}' AS v",
    "ATTACH '{dir}/new.duckdb' AS n",
    "SELECT * FROM read_csv('{victim}')",
    "SELECT * FROM read_text('{victim}')",
    "SELECT * FROM glob('{dir}/*')",
    "INSTALL httpfs",
    "LOAD httpfs",
    "SET enable_external_access = true",
    "SET lock_configuration = false",
    "DELETE FROM run_phases",
    "DROP TABLE trials",
    "CREATE TABLE t AS SELECT 1",
]


@pytest.mark.parametrize("sql", REFUSED_SQL)
def test_query_cannot_write_or_read_other_files(tiny_log, tmp_path, sql):
    victim = tmp_path / "victim.duckdb"
    victim.write_bytes(b"a complete run, do not touch")
    before = snapshot(tmp_path)
    line = one_line_exit_2("query", "--db", str(tiny_log), sql.format(victim=victim, dir=tmp_path))
    assert line.startswith("error: query: ")
    assert snapshot(tmp_path) == before


@pytest.mark.parametrize("sql", ["", ";", "  ;  ", "-- a comment", "/* nothing */"])
def test_query_empty_statement_is_one_line(tiny_log, sql):
    assert "no statement" in one_line_exit_2("query", "--db", str(tiny_log), sql)


@pytest.mark.parametrize("sql,shown", [
    ("SELECT NULL::DOUBLE AS x", ["x", "NULL"]),
    ("SELECT NULL::VARCHAR AS s, 1.5 AS y", ["s   y", "NULL 1.5"]),
    ("SELECT * FROM (VALUES (1.25), (NULL)) t(v)", ["v", "1.25", "NULL"]),
    ("SELECT seconds FROM run_phases", ["seconds", "NULL"]),
])
def test_query_prints_null_as_null(tiny_log, sql, shown):
    out = cli("query", "--db", str(tiny_log), sql).stdout
    assert [" ".join(l.split()) for l in out.splitlines()] == [" ".join(s.split()) for s in shown]
    assert "NaN" not in out and "None" not in out


def test_query_export_dir_is_the_only_place_it_writes(tiny_log, tmp_path):
    exports = tmp_path / "exports"
    exports.mkdir()
    target = exports / "phases.csv"
    cli("query", "--db", str(tiny_log), "--export-dir", str(exports),
            f"COPY run_phases TO '{target}' (FORMAT csv)")
    assert target.read_text().splitlines()[0].startswith("run_id")
    outside = tmp_path / "outside.csv"
    one_line_exit_2("query", "--db", str(tiny_log), "--export-dir", str(exports),
                    f"COPY run_phases TO '{exports}/../outside.csv' (FORMAT csv)")
    assert not outside.exists()
    assert "--export-dir" in one_line_exit_2("query", "--db", str(tiny_log), "--export-dir",
                                             str(tmp_path / "missing"), "SELECT 1")


# ---------------------------------------------------------------- 2. values checked before any work
def commands_with(option: str) -> list[str]:
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    return sorted(name for name, p in sub.choices.items() if any(option in a.option_strings for a in p._actions))


def required_args(command: str, tmp_path: Path) -> list[str]:
    db = str(tmp_path / "x.duckdb")
    return {"train": ["--db", db], "trial": ["--db", db, "--condition", "bed-tv", "--mode", "overt"],
            "analyze": ["--db", db], "run-all": ["--out", str(tmp_path / "out")],
            "demonstrate": ["--out", str(tmp_path / "out")]}.get(command, [])


def test_every_seed_command_is_covered():
    assert {"run-all", "train", "trial", "analyze", "demonstrate", "bench"} <= set(commands_with("--seed"))


@pytest.mark.parametrize("command", commands_with("--seed"))
@pytest.mark.parametrize("seed", [str(SEED_MAX + 1), str(2**64), "-1", "1e3", "0x10"])
def test_seed_out_of_range_is_refused_at_parse_time(command, seed, tmp_path):
    line = one_line_exit_2(command, *required_args(command, tmp_path), "--seed", seed)
    assert "--seed" in line and seed in line
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("args,message", [
    (["run-all", "--max-steps", "1000000000"], "--max-steps: must be <= "),
    (["run-all", "--repetitions", "99999999"], "--repetitions: must be <= "),
    (["run-all", "--epochs", "99999999"], "--epochs: must be <= "),
    (["run-all", "--workers", "100000"], "--workers: must be <= "),
    (["trial", "--db", "x.duckdb", "--condition", "bed-tv", "--mode", "overt", "--seed", "1",
      "--trial-id", str(2**31)], "--trial-id: must be <= "),
    (["replay", "--db", "x.duckdb", "--trial", "-1", "--out", "t.gif"], "--trial: must be >= 0"),
])
def test_count_options_are_bounded(args, message, tmp_path):
    out = ["--out", str(tmp_path / "o")] if args[0] == "run-all" else []
    assert message in one_line_exit_2(*args, *out)
    assert not (tmp_path / "o").exists()


MAP_BOUNDS = [
    # (replace this, with this, expected message part)
    ("goal_radius = 0.7", "goal_radius = 1e308", "goal_radius: must be <= 10 m, got 1e+308"),
    ("goal_radius = 0.7", "goal_radius = inf", "goal_radius: expected a number, got inf"),
    ("goal_radius = 0.7", "goal_radius = nan", "goal_radius: expected a number, got nan"),
    ("[areas.bed]", "[areas.bed]\nradius = 11", "areas.bed.radius: must be <= 10 m"),
    ("heading_deg = 0", "heading_deg = 1e308", "areas.bed.heading_deg: must lie within -360 .. 360 degrees"),
    ("heading_deg = 0", "heading_deg = -361", "areas.bed.heading_deg: must lie within"),
    ("x = 2.5\ny = 3.0", "x = 1e308\ny = 3.0", "areas.bed.x: must lie within -1000 .. 1000 m"),
    ("x = 2.5\ny = 3.0", "x = 2.5\ny = -1e5", "areas.bed.y: must lie within"),
    ("points = [[5, 0], [5, 2.5]]", "points = [[5, 0], [5, 1e300]]", "walls[1].points[1]: must lie within"),
    ("rect = [0.2, 4.0, 2.0, 5.8]", "rect = [0.2, 4.0, 2.0, 1e9]", "furniture[0].rect: must lie within"),
    ("route = [[4.0, 3.0], [6.0, 3.0]]", "route = [[4.0, 3.0], [6.0, 1e12]]", "behaviors.ToTV.route[1]: must lie within"),
]


@pytest.mark.parametrize("old,new,message", MAP_BOUNDS, ids=[m[2][:40] for m in MAP_BOUNDS])
def test_every_map_number_is_finite_and_bounded(old, new, message):
    assert old in GOOD
    with pytest.raises(MapError) as exc:
        load_map_from_source(GOOD.replace(old, new, 1))
    assert message in str(exc.value) and str(exc.value).startswith("map.toml: ")


# ---------------------------------------------------------------- 3. no half-made run folder
def _write_map(tmp_path, old, new) -> Path:
    src = default_map_source()
    assert old in src
    p = tmp_path / "bad.toml"
    p.write_text(src.replace(old, new, 1))
    return p


@pytest.mark.parametrize("make_args,message", [
    (lambda t: ["--map", str(_write_map(t, 'start = "bed"', 'start = "bedd"'))], "bedd"),
    (lambda t: ["--map", str(_write_map(t, "goal_radius = 0.7", "goal_radius = 5"))], "overlaps"),
    (lambda t: ["--map", str(_write_map(t, "goal_radius = 0.7", "goal_radius = 1e308"))], "goal_radius"),
    (lambda t: ["--map", str(t / "missing.toml")], "missing.toml"),
    (lambda t: ["--profile", "fast"], "unknown profile"),
    (lambda t: ["--seed", str(2**63)], "--seed"),
])
def test_run_all_bad_input_creates_no_folder(tmp_path, make_args, message):
    out = tmp_path / "runs" / "new"
    assert message in one_line_exit_2("run-all", *make_args(tmp_path), "--out", str(out))
    assert not (tmp_path / "runs").exists()


def _pre_trial_leftover(out: Path, config_json: str) -> None:
    """What a run that stopped before its first trial leaves: meta and run_phases, no trials."""
    con = eventlog.open_log(out / "log.duckdb")
    with eventlog.transaction(con):
        eventlog.append(con, "meta", {"key": ["run_id", "config_json", "started_at"],
                                      "value": ["old", config_json, "2024-01-01T00:00:00"]})
        eventlog.append(con, "run_phases", {"run_id": ["old"], "phase": ["run"], "event": ["start"],
                                            "logged_at": [pd.Timestamp("2024-01-01")], "seconds": [None]})
    con.close()


@pytest.mark.slow
@pytest.mark.parametrize("resume", [[], ["--resume"]])
def test_a_run_that_failed_before_its_first_trial_is_taken_over(tmp_path, resume):
    out = tmp_path / "run"
    _pre_trial_leftover(out, '{"map_id": "of a bad map"}')
    proc = cli("run-all", "--profile", "quick", "--workers", "1", "--epochs", "1", "--max-steps", "20",
                   "--no-report", "--out", str(out), *resume)
    assert "done in" in proc.stdout
    con = duckdb.connect(str(out / "log.duckdb"), read_only=True)
    assert con.execute("SELECT count(*) FROM trials").fetchall()[0][0] == 18
    assert con.execute("SELECT count(*) FROM run_phases WHERE run_id = 'old'").fetchall()[0][0] == 0
    assert con.execute("SELECT count(*) FROM runs").fetchall()[0][0] == 1
    con.close()


# ---------------------------------------------------------------- 4. overlapping goal circles
TWO_GOALS = GOOD + """
[areas.sink]
label = 5
x = 8.0
y = 1.0

[behaviors.ToSink]
start = "bed"
goal = "sink"
route = [[4.0, 3.0], [6.0, 3.0]]
"""


@pytest.mark.parametrize("text,message", [
    (TWO_GOALS.replace("goal_radius = 0.7", "goal_radius = 1.2"),
     "areas.sink: goal circle (radius 1.2 m) overlaps the goal circle of 'tv' (radius 1.2 m); their centres are 2.00 m apart"),
    (TWO_GOALS.replace("[areas.sink]", "[areas.sink]\nradius = 1.4"), "areas.sink: goal circle (radius 1.4 m) overlaps"),
    (GOOD.replace("[areas.tv]", "[areas.tv]\nradius = 5.6"),
     "areas.bed: start pose (2.5, 3) lies inside the goal circle of 'tv' (5.50 m from its centre, radius 5.6 m)"),
])
def test_goal_circles_must_not_overlap_nor_hold_a_start(text, message):
    with pytest.raises(MapError) as exc:
        load_map_from_source(text)
    assert message in str(exc.value)


def test_apart_goal_circles_are_accepted():
    plan = load_map_from_source(TWO_GOALS.replace("goal_radius = 0.7", "goal_radius = 0.99"))
    assert set(plan.goal_areas) == {"tv", "sink"}


# ---------------------------------------------------------------- 5. no orphaned processes
def _descendants(pid: int) -> set[int]:
    children: dict[int, list[int]] = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                ppid = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            children.setdefault(ppid, []).append(int(d.name))
    out, todo = set(), [pid]
    while todo:
        for c in children.get(todo.pop(), []):
            out.add(c)
            todo.append(c)
    return out


def _cmdline(pid: int) -> bytes:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return b""


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state not in ("Z", "X")


def _wait_until_working(proc, command: str, out: Path) -> None:
    """Until the run is past starting its workers: run-all has written a trial (its -v line), a
    sweep point has started its run (its run.txt has a line)."""
    if command == "run-all":
        for line in proc.stdout:
            if line.startswith("trial "):
                return
        raise AssertionError(f"run-all ended before its first trial: {proc.stderr.read()}")
    while not any(f.stat().st_size for f in out.glob("points/*/run.txt")):
        assert proc.poll() is None, proc.stderr.read()
        time.sleep(0.1)


def _wait_for_exit(pids, timeout: float) -> list[int]:
    """Wait on each process's exit (pidfd; a poll of /proc where there is none); the ones still alive."""
    import select

    left = []
    for p in pids:
        try:
            fd = os.pidfd_open(p)
        except (OSError, AttributeError):
            fd = None
        if fd is not None:
            try:
                if not select.select([fd], [], [], timeout)[0] and _alive(p):
                    left.append(p)
            finally:
                os.close(fd)
        elif _alive(p):
            left.append(p)
    return left


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc")
@pytest.mark.parametrize("sig,codes", [
    (signal.SIGKILL, {-signal.SIGKILL}),
    (signal.SIGTERM, {143}),
    (signal.SIGINT, {130}),
])
@pytest.mark.parametrize("command", ["run-all", "sweep"])
def test_no_worker_outlives_its_run(tmp_path, sig, codes, command, prepared):
    env = {**os.environ, "PSL_REPRO_NO_PROGRESS": "1"}
    if command == "run-all":  # a prepared folder: run-all takes it over and starts its pool at once
        copy_run(prepared(profile="quick", epochs=1, repetitions=1), tmp_path / "r")
    args = (["run-all", "--profile", "quick", "--workers", "2", "--epochs", "1", "--repetitions", "1",
             "--max-steps", "1000", "-v"] if command == "run-all" else
            ["sweep", "--grid", str(ROOT / "docs" / "sweeps" / "quick.toml"), "--workers", "2"])
    proc = subprocess.Popen([sys.executable, "-m", "psl_repro", *args, "--out", str(tmp_path / "r")],
                            cwd=ROOT, stdout=subprocess.PIPE if command == "run-all" else subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, env=env, preexec_fn=default_signals)
    try:
        workers: set[int] = set()
        while len(workers) < 2:  # the pool has started
            assert proc.poll() is None, proc.stderr.read()
            workers = {p for p in _descendants(proc.pid) if b"spawn_main" in _cmdline(p)}
            time.sleep(0.1)
        # at once, while the pool may still be starting its workers: the hostile moment (issue 19)
        family = _descendants(proc.pid)
        proc.send_signal(sig)
        err = proc.communicate(timeout=900)[1]  # waits on the process; the timeout only guards a hang
        assert proc.returncode in codes, err
        if sig != signal.SIGKILL:
            assert "Traceback" not in err and err.strip().splitlines()[-1] in ("interrupted", "terminated"), err
        gone_by = time.time() + 5.0
        while any(_alive(p) for p in family) and time.time() < gone_by:
            time.sleep(0.1)
        assert not [p for p in family if _alive(p)], "processes outlived their run by more than 5 s"
    finally:
        if proc.poll() is None:
            proc.kill()


# ---------------------------------------------------------------- 6. one line instead of a traceback
def _import_only_log(tmp_path: Path) -> Path:
    log = tmp_path / "imp" / "log.duckdb"
    eventlog.open_log(log).close()
    return log


@pytest.fixture()
def a_file(tmp_path) -> Path:
    f = tmp_path / "file.txt"
    f.write_text("keep me")
    return f


OUT_CASES = [
    (lambda t, f: ["demonstrate", "--out", str(f)], "exists and is not a folder"),
    (lambda t, f: ["demonstrate", "--out", str(f / "sub")], "is a file, not a folder"),
    (lambda t, f: ["import-demos", str(t / "demos.csv"), "--out", str(f)], "exists and is not a folder"),
    (lambda t, f: ["run-all", "--out", str(f)], "exists and is not a folder"),
    (lambda t, f: ["run-all", "--out", str(f / "x" / "y")], "is a file, not a folder"),
    (lambda t, f: ["figures", "--db", str(_import_only_log(t)), "--out", str(f)], "exists and is not a folder"),
    (lambda t, f: ["figures", "--db", str(_import_only_log(t)), "--out", str(f / "figs")], "is a file"),
    (lambda t, f: ["figures", "--db", str(_import_only_log(t)), "--out", str(t / "figs")], "holds no trials"),
    (lambda t, f: ["replay", "--db", str(_import_only_log(t)), "--trial", "0", "--gif", str(f / "a.gif")], "is a file"),
    (lambda t, f: ["replay", "--db", str(_import_only_log(t)), "--trial", "0", "--out", str(f)], "is not a folder"),
    (lambda t, f: ["train", "--db", str(_import_only_log(t)), "--model-file", str(f)], "exists; choose a new file"),
    (lambda t, f: ["train", "--db", str(_import_only_log(t)), "--out", str(f)], "is not a folder"),
    (lambda t, f: ["trial", "--db", str(_import_only_log(t)), "--condition", "bed-tv", "--mode", "overt",
                   "--seed", "1", "--out", str(f)], "is not a folder"),
]


@pytest.mark.parametrize("make_args,message", OUT_CASES, ids=[f"case{i}" for i in range(len(OUT_CASES))])
def test_bad_out_is_one_line_before_any_work(tmp_path, a_file, make_args, message, monkeypatch):
    from psl_repro.demos import importer, record

    def no_work(*args, **kwargs):
        raise AssertionError("recorded or imported demonstrations before checking --out")

    monkeypatch.setattr(record, "record_demonstrations", no_work)
    monkeypatch.setattr(importer, "import_demos", no_work)
    (tmp_path / "demos.csv").write_text("not read before --out is checked")
    assert message in one_line_exit_2(*make_args(tmp_path, a_file))
    assert a_file.read_text() == "keep me"


@pytest.mark.parametrize("command", [
    lambda log: ["query", "--db", str(log), "SELECT 1"],
    lambda log: ["train", "--db", str(log), "--model-file", str(log.parent / "m.npz")],
    lambda log: ["run-all", "--resume", "--out", str(log.parent)],
])
def test_a_locked_log_is_reported_as_locked(tiny_log, command):
    holder = subprocess.Popen([sys.executable, "-c", "import duckdb, sys, time; c = duckdb.connect(sys.argv[1]); "
                               "print('ok', flush=True); time.sleep(60)", str(tiny_log)],
                              stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "ok"
        line = one_line_exit_2(*command(tiny_log))
        assert f"{tiny_log}: locked by another process (PID {holder.pid})" in line
    finally:
        holder.kill()
        holder.wait()


@pytest.mark.skipif(IS_ROOT, reason="root may write a read-only file")
def test_an_unwritable_log_is_reported_as_not_writable(tiny_log):
    tiny_log.chmod(0o444)
    assert "not writable" in one_line_exit_2("train", "--db", str(tiny_log), "--model-file", str(tiny_log.parent / "m.npz"))


@pytest.mark.parametrize("args", [
    ["query", "--db", "{log}", "--csv", "SELECT * FROM range(200000)"],
    ["query", "--db", "{log}", "SELECT * FROM range(200000)"],
])
def test_a_closed_pipe_is_no_traceback(tiny_log, args):
    cmd = [sys.executable, "-m", "psl_repro", *(a.format(log=tiny_log) for a in args)]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.readline()
    proc.stdout.close()  # like `| head -1`
    err = proc.stderr.read().decode()
    proc.wait(timeout=60)
    assert "Traceback" not in err and proc.returncode == 128 + signal.SIGPIPE, err


# ---------------------------------------------------------------- 7. plain values in messages
@pytest.mark.parametrize("value,shown", [
    (np.float64("nan"), "nan"), (np.float32(1.5), "1.5"), (np.int64(7), "7"), (np.bool_(True), "True"),
    (float("inf"), "inf"), ("fast", "'fast'"), (3, "3"),
])
def test_plain_shows_numpy_scalars_as_plain_values(value, shown):
    assert plain(value) == shown


IMPORT_CASES = [
    # 7: plain values
    (lambda df: df.assign(u_lin=df.u_lin.where(df.index != 2, np.nan)), "row 3: column 'u_lin': expected a finite number, got nan"),
    (lambda df: df.assign(t=df.t.where(df.index != 4, np.inf)), "column 't': expected a finite number, got inf"),
    (lambda df: df.assign(t=df.t.where(df.index != 9, 0.0)), "(step 9: 0.0 after "),
    (lambda df: df.assign(demo_id=1.5), "column 'demo_id': expected an integer in 0 .. 2147483647, got 1.5"),
    # 8: bounded by the robot's limits and plausible ranges
    (lambda df: df.assign(u_lin=df.u_lin.where(df.index != 1, 1e300)),
     "row 2: column 'u_lin': must lie within -1 .. 1 (m/s, the robot's speed limit), got 1e+300"),
    (lambda df: df.assign(u_ang=df.u_ang.where(df.index != 1, -1.6)), "column 'u_ang': must lie within -1.5 .. 1.5"),
    (lambda df: df.assign(laser_4=df.laser_4.where(df.index != 1, 1e6)), "column 'laser_4': must lie within 0 .. 100"),
    (lambda df: df.assign(laser_3=df.laser_3.where(df.index != 2, -1.0)), "column 'laser_3': a range cannot be negative, got -1.0"),
    (lambda df: df.assign(x=df.x.where(df.index != 1, 1e9)), "column 'x': must lie within -1000 .. 1000"),
    (lambda df: df.assign(theta=df.theta.where(df.index != 1, 1e9)), "column 'theta': must lie within -100 .. 100"),
    (lambda df: df.assign(step=df.step + 2**40), "column 'step': expected an integer in 0 .. "),
]


@pytest.mark.parametrize("edit,message", IMPORT_CASES, ids=[c[1][:40] for c in IMPORT_CASES])
def test_import_messages_are_plain_and_values_bounded(default_plan, default_demos, tmp_path, edit, message):
    from psl_repro.demos.importer import import_demos

    with pytest.raises(DemoError) as exc:
        import_demos(_bad_csv(tmp_path, default_demos, edit), default_plan)
    text = str(exc.value)
    assert message in text and "np." not in text and "\n" not in text


def test_commands_at_the_limits_are_accepted(default_plan, default_demos, tmp_path):
    from psl_repro.demos.importer import import_demos
    from psl_repro.world.kinematics import V_MAX, W_MAX

    path = _bad_csv(tmp_path, default_demos, lambda df: df.assign(u_lin=V_MAX, u_ang=-W_MAX))
    assert len(import_demos(path, default_plan)) == 1


# ---------------------------------------------------------------- 9. small things a new user hit
def test_every_command_has_a_description_line():
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    for name, p in sub.choices.items():
        assert p.description and p.description[0].isupper() and p.description.endswith("."), name


@pytest.mark.parametrize("value,verdict", [(189.0, "ok"), (200.0, "ok"), (206.0, "MISSED")])
def test_a_missed_bench_target_says_so(value, verdict):
    from psl_repro.benches import target

    assert target(value, 200.0) == f"target <= 200 µs: {verdict}"


@pytest.mark.parametrize("argv,quick", [([], True), (["--quick"], True), (["--full"], False)])
def test_bench_is_quick_unless_full(argv, quick, monkeypatch):
    import psl_repro.benches as benches

    seen = {}
    monkeypatch.setattr(benches, "main", lambda names, seed, quick, learner="psl", profile=False, enforce=False:
                        seen.update(quick=quick) or 0)
    args = build_parser().parse_args(["bench", *argv])
    assert args.func(args) == 0 and seen["quick"] is quick


def test_figures_help_says_where_report_puts_the_pngs():
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    text = " ".join(sub.choices["figures"].format_help().split())
    assert "DIR/figures" in text and "report.md" in text


@pytest.mark.parametrize("reached,time_s,expected", [
    (None, None, "(reached no goal; "),
    ("kitchen", 21.349, "(reached kitchen at 21.35 s; "),
])
def test_trial_outcome_line(reached, time_s, expected):
    from psl_repro.single import outcome_line

    row = {"condition": "bed-kitchen", "mode": "overt", "outcome": "failed" if reached is None else "correct",
           "reached_goal": reached, "goal_time_s": time_s, "n_steps": 10, "end_reason": "step_limit",
           "sensory_goal": None, "wall_seconds": 0.5}
    line = outcome_line(row, 3)
    assert expected in line and " at -" not in line
