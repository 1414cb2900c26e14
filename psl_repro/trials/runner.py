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
from psl_repro.psl import _compiled as psl_kernels
from psl_repro.learner import Learner, place_estimate
from psl_repro.psl import ContextConfidence
from psl_repro.settings import check_fields, setting
from psl_repro.trials.conditions import TrialSpec, trial_generators
from psl_repro.trials.fallback import make_fallback
from psl_repro.trials.history import first_event_has_motor, history_window, next_event_has_motor
from psl_repro.trials.episode import TrialWorld, start_pose  # noqa: F401 (start_pose: re-exported)
from psl_repro.trials.goals import GoalWatch, RestWatch, SensoryClassifier, first_goal, outcome
from psl_repro.trials.places import PlaceTable
from psl_repro.world.kinematics import DT, Unicycle, clip_command

OVERT_HISTORIES = ("events", "sensors")
FALLBACKS = ("search", "straight", "reference")  # trials/fallback.py
OVERT_FIRST_EVENTS = ("no_command", "at_rest")
#: λ modes (docs/recognition.md): the paper's goal signal, every context at 1.0 (the reference's
#: setAllActive), or all active at first and then λ_t = γ_t (eq. 15; the reference's propagateToLibrary)
LAMBDA_MODES = ("goal", "all", "recognition")
#: Covert end rules (docs/psl.md row 11): ours, at rest for ``rest_steps``; the authors', none
#: (the step limit; the outcome is the first goal the path enters, as always)
COVERT_ENDS = ("rest", "steps")
#: Trial start poses: the area's pose with the paper's jitter (Section 4.2), or the recorded
#: start poses of the demonstrations from that area (the authors' runs started from start files)
START_POSES = ("jitter", "demos")


