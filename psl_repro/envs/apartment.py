"""``psl_repro/Apartment-v0``: the apartment (or any floor plan) as a Gymnasium environment (docs/gymnasium.md).

The robot, its laser, the start jitter, the test perturbations and the goal rule are the
trial runner's own (``psl_repro.trials.episode.TrialWorld``), so a command sequence driven
here gives the poses an overt trial of the same seed gives.
"""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from psl_repro.events import LASER_RANGE, N_SECTORS
from psl_repro.trials.episode import TrialWorld
from psl_repro.trials.goals import STEPS_AFTER_GOAL
from psl_repro.trials.runner import TrialSettings
from psl_repro.world.floorplan import FloorPlan, load_map, load_map_from_source
from psl_repro.world.kinematics import DT, ROBOT_RADIUS, V_MAX, W_MAX, clip_command
from psl_repro.world.laser import BEAM_ANGLES

#: ``end`` choices: stop where the path first enters a goal circle, where a trial stops
#: (``STEPS_AFTER_GOAL`` steps later), or only at ``max_steps`` (truncated)
ENDS = ("goal", "trial", "never")
SEED_LIMIT = 2**63  # a trial seed is a non-negative 63-bit integer (psl_repro/seeding.py)


def observation_space() -> spaces.Box:
    """The 20 laser sectors in metres (the trial runner's percepts, float64)."""
    return spaces.Box(0.0, LASER_RANGE, (N_SECTORS,), dtype=np.float64)


def action_space() -> spaces.Box:
    """(u_lin, u_ang) within the robot's limits (world/kinematics.py)."""
    return spaces.Box(np.array([-V_MAX, -W_MAX]), np.array([V_MAX, W_MAX]), dtype=np.float64)


class ApartmentEnv(gym.Env):
    """The robot in a floor plan, 20 Hz.

    Observation: the 20 laser sectors in metres (``Box(0, 16, (20,), float64)``, the trial
    runner's percepts bit for bit). Action: ``(u_lin, u_ang)`` within the robot's limits
    (``Box([-1, -1.5], [1, 1.5], float64)``; a command outside is clipped, NaN counts as 0).
    Reward 1.0 on the step whose pose first enters the goal's circle. Terminated where the
    path first enters any goal circle (``end="goal"``, the moment a trial's outcome is
    decided: correct, or wrong_goal with reward 0), ``end="trial"`` where a trial ends
    (``STEPS_AFTER_GOAL`` steps later), ``end="never"`` not at all; truncated after
    ``max_steps`` steps (default the trials' 1000).

    The plan: ``plan`` (a FloorPlan), ``map_path`` (a TOML file), ``map_source`` (its text, as
    a log's ``maps`` table holds it; ``map_name`` names it in errors), else the default apartment.

    ``reset(seed=..., options=...)`` options: ``start`` and ``goal`` (area names; default
    drawn from ``np_random``), ``trial_seed`` (the trial's own seed: its start jitter, laser
    noise and perturbation draws; default drawn from ``np_random``, so ``reset(seed=s)``
    repeats an episode), ``pose`` ((x, y, theta): start exactly there, no jitter).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": int(round(1 / DT))}

    def __init__(self, plan: FloorPlan | None = None, map_path: str | None = None,
                 settings: TrialSettings | None = None, max_steps: int | None = None, end: str = "goal",
                 render_mode: str | None = None, render_size: int = 480, map_source: str | None = None,
                 map_name: str = "map.toml"):
        if plan is None:
            plan = load_map(map_path) if map_source is None else load_map_from_source(map_source, map_name)
        if end not in ENDS:
            raise ValueError(f"end must be one of {', '.join(ENDS)}, got {end!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        settings = settings or TrialSettings()
        if max_steps is not None:
            settings = dataclasses.replace(settings, max_steps=int(max_steps))
        self.plan, self.settings, self.end = plan, settings, end
        self.render_mode, self.render_size = render_mode, int(render_size)
        self.observation_space = observation_space()
        self.action_space = action_space()
        self._tw: TrialWorld | None = None
        self._goals = {g: plan.goal_circle(g) for g in plan.goal_areas}
        self._rooms = RoomIndex(plan)

    # ---------------------------------------------------------------- Gymnasium API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        opts = dict(options or {})
        unknown = set(opts) - {"start", "goal", "trial_seed", "pose"}
        if unknown:
            raise ValueError(f"unknown reset option(s) {', '.join(sorted(unknown))} "
                             "(known: start, goal, trial_seed, pose)")
        rng = self.np_random
        start = opts.get("start") or self.plan.start_areas[int(rng.integers(len(self.plan.start_areas)))]
        goal = opts.get("goal") or self.plan.goal_areas[int(rng.integers(len(self.plan.goal_areas)))]
        if start not in self.plan.start_areas:
            raise ValueError(f"start {start!r}: not a start area (known: {', '.join(self.plan.start_areas)})")
        if goal not in self.plan.goal_areas:
            raise ValueError(f"goal {goal!r}: not a goal area (known: {', '.join(self.plan.goal_areas)})")
        trial_seed = opts.get("trial_seed")
        if trial_seed is None:
            trial_seed = int(rng.integers(SEED_LIMIT, dtype=np.uint64))
        if isinstance(trial_seed, bool) or not 0 <= int(trial_seed) < SEED_LIMIT or int(trial_seed) != trial_seed:
            raise ValueError(f"trial_seed must be an integer in 0 .. 2**63-1, got {trial_seed!r}")
        after = {"goal": 0, "trial": STEPS_AFTER_GOAL, "never": None}[self.end]
        self._tw = TrialWorld(self.plan, start, int(trial_seed), self.settings, pose=opts.get("pose"),
                              after=0 if after is None else after)
        self._start, self._goal, self._trial_seed = start, goal, int(trial_seed)
        self._context = self.plan.behavior_for_goal(goal).context
        self._t = 0
        self._pose = self._tw.pose0
        self._tw.goal_ends(0, self._pose)  # a start inside a goal circle (maps forbid it) counts at step 0
        return self._tw.obs0.copy(), self._info(False)

    def step(self, action):
        if self._tw is None:
            raise RuntimeError("call reset() before step()")
        if self._t >= self.settings.max_steps:
            raise RuntimeError(f"the episode was truncated after {self._t} steps; call reset()")
        a = np.asarray(action, dtype=float).reshape(-1)
        if a.shape != (2,):
            raise ValueError(f"action must be (u_lin, u_ang), got shape {np.shape(action)}")
        u_lin, u_ang = clip_command(a[0], a[1])
        tw = self._tw
        before = tw.goal
        res = tw.step(self._t, u_lin, u_ang)
        self._t += 1
        self._pose = res.pose
        ends = tw.goal_ends(self._t, res.pose)
        entered = before is None and tw.goal is not None
        reward = 1.0 if entered and tw.goal == self._goal else 0.0
        terminated = self.end != "never" and ends
        truncated = not terminated and self._t >= self.settings.max_steps
        return res.obs.copy(), reward, bool(terminated), bool(truncated), self._info(res.collided)

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        return render_rgb(self.plan, self._pose if self._tw else None,
                          self._tw.ranges if self._tw else None, self._goal if self._tw else None,
                          self.render_size)

    # ---------------------------------------------------------------- helpers
    def _info(self, collided: bool) -> dict:
        x, y, th = self._pose
        room = self._rooms(x, y)
        tw = self._tw
        return {"pose": np.array(self._pose), "room": room, "start": self._start, "goal": self._goal,
                "context": self._context, "reached": tw.goal, "goal_step": tw.goal_step, "collided": bool(collided),
                "step": self._t, "t": self._t * DT, "trial_seed": self._trial_seed}

    @property
    def trial_world(self) -> TrialWorld | None:
        """The episode's world (the trial runner's ``TrialWorld``): its ``ranges`` are the last 271 beams."""
        return self._tw


class RoomIndex:
    """``index(x, y)``: the room holding a point, the rule of ``FloorPlan.room_of`` (ray crossing,
    first listed room wins) in plain floats: a few µs instead of numpy's overhead per step."""

    def __init__(self, plan: FloorPlan):
        self._rooms = [(name, [tuple(map(float, v)) for v in room.polygon]) for name, room in plan.rooms.items()]

    def __call__(self, x: float, y: float) -> str | None:
        for name, poly in self._rooms:
            inside = False
            x0, y0 = poly[-1]
            for x1, y1 in poly:  # edge (x1, y1) -> (x0, y0), as point_in_polygon's v -> roll(v, -1)
                if (y1 > y) != (y0 > y) and x < x1 + (y - y1) * (x0 - x1) / (y0 - y1):
                    inside = not inside
                x0, y0 = x1, y1
            if inside:
                return name
        return None


