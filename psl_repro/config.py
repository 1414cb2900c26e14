"""A run's configuration: every setting of a run, defined once (``psl_repro/settings.py``).

``RunConfig`` holds the run-level settings and the trial settings (``TrialSettings``,
``psl_repro/trials/runner.py``); ``PSLOverrides`` the PSL parameters a run or a sweep point
may change from the paper's; ``Execution`` the options that change how a run is executed
but not what it logs. ``SETTINGS`` lists them all by group; the command line, the sweep
grid, ``--resume`` and ``docs/settings.md`` are generated from it.
"""

from __future__ import annotations

import dataclasses
import json
import os
from dataclasses import asdict, dataclass, field

from psl_repro.errors import UsageError
from psl_repro.events import WIDTH_LASER, default_widths
from psl_repro.learner import LEARNERS
from psl_repro.psl.params import PSLParams
from psl_repro.settings import MAX_COUNT, SEED_MAX, Setting, check_fields, of, result_differences, setting
from psl_repro.trials.conditions import Profile, get_profile
from psl_repro.trials.runner import TrialSettings


def _override(name: str, note: str = "", **kw) -> dataclasses.Field:
    """A run's override of PSL parameter ``name``: its definition in ``PSLParams`` (type, bounds,
    choices, default, help), None when the run keeps the default."""
    s = next(x for x in of(PSLParams) if x.name == name)
    s = dataclasses.replace(s, help=s.help + note, optional=True, grid="list", **kw)
    return dataclasses.field(default=None, metadata={"setting": s})


@dataclass(frozen=True)
class PSLOverrides:
    """PSL parameters a run may change from the defaults (``PSLParams``; None: the default).

    Each is the ``PSLParams`` setting of that name; ``laser_width`` sets the width of the laser
    dimensions in ``widths``. :func:`psl_params` applies them.
    """

    confidence: str | None = _override("confidence")
    selection: str | None = _override("selection", " (kNN: max, docs/baselines.md)")
    laser_width: float | None = dataclasses.field(default=None, metadata={"setting": Setting(
        "", float, WIDTH_LASER, "membership width ε of the laser dimensions (m)", "Section 5", lo=0.0, lo_open=True,
        optional=True, grid="list")})
    alpha_hat: float | None = _override("alpha_hat")
    train_skip: int | None = _override("train_skip", "; the kNN baseline leaves out the same targets "
                                       "(docs/baselines.md)", cli="--train-skip")
    train_order: str | None = _override("train_order", cli="--train-order")
    parent_choice: str | None = _override("parent_choice", cli="--parent-choice")

    def __post_init__(self):
        check_fields(self)

    def pairs(self) -> tuple[tuple[str, object], ...]:
        """The overrides given, as (name, value) pairs sorted by name (how ``config_json`` stores them)."""
        return tuple((k, getattr(self, k)) for k in PSL_OVERRIDES if getattr(self, k) is not None)

    @classmethod
    def from_pairs(cls, pairs) -> "PSLOverrides":
        """The overrides of (name, value) pairs (``config_json``'s ``psl_overrides``, a sweep point);
        ValueError naming an unknown parameter."""
        d = {}
        for k, v in pairs:
            if k not in PSL_OVERRIDES:
                raise ValueError(f"psl override: unknown parameter {k!r} (known: {', '.join(PSL_OVERRIDES)})")
            d[k] = v
        return cls(**d)


#: PSL parameters a run (or a sweep point) may change from the paper's, sorted by name.
PSL_OVERRIDES = tuple(sorted(s.name for s in of(PSLOverrides)))


