"""What the trials take from the demonstrations: the goal percepts and the demonstrations' places."""

from __future__ import annotations

import numpy as np

from psl_repro.trials.goals import SensoryClassifier, goal_prototypes
from psl_repro.trials.places import PlaceTable


def demo_classifier(demos, plan) -> SensoryClassifier:
    goals = {g: plan.goal_circle(g) for g in plan.goal_areas}
    x = np.concatenate([d.columns()["x"] for d in demos])
    y = np.concatenate([d.columns()["y"] for d in demos])
    laser = np.concatenate([d.columns()["laser"] for d in demos])
    return SensoryClassifier(goal_prototypes(x, y, laser, goals))


def demo_places(demos) -> PlaceTable:
    """Training sequence -> demo id, poses and recorded percepts, in the order train_model gives
    them to PSL.fit."""
    return PlaceTable.from_tracks((d.demo_id, d.x, d.y, d.laser) for d in demos)


def used_demos(demos, n: int, say=None) -> list:
    """The first ``n`` demonstrations of each behaviour (by repetition, else demo id), in log order."""
    order = sorted(range(len(demos)), key=lambda i: (demos[i].repetition is None, demos[i].repetition or 0,
                                                     demos[i].demo_id))
    counts: dict[str, int] = {}
    keep = set()
    for i in order:
        if counts.setdefault(demos[i].behavior, 0) < n:
            counts[demos[i].behavior] += 1
            keep.add(i)
    if say is not None and len(keep) < len(demos):
        say(f"demonstrations: the first {n} per behaviour used ({len(keep)} of {len(demos)})")
    return [d for i, d in enumerate(demos) if i in keep]


def demo_start_poses(demos, plan) -> dict[str, list[tuple[float, float, float]]]:
    """Start area -> the recorded first poses of the demonstrations of the behaviour starting
    there, by repetition (the ``start_poses = "demos"`` trial setting)."""
    out: dict[str, list] = {}
    for d in sorted(demos, key=lambda d: (d.repetition is None, d.repetition or 0, d.demo_id)):
        try:
            area = plan.behavior(d.behavior).start
        except Exception:
            continue
        out.setdefault(area, []).append((float(d.x[0]), float(d.y[0]), float(d.theta[0])))
    return out
