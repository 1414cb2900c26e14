"""The paper's demonstration check (Section 5).

"These demonstrations were verified by training PSL on all demonstrations from a single
behavior and letting PSL act as a controller for the robot" (Section 5). For every behaviour
we train PSL on that behaviour's demonstrations alone (its own context only, the run's
epochs), then run ``runs`` overt trials of its own condition (start area -> goal area) from
the trial start distribution. A behaviour passes with at least ``required(runs)`` correct:
9 of 10, scaled to other run counts.

It combines demonstrations, training (``learners.py``) and the trial runner, and returns
plain rows; the caller logs them (``demo_verifications``). docs/architecture.md.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from typing import Callable, Iterator, Sequence

import numpy as np

from psl_repro.errors import CheckFailed, UsageError
from psl_repro.outcomes import Outcome
from psl_repro.seeding import verification_seed
from psl_repro.learners import train_model
from psl_repro.trials.conditions import PROFILES, Condition, TrialSpec
from psl_repro.trials.perturb import unperturbed
from psl_repro.trials.runner import TrialContext, TrialResult, TrialSettings, run_trial
from psl_repro.trials.from_demos import demo_places
from psl_repro.trials.goals import SensoryClassifier

DEFAULT_RUNS = PROFILES["paper"].verify_runs
PAPER_EPOCHS = PROFILES["paper"].epochs  # the paper's training (Section 5), used by ``demonstrate``
PASS_FRACTION = 0.9  # 9 of 10


@dataclass(frozen=True)
class Verification:
    behavior: str
    runs: int
    correct: int
    fallback_share: float  # of all overt steps of its runs
    collisions: int  # runs that touched a wall or furniture
    seconds: float
    #: the failed runs, each its outcome and the steps the take-over diagnosis reads (``failed_run``)
    failed: tuple = ()

    @property
    def passed(self) -> bool:
        return self.correct >= required(self.runs)

    def row(self) -> dict:
        return {"behavior": self.behavior, "runs": self.runs, Outcome.CORRECT: self.correct,
                "fallback_share": self.fallback_share, "collisions": self.collisions,
                "passed": self.passed, "seconds": self.seconds}


def required(runs: int) -> int:
    """Correct runs needed to pass: 9 of 10, scaled (rounded up) for other run counts."""
    return int(np.ceil(PASS_FRACTION * runs - 1e-9))


def verify_behavior(plan, behavior, demos: Sequence, epochs: int, run_seed: int, runs: int = DEFAULT_RUNS,
                    settings: TrialSettings | None = None, params=None) -> Verification:
    """Train on ``behavior``'s demonstrations alone and drive its own condition ``runs`` times."""
    t0 = time.perf_counter()
    correct = fallback = steps = collided = 0
    failed = []
    for rep, result in enumerate(check_trials(plan, behavior, demos, epochs, run_seed, runs, settings, params,
                                              places=True)):
        row = result.row
        correct += row["outcome"] == Outcome.CORRECT
        fallback += row["fallback_steps"]
        steps += row["n_steps"]
        collided += row["n_collisions"] > 0
        if row["outcome"] != Outcome.CORRECT:
            failed.append(failed_run(rep, result))
    return Verification(behavior.name, runs, int(correct), fallback / max(steps, 1), int(collided),
                        time.perf_counter() - t0, tuple(failed))


#: the step columns of a failed check run kept for the take-over diagnosis (analysis/takeover.py)
FAILED_RUN_STEPS = ("t", "x", "y", "u_lin", "u_ang", "fallback", "source_demo_id")


def failed_run(repetition: int, result: TrialResult) -> dict:
    """A failed check run as plain data (JSON): its outcome and the steps the take-over diagnosis
    reads, so the report need not rerun the check (NaN and masked values as None)."""
    steps = {}
    for k in FAILED_RUN_STEPS:
        col = np.ma.filled(np.ma.asarray(result.events[k]).astype(float), np.nan)
        steps[k] = [None if v != v else v for v in col.tolist()]
    r = result.row
    return {"repetition": repetition, "outcome": str(r["outcome"]), "reached_goal": r["reached_goal"],
            "end_reason": r["end_reason"], "n_collisions": int(r["n_collisions"]), "steps": steps}


def failed_runs_key(run_id: str, behavior: str) -> str:
    """The ``meta`` key of a check's failed runs (docs/world.md, the take-over)."""
    return f"demo_check_failed_runs {run_id} {behavior}"


