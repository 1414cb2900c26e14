"""Test-trial perturbations (psl_repro/trials/perturb.py, docs/perturbations.md): off changes
nothing, on changes what it should and nothing else, the draws are paired, bad input is exit 2."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import cli
from psl_repro.errors import UsageError
from psl_repro.trials import perturb
from psl_repro.trials.conditions import TrialSpec, get_condition
from psl_repro.trials.runner import TrialSettings, run_trial, start_pose
from psl_repro.world.floorplan import load_map
from psl_repro.world.robot import World

ROOT = Path(__file__).resolve().parents[1]
MOVABLE = ROOT / "psl_repro" / "data" / "apartment-movable.toml"


@pytest.fixture(scope="module")
def ctx(quick_log):
    from psl_repro.single import context_from_log

    return context_from_log(quick_log, TrialSettings(max_steps=150))


def _run(ctx, mode="overt", cond="storage-kitchen", seed=123, plan=None, **settings):
    c = dataclasses.replace(ctx, settings=dataclasses.replace(ctx.settings, **settings), plan=plan or ctx.plan)
    return run_trial(TrialSpec(0, get_condition(c.plan, cond), mode, 0, seed=seed), c)


def _same(a, b, skip=()):
    """Rows (but wall time) and event columns equal."""
    ra = {k: v for k, v in a.row.items() if k != "wall_seconds"}
    rb = {k: v for k, v in b.row.items() if k != "wall_seconds"}
    assert ra == rb
    for k in a.events:
        if k not in skip:
            np.testing.assert_array_equal(np.ma.getdata(a.events[k]), np.ma.getdata(b.events[k]), err_msg=k)


# ---------------------------------------------------------------- off: nothing changes
@pytest.mark.parametrize("mode", ["overt", "covert"])
def test_perturbations_off_give_the_same_trial(ctx, mode):
    base = _run(ctx, mode)
    off = _run(ctx, mode, laser_dropout=0.0, drive_bias=0.0, drive_noise=0.0, move_obstacles=0.0,
               moved_obstacles="boxes", plan=load_map(MOVABLE))
    _same(base, off)
    for k in base.signals:
        np.testing.assert_array_equal(base.signals[k], off.signals[k])


def test_the_quick_run_is_the_one_before_the_perturbations(quick_log):
    """Pinned from `run-all --profile quick` at seed 0: every perturbation off, the trials and
    their events are the same. First pinned at 91bf742 (before the perturbations), pinned again
    when the profile took the authors' parent choice (parent_choice = last, docs/psl.md row 14)."""
    import duckdb

    con = duckdb.connect(str(quick_log), read_only=True)
    try:
        steps = con.execute("SELECT list(n_steps ORDER BY trial_id) FROM trials").fetchone()[0]
        n, x, y, th, laser = con.execute("SELECT count(*), sum(x), sum(y), sum(theta), sum(list_sum(laser)) "
                                         "FROM trial_events").fetchone()
    finally:
        con.close()
    assert steps == [343, 519, 523, 494, 1000, 574, 354, 535, 546, 1000, 828, 825, 418, 1000, 1000, 1000, 973, 1000]
    assert n == 12932
    assert (x, y, th) == pytest.approx((4403.193887186189, 35663.74670845344, -1314.783184407928), abs=1e-6)
    assert laser == pytest.approx(630334.8797518313, abs=1e-3)


def test_world_without_dropout_masks_is_todays_world():
    plan = load_map()
    a, b = World(plan), World(plan)
    ya = a.reset((0.0, 1.5, 0.0), np.random.default_rng(4))
    yb = b.reset((0.0, 1.5, 0.0), np.random.default_rng(4), None)
    np.testing.assert_array_equal(ya, yb)
    for _ in range(5):
        np.testing.assert_array_equal(a.step((0.4, 0.2)).obs, b.step((0.4, 0.2)).obs)


def test_the_check_runs_unperturbed():
    s = TrialSettings(laser_noise=0.05, laser_dropout=0.2, drive_bias=0.1, drive_noise=0.1, move_obstacles=0.5,
                      start_jitter_xy=0.5, start_jitter_theta=0.5, moved_obstacles="boxes", max_steps=77)
    u = perturb.unperturbed(s)
    assert u == TrialSettings(max_steps=77)


