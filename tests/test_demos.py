"""The simulated teleoperator, recording and verification, the log, determinism, import, CLI."""

import math
import subprocess
import sys
from pathlib import Path

import duckdb
import numpy as np
import pandas as pd
import pytest

from psl_repro.cli import main
from psl_repro.demos.importer import export_demos, import_demos
from psl_repro.demos.record import (DURATION_RANGE, behavior_overlaps, demo_seed, demo_training_set,
                                    load_demos, record_demonstration, record_demonstrations, write_demos)
from psl_repro.errors import DemoError
from psl_repro.eventlog import open_log
from psl_repro.events import LASER, U_ANG, U_LIN
from psl_repro.world.kinematics import DT, integrate_commands
from psl_repro.world.laser import Laser
from tests.world_helpers import arrays_equal, bad_csv as _bad_csv, room_plan

ROOT = Path(__file__).resolve().parents[1]


def test_all_twelve_default_demonstrations_verify(default_plan, default_demos):
    demos = default_demos
    assert [d.demo_id for d in demos] == list(range(1, 13))
    assert [d.behavior for d in demos] == ["ToKitchen"] * 4 + ["ToTV"] * 4 + ["GoOut"] * 4
    assert len({d.seed for d in demos}) == 12
    lo, hi = DURATION_RANGE
    for d in demos:
        b = default_plan.behavior(d.behavior)
        assert d.verified and d.collisions == 0
        assert lo <= d.duration_s <= hi
        gx, gy, gr = default_plan.goal_circle(b.goal)
        assert math.hypot(d.x[-1] - gx, d.y[-1] - gy) <= gr
        sx, sy, sth = default_plan.area_pose(b.start)
        assert abs(d.x[0] - sx) <= 0.15 and abs(d.y[0] - sy) <= 0.15
        assert abs(d.theta[0] - sth) <= math.radians(10)
        tail = slice(-int(0.9 / DT), None)  # stands still for about a second at the end
        assert np.ptp(d.x[tail]) < 0.01 and np.ptp(d.y[tail]) < 0.01
        assert d.u_lin[-1] == 0.0 and d.u_ang[-1] == 0.0
        assert default_plan.clearance(d.path).min() > 0.3  # never touched anything


def test_each_pair_of_behaviours_overlaps_by_at_least_2m(default_demos):
    overlaps = behavior_overlaps(default_demos)
    assert set(overlaps) == {("ToKitchen", "ToTV"), ("ToKitchen", "GoOut"), ("ToTV", "GoOut")}
    for pair, (smallest, _median) in overlaps.items():
        assert smallest >= 2.0, pair


def test_demonstrations_look_human(default_demos):
    by = {}
    for d in default_demos:
        by.setdefault(d.behavior, []).append(d)
    for name, ds in by.items():
        cruise = [np.percentile(d.u_lin, 90) for d in ds]
        assert np.ptp(cruise) > 0.03, name  # cruise speed differs between demonstrations
        for d in ds:
            assert np.abs(np.diff(d.u_lin)).max() < 0.35  # a lagged stick, no bang-bang jumps
            assert 0.0 < np.std(np.diff(d.u_ang)) < 0.2  # small stick noise
            assert d.u_lin.max() <= 1.0 and np.abs(d.u_ang).max() <= 1.5
        paths_differ = np.hypot(ds[0].x[:200] - ds[1].x[:200], ds[0].y[:200] - ds[1].y[:200]).max()
        assert paths_differ > 0.05, name


def test_logging_convention_pose_and_scan_at_t_command_issued_at_t(default_plan, default_demos):
    d = default_demos[5]
    assert np.array_equal(d.step, np.arange(d.n_steps))
    assert np.allclose(d.t, d.step * DT)
    # no contacts, so the poses are the kinematics of the logged commands: row t+1 = row t + u_t
    poses = integrate_commands((d.x[0], d.y[0], d.theta[0]), d.u_lin[:-1], d.u_ang[:-1])
    assert np.allclose(poses, np.column_stack([d.x, d.y, d.theta]), rtol=0, atol=1e-9)
    exact = Laser.for_plan(default_plan, noise_sigma=0.0)
    for t in (0, 100, d.n_steps - 1):
        _, sectors = exact.scan((d.x[t], d.y[t], d.theta[t]), np.random.default_rng(0))
        assert np.abs(d.laser[t] - sectors).max() < 0.02  # the scan of row t is taken at pose t


def test_training_pairs_follow_the_event_layout(default_demos):
    pairs = demo_training_set(default_demos)
    assert [c for c, _ in pairs] == [d.context for d in default_demos]
    d, (_ctx, ev) = default_demos[0], pairs[0]
    assert ev.shape == (d.n_steps, 22)
    assert np.all(ev[0, [U_ANG, U_LIN]] == 0.0)
    assert ev[1, U_LIN] == d.u_lin[0] and ev[1, U_ANG] == d.u_ang[0]
    assert np.array_equal(ev[:, LASER], d.laser)


