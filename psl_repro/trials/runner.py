"""Overt and covert trial runners (Section 4.3, eqs. 12-15; docs/psl.md, Trials).

``run_trial(spec, ctx)`` is a pure function of the trial spec and a read-only
:class:`TrialContext` (plan, trained PSL, goal percepts, demonstration places, settings).
It returns the trial's columns; the caller writes them to the log. Nothing here touches
the log.

End rules. An overt trial ends ``STEPS_AFTER_GOAL`` steps after its true path enters a
goal circle. A covert trial is judged three ways (dead-reckoned path, imagined place,
percepts), so no single track may end it: it ends when the simulation has come to rest
for ``rest_steps`` steps after having moved (every demonstration ends standing still in
its goal for about 1 s), when nothing matches (``no_prediction``), or at the step limit.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from psl_repro import events as E
from psl_repro import kernels
from psl_repro.learner import Learner, place_estimate
from psl_repro.psl import ContextConfidence, prediction_errors
from psl_repro.settings import check_fields, setting
from psl_repro.trials import perturb
from psl_repro.trials.conditions import TrialSpec, trial_generators
from psl_repro.trials.fallback import make_fallback
from psl_repro.trials.history import first_event_has_motor, next_event_has_motor
from psl_repro.trials.goals import GoalWatch, RestWatch, SensoryClassifier, first_goal, outcome
from psl_repro.trials.places import PlaceTable
from psl_repro.world.kinematics import DT, Unicycle, clip_command
from psl_repro.world.robot import World

OVERT_HISTORIES = ("events", "sensors")
FALLBACKS = ("search", "straight", "reference")  # trials/fallback.py
OVERT_FIRST_EVENTS = ("no_command", "at_rest")
#: λ modes (docs/recognition.md): the paper's goal signal, every context at 1.0 (the reference's
#: setAllActive), or all active at first and then λ_t = γ_t (eq. 15; the reference's propagateToLibrary)
LAMBDA_MODES = ("goal", "all", "recognition")


@dataclass(frozen=True)
class TrialSettings:
    """Settings of the trial runners, each defined once (``psl_repro/settings.py``, docs/settings.md)."""

    max_steps: int = setting(1000, "step limit of a trial (steps of 0.05 s)", lo=1, hi=100_000, cli="--max-steps",
                             grid="top")
    lam_goal: float = setting(1.0, "responsibility λ of the goal's context", "Section 5", lo=0.0)
    lam_other: float = setting(0.1, "responsibility λ of the non-goal contexts (the goal's has lam_goal)",
                              "Section 5", lo=0.0, grid="list")
    lambda_mode: str = setting("goal", "λ of a trial: goal (lam_goal for the goal's context, lam_other for the others), "
                               "all (every context 1.0, no goal) or recognition (all 1.0 at first, then λ_t = γ_t)",
                               "Section 4.3, eq. 15; docs/recognition.md", choices=LAMBDA_MODES, cli="--lambda",
                               grid="list", legacy="goal")
    overt_history: str = setting("sensors", "overt history: laser only, as the authors' code ran the paper's "
                                 "experiment, or full events e_t = (u_{t-1}, y_t) (the paper's Section 4)",
                                 "docs/psl.md, Paper versus reference, row 4", choices=OVERT_HISTORIES,
                                 cli="--overt-history", grid="list", legacy="events")
    fallback: str = setting("search", "what drives an overt robot while PSL predicts nothing: look around on the "
                            "spot for a demonstrated view, straight on with obstacle avoidance, or the authors' obstacle avoidance "
                            "plus straight on (reference; docs/psl.md row 7)",
                            "psl_repro/trials/fallback.py", choices=FALLBACKS, cli="--fallback", grid="list",
                            legacy="straight")
    overt_first_event: str = setting("no_command", "motor part of an overt run's first event: none, "
                                     "e_1 = (∅, y_1), or the zero command of a robot at rest", "Section 4.3",
                                     choices=OVERT_FIRST_EVENTS, cli="--overt-first-event", grid="list",
                                     legacy="no_command")
    # 0.1: a context whose predictions are off by a typical wrong-context error (delta ~ 0.2-0.3)
    # loses most of its share within a few steps, while the small errors of the right context
    # (delta ~ 0.02-0.05) cost it little, so gamma moves between contexts as the route passes their parts.
    sigma: float = setting(0.1, "width of the context-confidence update", "eq. 15", lo=0.0, lo_open=True)
    laser_noise: float = setting(0.01, "laser range noise (sd, m); levels above 0.01 perturb the test trials only",
                                 "Section 5; docs/perturbations.md", lo=0.0, grid="list")
    rest_speed: float = setting(0.02, "speed below which a covert robot is at rest: the teleoperator's stick dead "
                                "zone (psl_repro/demos/teleop.py)", lo=0.0)
    rest_steps: int = setting(20, "steps at rest that end a covert trial (1 s at 20 Hz)", lo=1)
    start_jitter_xy: float = setting(0.15, "start position jitter (m, uniform in ±value per axis)",
                                     "Section 4.2, Figure 3; docs/perturbations.md", lo=0.0, grid="list")
    start_jitter_theta: float = setting(math.radians(10.0), "start heading jitter (rad, uniform in ±value)",
                                        "Section 4.2, Figure 3; docs/perturbations.md", lo=0.0, grid="list")
    # perturbations of the test trials, off by default (trials/perturb.py, docs/perturbations.md)
    laser_dropout: float = setting(0.0, "probability that a laser sector returns no echo in a scan (reads the "
                                   "maximum range)", "docs/perturbations.md", lo=0.0, hi=1.0, grid="list",
                                   cli="--laser-dropout", legacy=0.0)
    drive_bias: float = setting(0.0, "wheel bias: one wheel runs this fraction faster, the other slower (side "
                                "drawn per trial)", "docs/perturbations.md", lo=0.0, hi=0.5, grid="list",
                                cli="--drive-bias", legacy=0.0)
    drive_noise: float = setting(0.0, "command noise: sd of each wheel's speed error per step, as a fraction of "
                                 "its speed", "docs/perturbations.md", lo=0.0, hi=1.0, grid="list",
                                 cli="--drive-noise", legacy=0.0)
    move_obstacles: float = setting(0.0, "furniture moved: each movable obstacle (the map's movable list) is "
                                    "displaced by up to this many metres per trial", "Section 4.2; docs/world.md",
                                    lo=0.0, hi=5.0, grid="list", cli="--move-obstacles", legacy=0.0)
    moved_obstacles: str = setting("", "comma-separated names of the obstacles move_obstacles moves (default: "
                                   "all the map's movable ones)", "docs/world.md", cli="--moved-obstacles",
                                   legacy="")

    def __post_init__(self):
        check_fields(self)


@dataclass
class TrialContext:
    plan: object
    psl: Learner  # PSL or the kNN baseline (psl_repro/learner.py)
    classifier: SensoryClassifier
    settings: TrialSettings = field(default_factory=TrialSettings)
    run_id: str = ""
    model_id: str = ""
    places: PlaceTable | None = None  # the training sequences' poses (and percepts); None: no imagined place

    def __post_init__(self):
        if self.places is not None:
            self.places.check_sources(self.psl.sources())

    @property
    def goals(self) -> dict[str, tuple[float, float, float]]:
        return {g: self.plan.goal_circle(g) for g in self.plan.goal_areas}


@dataclass
class TrialResult:
    row: dict
    events: dict[str, np.ndarray]
    signals: dict[str, np.ndarray]


def start_pose(plan, area: str, rng: np.random.Generator, settings: TrialSettings) -> tuple[float, float, float]:
    x, y, th = plan.area_pose(area)
    dx, dy = rng.uniform(-settings.start_jitter_xy, settings.start_jitter_xy, 2)
    dth = rng.uniform(-settings.start_jitter_theta, settings.start_jitter_theta)
    return float(x + dx), float(y + dy), float(th + dth)


class _Log:
    """Column buffers of one trial (preallocated; one row per step)."""

    def __init__(self, n: int, contexts: tuple[str, ...], sensory_place: bool = False):
        # a generated percept's imagined place: the sensory place estimate of the predicted sectors
        self.predicted = np.full((n, E.N_SECTORS), np.nan) if sensory_place else None
        self.u_lin = np.full(n, np.nan)
        self.u_ang = np.full(n, np.nan)
        self.laser = np.zeros((n, E.N_SECTORS), dtype=np.float32)
        self.pose = np.zeros((n, 3))
        self.n_matching = np.zeros(n, dtype=np.int32)
        self.fallback = np.zeros(n, dtype=bool)
        self.collided = np.zeros(n, dtype=bool)
        self.hyp_id = np.full(n, -1, dtype=np.int32)
        self.hyp_len = np.zeros(n, dtype=np.int32)
        self.src = np.full((n, 2), -1, dtype=np.int64)
        self.delta = np.full((n, len(contexts)), np.nan)
        self.gamma = np.zeros((n, len(contexts)))
        self.lam = np.zeros((n, len(contexts)))  # the λ each step's prediction used

    def columns(self, trial_id: int, n: int, contexts, places: PlaceTable | None) -> tuple[dict, dict]:
        step = np.arange(n, dtype=np.int32)
        src = self.src[:n] if places is not None else np.full((n, 2), -1, dtype=np.int64)
        demo_id, px, py = (places or PlaceTable.from_tracks([])).lookup(src[:, 0], src[:, 1])
        if self.predicted is not None and places is not None:
            px, py = places.sensory(self.predicted[:n])
        ev = {
            "trial_id": np.full(n, trial_id, dtype=np.int32),
            "step": step,
            "t": step * DT,
            "u_lin": self.u_lin[:n],
            "u_ang": self.u_ang[:n],
            "laser": self.laser[:n],
            "x": self.pose[:n, 0],
            "y": self.pose[:n, 1],
            "theta": self.pose[:n, 2],
            "n_matching": self.n_matching[:n],
            "fallback": self.fallback[:n],
            "collided": self.collided[:n],
            "hypothesis_id": np.ma.masked_less(self.hyp_id[:n], 0),  # NULL when no hypothesis drove
            "hypothesis_length": self.hyp_len[:n],
            "source_demo_id": demo_id,  # NULL when no hypothesis drove (or no place table)
            "source_step": np.ma.masked_array(src[:, 1].astype(np.int32), mask=src[:, 0] < 0),
            "place_x": px,
            "place_y": py,
        }
        C = len(contexts)
        sig = {
            "trial_id": np.full(n * C, trial_id, dtype=np.int32),
            "step": np.repeat(step, C),
            "context": np.tile(np.array(contexts, dtype=object), n),
            "lambda": self.lam[:n].ravel(),
            "delta": self.delta[:n].ravel(),
            "gamma": self.gamma[:n].ravel(),
        }
        return ev, sig


def run_trial(spec: TrialSpec, ctx: TrialContext, step_times: list | None = None) -> TrialResult:
    """Run one overt or covert trial; returns its ``trials`` row and per-step columns.

    ``step_times``, when given, receives each step's wall time in seconds (for the bench).
    """
    t_wall = time.perf_counter()
    s, psl, plan = ctx.settings, ctx.psl, ctx.plan
    cond = spec.condition
    contexts = psl.contexts
    if s.lambda_mode == "goal":  # the paper's constant goal signal (Section 5)
        lam = np.array([s.lam_goal if c == cond.context else s.lam_other for c in contexts])
    else:  # all active (the reference's setAllActive); recognition then follows γ (docs/recognition.md)
        lam = np.ones(len(contexts))
    lam_map = dict(zip(contexts, lam.tolist()))
    follow_gamma = s.lambda_mode == "recognition"
    jitter_rng, laser_rng, psl_rng = trial_generators(spec.seed)
    pose = start_pose(plan, cond.start_area, jitter_rng, s)
    pose0 = pose
    world = World(perturb.moved_plan(plan, spec.seed, s, (pose,)), laser_noise=s.laser_noise)
    y = world.reset(pose, laser_rng, perturb.dropout_masks(spec.seed, s.laser_dropout, s.max_steps + 1))
    drive = perturb.Drive(spec.seed, s.drive_bias, s.drive_noise, s.max_steps)
    covert = spec.mode == "covert"
    uni = Unicycle(*pose) if covert else None
    n_max = s.max_steps
    log = _Log(n_max, contexts, place_estimate(psl) == "sensory")
    log.lam[:] = lam  # constant unless λ follows γ (below)
    hist = np.empty((n_max + 1, E.D))
    hist[0] = E.make_event(0.0, 0.0, y)
    if not first_event_has_motor(spec.mode, s.overt_first_event):
        hist[0, E.MOTOR] = np.nan  # e_1 = (∅, y_1), Section 4.3: no command before the first event
    widths = np.asarray(psl.params.widths, dtype=float)
    kern = kernels.load()
    gamma = ContextConfidence(contexts, sigma=s.sigma)
    watch = GoalWatch(ctx.goals)
    window = psl.history_length
    prev_cpreds = None
    fallback = make_fallback(s.fallback)
    end_reason = "step_limit"
    n = n_max
    collisions = 0
    rest = RestWatch(s.rest_speed, s.rest_steps)
    clock = time.perf_counter
    for t in range(n_max):
        t_step = clock()
        e_t = hist[t]
        if prev_cpreds is None:
            log.gamma[t] = gamma.gamma
        else:  # δ_t of the predictions made at t-1 (eq. 14), then γ_t (eq. 15)
            d = prediction_errors(e_t, [prev_cpreds[c] for c in contexts], widths, kern)
            log.delta[t] = d
            log.gamma[t] = gamma.update(d)
            if follow_gamma:  # λ_t = γ_t (the reference's Responsibility.propagateToLibrary)
                lam_map = dict(zip(contexts, log.gamma[t].tolist()))
                log.lam[t] = log.gamma[t]
        pred, cpreds = psl.predict_with_contexts(hist[max(0, t + 1 - window) : t + 1], lam_map, psl_rng)
        prev_cpreds = cpreds
        log.n_matching[t] = pred.n_matching
        log.laser[t] = e_t[E.LASER]
        log.pose[t] = pose
        if pred.event is not None:
            u_lin, u_ang = clip_command(pred.event[E.U_LIN], pred.event[E.U_ANG])
            fallback.predicted(u_lin, u_ang)
            log.hyp_id[t], log.hyp_len[t] = pred.hypothesis_id, pred.length
            if log.predicted is not None:
                log.predicted[t] = pred.event[E.LASER]
            if pred.source is not None:
                log.src[t] = pred.source
        elif covert:
            # the internal simulation has lost its way (docs/psl.md, Trials)
            watch.update(t, pose[0], pose[1])
            end_reason, n = "no_prediction", t + 1
            break
        else:
            u_lin, u_ang = fallback.command(e_t[E.LASER], world.ranges)
            log.fallback[t] = True
        log.u_lin[t], log.u_ang[t] = u_lin, u_ang
        if covert:
            watch.update(t, pose[0], pose[1])
            if rest.update(u_lin, u_ang):
                end_reason, n = "rest", t + 1
                break
        elif watch.update(t, pose[0], pose[1]):
            end_reason, n = "goal", t + 1
            break
        if covert:
            pose = uni.step(u_lin, u_ang)
            hist[t + 1] = pred.event
        else:
            res = world.step(drive(t, u_lin, u_ang))
            pose = res.pose
            log.collided[t] = res.collided
            collisions += bool(res.collided)
            hist[t + 1] = E.make_event(u_lin, u_ang, res.obs)
            if not next_event_has_motor(s.overt_history, log.fallback[t]):  # trials/history.py
                hist[t + 1, E.MOTOR] = np.nan
        if step_times is not None:
            step_times.append(clock() - t_step)
    ev, sig = log.columns(spec.trial_id, n, contexts, ctx.places)
    sensory_goal, sensory_step = ctx.classifier.classify(ev["laser"])
    goal_time = None if watch.goal is None else watch.step * DT
    place_goal, place_step = place_reach(ev["place_x"], ev["place_y"], ctx.goals)
    row = {
        "trial_id": spec.trial_id,
        "run_id": ctx.run_id,
        "model_id": ctx.model_id,
        "condition": cond.name,
        "start_area": cond.start_area,
        "goal_area": cond.goal_area,
        "context": cond.context,
        "mode": spec.mode,
        "repetition": spec.repetition,
        "seed": spec.seed,
        "outcome": outcome(cond.goal_area, watch.goal),
        "reached_goal": watch.goal,
        "goal_time_s": goal_time,
        "n_steps": n,
        "end_reason": end_reason,
        "wall_seconds": time.perf_counter() - t_wall,
        "sensory_goal": sensory_goal,
        "sensory_outcome": outcome(cond.goal_area, sensory_goal),
        "sensory_time_s": None if sensory_step is None else sensory_step * DT,
        "place_goal": place_goal,
        "place_outcome": outcome(cond.goal_area, place_goal) if ctx.places is not None else None,
        "place_time_s": None if place_step is None else place_step * DT,
        "start_x": pose0[0],
        "start_y": pose0[1],
        "start_theta": pose0[2],
        "n_collisions": collisions,
        "fallback_steps": int(log.fallback[:n].sum()),
        "lambda_mode": s.lambda_mode,
    }
    return TrialResult(row, ev, sig)


def place_reach(place_x, place_y, goals) -> tuple[str | None, int | None]:
    """The first goal circle the imagined-place track enters, and the step whose percept it is.

    Row t's place is where the percept predicted for step t+1 was recorded, so the step is
    the row's index plus one.
    """
    x, y = np.asarray(place_x, float), np.asarray(place_y, float)
    ok = np.isfinite(x)
    g, k = first_goal(np.where(ok, x, np.inf), np.where(ok, y, np.inf), goals)
    return g, None if k is None else k + 1