# ---------------------------------------------------------------- on: what it should, and nothing else
def test_dropout_changes_only_the_dropped_sectors_of_the_scan(ctx):
    base, drop = _run(ctx, "covert"), _run(ctx, "covert", laser_dropout=0.3)
    # covert: the first scan is the only one read from the world
    la, lb = base.events["laser"][0], drop.events["laser"][0]
    mask = perturb.dropout_masks(123, 0.3, 1)[0]
    assert mask.any() and not mask.all()
    np.testing.assert_array_equal(lb[mask], np.float32(World(ctx.plan).laser.max_range))
    np.testing.assert_array_equal(la[~mask], lb[~mask])
    assert (base.row["start_x"], base.row["start_theta"]) == (drop.row["start_x"], drop.row["start_theta"])


def test_dropout_in_an_overt_trial_changes_scans_not_the_start(ctx):
    base, drop = _run(ctx), _run(ctx, laser_dropout=0.5)
    assert not np.array_equal(base.events["laser"][0], drop.events["laser"][0])
    assert [base.row[k] for k in ("start_x", "start_y", "start_theta")] == \
           [drop.row[k] for k in ("start_x", "start_y", "start_theta")]


def test_drive_bias_and_noise_change_poses_not_the_start_or_the_first_scan(ctx):
    base = _run(ctx)
    for kw in ({"drive_bias": 0.1}, {"drive_noise": 0.2}):
        p = _run(ctx, **kw)
        assert [base.row[k] for k in ("start_x", "start_y", "start_theta")] == \
               [p.row[k] for k in ("start_x", "start_y", "start_theta")]
        np.testing.assert_array_equal(base.events["laser"][0], p.events["laser"][0])
        n = min(len(base.events["x"]), len(p.events["x"]))
        assert not np.allclose(base.events["x"][:n], p.events["x"][:n]), kw
        # the logged command is the learner's; the first one is the same
        assert base.events["u_lin"][0] == p.events["u_lin"][0]


def test_drive_does_not_touch_a_covert_trial(ctx):
    _same(_run(ctx, "covert"), _run(ctx, "covert", drive_bias=0.2, drive_noise=0.3))


def test_drive_hand_computed():
    d = perturb.Drive(7, 0.1, 0.0, 3)
    side = 1.0 if perturb.perturbation_rng(7, "drive").random() < 0.5 else -1.0
    v, w = d(0, 0.5, 0.0)  # straight on: v_r = 0.5 (1 + 0.1 s), v_l = 0.5 (1 - 0.1 s)
    assert v == pytest.approx(0.5) and w == pytest.approx(side * 2 * 0.05 / perturb.WHEEL_BASE)
    assert perturb.Drive(7, 0.0, 0.0, 3)(1, 0.3, 0.2) == (0.3, 0.2)


def test_moved_furniture_changes_the_world_not_the_start(ctx):
    plan = load_map(MOVABLE)
    base = _run(ctx, plan=plan)
    moved = _run(ctx, plan=plan, move_obstacles=1.0)
    assert [base.row[k] for k in ("start_x", "start_y", "start_theta")] == \
           [moved.row[k] for k in ("start_x", "start_y", "start_theta")]
    assert not np.array_equal(base.events["laser"][0], moved.events["laser"][0])  # the boxes by the storage start
    q = perturb.moved_plan(plan, 123, TrialSettings(move_obstacles=1.0))
    changed = {o for o, a, b in zip(plan.segment_owner, plan.segments, q.segments) if not np.array_equal(a, b)}
    assert changed and changed <= {f"furniture {n!r}" for n in plan.movable}
    assert [a.pose for a in q.areas.values()] == [a.pose for a in plan.areas.values()]
    only = perturb.moved_plan(plan, 123, TrialSettings(move_obstacles=1.0, moved_obstacles="boxes"))
    changed = {o for o, a, b in zip(plan.segment_owner, plan.segments, only.segments) if not np.array_equal(a, b)}
    assert changed == {"furniture 'boxes'"}