def test_a_demonstration_depends_on_its_identity_not_on_recording_order(default_plan, default_demos):
    alone = record_demonstration(default_plan, "GoOut", 2, seed=0)
    same = default_demos[10]
    assert alone.demo_id == same.demo_id == 11 and alone.seed == same.seed == demo_seed(0, "GoOut", 2)
    assert arrays_equal(alone.x, same.x) and arrays_equal(alone.laser, same.laser)
    other = record_demonstration(default_plan, "GoOut", 2, seed=1)
    assert other.seed != same.seed and not np.array_equal(other.x[:50], same.x[:50])


def _log_rows(path):
    con = open_log(path, read_only=True)
    try:
        con.execute("SELECT 1").fetchall()  # finish any pending result before sql()
        return (con.sql("SELECT * FROM demos ORDER BY demo_id").to_arrow_table(),
                con.sql("SELECT * FROM demo_events ORDER BY demo_id, step").to_arrow_table(),
                con.sql("SELECT * FROM maps").to_arrow_table())
    finally:
        con.close()


def test_same_seed_gives_byte_identical_demonstrations_in_the_log(default_plan, default_demos, tmp_path):
    again = record_demonstrations(default_plan, seed=0)
    for name, demos in (("a", default_demos), ("b", again)):
        con = open_log(tmp_path / name / "log.duckdb")
        write_demos(con, default_plan, demos)
        con.close()
    a, b = _log_rows(tmp_path / "a" / "log.duckdb"), _log_rows(tmp_path / "b" / "log.duckdb")
    for ta, tb in zip(a, b):
        assert ta.num_rows > 0 and ta.equals(tb)
    events = a[1]
    assert events.num_rows == sum(d.n_steps for d in default_demos)
    for col in ("x", "u_lin", "laser"):
        assert events.column(col).combine_chunks().to_string() == b[1].column(col).combine_chunks().to_string()


def test_log_round_trip_and_one_transaction(default_plan, default_demos, tmp_path):
    con = open_log(tmp_path / "log.duckdb")
    write_demos(con, default_plan, default_demos)
    back = load_demos(con)
    assert [d.demo_id for d in back] == [d.demo_id for d in default_demos]
    for a, b in zip(back, default_demos):
        assert (a.behavior, a.context, a.seed, a.verified, a.origin, a.map_id) == \
               (b.behavior, b.context, b.seed, True, "simulated", default_plan.map_id)
        for col in ("step", "t", "x", "y", "theta", "u_lin", "u_ang", "laser"):
            assert np.array_equal(getattr(a, col), getattr(b, col)), col
    rows = con.execute("SELECT count(*) FROM demo_events").fetchall()[0][0]
    with pytest.raises(duckdb.ConstraintException):  # same ids again: the primary key refuses, nothing is half-written
        write_demos(con, default_plan, default_demos[:2])
    assert con.execute("SELECT count(*) FROM demo_events").fetchall()[0][0] == rows
    assert con.execute("SELECT count(*) FROM maps").fetchall()[0][0] == 1
    con.close()


SHORT_ROUTE = """
[[walls]]
points = [[-5, -5], [5, -5], [5, 5], [-5, 5]]
closed = true
[areas.a]
x = 0
y = 0
[areas.b]
x = 2
y = 0
[behaviors.Hop]
start = "a"
goal = "b"
"""


def test_a_failing_demonstration_is_an_error_naming_it():
    from psl_repro.world.floorplan import load_map_from_source

    plan = load_map_from_source(SHORT_ROUTE, "short.toml")
    with pytest.raises(DemoError, match=r"demonstration 1 \(Hop, repetition 0, seed \d+\) failed verification: "
                                        r"lasted [\d.]+ s, outside 15-35 s"):
        record_demonstrations(plan, seed=0)
    d = record_demonstration(plan, "Hop", 0, seed=0, check=False)
    assert d.verified is False


def test_import_round_trip_csv_and_parquet(default_plan, default_demos, tmp_path):
    demos = default_demos[:3:2]
    for suffix in (".csv", ".parquet"):
        path = export_demos(demos, tmp_path / f"demos{suffix}")
        got = import_demos(path, default_plan)
        assert [d.demo_id for d in got] == [d.demo_id for d in demos]
        for a, b in zip(got, demos):
            assert a.origin == "imported" and a.verified is None and a.seed is None
            assert a.context == b.context and a.map_id == default_plan.map_id
            for col in ("step", "u_lin", "u_ang", "laser", "x"):
                assert np.allclose(getattr(a, col), getattr(b, col), rtol=0, atol=1e-12), col


def test_import_without_poses_and_in_any_row_order(default_demos, tmp_path):
    df = pd.read_csv(export_demos(default_demos[:2], tmp_path / "d.csv"))
    df = df.drop(columns=["x", "y", "theta"]).sample(frac=1.0, random_state=0)
    df["context"] = "Fetch"
    df.to_csv(tmp_path / "robot.csv", index=False)
    got = import_demos(tmp_path / "robot.csv")
    assert [d.demo_id for d in got] == [1, 2] and got[0].context == "Fetch"
    assert np.isnan(got[0].x).all() and np.array_equal(got[0].u_lin, default_demos[0].u_lin)