@dataclass(frozen=True)
class TrialSettings:
    """Settings of the trial runners, each defined once (``psl_repro/settings.py``, docs/settings.md)."""

    max_steps: int = setting(1000, f"step limit of a trial (steps of {DT:g} s)", lo=1, hi=100_000, cli="--max-steps",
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
    covert_end: str = setting("rest", "what ends a covert trial besides no prediction and max_steps: rest (ours, "
                              "rest_steps at rest) or steps (the authors' loop: no end rule)",
                              "docs/psl.md, Paper versus reference, row 11; docs/coherence.md", choices=COVERT_ENDS,
                              grid="list", legacy="rest")
    start_poses: str = setting("jitter", "trial start poses: jitter (the area's pose with start_jitter_xy and "
                               "start_jitter_theta) or demos (repetition r starts at the recorded start pose of "
                               "demonstration r mod n of the behaviour that starts there; the check keeps the jitter)",
                               "Section 4.2; docs/coherence.md", choices=START_POSES, grid="list", legacy="jitter")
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
    start_poses: dict | None = None  # start area -> the demonstrations' start poses (settings.start_poses "demos")

    def __post_init__(self):
        if self.places is not None:
            self.places.check_sources(self.psl.sources())

    @property
    def goals(self) -> dict[str, tuple[float, float, float]]:
        return {g: self.plan.goal_circle(g) for g in self.plan.goal_areas}

    def start_pose(self, area: str, repetition: int):
        """A trial's start pose when ``start_poses`` is "demos" (None: drawn with the jitter)."""
        if self.settings.start_poses != "demos" or not self.start_poses or not self.start_poses.get(area):
            return None
        poses = self.start_poses[area]
        return poses[repetition % len(poses)]


@dataclass
class TrialResult:
    row: dict
    events: dict[str, np.ndarray]
    signals: dict[str, np.ndarray]


class _Log:
    """Column buffers of one trial (preallocated; one row per step)."""

    def __init__(self, n: int, contexts: tuple[str, ...], sensory_place: bool = False):
        self.contexts = tuple(contexts)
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


class _PSLStep:
    """The PSL work of every step in both modes: δ_t of the predictions made at t-1 (eq. 14),
    then γ_t (eq. 15) and, in λ mode recognition, λ_t = γ_t; then the prediction from the
    recent history under λ (Section 4.3). Writes the step's λ, δ, γ, matches and drawn
    hypothesis into ``log``."""

    def __init__(self, psl: Learner, s: TrialSettings, context: str | None, log: "_Log", rng: np.random.Generator):
        contexts = psl.contexts
        if s.lambda_mode == "goal":  # the paper's constant goal signal (Section 5)
            lam = np.array([s.lam_goal if c == context else s.lam_other for c in contexts])
        else:  # all active (the reference's setAllActive); recognition then follows γ (docs/recognition.md)
            lam = np.ones(len(contexts))
        self.lam_map = dict(zip(contexts, lam.tolist()))
        self.follow_gamma = s.lambda_mode == "recognition"
        log.lam[:] = lam  # constant unless λ follows γ (below)
        self.psl, self.contexts, self.log, self.rng = psl, contexts, log, rng
        self.widths = np.asarray(psl.params.widths, dtype=float)
        self.kern = psl_kernels.load()  # δ, compiled (psl/_compiled.py)
        self.gamma = ContextConfidence(contexts, sigma=s.sigma)
        self.window = psl.history_length
        self.prev_cpreds = None

    def __call__(self, t: int, hist: np.ndarray):
        log, contexts = self.log, self.contexts
        if self.prev_cpreds is None:
            log.gamma[t] = self.gamma.gamma
        else:  # δ_t of the predictions made at t-1 (eq. 14), then γ_t (eq. 15)
            log.delta[t], log.gamma[t] = self.gamma.observe(hist[t], [self.prev_cpreds[c] for c in contexts],
                                                            self.widths, self.kern)
            if self.follow_gamma:  # λ_t = γ_t (the reference's Responsibility.propagateToLibrary)
                self.lam_map = dict(zip(contexts, log.gamma[t].tolist()))
                log.lam[t] = log.gamma[t]
        pred, self.prev_cpreds = self.psl.predict_with_contexts(history_window(hist, t, self.window),
                                                                self.lam_map, self.rng)
        log.n_matching[t] = pred.n_matching
        if pred.event is not None:
            log.hyp_id[t], log.hyp_len[t] = pred.hypothesis_id, pred.length
            if log.predicted is not None:
                log.predicted[t] = pred.event[E.LASER]
            if pred.source is not None:
                log.src[t] = pred.source
        return pred


class PSLPolicy:
    """PSL driving the robot (overt mode, Section 4.3, Mode 1) as a policy of
    ``psl_repro.envs.evaluate`` (docs/gymnasium.md): ``reset(seed=, context=)`` before a trial,
    then ``policy(observation_history, context) -> (u_lin, u_ang)`` each step. The overt trial
    runner drives PSL through this very class, so evaluating it gives run-all's overt trials.

    Per trial it keeps PSL's event history ``e_t = (u_{t-1}, y_t)`` with the motor part left out
    where trials/history.py says, and the fallback that drives while nothing matches
    (trials/fallback.py); ``step_log`` holds its steps' λ, δ, γ, matches and fallback flags.
    """

    needs_scan = True  # the reference fallback reads the 271 raw beams

    def __init__(self, psl: Learner, settings: TrialSettings | None = None):
        self.psl = psl
        self.settings = settings or TrialSettings()
        self.step_log: _Log | None = None  # the trial's step columns; run_trial logs into it

    def reset(self, *, seed: int, context: str | None, **_) -> None:
        s = self.settings
        self.step_log = _Log(s.max_steps, self.psl.contexts, place_estimate(self.psl) == "sensory")
        self._step = _PSLStep(self.psl, s, context, self.step_log, trial_generators(seed)[2])
        self._hist = np.empty((s.max_steps + 1, E.D))
        self._fallback = make_fallback(s.fallback)
        self._first_motor = first_event_has_motor("overt", s.overt_first_event)
        self._u = (0.0, 0.0)

    def __call__(self, observation_history, context=None, scan=None) -> tuple[float, float]:
        t = len(observation_history) - 1
        hist, log = self._hist, self.step_log
        if t == 0:
            hist[0] = E.make_event(0.0, 0.0, observation_history[0])
            if not self._first_motor:
                hist[0, E.MOTOR] = np.nan  # e_1 = (∅, y_1), Section 4.3: no command before the first event
        else:
            hist[t] = E.make_event(self._u[0], self._u[1], observation_history[t])
            if not next_event_has_motor(self.settings.overt_history, log.fallback[t - 1]):  # trials/history.py
                hist[t, E.MOTOR] = np.nan
        pred = self._step(t, hist)
        if pred.event is not None:
            u_lin, u_ang = clip_command(pred.event[E.U_LIN], pred.event[E.U_ANG])
            self._fallback.predicted(u_lin, u_ang)
        else:
            u_lin, u_ang = self._fallback.command(hist[t, E.LASER], scan)
            log.fallback[t] = True
        self._u = (u_lin, u_ang)
        return u_lin, u_ang


def drive_overt(tw: TrialWorld, act, log: "_Log", n_max: int, step_times: list | None = None) -> tuple[int, str, int]:
    """An overt trial's loop: at each step t log the pose and scan, ask ``act(t, scan)`` for the
    command, end by the goal rule (``TrialWorld.goal_ends``) or else drive one step. Returns
    (steps, end reason, steps with a contact)."""
    pose, obs = tw.pose0, tw.obs0
    collisions = 0
    clock = time.perf_counter
    for t in range(n_max):
        t_step = clock()
        log.laser[t] = obs
        log.pose[t] = pose
        u_lin, u_ang = act(t, obs)
        log.u_lin[t], log.u_ang[t] = u_lin, u_ang
        if tw.goal_ends(t, pose):
            return t + 1, "goal", collisions
        res = tw.step(t, u_lin, u_ang)
        pose, obs = res.pose, res.obs
        log.collided[t] = res.collided
        collisions += bool(res.collided)
        if step_times is not None:
            step_times.append(clock() - t_step)
    return n_max, "step_limit", collisions


def policy_actor(policy, context: str | None, tw: TrialWorld, n_max: int, clip: bool = True):
    """``act(t, scan)`` for :func:`drive_overt` from a policy of the evaluate protocol: the
    policy sees the scans so far (a read-only (t+1, 20) view, metres) and the goal's context;
    its command is logged clipped to the robot's limits (NaN counts as 0), as the robot
    executes it (``clip=False``: as given; PSL's own commands are clipped already, and its
    fallback's are logged as the runner always logged them)."""
    seen = np.zeros((n_max, E.N_SECTORS))
    scan = getattr(policy, "needs_scan", False)

    def act(t: int, obs) -> tuple[float, float]:
        seen[t] = obs
        view = seen[: t + 1]
        view.flags.writeable = False
        u = policy(view, context, scan=tw.ranges) if scan else policy(view, context)
        if type(u) is tuple and len(u) == 2 and type(u[0]) is float and type(u[1]) is float:
            u_lin, u_ang = u  # PSLPolicy's own commands: already two floats
        else:
            try:
                u_lin, u_ang = (float(v) for v in np.asarray(u, dtype=float).reshape(2))
            except (TypeError, ValueError):
                raise ValueError(f"policy returned {u!r} at step {t}; expected a command (u_lin, u_ang)") from None
        return clip_command(u_lin, u_ang) if clip else (u_lin, u_ang)

    return act


def _covert(tw: TrialWorld, psl: Learner, s: TrialSettings, context: str | None, log: "_Log",
            psl_rng: np.random.Generator, step_times: list | None) -> tuple[int, str, GoalWatch]:
    """A covert trial's loop (Section 4.3, Mode 2): PSL's predicted events are its percepts, the
    commands move a dead-reckoned unicycle; ends at rest, without a prediction, or at the limit."""
    n_max = s.max_steps
    pose = tw.pose0
    uni = Unicycle(*pose)
    hist = np.empty((n_max + 1, E.D))
    hist[0] = E.make_event(0.0, 0.0, tw.obs0)
    if not first_event_has_motor("covert", s.overt_first_event):
        hist[0, E.MOTOR] = np.nan  # e_1 = (∅, y_1), Section 4.3: no command before the first event
    step = _PSLStep(psl, s, context, log, psl_rng)
    watch = tw.watch
    rest = RestWatch(s.rest_speed, s.rest_steps)
    clock = time.perf_counter
    for t in range(n_max):
        t_step = clock()
        pred = step(t, hist)
        log.laser[t] = hist[t, E.LASER]
        log.pose[t] = pose
        if pred.event is None:  # the internal simulation has lost its way (docs/psl.md, Trials)
            watch.update(t, pose[0], pose[1])
            return t + 1, "no_prediction", watch
        u_lin, u_ang = clip_command(pred.event[E.U_LIN], pred.event[E.U_ANG])
        log.u_lin[t], log.u_ang[t] = u_lin, u_ang
        watch.update(t, pose[0], pose[1])
        if rest.update(u_lin, u_ang) and s.covert_end == "rest":
            return t + 1, "rest", watch
        pose = uni.step(u_lin, u_ang)
        hist[t + 1] = pred.event
        if step_times is not None:
            step_times.append(clock() - t_step)
    return n_max, "step_limit", watch


def run_trial(spec: TrialSpec, ctx: TrialContext, step_times: list | None = None, policy=None) -> TrialResult:
    """Run one overt or covert trial; returns its ``trials`` row and per-step columns.

    ``step_times``, when given, receives each step's wall time in seconds (for the bench).
    ``policy``: an overt trial driven by this policy of the evaluate protocol (docs/gymnasium.md)
    instead of ``ctx.psl``; None: PSL (:class:`PSLPolicy` overt, the covert loop below).
    """
    t_wall = time.perf_counter()
    s, psl, plan = ctx.settings, ctx.psl, ctx.plan
    cond = spec.condition
    covert = spec.mode == "covert"
    if policy is not None and covert:
        raise ValueError("a policy drives overt trials only")
    tw = TrialWorld(plan, cond.start_area, spec.seed, s, pose=ctx.start_pose(cond.start_area, spec.repetition))
    pose0 = tw.pose0
    n_max = s.max_steps
    collisions = 0
    if not covert:
        if policy is None:
            policy = PSLPolicy(psl, s)
        if hasattr(policy, "reset"):
            policy.reset(seed=spec.seed, context=cond.context, condition=cond.name)
        log = getattr(policy, "step_log", None)  # PSLPolicy logs its λ, δ, γ and matches itself
        if not isinstance(log, _Log):
            log = _Log(n_max, ())
        act = policy_actor(policy, cond.context, tw, n_max, clip=not isinstance(policy, PSLPolicy))
        n, end_reason, collisions = drive_overt(tw, act, log, n_max, step_times)
        watch = tw.watch
    else:
        log = _Log(n_max, psl.contexts, place_estimate(psl) == "sensory")
        n, end_reason, watch = _covert(tw, psl, s, cond.context, log, trial_generators(spec.seed)[2], step_times)
    places = ctx.places if log.contexts else None  # a policy without PSL's log has no imagined place
    ev, sig = log.columns(spec.trial_id, n, log.contexts, places)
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
        "place_outcome": outcome(cond.goal_area, place_goal) if places is not None else None,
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
