"""The world of one trial: start, robot, laser, test perturbations and the goal rule, in one place.

The overt trial runner (``runner.run_trial``), the Gymnasium environment (``psl_repro.envs``)
and ``psl_repro.envs.evaluate`` all drive a robot through this class, so they share the same
world, robot, laser and goal rules (no second copy; docs/gymnasium.md).

A trial's seed gives its start jitter and laser noise (``conditions.trial_generators``, the
first two streams; the third is the learner's) and its perturbation draws (``perturb``).
"""

from __future__ import annotations

import numpy as np

from psl_repro.trials import perturb
from psl_repro.trials.conditions import trial_generators
from psl_repro.trials.goals import GoalWatch, STEPS_AFTER_GOAL
from psl_repro.world.robot import StepResult, World


def start_pose(plan, area: str, rng: np.random.Generator, settings) -> tuple[float, float, float]:
    """The paper's start jitter (Section 4.2, Figure 3) around an area's pose."""
    x, y, th = plan.area_pose(area)
    dx, dy = rng.uniform(-settings.start_jitter_xy, settings.start_jitter_xy, 2)
    dth = rng.uniform(-settings.start_jitter_theta, settings.start_jitter_theta)
    return float(x + dx), float(y + dy), float(th + dth)


class TrialWorld:
    """One episode of a robot in a trial's world.

    ``TrialWorld(plan, start_area, seed, settings)`` draws the start pose (or takes ``pose``),
    builds the trial's world (furniture moved, laser noise and dropout) and resets the robot;
    ``obs0`` is the first scan. ``step(t, u_lin, u_ang)`` applies a command for step t through
    the biased, noisy drive (``perturb.Drive``; off by default) and returns the World's
    ``StepResult``. ``goal_ends(t, pose)`` is the overt end rule: True once the path has been
    inside a goal circle for ``after`` steps (``GoalWatch``; ``goal``/``goal_step`` say which
    and when).
    """

    def __init__(self, plan, start_area: str, seed: int, settings, pose=None, after: int = STEPS_AFTER_GOAL):
        jitter_rng, laser_rng, _ = trial_generators(seed)
        if pose is None:
            pose = start_pose(plan, start_area, jitter_rng, settings)
        self.plan = plan
        self.pose0 = tuple(float(v) for v in pose)
        self.world = World(perturb.moved_plan(plan, seed, settings, (self.pose0,)), laser_noise=settings.laser_noise)
        self.obs0 = self.world.reset(self.pose0, laser_rng,
                                     perturb.dropout_masks(seed, settings.laser_dropout, settings.max_steps + 1))
        self._drive = perturb.Drive(seed, settings.drive_bias, settings.drive_noise, settings.max_steps)
        self.goals = {g: plan.goal_circle(g) for g in plan.goal_areas}
        self.watch = GoalWatch(self.goals, after=after)

    def step(self, t: int, u_lin: float, u_ang: float) -> StepResult:
        return self.world.step(self._drive(t, u_lin, u_ang))

    def goal_ends(self, t: int, pose) -> bool:
        return self.watch.update(t, pose[0], pose[1])

    @property
    def goal(self) -> str | None:
        return self.watch.goal

    @property
    def goal_step(self) -> int | None:
        return self.watch.step

    @property
    def ranges(self) -> np.ndarray:
        """The last full scan (271 beams)."""
        return self.world.ranges
