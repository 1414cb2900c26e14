"""What drives an overt robot while PSL has no prediction (docs/world.md, "Overt control").

PSL predicts nothing when no hypothesis matches the current event (eq. 6). The robot then
needs a command from somewhere; how it gets one decides whether it finds its way back into
the demonstrated states or drives away from them. The rules, each with its reason:

1. **Keep the last command for a moment** (up to ``HOLD_STEPS`` = 0.5 s) while the way ahead
   is clear. A drive keeps its last set-point until a new one arrives; a gap of a few steps
   in PSL's predictions is not a reason to change course.
2. **Then look around for a familiar view** (``search``, the default): stop and turn on the
   spot, first ``SEARCH_SWEEP`` (about 45 degrees) in the direction of the recent turn, then
   as far the other way, then back, creeping at 0.1 m/s only while the way ahead is clear.
   Measured reason: overt runs lose their match where the demonstrations turn (into a door,
   at the hall junction), and at the loss the robot is on the demonstrated line but 5-10
   degrees behind the demonstrations' heading, because it kept replaying the straight part
   of the route a little too long (docs/world.md). Turning on the spot brings one of the
   demonstrated views back into the widths; driving on takes the robot away from all of
   them. A lost person does the same: stop, look around, recognise the way.
3. **Between searches, go straight on, avoiding only what is near**: the last demonstrated
   speed, and a turn only away from an obstacle closer than 0.6 m to the side or 0.8 m ahead
   ("forward with obstacle avoidance", the reference's fallback), for ``DRIVE_STEPS`` (1 s),
   then search again. ``search=False`` gives this rule alone after the hold (the fallback of
   earlier versions). Steering toward the more open side drew lost robots through every side
   door they passed (measured: docs/world.md).
4. **A fallback step's command is not PSL's**: the next event carries no motor part (NaN,
   skipped by matching), exactly like e_1 = (∅, y_1) in Section 4.3. In the paper the motor
   part of an event is the model's own action u_{t-1} = π_psl(η, λ) (Section 4.3, Mode 1);
   a command PSL did not choose would otherwise keep every later event away from the
   demonstrated ones and the robot in fallback for good. This is applied by the runner.
"""

from __future__ import annotations

import math

import numpy as np

from psl_repro.world.kinematics import DT
from psl_repro.world.laser import BEAM_ANGLES

HOLD_STEPS = 10  # 0.5 s at 20 Hz
SEARCH_RATE = 0.6  # rad/s, turning on the spot
SEARCH_SWEEP = 0.8  # rad (about 45 degrees) each way
SEARCH_CREEP = 0.1  # m/s while the way ahead is clear
SWEEP_STEPS = int(round(SEARCH_SWEEP / SEARCH_RATE / DT))  # 13 steps at 20 Hz
DRIVE_STEPS = 20  # 1 s of rule 3 between searches
FRONT = slice(8, 12)  # sectors straight ahead (-27 deg ... +27 deg)
LEFT = slice(12, 17)
RIGHT = slice(3, 8)


def avoid_command(sectors: np.ndarray, speed: float | None) -> tuple[float, float]:
    """Straight on at ``speed`` (0.5 m/s if unknown), turning only away from near obstacles."""
    s = np.asarray(sectors, float)
    if s[FRONT].min() < 0.8:  # blocked ahead: turn on the spot toward the more open side
        return 0.1, (0.5 if s[LEFT].mean() >= s[RIGHT].mean() else -0.5)
    v = 0.5 if speed is None else float(np.clip(speed, 0.2, 0.9))
    left, right = s[LEFT].min(), s[RIGHT].min()
    if min(left, right) < 0.6:
        return v, (0.4 if left > right else -0.4)
    return v, 0.0


class Fallback:
    """Per-trial state: ``predicted(u)`` after each PSL step, ``command(sectors)`` when lost."""

    def __init__(self, hold_steps: int = HOLD_STEPS, search: bool = True):
        self.hold_steps = int(hold_steps)
        self.search = bool(search)
        self.last: tuple[float, float] | None = None
        self.lost = 0
        self.turn = 0.0  # recent angular command (exponential average), for the search direction

    def predicted(self, u_lin: float, u_ang: float) -> None:
        self.last = (float(u_lin), float(u_ang))
        self.lost = 0
        self.turn = 0.8 * self.turn + 0.2 * float(u_ang)

    def command(self, sectors: np.ndarray, ranges: np.ndarray | None = None) -> tuple[float, float]:
        self.lost += 1
        s = np.asarray(sectors, float)
        clear = s[FRONT].min() > 0.6
        if self.last is not None and self.lost <= self.hold_steps and clear:
            return self.last
        speed = None if self.last is None else self.last[0]
        if not self.search:
            return avoid_command(s, speed)
        n = SWEEP_STEPS
        k = (self.lost - self.hold_steps - 1) % (4 * n + DRIVE_STEPS)
        if k >= 4 * n:
            return avoid_command(s, speed)
        d = -1.0 if self.turn < 0 else 1.0
        if n <= k < 3 * n:  # the other way, past the start
            d = -d
        return (SEARCH_CREEP if clear else 0.0), d * SEARCH_RATE


# The reference implementation's fallback (docs/psl.md, "Paper versus reference"): the mean of
# a reactive obstacle-avoidance command and the target command (1 m/s straight on), taken at
# once whenever nothing matches. Our reading of its rule, on the 271 raw beams:
REF_TARGET_SPEED = 1.0  # m/s, the target command's linear speed (angular 0)
REF_TURN_POWER = 0.08
REF_SPEED_POWER = 0.03
REF_MAX_BRAKE = 0.5  # m/s, limit of the avoidance component's linear part
REF_SIDE_ANGLE = math.pi / 10
REF_MIN_FRONT = 0.01  # m: only echoes ahead of the scanner count


def reference_command(ranges: np.ndarray, angles: np.ndarray = BEAM_ANGLES) -> tuple[float, float]:
    """(u_lin, u_ang) of the reference fallback for one scan (beam angles positive to the left).

    Each echo ahead weighs as an obstacle to either side by its squared range times its
    angular distance from +-pi/10; the avoidance component turns by the difference of the
    inverse weights and brakes by the smallest; the target component drives straight on.
    """
    d = np.asarray(ranges, float)
    a = np.asarray(angles, float)
    ahead = np.cos(a) * d > REF_MIN_FRONT
    if not ahead.any():
        return REF_TARGET_SPEED / 2, 0.0
    d2 = d[ahead] ** 2
    left = float(((0.1 + np.abs(REF_SIDE_ANGLE + a[ahead])) * d2).min())
    right = float(((0.1 + np.abs(REF_SIDE_ANGLE - a[ahead])) * d2).min())
    turn = REF_TURN_POWER / left - REF_TURN_POWER / right
    brake = max(-REF_MAX_BRAKE, -REF_SPEED_POWER / min(left, right) * REF_TARGET_SPEED)
    return (brake + REF_TARGET_SPEED) / 2, turn / 2


class ReferenceFallback:
    """The reference fallback as a per-trial object with :class:`Fallback`'s interface."""

    def predicted(self, u_lin: float, u_ang: float) -> None:
        pass

    def command(self, sectors: np.ndarray, ranges: np.ndarray | None = None) -> tuple[float, float]:
        if ranges is None:
            raise ValueError("the reference fallback needs the raw scan")
        return reference_command(ranges)


def make_fallback(name: str):
    """The fallback of a trial setting: ``search``, ``straight`` or ``reference``."""
    if name == "reference":
        return ReferenceFallback()
    return Fallback(search=name == "search")
