"""Test-trial perturbations (docs/perturbations.md): sector dropout, wheel bias and command
noise, furniture moved. Start jitter and laser noise are the runner's own (``start_pose``,
``World(laser_noise=...)``).

Paired design: each perturbation draws from its own stream of the trial seed
(``seeding.perturbation_rng``), the same number of standard draws at every level, scaled by
the level. So every learner and level of a run seed sees the same draws, and a perturbation
that is off draws nothing and changes nothing.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from psl_repro.errors import UsageError
from psl_repro.events import N_SECTORS
from psl_repro.seeding import perturbation_rng
from psl_repro.world import geometry as geo
from psl_repro.world.kinematics import ROBOT_RADIUS

#: trial settings that perturb test trials only; the demonstration check runs without them
PERTURBATIONS = ("start_jitter_xy", "start_jitter_theta", "laser_noise", "laser_dropout", "drive_bias",
                 "drive_noise", "move_obstacles", "moved_obstacles")
WHEEL_BASE = 2 * ROBOT_RADIUS  # m, the disc's wheels sit at its rim
#: a moved obstacle keeps this far from every area centre (the robot must fit at start and goal)
AREA_CLEARANCE = ROBOT_RADIUS + 0.05


def unperturbed(settings):
    """``settings`` with every perturbation at its default (the demonstration check's)."""
    defaults = {f.name: f.default for f in dataclasses.fields(settings) if f.name in PERTURBATIONS}
    return dataclasses.replace(settings, **defaults)


def dropout_masks(seed: int, p: float, n_scans: int) -> np.ndarray | None:
    """(n_scans, 20) True where a sector reads no echo; None when off. Nested in p for one seed."""
    if p <= 0:
        return None
    return perturbation_rng(seed, "laser_dropout").random((n_scans, N_SECTORS)) < p


class Drive:
    """The executed command of a biased, noisy differential drive.

    Wheel speeds v_r,l = u_lin ± u_ang B/2 become v_r (1 + s b + σ z_r) and v_l (1 - s b + σ z_l),
    with b the bias, s = ±1 its side (drawn per trial) and z standard normals (one pair per step).
    """

    def __init__(self, seed: int, bias: float, noise: float, n_steps: int):
        self.on = bias > 0 or noise > 0
        if self.on:
            rng = perturbation_rng(seed, "drive")
            side = 1.0 if rng.random() < 0.5 else -1.0
            z = rng.standard_normal((n_steps, 2))
            self.gain = np.column_stack([1.0 + side * bias + noise * z[:, 0], 1.0 - side * bias + noise * z[:, 1]])

    def __call__(self, t: int, u_lin: float, u_ang: float) -> tuple[float, float]:
        if not self.on:
            return u_lin, u_ang
        half = 0.5 * WHEEL_BASE * u_ang
        g = self.gain[t]
        v_r, v_l = (u_lin + half) * g[0], (u_lin - half) * g[1]
        return 0.5 * (v_r + v_l), (v_r - v_l) / WHEEL_BASE


def obstacle_names(plan, settings) -> tuple[str, ...]:
    """The obstacles a trial moves: ``moved_obstacles`` (comma-separated), else all the map's movable."""
    text = settings.moved_obstacles.strip()
    return tuple(n.strip() for n in text.split(",")) if text else plan.movable


def check_plan_settings(plan, settings) -> None:
    """Settings that need the map: one UsageError, before any work."""
    names = obstacle_names(plan, settings)
    for n in names:
        if n not in plan.movable:
            raise UsageError(f"moved_obstacles: {n!r} is not a movable obstacle of map {plan.name!r} "
                             f"(movable: {', '.join(plan.movable) or 'none; declare movable = [...] in the map'})")
    if settings.move_obstacles > 0 and not names:
        raise UsageError(f"move_obstacles: map {plan.name!r} declares no movable obstacles "
                         "(movable = [...] in the map, docs/world.md)")


def moved_plan(plan, seed: int, settings, starts=()):
    """The trial's world: each moved obstacle shifted by up to ``move_obstacles`` m (uniform in a
    disc), halved until it keeps clear of every area centre and ``starts``; ``plan`` when off."""
    d = settings.move_obstacles
    if d <= 0:
        return plan
    names = set(obstacle_names(plan, settings))
    u = perturbation_rng(seed, "move_obstacles").random((len(plan.movable), 2))  # one pair per movable, in map order
    keep = np.array([[a.x, a.y] for a in plan.areas.values()] + [list(s[:2]) for s in starts], float)
    polys = {f.name: f.polygon for f in plan.furniture}
    offsets = {}
    for (u_r, u_a), name in zip(u, plan.movable):
        if name not in names:
            continue
        off = d * math.sqrt(u_r) * np.array([math.cos(2 * math.pi * u_a), math.sin(2 * math.pi * u_a)])
        for _ in range(5):
            poly = polys[name] + off
            segs = geo.polyline_segments(poly, closed=True)
            if (geo.point_segment_distance(keep, segs).min() >= AREA_CLEARANCE
                    and not geo.point_in_polygon(keep, poly).any()):
                break
            off = off / 2
        else:
            off = np.zeros(2)
        offsets[name] = (float(off[0]), float(off[1]))
    return plan.displaced(offsets)
