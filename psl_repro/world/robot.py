"""The robot in pymunk: a differential-drive disc with a 270° laser (paper, Section 5; docs/world.md).

A small stepping API in the Gymnasium spirit, without Gymnasium::

    world = World(plan)
    obs = world.reset(pose, rng)          # the 20 laser sectors at the start pose
    res = world.step((u_lin, u_ang))      # StepResult(obs, pose, collided)

Each ``reset`` builds a fresh pymunk Space, so episodes never share solver state.

Drive: commands are clipped to |u_lin| <= 1 m/s and |u_ang| <= 1.5 rad/s. A speed controller
moves the speeds toward the command with bounded acceleration (``kinematics.A_LIN``,
``kinematics.A_ANG``), in SUBSTEPS physics substeps per 50 ms control step. The speeds drive
the body through a kinematic control body and two motor constraints (pivot for the forward
speed, gear for the turn rate) whose force and torque are bounded, like wheels with bounded
traction: contacts with walls and furniture are hard constraints and always win, so the disc
never passes through them. While the body touches nothing its velocity is set directly to
the controller's, so a free-space path equals :func:`psl_repro.world.kinematics.integrate_commands`
for the same commands. In contact, the controller restarts from the measured speed (a torque
controller feels the wheels being held back).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import pymunk
from pymunk._chipmunk import lib as _cp

from psl_repro.world import _compiled
from psl_repro.world.floorplan import FloorPlan
from psl_repro.world.kinematics import A_ANG, A_LIN, DT, ROBOT_RADIUS, SUBSTEPS, clip_command
from psl_repro.world.laser import BEAM_SECTOR, Laser, sector_means

ROBOT_MASS = 20.0  # kg
MAX_TRACTION = 10.0  # m/s^2: the motor constraints' force bound, per kg
WALL_RADIUS = 0.01  # m, collision thickness of a wall segment (the laser sees the centre line)


class StepResult(NamedTuple):
    obs: np.ndarray  # (20,) laser sectors at the new pose
    pose: tuple[float, float, float]  # true (x, y, theta) after the step
    collided: bool  # the body touched a wall or furniture during the step


def build_space(segments: np.ndarray, pose, radius: float = ROBOT_RADIUS, mass: float = ROBOT_MASS):
    """A fresh Space with static segments, the robot disc at ``pose`` and its motor constraints.

    Returns (space, body, control_body).
    """
    space = pymunk.Space()
    space.collision_slop = 0.002
    space.collision_bias = 0.1 ** 60  # fast penetration recovery at small substeps
    static = space.static_body
    for x0, y0, x1, y1 in np.asarray(segments, dtype=float).tolist():
        s = pymunk.Segment(static, (x0, y0), (x1, y1), WALL_RADIUS)
        s.friction = 0.6
        s.elasticity = 0.0
        space.add(s)
    body = pymunk.Body(mass, pymunk.moment_for_circle(mass, 0.0, radius))
    body.position = (float(pose[0]), float(pose[1]))
    body.angle = float(pose[2])
    disc = pymunk.Circle(body, radius)
    disc.friction = 0.6
    disc.elasticity = 0.0
    control = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
    control.position = body.position
    pivot = pymunk.PivotJoint(control, body, (0.0, 0.0), (0.0, 0.0))
    pivot.max_bias = 0.0
    pivot.max_force = MAX_TRACTION * mass
    gear = pymunk.GearJoint(control, body, 0.0, 1.0)
    gear.max_bias = 0.0
    gear.max_force = MAX_TRACTION * mass * radius  # torque bound
    space.add(body, disc, control, pivot, gear)
    return space, body, control


class World:
    """One robot in one floor plan. ``reset`` starts an episode; ``step`` advances 50 ms."""

    def __init__(self, plan: FloorPlan, laser_noise: float = 0.01, substeps: int = SUBSTEPS,
                 dt: float = DT, a_lin: float = A_LIN, a_ang: float = A_ANG):
        self.plan = plan
        self.laser = Laser.for_plan(plan, noise_sigma=laser_noise, kernels=_compiled.load())
        self.substeps = int(substeps)
        self.dt = float(dt)
        self.a_lin, self.a_ang = float(a_lin), float(a_ang)
        self._space = None
        self._rng: np.random.Generator | None = None
        self._dropout: np.ndarray | None = None
        self.ranges = np.full(271, self.laser.max_range)  # last full scan
        self.obs = np.zeros(20)
        self.step_count = 0
        self.v = 0.0  # controller speeds
        self.w = 0.0
        self._contact = False

    @property
    def pose(self) -> tuple[float, float, float]:
        b = self._body
        return float(b.position.x), float(b.position.y), float(b.angle)

    @property
    def t(self) -> float:
        return self.step_count * self.dt

    def reset(self, pose, rng: np.random.Generator, dropout: np.ndarray | None = None) -> np.ndarray:
        """Start an episode at ``pose`` (x, y, theta), standing still; returns the first sectors.

        ``rng`` draws the laser noise for the whole episode. ``dropout`` (scans x 20, bool): row k
        marks the sectors of scan k (0: this one) that return no echo and read the maximum range.
        """
        self._dropout = dropout
        if not isinstance(rng, np.random.Generator):
            raise TypeError("rng must be a numpy.random.Generator")
        self._space, self._body, self._control = build_space(self.plan.segments, pose)
        touched = self._touched = [False]  # set by pre_solve: the disc is the only shape that moves

        def pre_solve(arbiter, space, data):
            touched[0] = True

        self._space.on_collision(pre_solve=pre_solve)
        self._rng = rng
        self.step_count = 0
        self.v = self.w = 0.0
        self._contact = self._touching()
        self.ranges, self.obs = self._scan(self.pose)
        return self.obs

    def _scan(self, pose) -> tuple[np.ndarray, np.ndarray]:
        r, obs = self.laser.scan(pose, self._rng)
        if self._dropout is not None:
            drop = self._dropout[self.step_count]
            if drop.any():
                r = np.where(drop[BEAM_SECTOR], self.laser.max_range, r)
                obs = sector_means(r)
        return r, obs

    def _touching(self) -> bool:
        """Whether the robot's body has an arbiter now (pymunk's own account of a contact)."""
        hit = []
        self._body.each_arbiter(lambda arb: hit.append(True))
        return bool(hit)

    def _contact_now(self) -> bool:
        """Whether the last substep touched anything: pre_solve ran for a pair, so the pair's
        arbiter is on the body, as ``_touching`` finds at several times the cost
        (docs/performance.md)."""
        return self._touched[0]

    def step(self, command) -> StepResult:
        """Apply (u_lin, u_ang) for one control step; returns the new sectors, pose and contact."""
        if self._space is None:
            raise RuntimeError("call reset() before step()")
        u_lin, u_ang = clip_command(command[0], command[1])
        body, space = self._body, self._space
        # pymunk's own C calls, without its Python property wrappers (they cost more than the
        # physics); the same calls with the same values (docs/performance.md)
        b, c = body._body, self._control._body
        set_vel, set_w, get_angle = _cp.cpBodySetVelocity, _cp.cpBodySetAngularVelocity, _cp.cpBodyGetAngle
        h = self.dt / self.substeps
        dv, dw = self.a_lin * h, self.a_ang * h
        v0, w0 = self.v, self.w
        k = 0
        collided = False
        contact = self._contact
        touched, cp_space = self._touched, space._space
        # Space.step's queues: only a queued body, shape or callback needs Space.step itself; the
        # substeps below queue nothing (pre_solve only sets ``touched``), so once a substep has
        # run Space.step the queues stay empty for the rest of the step
        queued = bool(space._bodies_to_check or space._add_later or space._remove_later or space._post_step_callbacks)
        for _ in range(self.substeps):
            k += 1
            if contact:  # restart the ramp from the measured speeds
                th = get_angle(b)
                bv = _cp.cpBodyGetVelocity(b)
                v0 = bv.x * math.cos(th) + bv.y * math.sin(th)
                w0 = _cp.cpBodyGetAngularVelocity(b)
                k = 1
            ev, ew = u_lin - v0, u_ang - w0
            kv, kw = k * dv, k * dw
            v = v0 + (kv if ev > kv else (-kv if ev < -kv else ev))  # = kinematics.ramp
            w = w0 + (kw if ew > kw else (-kw if ew < -kw else ew))
            th = get_angle(b)
            vel = (v * math.cos(th), v * math.sin(th))
            set_vel(c, vel)
            set_w(c, w)
            if not contact:
                set_vel(b, vel)
                set_w(b, w)
            touched[0] = False
            if queued:
                space.step(h)
                queued = bool(space._bodies_to_check or space._add_later or space._remove_later
                              or space._post_step_callbacks)
            else:  # what Space.step does when it has nothing queued
                _cp.cpSpaceStep(cp_space, h)
            contact = self._contact_now()
            collided |= contact
        self._contact = contact
        self.v, self.w = v, w
        self.step_count += 1
        pose = self.pose
        self.ranges, self.obs = self._scan(pose)
        return StepResult(self.obs, pose, collided)