def check_trials(plan, behavior, demos: Sequence, epochs: int, run_seed: int, runs: int = DEFAULT_RUNS,
                 settings: TrialSettings | None = None, params=None, places: bool = False) -> Iterator[TrialResult]:
    """The check's overt runs of ``behavior``, one result each (row and steps), in order; with
    ``places`` the steps also carry the imagined place (it changes no draw)."""
    own = [d for d in demos if d.behavior == behavior.name]
    if not own:
        raise UsageError(f"demonstration check: behaviour {behavior.name!r} has no demonstrations")
    seed = verification_seed(run_seed, behavior.name, None)
    psl, _, _ = train_model(own, epochs, seed, params=params, label=f"demonstration check ({behavior.name}) training")
    ctx = TrialContext(plan, psl, SensoryClassifier({}), unperturbed(settings or TrialSettings()),  # test trials only
                       places=demo_places(own) if places else None)
    cond = Condition(behavior.start, behavior.goal, behavior.context)
    for rep in range(runs):
        yield run_trial(TrialSpec(rep, cond, "overt", rep, verification_seed(run_seed, behavior.name, rep)), ctx)


def verify_demonstrations(plan, demos: Sequence, epochs: int, run_seed: int, runs: int = DEFAULT_RUNS,
                          settings: TrialSettings | None = None, progress: Callable | None = None,
                          params=None) -> list[Verification]:
    out = []
    for b in plan.behaviors:
        v = verify_behavior(plan, b, demos, epochs, run_seed, runs, settings, params)
        out.append(v)
        if progress is not None:
            progress(v)
    return out


def write_verifications(con, run_id: str, results: Sequence[Verification], epochs: int) -> None:
    from psl_repro import eventlog

    with eventlog.transaction(con):
        eventlog.append(con, "demo_verifications", {
            "run_id": [run_id] * len(results), "behavior": [v.behavior for v in results],
            "runs": [v.runs for v in results], Outcome.CORRECT: [v.correct for v in results],
            "fallback_share": [v.fallback_share for v in results], "collisions": [v.collisions for v in results],
            "passed": [v.passed for v in results], "epochs": [epochs] * len(results),
            "seconds": [v.seconds for v in results],
        })
        logged = [v for v in results if v.failed]
        if logged:  # the failed runs, for the take-over diagnosis (no rerun when the report is written)
            eventlog.append(con, "meta", {"key": [failed_runs_key(run_id, v.behavior) for v in logged],
                                          "value": [json.dumps(list(v.failed)) for v in logged]})


def read_verifications(con, run_id: str | None = None) -> list[Verification]:
    sql = "SELECT behavior, runs, correct, fallback_share, collisions, seconds FROM demo_verifications"
    rows = con.execute(sql + (" WHERE run_id = ?" if run_id else "") + " ORDER BY rowid",
                       [run_id] if run_id else []).fetchall()
    return [Verification(b, int(r), int(c), float(f), int(k), float(t)) for b, r, c, f, k, t in rows]


def format_table(results: Sequence[Verification]) -> str:
    lines = ["behaviour   correct  fallback  collided runs  verdict"]
    for v in results:
        lines.append(f"{v.behavior:<11} {v.correct:>3}/{v.runs:<3} {v.fallback_share:>7.0%}  {v.collisions:>5}/{v.runs:<8} "
                     f"{'pass' if v.passed else 'FAIL'}")
    return "\n".join(lines)


def announce(results: Sequence[Verification], strict: bool, say: Callable[[str], None],
             warn: Callable[[str], None] | None = None) -> None:
    """Print the check's table; a failed check raises (``strict``) or is a warning."""
    for line in format_table(results).splitlines():
        say("  " + line)
    bad = failure_message(results)
    if bad and strict:
        raise CheckFailed(bad)
    if bad:
        (warn or say)("warning: " + bad + " (--strict-verify makes this an error)")


def failure_message(results: Sequence[Verification]) -> str | None:
    bad = [v for v in results if not v.passed]
    if not bad:
        return None
    parts = ", ".join(f"{v.behavior} {v.correct}/{v.runs}" for v in bad)
    need = ", ".join(sorted({f"{required(v.runs)}/{v.runs}" for v in bad}))
    return f"demonstration check failed: {parts} correct (needs {need}; paper, Section 5)"
