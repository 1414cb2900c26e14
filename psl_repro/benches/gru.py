"""``python -m psl_repro bench gru`` (also ``bench trial --learner gru``): the recurrent baseline's
training time and per-step cost (docs/baselines.md, docs/performance.md).

Targets (issue 31): training on the 12 demonstrations <= 60 s on 2 cores (``--full``: the run's
training, early stopping and all; quick: capped at a few epochs, no verdict), and a covert step
<= 500 µs, the trial's sensory place estimate included (it runs once at the trial's end, and is
spread over its steps here).
"""

from __future__ import annotations

import time

import numpy as np


def run(seed: int = 0, quick: bool = True, part=print) -> None:
    import importlib.util

    from psl_repro.benches import describe_us, target
    from psl_repro.config import psl_params
    from psl_repro.demos.record import record_demonstrations
    from psl_repro.events import default_widths
    from psl_repro.experiment import demo_classifier, demo_places
    from psl_repro.learners import fit_gru
    from psl_repro.trials.conditions import Profile, trial_list
    from psl_repro.trials.runner import TrialContext, TrialSettings, run_trial
    from psl_repro.world.floorplan import load_map

    if importlib.util.find_spec("torch") is None:
        print('gru: skipped, PyTorch is not installed (pip install -e ".[neural]", README)')
        return
    plan = load_map()
    demos = record_demonstrations(plan, seed=seed)
    part("training")
    cap = 5 if quick else None
    c0 = time.process_time()
    gru, recs, secs = fit_gru(demos, default_widths(), seed, skip=psl_params().train_skip, max_epochs=cap)
    cpu = time.process_time() - c0
    best = gru.facts.get("best_epoch")
    verdict = f"  ({target(secs, 60.0, 's')})" if cap is None else "  (capped at 5 epochs: no verdict; --full trains as a run)"
    print(f"gru training on {len(demos)} demonstrations: {secs:.1f} s wall, {cpu:.1f} s CPU, best epoch {best}, "
          f"{len(recs)} epochs on all{verdict}")
    settings = TrialSettings(max_steps=300 if quick else 1000)
    specs = trial_list(plan, Profile("bench", 1, repetitions=1), seed)
    ctx = TrialContext(plan, gru, demo_classifier(demos, plan), settings, "bench", "bench", demo_places(demos))
    per_mode = 2 if quick else 6
    for mode in ("overt", "covert"):
        part(f"{mode} steps")
        steps, whole, n = [], 0.0, 0
        for spec in [s for s in specs if s.mode == mode][:per_mode]:
            t0 = time.perf_counter()
            r = run_trial(spec, ctx, step_times=steps)
            whole += time.perf_counter() - t0
            n += r.row["n_steps"]
        st = np.array(steps) * 1e6
        per = whole / max(n, 1) * 1e6
        tail = f"  ({target(per, 500.0)})" if mode == "covert" else ""
        print(f"gru {mode} step ({per_mode} trials): {describe_us(st)}; whole trial per step {per:.1f} µs{tail}")