@dataclass(frozen=True)
class RunConfig:
    profile: str = setting("paper", "paper (8 epochs, 20 repetitions, 360 trials, the check with 10 runs per "
                           "behaviour) or quick (2 epochs, 1 repetition, 18 trials, no check)",
                           "Section 5", cli="--profile", grid="top")
    seed: int = setting(0, "run seed (demonstrations, training, trial seeds; psl_repro/seeding.py)", lo=0, hi=SEED_MAX, cli="--seed", grid="list")
    map_path: str | None = setting(None, "a floor-plan TOML file (default: the built-in apartment); compared on "
                                   "--resume by its content (map_id), not its path", kind=os.PathLike, optional=True,
                                   results=False)
    settings: TrialSettings = field(default_factory=TrialSettings)
    epochs: int | None = setting(None, "training epochs (default: the profile's)", "Section 5", kind=int, lo=1,
                                 hi=MAX_COUNT, optional=True, cli="--epochs", grid="list")
    repetitions: int | None = setting(None, "repetitions per condition and mode (default: the profile's)",
                                      "Section 5", kind=int, lo=1, hi=MAX_COUNT, optional=True, cli="--repetitions",
                                      grid="list")
    learner: str = setting("psl", "psl, knn: the nearest-neighbour baseline, or gru: the recurrent baseline "
                           "(needs the neural extra)", "docs/baselines.md",
                           choices=LEARNERS, cli="--learner", grid="list")
    knn_k: int = setting(1, "with learner knn: neighbours per context", "docs/baselines.md", lo=1, hi=MAX_COUNT,
                         cli="--knn-k")
    psl_overrides: PSLOverrides = field(default_factory=PSLOverrides)
    demos_per_behavior: int = setting(4, "demonstrations per behaviour used: the first N of the 4 recorded (training, "
                                      "the check, goal percepts and places follow)", "Section 5; docs/perturbations.md",
                                      lo=1, hi=4, cli="--demos-per-behavior", grid="list", legacy=4)
    demo_standing: float = setting(0.4, "mean time (s) the teleoperator stands at the start before touching the stick; "
                                   "each demonstration draws ±0.2 s around it (study factor, docs/coherence.md)",
                                   "psl_repro/demos/teleop.py; docs/coherence.md", kind=float, lo=0.2, hi=10.0,
                                   grid="list", legacy=0.4)
    demo_laser_noise: float = setting(0.01, "laser range noise of the demonstrations (sd, m); 0: noise-free "
                                      "demonstrations, as a simulated laser in MRDS would record them (study factor)",
                                      "Section 5; docs/coherence.md", kind=float, lo=0.0, hi=1.0, grid="list",
                                      legacy=0.01)
    verify_runs: int | None = setting(None, "the paper's demonstration check: N overt runs per behaviour with PSL "
                                      "trained on that behaviour alone (default: the profile's; 0 skips it)",
                                      "Section 5", kind=int, lo=0, hi=1000, optional=True, cli="--verify-runs",
                                      grid="list")
    strict_verify: bool = setting(False, "a behaviour that fails the demonstration check stops the run "
                                  "(default: a warning)", "Section 5", cli="--strict-verify", results=False)

    def __post_init__(self):
        check_run_options(self)

    def resolved_profile(self) -> Profile:
        p = get_profile(self.profile)
        return Profile(
            p.name,
            epochs=p.epochs if self.epochs is None else self.epochs,
            repetitions=p.repetitions if self.repetitions is None else self.repetitions,
            verify_runs=p.verify_runs if self.verify_runs is None else self.verify_runs,
        )

    def to_json(self, map_id: str) -> str:
        d = asdict(self)
        d["map_id"] = map_id
        d["map_path"] = None if self.map_path is None else str(self.map_path)
        d["psl_overrides"] = [list(x) for x in self.psl_overrides.pairs()]
        p = self.resolved_profile()
        d["epochs"], d["repetitions"], d["verify_runs"] = p.epochs, p.repetitions, p.verify_runs
        return json.dumps(d, sort_keys=True)


@dataclass(frozen=True)
class Execution:
    """How a run or sweep is executed; none of these changes what it logs."""

    workers: int | None = setting(None, "worker processes (default: all CPUs)", kind=int, lo=1, hi=1024,
                                  optional=True, cli="--workers", results=False)
    no_report: bool = setting(False, "log only: no printed tables, figures or report (draw them later with "
                              "figures --db LOG --out DIR --report)", cli="--no-report", results=False)


#: How ``recognize`` holds demonstrations out (docs/recognition.md).
HOLDOUTS = ("leave-one-out",)
#: σ of eq. 15 swept by ``recognize``: five values, as the reference's PslRecognitionApp swept five
#: (its 0.5-4 scaled errors in metres; our δ lies in [0, 1]), around the trials' 0.1.
RECOGNITION_SIGMAS = (0.025, 0.05, 0.1, 0.2, 0.4)


@dataclass(frozen=True)
class RecognitionSettings:
    """``recognize``: recognising a behaviour while it is shown (docs/recognition.md)."""

    holdout: str = setting("leave-one-out", "each demonstration is recognised by a model trained on the others",
                           "docs/recognition.md", choices=HOLDOUTS, cli="--holdout")
    sigmas: tuple = setting(RECOGNITION_SIGMAS, "the widths σ of the context-confidence update to sweep (each > 0)",
                            "eq. 15", kind=float, lo=0.0, lo_open=True, cli="--sigma")
    nested: bool = setting(False, "choose σ without the test set: per held-out demonstration, an inner "
                                  "leave-one-out over the other demonstrations picks σ, and the held-out result is "
                                  "reported at that σ (one model per pair of left-out demonstrations)",
                           "docs/recognition.md", cli="--nested")

    def __post_init__(self):
        s = {x.name: x for x in of(RecognitionSettings)}
        try:
            s["holdout"].check(self.holdout, "--holdout")
            if not self.sigmas:
                raise ValueError("--sigma: needs at least one value")
            for v in self.sigmas:
                s["sigmas"].check(v, "--sigma")
        except ValueError as exc:
            raise UsageError(str(exc)) from None


