"""Conditions, profiles and the canonical trial list (the paper's Section 5: nine conditions, 20 runs per mode).

A trial's identity is (condition, mode, repetition). Its ``trial_id`` is its position in
the canonical list, and its seed comes from the run seed and its identity alone, never
from the order in which trials happen to run.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from psl_repro.errors import UsageError
from psl_repro.seeding import MODES, generators, trial_seed  # noqa: F401 (trial_seed: re-exported)

@dataclass(frozen=True)
class Condition:
    """A start and goal; without a goal (λ modes all and recognition) the start alone, named by it."""

    start_area: str
    goal_area: str | None
    context: str | None

    @property
    def name(self) -> str:
        return self.start_area if self.goal_area is None else f"{self.start_area}-{self.goal_area}"


@dataclass(frozen=True)
class Profile:
    name: str
    epochs: int
    repetitions: int
    verify_runs: int = 10  # the demonstration check's runs per behaviour (0: skipped)


PROFILES: dict[str, Profile] = {
    "paper": Profile("paper", epochs=8, repetitions=20),
    "quick": Profile("quick", epochs=2, repetitions=1, verify_runs=0),  # a first look: no check
}


def get_profile(name: str) -> Profile:
    try:
        return PROFILES[name]
    except KeyError:
        raise UsageError(f"unknown profile {name!r} (known: {', '.join(PROFILES)})") from None


def conditions(plan) -> list[Condition]:
    """Every start area x every goal area of the plan's behaviours; the goal picks the context."""
    return [
        Condition(start, goal, plan.behavior_for_goal(goal).context)
        for start in plan.start_areas
        for goal in plan.goal_areas
    ]


def goalless_conditions(plan) -> list[Condition]:
    """Every start area without a goal: the conditions of λ modes all and recognition (docs/recognition.md)."""
    return [Condition(start, None, None) for start in plan.start_areas]


def conditions_for(plan, lambda_mode: str = "goal") -> list[Condition]:
    return conditions(plan) if lambda_mode == "goal" else goalless_conditions(plan)


def get_condition(plan, name: str, lambda_mode: str = "goal") -> Condition:
    for c in conditions_for(plan, lambda_mode):
        if c.name == name:
            return c
    known = ", ".join(c.name for c in conditions_for(plan, lambda_mode))
    raise UsageError(f"unknown condition {name!r} (known with --lambda {lambda_mode}: {known})")


@dataclass(frozen=True)
class TrialSpec:
    trial_id: int
    condition: Condition
    mode: str
    repetition: int
    seed: int


def trial_list(plan, profile: Profile, run_seed: int, lambda_mode: str = "goal") -> list[TrialSpec]:
    """Modes x conditions x repetitions; without a goal (λ modes all, recognition) the conditions
    are the starts, and a start's seeds are the same in both modes (paired runs)."""
    specs = []
    for mode in MODES:
        for cond in conditions_for(plan, lambda_mode):
            for rep in range(profile.repetitions):
                specs.append(TrialSpec(len(specs), cond, mode, rep, trial_seed(run_seed, cond.name, mode, rep)))
    return specs


def trial_generators(seed: int) -> tuple[np.random.Generator, np.random.Generator, np.random.Generator]:
    """(start jitter, laser noise, PSL draws) generators of one trial, spawned from its seed."""
    return generators(seed, 3)
