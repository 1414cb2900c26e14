"""``python -m psl_repro bench trial``: per-step cost of overt and covert trials, and log writes.

Trains the paper's model (8 epochs; 2 in the quick bench) on the default apartment's demonstrations, then times
every step of a few trials per mode. An overt step is physics + laser + PSL (prediction and
the per-context predictions for delta) + log buffering; a covert step is PSL + dead
reckoning + log buffering.
"""

from __future__ import annotations

import time

import duckdb
import numpy as np

from psl_repro import kernels

from psl_repro.benches import describe_us, in_units, target

#: median step targets (paper-profile model, 2 cores, idle; issue 38; docs/performance.md)
STEP_TARGET_US = {"overt": 150.0, "covert": 90.0}
TRAIN_TARGET_S = 10.0  # 8 epochs on the 12 demonstrations

#: (part, the functions whose cumulative time it is, the parts inside them to subtract), for
#: ``bench trial --profile``; the functions are (file suffix, name)
PARTS = (
    ("laser cast", [("world/laser.py", "scan")], ()),
    ("pymunk step and speed controller", [("world/robot.py", "step")], ("laser cast",)),
    # with the compiled kernels the per-context predictions come out of the control prediction's pass
    ("PSL prediction for control", [("psl/library.py", "predict_with_contexts")],
     ("per-context predictions (eq. 14)",)),
    ("per-context predictions (eq. 14)", [("psl/library.py", "_context_predictions")], ()),
    ("delta and gamma (eqs. 14-15)", [("psl/signals.py", "observe")], ()),
    ("provenance lookup", [("trials/places.py", "lookup")], ()),
    ("buffering (trial columns)", [("trials/runner.py", "columns")], ("provenance lookup",)),
    ("DuckDB insert", [("eventlog/__init__.py", "write_trial")], ()),
    ("sensory classifier", [("trials/goals.py", "classify")], ()),
)
PARTS_BY_NAME = {name: (funcs, sub) for name, funcs, sub in PARTS}


def step_parts(stats: dict, total: float) -> list[tuple[str, float]]:
    """Seconds per part of ``PARTS`` from ``pstats.Stats(...).stats``, then the rest of ``total``."""
    def cum(name: str) -> float:
        funcs = PARTS_BY_NAME[name][0]
        return sum(v[3] for (fname, _line, fn), v in stats.items()
                   if any(fname.replace("\\", "/").endswith(sfx) and fn == f for sfx, f in funcs))

    out = [(name, max(0.0, cum(name) - sum(cum(s) for s in sub))) for name, _f, sub in PARTS]
    return out + [("the runner's loop and the rest", max(0.0, total - sum(s for _, s in out)))]


def profile_table(ctx, chosen, unprofiled_us: float) -> str:
    """Where a step's time goes: cProfile over ``chosen`` trials (run and logged), as shares
    and as µs per step scaled to the unprofiled median (the profiler's overhead cancels)."""
    import cProfile
    import pstats

    from psl_repro import eventlog
    from psl_repro.trials.runner import run_trial

    con = duckdb.connect(":memory:")  # a fresh log: these trials are logged a second time
    eventlog.create_schema(con)
    prof = cProfile.Profile()
    n_steps = 0
    t0 = time.perf_counter()
    prof.enable()
    for spec in chosen:
        r = run_trial(spec, ctx)
        eventlog.write_trial(con, r.row, r.events, r.signals)
        n_steps += r.row["n_steps"]
    prof.disable()
    total = time.perf_counter() - t0
    parts = step_parts(pstats.Stats(prof).stats, total)
    lines = [f"  {'part':<36} {'share':>6} {'µs/step':>8}"]
    for name, secs in parts:
        share = secs / total if total > 0 else 0.0
        lines.append(f"  {name:<36} {share:6.1%} {share * unprofiled_us:8.1f}")
    lines.append(f"  ({n_steps} steps; µs/step are shares of the unprofiled per-step time {unprofiled_us:.0f} µs, "
                 f"trial and log work included)")
    return "\n".join(lines)