@pytest.mark.parametrize("edit,message", [
    (lambda df: df.drop(columns=["laser_7"]), "missing column(s) laser_7"),
    (lambda df: df.assign(speed=1.0), "unexpected column 'speed'"),
    (lambda df: df.assign(u_lin=df.u_lin.astype(object).where(df.index != 4, "fast")),
     "row 5: column 'u_lin': expected a finite number, got 'fast'"),
    (lambda df: df.assign(laser_3=df.laser_3.where(df.index != 2, -1.0)), "row 3: column 'laser_3': a range cannot"),
    (lambda df: df[df.step != 7], "column 'step' must run 0, 1, 2"),
    (lambda df: df.assign(t=df.t.where(df.index != 9, 0.0)), "column 't' must increase"),
    (lambda df: df.assign(behavior=df.behavior.where(df.index != 3, "ToTV")), "'behavior' changes"),
    (lambda df: df.assign(demo_id=1.5), "column 'demo_id': expected an integer"),
    (lambda df: df.assign(behavior="Dance"), "behavior 'Dance' is not in map 'apartment'"),
    (lambda df: df.iloc[:0], "no rows"),
])
def test_import_errors_are_precise(default_plan, default_demos, tmp_path, edit, message):
    path = _bad_csv(tmp_path, default_demos, edit)
    with pytest.raises(DemoError) as exc:
        import_demos(path, default_plan)
    assert message in str(exc.value) and "\n" not in str(exc.value)


def test_import_refuses_unknown_files(tmp_path):
    with pytest.raises(DemoError, match="no such file"):
        import_demos(tmp_path / "none.csv")
    (tmp_path / "x.json").write_text("{}")
    with pytest.raises(DemoError, match="unknown file type '.json'"):
        import_demos(tmp_path / "x.json")


@pytest.mark.slow
def test_demonstrate_command_records_draws_and_then_refuses(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["demonstrate", "--out", str(out), "--seed", "0", "--verify-runs", "1"]) == 0
    printed = capsys.readouterr().out
    assert "recorded 12 verified demonstrations" in printed and "shared stretch ToKitchen/ToTV" in printed
    assert "spread of GoOut's demonstrations across the route" in printed
    assert "demonstration check (paper, Section 5" in printed and "ToKitchen" in printed.split("demonstration check")[1]
    png = out / "figures" / "fig04_environment.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000
    con = open_log(out / "log.duckdb", read_only=True)
    assert con.execute("SELECT count(*), bool_and(verified) FROM demos").fetchall()[0] == (12, True)
    assert con.execute("SELECT count(*), sum(runs) FROM demo_verifications").fetchall()[0] == (3, 3)
    con.close()
    before = (out / "log.duckdb").read_bytes()
    assert main(["demonstrate", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "already holds 12 demonstrations" in err and "\n" not in err
    assert (out / "log.duckdb").read_bytes() == before


def test_demonstrate_refuses_bad_input_and_writes_nothing(tmp_path, capsys):
    bad = tmp_path / "map.toml"
    bad.write_text((ROOT / "psl_repro" / "data" / "apartment.toml").read_text()
                   .replace('start = "bed"', 'start = "bedd"'))
    out = tmp_path / "run"
    assert main(["demonstrate", "--out", str(out), "--map", str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"error: {bad}: behaviors.ToTV.start: unknown area 'bedd' (known: storage, kitchen, bed, tv, " \
                  "bathroom, elevator)"
    assert main(["demonstrate", "--out", str(out), "--seed", "-1"]) == 2
    assert "--seed: must be >= 0" in capsys.readouterr().err
    assert main(["demonstrate", "--out", str(out), "--map", str(tmp_path / "none.toml")]) == 2
    assert "no such map file" in capsys.readouterr().err
    assert not out.exists()


def test_import_demos_command_and_figure_script(default_plan, default_demos, tmp_path, capsys):
    src = export_demos(default_demos, tmp_path / "demos.parquet")
    out = tmp_path / "imported"
    assert main(["import-demos", str(src), "--out", str(out), "--map", str(ROOT / "psl_repro/data/apartment.toml")]) == 0
    assert "imported 12 demonstrations" in capsys.readouterr().out
    con = open_log(out / "log.duckdb", read_only=True)
    assert con.execute("SELECT DISTINCT origin FROM demos").fetchall() == [("imported",)]
    con.close()
    # the figure script runs on its own and reads only the log
    figs = tmp_path / "figs"
    res = subprocess.run([sys.executable, str(ROOT / "paper_figures" / "fig04_environment.py"),
                          "--db", str(out / "log.duckdb"), "--out", str(figs)],
                         capture_output=True, text=True, cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert (figs / "fig04_environment.png").stat().st_size > 20_000
    assert main(["import-demos", str(src), "--out", str(out)]) == 2
    assert "already holds 12 demonstrations" in capsys.readouterr().err