def test_moved_furniture_keeps_clear_of_areas_and_starts():
    plan = load_map(MOVABLE)
    pts = np.array([[a.x, a.y] for a in plan.areas.values()])
    for seed in range(30):
        q = perturb.moved_plan(plan, seed, TrialSettings(move_obstacles=2.0))
        assert q.clearance(pts).min() >= perturb.AREA_CLEARANCE - 1e-9
        assert not q.inside_furniture(pts).any()


def test_movable_map_is_the_apartment_plus_its_movable_list():
    a = (ROOT / "psl_repro" / "data" / "apartment.toml").read_text(encoding="utf-8")
    lines = [line for line in MOVABLE.read_text(encoding="utf-8").split("\n")[4:] if not line.startswith("movable = ")]
    assert "\n".join(lines).replace('name = "apartment-movable"', 'name = "apartment"', 1) == a


def test_start_jitter_levels_scale_the_same_draws():
    plan = load_map()
    base = plan.area_pose("bed")
    poses = [start_pose(plan, "bed", np.random.default_rng(9), TrialSettings(start_jitter_xy=a, start_jitter_theta=t))
             for a, t in ((0.15, math.radians(10)), (0.3, math.radians(20)), (0.6, math.radians(40)))]
    d = np.array(poses) - np.array(base)
    np.testing.assert_allclose(d[1], 2 * d[0], atol=1e-12)
    np.testing.assert_allclose(d[2], 4 * d[0], atol=1e-12)


def test_laser_noise_levels_scale_the_same_draws():
    plan = load_map()
    clean = World(plan, laser_noise=0.0).laser.ranges((0.0, 1.5, 0.0))
    hit = clean < World(plan).laser.max_range
    noise = [World(plan, laser_noise=s).laser.scan((0.0, 1.5, 0.0), np.random.default_rng(3))[0] - clean
             for s in (0.01, 0.03)]
    np.testing.assert_allclose(noise[1][hit], 3 * noise[0][hit], atol=1e-9)


def test_draws_are_paired_across_levels():
    a, b = perturb.dropout_masks(11, 0.1, 50), perturb.dropout_masks(11, 0.3, 50)
    assert (a <= b).all() and b.sum() > a.sum()  # nested: every sector dropped at 0.1 is dropped at 0.3
    assert perturb.dropout_masks(11, 0.0, 50) is None
    g1, g2 = perturb.Drive(11, 0.05, 0.1, 20).gain, perturb.Drive(11, 0.1, 0.2, 20).gain
    np.testing.assert_allclose(g2 - 1, 2 * (g1 - 1))
    s1, s2 = TrialSettings(move_obstacles=0.2), TrialSettings(move_obstacles=0.4)
    plan = load_map(MOVABLE)
    f1 = {f.name: f.polygon for f in perturb.moved_plan(plan, 5, s1).furniture}
    f2 = {f.name: f.polygon for f in perturb.moved_plan(plan, 5, s2).furniture}
    f0 = {f.name: f.polygon for f in plan.furniture}
    np.testing.assert_allclose(f2["bench"] - f0["bench"], 2 * (f1["bench"] - f0["bench"]))


def test_demos_per_behavior_takes_the_first_n(default_demos):
    from psl_repro.experiment import used_demos

    lines = []
    one = used_demos(default_demos, 1, lines.append)
    assert len(one) == 3 and {d.repetition for d in one} == {0} and lines
    assert used_demos(default_demos, 4, lines.append) == default_demos


def test_run_all_trains_on_the_first_n_demonstrations(prepared, tmp_path, monkeypatch):
    from psl_repro import experiment as X
    from tests.conftest import copy_run

    out = copy_run(prepared(profile="quick", demos_per_behavior=1), tmp_path / "run")
    (out / X.MODEL_FILE).unlink()  # so run-all trains again, on what it selects
    seen = []

    class Stop(Exception):
        pass

    def fit(config, demos, *a, **k):
        seen.extend(demos)
        raise Stop

    monkeypatch.setattr(X, "fit_learner", fit)
    with pytest.raises(Stop):
        X.run_all(X.RunConfig(profile="quick", demos_per_behavior=1), out=out, workers=1, say=lambda line: None,
                  report=False)
    assert sorted(d.demo_id for d in seen) == [1, 5, 9]  # the first of each behaviour (log demos carry no repetition)
    assert len({d.behavior for d in seen}) == 3


