"""Goal detection on paths and the sensory goal classifier (Section 7; docs/psl.md, Trials).

Pure functions over arrays, so the analysis can rerun them on a log.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np

from psl_repro.trials import _compiled as _kernels
from psl_repro.events import WIDTH_LASER
from psl_repro.outcomes import Outcome

#: After a goal is first reached, the trial runs this many more steps (2 s).
STEPS_AFTER_GOAL = 40


def first_goal(x: np.ndarray, y: np.ndarray, goals: Mapping[str, tuple[float, float, float]]) -> tuple[str | None, int | None]:
    """The first goal circle ``(cx, cy, r)`` that the path enters, and the step it does."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    best_name, best_step = None, None
    for name, (cx, cy, r) in goals.items():
        inside = np.flatnonzero((x - cx) ** 2 + (y - cy) ** 2 <= r * r)
        if inside.size and (best_step is None or inside[0] < best_step):
            best_name, best_step = name, int(inside[0])
    return best_name, best_step


class GoalWatch:
    """Online goal detection: ``update(step, x, y)`` says when the trial should end."""

    def __init__(self, goals: Mapping[str, tuple[float, float, float]], after: int = STEPS_AFTER_GOAL):
        self._goals = [(n, float(cx), float(cy), float(r) ** 2) for n, (cx, cy, r) in goals.items()]
        self.after = after
        self.goal: str | None = None
        self.step: int | None = None

    def update(self, step: int, x: float, y: float) -> bool:
        if self.goal is None:
            for name, cx, cy, r2 in self._goals:
                if (x - cx) ** 2 + (y - cy) ** 2 <= r2:
                    self.goal, self.step = name, step
                    break
        return self.goal is not None and step >= self.step + self.after


class RestWatch:
    """The covert end rule: ``update(u_lin, u_ang)`` is True once the commands have stayed
    inside the dead zone (``|u| < speed`` for both) for ``steps`` consecutive steps after
    at least one command outside it. Every demonstration ends like this, standing still in
    its goal for about 1 s."""

    def __init__(self, speed: float, steps: int):
        self.speed, self.steps = float(speed), int(steps)
        self.moved, self.still = False, 0

    def update(self, u_lin: float, u_ang: float) -> bool:
        if abs(u_lin) < self.speed and abs(u_ang) < self.speed:
            self.still += 1
        else:
            self.moved, self.still = True, 0
        return self.moved and self.still >= self.steps


def outcome(goal_area: str | None, reached: str | None) -> Outcome:
    """Correct, wrong goal or failed; without a goal (λ modes all and recognition,
    docs/recognition.md) reached (some goal) or failed (none)."""
    if reached is None:
        return Outcome.FAILED
    if goal_area is None:
        return Outcome.REACHED
    return Outcome.CORRECT if reached == goal_area else Outcome.WRONG_GOAL


# ------------------------------------------------------------------ sensory classifier
@dataclass(frozen=True)
class SensoryClassifier:
    """Judges a covert run by its percepts alone (docs/psl.md, Trials).

    Each goal keeps the laser sectors the demonstrations recorded inside its goal circle.
    A simulated percept *resembles* a goal when its membership (min over the 20 sectors of
    the triangular membership, width 1.6 m) to some recorded goal percept reaches
    ``threshold``. The sensory goal is the first goal resembled for ``dwell`` consecutive
    steps.

    The classifier also runs on overt trials, where the true path is known, which validates
    it: on the default apartment (seed 0, 180 overt runs) false alarms, a goal named that
    the robot never reached, first appear at a threshold of 0.4; 0.6 keeps a margin. How
    often it agrees with the path is computed from each run's log by its report (section
    "Classifier agreement"), not written here.
    """

    prototypes: Mapping[str, np.ndarray]  # goal -> (n, 20) sectors
    width: float = WIDTH_LASER
    threshold: float = 0.6
    dwell: int = 5

    def resemblance(self, laser: np.ndarray) -> dict[str, np.ndarray]:
        """Per goal, the best membership of each step's percept to that goal's percepts."""
        laser = np.asarray(laser, float)
        kern = _kernels.load()
        return {g: best_membership(laser, P, self.width, dtype=np.float64, kernels=kern)[0]
                for g, P in self.prototypes.items()}

    def classify(self, laser: np.ndarray) -> tuple[str | None, int | None]:
        """The sensory goal and the step at which its dwell began, or (None, None)."""
        first_name, first_step = None, None
        for g, r in self.resemblance(laser).items():
            k = first_dwell(r >= self.threshold, self.dwell)
            if k is not None and (first_step is None or k < first_step):
                first_name, first_step = g, k
        return first_name, first_step