def render_rgb(plan: FloorPlan, pose=None, ranges=None, goal: str | None = None, size: int = 480) -> np.ndarray:
    """(H, W, 3) uint8: walls, furniture, goal circles (the goal filled), the robot and its scan."""
    from PIL import Image, ImageDraw

    x0, y0, x1, y1 = plan.bounds
    pad = 0.5
    scale = (size - 1) / max(x1 - x0 + 2 * pad, y1 - y0 + 2 * pad)
    W, H = int(np.ceil((x1 - x0 + 2 * pad) * scale)) + 1, int(np.ceil((y1 - y0 + 2 * pad) * scale)) + 1

    def px(x, y):
        return (x - x0 + pad) * scale, H - 1 - (y - y0 + pad) * scale

    img = Image.new("RGB", (W, H), (255, 255, 255))
    d = ImageDraw.Draw(img)
    for f in plan.furniture:
        d.polygon([px(*p) for p in f.polygon], fill=(215, 200, 175), outline=(150, 130, 100))
    for name, (cx, cy, r) in {g: plan.goal_circle(g) for g in plan.goal_areas}.items():
        a, b = px(cx - r, cy + r), px(cx + r, cy - r)
        d.ellipse([a, b], outline=(40, 140, 60), fill=(190, 235, 195) if name == goal else None, width=2)
    for sx0, sy0, sx1, sy1 in plan.segments[[o == "wall" for o in plan.segment_owner]]:
        d.line([px(sx0, sy0), px(sx1, sy1)], fill=(0, 0, 0), width=3)
    if pose is not None:
        x, y, th = pose
        if ranges is not None:
            ang = th + BEAM_ANGLES
            ends = np.column_stack([x + np.cos(ang) * ranges, y + np.sin(ang) * ranges])
            o = px(x, y)
            for ex, ey in ends[::3]:
                d.line([o, px(ex, ey)], fill=(230, 80, 80), width=1)
        a, b = px(x - ROBOT_RADIUS, y + ROBOT_RADIUS), px(x + ROBOT_RADIUS, y - ROBOT_RADIUS)
        d.ellipse([a, b], fill=(60, 90, 200))
        d.line([px(x, y), px(x + ROBOT_RADIUS * np.cos(th), y + ROBOT_RADIUS * np.sin(th))], fill=(255, 255, 255),
               width=2)
    return np.asarray(img, dtype=np.uint8)