# ---------------------------------------------------------------- bad input: exit 2, one line, nothing written
@pytest.mark.parametrize("args,needle", [
    (["--laser-dropout", "1.5"], "--laser-dropout"),
    (["--laser-dropout", "-0.1"], "--laser-dropout"),
    (["--drive-noise", "-1"], "--drive-noise"),
    (["--drive-bias", "-0.1"], "--drive-bias"),
    (["--move-obstacles", "-1"], "--move-obstacles"),
    (["--demos-per-behavior", "0"], "--demos-per-behavior"),
    (["--move-obstacles", "0.5"], "declares no movable obstacles"),
    (["--map", str(MOVABLE), "--move-obstacles", "0.5", "--moved-obstacles", "sofaa"], "'sofaa'"),
])
def test_bad_input_is_one_line_before_any_work(tmp_path, args, needle):
    out = tmp_path / "run"
    r = cli("run-all", "--profile", "quick", "--out", out, *args, check=False)
    assert r.returncode == 2, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and needle in r.stderr, r.stderr
    assert not out.exists()


@pytest.mark.parametrize("grid,needle", [
    ("laser_noise = [-0.01]", "grid laser_noise"),
    ("laser_dropout = [0.1, 1.2]", "grid laser_dropout"),
    ("demos_per_behavior = [0]", "grid demos_per_behavior"),
    ("move_obstacles = [0.5]", "declares no movable obstacles"),
])
def test_bad_grid_values_are_one_line_before_any_work(tmp_path, grid, needle):
    g = tmp_path / "g.toml"
    g.write_text(f'profile = "quick"\n[grid]\nseed = [0]\n{grid}\n', encoding="utf-8")
    out = tmp_path / "sweep"
    r = cli("sweep", "--grid", g, "--out", out, "--workers", "1", check=False)
    assert r.returncode == 2, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and needle in r.stderr, r.stderr
    assert not out.exists()


def test_an_unknown_movable_name_in_a_map_is_a_map_error(tmp_path):
    from psl_repro.errors import MapError

    text = MOVABLE.read_text(encoding="utf-8").replace('movable = ["boxes"', 'movable = ["boxess"')
    with pytest.raises(MapError, match=r"movable\[0\]: unknown furniture 'boxess'"):
        from psl_repro.world.floorplan import load_map_from_source
        load_map_from_source(text, "m.toml")


def test_check_plan_settings():
    plan = load_map(MOVABLE)
    perturb.check_plan_settings(plan, TrialSettings(move_obstacles=0.5, moved_obstacles="boxes, desk"))
    with pytest.raises(UsageError, match="'sofa' is not a movable obstacle"):
        perturb.check_plan_settings(plan, TrialSettings(moved_obstacles="sofa"))


# ---------------------------------------------------------------- the shipped study
AXIS_GRIDS = {"start-xy": "start_jitter_xy", "start-theta": "start_jitter_theta", "laser-noise": "laser_noise",
              "laser-dropout": "laser_dropout", "drive-bias": "drive_bias", "drive-noise": "drive_noise",
              "furniture": "move_obstacles", "demos": "demos_per_behavior"}


def test_shipped_study_grids():
    from psl_repro.sweep.differ import AXES
    from psl_repro.sweep.grid import load_grid, point_config

    total = 0
    for name, key in AXIS_GRIDS.items():
        g = load_grid(ROOT / "docs" / "sweeps" / f"perturb-{name}.toml")
        assert set(g.values["learner"]) == {"psl", "knn"} and len(g.values["seed"]) >= 3
        assert 3 <= len(g.values[key]) <= 4
        assert [k for k in g.keys if k in AXES] == [key]  # one axis alone
        default = TrialSettings().__getattribute__(key) if key != "demos_per_behavior" else 4
        assert default in g.values[key] or (key in ("laser_dropout", "drive_bias", "drive_noise", "move_obstacles")
                                             and 0.0 in g.values[key])
        total += len(g.points())
        for p in g.points():
            point_config(g, p)
    g = load_grid(ROOT / "docs" / "sweeps" / "perturb-combined.toml")
    assert set(k for k in g.keys if k in AXES) == set(AXES) and len(g.points()) == 6
    total += len(g.points())
    assert total == 156  # docs/perturbations.md counts its cost from this