def best_membership(percepts, prototypes, width: float = WIDTH_LASER, chunk: int = 1024,
                    dtype=np.float32, kernels=None) -> tuple[np.ndarray, np.ndarray]:
    """For each percept (T, 20): its largest event membership to any prototype (n, 20), and
    the index of that prototype (-1 when there are none). ``kernels``: the compiled backend
    (psl_repro.kernels.load()), or None for numpy; both give the same bits.

    Membership is PSL's: min over sectors of the triangular membership with cone zero at
    ``width`` metres, i.e. ``max(0, 1 - max_s |p_s - q_s| / width)`` (Section 4.2). Ties take
    the first prototype. The classifier computes in float64, the analysis in float32 (less memory).
    """
    P = np.asarray(percepts, dtype=dtype)
    Q = np.asarray(prototypes, dtype=dtype).reshape(-1, P.shape[1] if P.ndim == 2 else 20)
    # float32: numpy divides in float32 only by a Python number (a numpy float64 width would
    # promote), so only then does the float32 kernel do numpy's arithmetic
    kernel = None if kernels is None or P.ndim != 2 else (
        kernels.best_membership if P.dtype == np.float64 else
        kernels.best_membership32 if P.dtype == np.float32 and type(width) in (float, int) else None)
    if kernel is not None and np.isfinite(P).all() and np.isfinite(Q).all():
        return kernel(np.ascontiguousarray(P), np.ascontiguousarray(Q), float(width))
    QT = np.ascontiguousarray(Q.T)
    best = np.zeros(len(P))
    arg = np.full(len(P), -1, dtype=np.int64)
    if QT.shape[1] == 0 or len(P) == 0:
        return best, arg
    for i in range(0, len(P), chunk):
        p = P[i:i + chunk]
        d = np.abs(p[:, 0, None] - QT[0][None])  # max over sectors, one sector at a time (no 3-D array)
        for s in range(1, P.shape[1]):
            np.maximum(d, np.abs(p[:, s, None] - QT[s][None]), out=d)
        j = d.argmin(axis=1)
        arg[i:i + chunk] = j
        best[i:i + chunk] = np.maximum(0.0, 1.0 - d[np.arange(len(j)), j] / width)
    return best, arg


def first_dwell(mask, dwell: int) -> int | None:
    """First index at which ``mask`` holds for ``dwell`` consecutive steps, or None."""
    m = np.asarray(mask, dtype=np.int64)
    if dwell < 1 or len(m) < dwell:
        return None
    run = np.convolve(m, np.ones(dwell, dtype=np.int64), mode="valid")
    hits = np.flatnonzero(run == dwell)
    return int(hits[0]) if hits.size else None


def goal_prototypes(demo_x, demo_y, demo_laser, goals: Mapping[str, tuple[float, float, float]]) -> dict[str, np.ndarray]:
    """Laser sectors recorded inside each goal circle (any demonstration)."""
    x, y, laser = np.asarray(demo_x, float), np.asarray(demo_y, float), np.asarray(demo_laser, float)
    return {g: laser[(x - cx) ** 2 + (y - cy) ** 2 <= r * r] for g, (cx, cy, r) in goals.items()}
