"""Kinematics (acceleration-limited unicycle) and the pymunk robot: arcs, walls, determinism."""

import math

import numpy as np
import pytest

from psl_repro.world.kinematics import (A_ANG, A_LIN, DT, ROBOT_RADIUS, W_MAX, Unicycle, integrate_commands)
from psl_repro.world.robot import WALL_RADIUS, StepResult, World
from tests.world_helpers import room_plan, wall


def test_constant_commands_give_the_expected_arc_after_the_transient():
    v, w, T = 0.5, 0.5, 300  # radius v / w = 1 m, 15 s
    poses = integrate_commands((0.0, 0.0, 0.0), np.full(T, v), np.full(T, w))
    t = np.arange(T + 1) * DT
    settled = t >= 2.0  # both speeds reach the command within v / A_LIN = 0.5 s
    x, y, th = poses[settled].T
    cx, cy = x - np.sin(th), y + np.cos(th)  # centre of a radius-1 circle, left of the heading
    assert np.ptp(cx) < 0.01 and np.ptp(cy) < 0.01
    assert np.hypot(x - cx.mean(), y - cy.mean()) == pytest.approx(np.ones(settled.sum()), abs=0.01)
    dth = np.diff(th)
    assert np.allclose(dth, w * DT, atol=1e-12)  # turning exactly at the commanded rate


def test_straight_line_accelerates_at_the_bound_then_cruises():
    T = 60  # 3 s at u_lin = 1: 1 s of ramp (0.5 m) then 2 s at 1 m/s
    poses = integrate_commands((1.0, 2.0, 0.0), np.ones(T), np.zeros(T))
    assert poses[-1, 0] - 1.0 == pytest.approx(2.5, abs=0.01)
    assert np.allclose(poses[:, 1], 2.0) and np.allclose(poses[:, 2], 0.0)
    half = integrate_commands((0.0, 0.0, 0.0), np.ones(10), np.zeros(10))  # 0.5 s ramp: a t^2 / 2
    assert half[-1, 0] == pytest.approx(0.5 * A_LIN * 0.5 ** 2, abs=0.005)


def test_commands_are_clipped_to_the_limits():
    poses = integrate_commands((0.0, 0.0, 0.0), np.full(100, 5.0), np.full(100, 9.0))
    assert np.all(np.diff(poses[:, 2]) <= W_MAX * DT + 1e-12)
    step_len = np.hypot(*np.diff(poses[:, :2], axis=0).T)
    assert np.all(step_len <= 1.0 * DT + 1e-12)


def test_stepwise_and_vectorised_kinematics_agree():
    rng = np.random.default_rng(0)
    u_lin, u_ang = rng.uniform(-1.3, 1.3, 500), rng.uniform(-2, 2, 500)
    model = Unicycle(1.0, -2.0, 0.4)
    stepwise = np.array([model.pose] + [model.step(a, b) for a, b in zip(u_lin, u_ang)])
    assert np.allclose(stepwise, integrate_commands((1.0, -2.0, 0.4), u_lin, u_ang), rtol=0, atol=1e-12)


def test_pose_convention_row_t_plus_1_is_row_t_advanced_by_u_t():
    u_lin, u_ang = np.array([0.4, 0.8, 0.0]), np.array([0.0, 1.0, -1.0])
    poses = integrate_commands((0.0, 0.0, 0.0), u_lin, u_ang)
    assert poses.shape == (4, 3)
    m = Unicycle(0.0, 0.0, 0.0)
    for t in range(3):
        assert np.allclose(m.step(u_lin[t], u_ang[t]), poses[t + 1])


def test_world_free_space_path_equals_the_kinematics():
    plan = room_plan()
    world = World(plan, laser_noise=0.0)
    world.reset((0.0, 0.0, 0.2), np.random.default_rng(0))
    rng = np.random.default_rng(1)
    T = 80  # stays well inside the 10 m room
    u_lin, u_ang = rng.uniform(-0.6, 0.6, T), rng.uniform(-1.5, 1.5, T)
    path = [world.pose]
    for a, b in zip(u_lin, u_ang):
        res = world.step((a, b))
        assert isinstance(res, StepResult) and not res.collided
        path.append(res.pose)
    assert np.allclose(np.array(path), integrate_commands((0.0, 0.0, 0.2), u_lin, u_ang), rtol=0, atol=1e-9)