#: Every setting, by group (docs/settings.md).
SETTINGS: dict[str, tuple[Setting, ...]] = {
    "run": of(RunConfig),
    "trial": of(TrialSettings),
    "psl": of(PSLOverrides),
    "execution": of(Execution),
    "recognition": of(RecognitionSettings),
}


def find(name: str) -> Setting:
    """The definition of setting ``name`` (any group)."""
    for group in SETTINGS.values():
        for s in group:
            if s.name == name:
                return s
    raise KeyError(name)


def _label(s: Setting) -> str:
    return s.cli or s.name


def check_workers(workers) -> int | None:
    try:
        return find("workers").check(workers, "--workers")
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def check_run_options(config: RunConfig) -> None:
    """The run-level settings of a RunConfig: one UsageError naming a bad value."""
    try:
        check_fields(config, _label)
        if not isinstance(config.psl_overrides, PSLOverrides):
            raise ValueError(f"psl_overrides: expected PSLOverrides, got {type(config.psl_overrides).__name__}")
        psl_params(config.psl_overrides)
        if config.learner == "gru":
            check_torch()
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def check_torch() -> None:
    """Training the recurrent baseline needs PyTorch (the neural extra): ValueError naming what to
    install when it is missing (its trained models run without it)."""
    import importlib.util

    if importlib.util.find_spec("torch") is None:
        from psl_repro.baselines.gru import INSTALL

        raise ValueError(f"--learner gru: needs PyTorch; install it with {INSTALL}")


def psl_params(overrides: PSLOverrides | None = None) -> PSLParams:
    """The PSL parameters of a run, the one place ``train``, ``run-all``, the demonstration check
    and a sweep point build them: ``PSLParams``' defaults (the paper's as run) with the robot's
    widths, 0.15 rad/s, 0.2 m/s and 1.6 m per laser sector (Section 5), and ``overrides`` applied."""
    o = dict(overrides.pairs()) if overrides is not None else {}
    widths = default_widths(laser=float(o.pop("laser_width"))) if "laser_width" in o else default_widths()
    return PSLParams(widths=tuple(widths), **o)


def settings_differences(old_json: str, new_json: str) -> list[str]:
    """The result-changing settings on which two runs' ``config_json`` differ (``--resume``)."""
    old, new = json.loads(old_json), json.loads(new_json)
    flat = [s for group in SETTINGS.values() for s in group]
    return result_differences(old, new, flat, {"settings": SETTINGS["trial"]})


def with_legacy(logged: dict) -> dict:
    """A log's trial settings, with the value the code of its time used for each setting it
    predates (``Setting.legacy``); {} for a log without settings (not a run-all log)."""
    if not logged:
        return {}
    legacy = {s.name: s.legacy for s in SETTINGS["trial"] if s.has_legacy}
    return {**legacy, **logged}


def logged_trial_settings(con) -> dict:
    """The one reader of a log's trial settings: what the run logged, with the legacy value of
    each setting it predates; {} for a log without a run-all configuration."""
    from psl_repro import eventlog

    return with_legacy(eventlog.logged_settings(con))


def settings_markdown() -> str:
    """docs/settings.md, generated from the definitions (``python -m psl_repro.config > docs/settings.md``)."""
    from psl_repro.settings import markdown_table

    return (
        "# Settings\n\n"
        "Generated from the definitions (`psl_repro/config.py`, `psl_repro/trials/runner.py`) by\n"
        "`python -m psl_repro.config > docs/settings.md`; a test fails when this file differs. Each\n"
        "setting is defined once, with its type, default, bounds or choices, help and the paper's\n"
        "section; the command-line options, the sweep grid's checks, what `--resume` compares and\n"
        "this table come from that definition (`psl_repro/settings.py`).\n\n"
        "Groups: `run` (RunConfig), `trial` (TrialSettings, in `config_json` under `settings`),\n"
        "`psl` (PSL parameters a run or sweep point may change: `psl_overrides`), `execution`\n"
        "(how a run is executed; never changes the log), `recognition` (`recognize`, docs/recognition.md). A `[grid]` list may vary the settings\n"
        "marked so (docs/sweeps.md). `--resume` refuses a run whose settings differ, except those\n"
        "that cannot change results (`map_path`: the map is compared by content, `strict_verify`,\n"
        "`workers`).\n\n"
        + markdown_table(SETTINGS.items()) + "\n"
    )


if __name__ == "__main__":
    print(settings_markdown(), end="")