def numpy_step_times(ctx, chosen) -> np.ndarray:
    """Step times (µs) of ``chosen`` trials run on the numpy path (psl_repro/kernels): the
    baseline of the compiled kernels' ratio, measured in the same process."""
    import os

    from psl_repro.trials.runner import run_trial

    psl, saved, env = ctx.psl, ctx.psl._kernels, os.environ.get(kernels.ENV)
    steps: list[float] = []
    try:
        os.environ[kernels.ENV] = "numpy"  # the worlds the trials build read it
        psl._kernels = None
        for spec in chosen:
            run_trial(spec, ctx, step_times=steps)
    finally:
        psl._kernels = saved
        if env is None:
            os.environ.pop(kernels.ENV, None)
        else:
            os.environ[kernels.ENV] = env
    return np.array(steps) * 1e6


def run(seed: int = 0, quick: bool = True, part=print, profile: bool = False, unit_us: float | None = None) -> None:
    from psl_repro import eventlog
    from psl_repro.demos.record import record_demonstrations
    from psl_repro.experiment import demo_classifier, train_model
    from psl_repro.trials.conditions import Profile, trial_list
    from psl_repro.trials.runner import TrialContext, TrialSettings, run_trial
    from psl_repro.world.floorplan import load_map

    plan = load_map()
    part("recording demonstrations and training")
    t0 = time.perf_counter()
    demos = record_demonstrations(plan, seed=seed)
    print(f"12 demonstrations recorded in {time.perf_counter() - t0:.1f} s")
    epochs = 2 if quick else 8
    psl, recs, secs = train_model(demos, epochs, seed)
    print(f"training: {epochs} epochs in {secs:.1f} s -> {len(psl)} hypotheses "
          f"(mean length {psl.summary()['mean_length']:.2f})"
          + (f"   {target(secs, TRAIN_TARGET_S, 's')}" if epochs == 8 else ""))
    ctx = TrialContext(plan, psl, demo_classifier(demos, plan), TrialSettings(), "bench", "bench")
    specs = trial_list(plan, Profile("bench", epochs, repetitions=1), seed)
    per_mode = 3 if quick else 9
    con = duckdb.connect(":memory:")
    eventlog.create_schema(con)
    for mode in ("overt", "covert"):
        chosen = [s for s in specs if s.mode == mode][:per_mode]
        part(f"{len(chosen)} {mode} trials")
        steps, writes, trial_secs, n_steps = [], [], 0.0, 0
        for spec in chosen:
            t1 = time.perf_counter()
            r = run_trial(spec, ctx, step_times=steps)
            trial_secs += time.perf_counter() - t1
            n_steps += r.row["n_steps"]
            t2 = time.perf_counter()
            eventlog.write_trial(con, r.row, r.events, r.signals)
            writes.append(time.perf_counter() - t2)
        st = np.array(steps) * 1e6
        verdict = (target(float(np.median(st)), STEP_TARGET_US[mode]) if epochs == 8 else
                   f"({epochs}-epoch model; the target of {STEP_TARGET_US[mode]:g} µs is for 8 epochs: --full)")
        print(f"{mode} step ({len(chosen)} trials, {len(st)} steps): {describe_us(st)}   {verdict}")
        if unit_us:
            print(f"  median{in_units(float(np.median(st)), unit_us)} of the calibration workload")
        per_step = (trial_secs + sum(writes)) / n_steps * 1e6
        print(f"  whole trials: {trial_secs / len(chosen):.2f} s per trial on average "
              f"({trial_secs / n_steps * 1e6:.0f} µs per step including per-trial work); "
              f"log write {np.median(writes) * 1e3:.1f} ms per trial (median)")
        if kernels.active() == "numba":
            part(f"the {len(chosen)} {mode} trials again with the numpy kernels")
            ref = numpy_step_times(ctx, chosen)
            print(f"  {mode} step with the numpy kernels: median {np.median(ref):.1f} µs; the compiled kernels are "
                  f"{np.median(ref) / np.median(st):.2f}x as fast (median), {ref.mean() / st.mean():.2f}x (mean)")
        else:
            print(f"  kernels: numpy ({kernels.ENV}=numpy, or numba not installed: pip install -e \".[fast]\")")
        if profile:
            part(f"profiling the {len(chosen)} {mode} trials again")
            print(f"{mode} step, where the time goes (cProfile):")
            print(profile_table(ctx, chosen, per_step))