def test_world_step_reports_obs_pose_and_ranges():
    plan = room_plan(wall(2, -3, 2, 3))
    world = World(plan, laser_noise=0.0)
    obs = world.reset((0.0, 0.0, 0.0), np.random.default_rng(0))
    assert obs.shape == (20,) and world.ranges.shape == (271,)
    assert world.ranges[135] == pytest.approx(2.0)
    res = world.step((0.5, 0.0))
    assert res.pose[0] > 0 and np.array_equal(res.obs, world.obs)
    assert world.t == pytest.approx(DT)


def test_driving_into_a_wall_stops_the_robot_without_passing_through():
    plan = room_plan(wall(2, -3, 2, 3))
    world = World(plan, laser_noise=0.0)
    world.reset((0.0, 0.0, 0.0), np.random.default_rng(0))
    xs, hits = [], []
    for _ in range(100):  # 5 s at full speed toward a wall 2 m away
        res = world.step((1.0, 0.0))
        xs.append(res.pose[0])
        hits.append(res.collided)
    xs = np.array(xs)
    stop = 2.0 - WALL_RADIUS - ROBOT_RADIUS
    assert any(hits) and not any(hits[:20])
    assert xs.max() < stop + 0.005  # at most the solver's slop of penetration
    assert xs[-1] == pytest.approx(stop, abs=0.005)
    assert abs(world.v) < 0.05  # the controller feels the wall and holds the speed near zero


def test_oblique_and_thin_obstacles_are_never_tunnelled():
    plan = room_plan("""
[[furniture]]
name = "plank"
rect = [1.5, -2.0, 1.52, 2.0]
""")
    for heading in (0.0, 0.5, -1.0):
        world = World(plan, laser_noise=0.0)
        world.reset((0.0, 0.0, heading), np.random.default_rng(0))
        for _ in range(100):
            x, y, _th = world.step((1.0, 0.0)).pose
            if -2.0 <= y <= 2.0:
                assert x < 1.5 - ROBOT_RADIUS + 0.01


def test_the_contact_flag_is_pymunks_arbiter_account_at_every_substep():
    """World.step reads contact from a pre_solve flag; it must say what the body's arbiters say."""
    checked = []

    class Checked(World):
        def _contact_now(self):
            flag = super()._contact_now()
            checked.append((flag, self._touching()))
            return flag

    plan = room_plan(wall(2, -3, 2, 3))
    world = Checked(plan, laser_noise=0.0)
    world.reset((0.0, 0.0, 0.0), np.random.default_rng(0))
    # into the wall, along it while pressing on it, away from it, and into it again
    for cmd, n in (((1.0, 0.0), 50), ((0.6, 0.4), 40), ((-0.5, 0.0), 20), ((0.8, -0.3), 60)):
        for _ in range(n):
            world.step(cmd)
    flags = np.array(checked)
    assert (flags[:, 0] == flags[:, 1]).all()
    assert 0.05 < flags[:, 0].mean() < 0.95  # both contact and free substeps were checked


def test_each_reset_builds_a_fresh_space_so_episodes_repeat_exactly():
    plan = room_plan(wall(2, -3, 2, 3))
    world = World(plan, laser_noise=0.01)

    def episode():
        world.reset((0.0, 0.5, 0.1), np.random.default_rng(5))
        return np.array([np.r_[world.step((0.9, 0.3)).pose, world.obs] for _ in range(60)])

    first = episode()
    second = episode()
    assert first.tobytes() == second.tobytes()


def test_step_before_reset_is_an_error():
    with pytest.raises(RuntimeError):
        World(room_plan()).step((0.1, 0.0))


def test_documented_limits():
    assert A_LIN == 1.0 and A_ANG == 4.0 and W_MAX == 1.5 and DT == 0.05
    assert math.isclose(ROBOT_RADIUS, 0.3)
