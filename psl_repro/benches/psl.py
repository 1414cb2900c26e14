"""``python -m psl_repro bench psl``: PSL training and prediction speed.

First on the 12 simulated demonstrations of the default apartment (the paper's setting,
Section 5), then on a synthetic set, with growth measurements. The synthetic set has 12
demonstrations (3 contexts x 4), 400-700 steps each, 22 dimensions: smooth laser-like
signals in [0, 16] m and speed-like commands, each demonstration a time-warped, noisy
replay of its behaviour's underlying route.
"""

from __future__ import annotations

import time

import numpy as np

from psl_repro.benches import describe_us, timings_us
from psl_repro.psl import PSL, PSLParams

CONTEXTS = ("ToKitchen", "ToTV", "GoOut")
WIDTHS = (0.15, 0.2) + (1.6,) * 20  # u_ang, u_lin, 20 laser sectors


def synthetic_demos(seed: int = 0, per_context: int = 4) -> list[tuple[str, np.ndarray]]:
    """Deterministic synthetic demonstrations ``[(context, events (T, 22)), ...]``."""
    demos = []
    for ctx, child in zip(CONTEXTS, np.random.SeedSequence(seed).spawn(len(CONTEXTS))):
        route_seq, reps_seq = child.spawn(2)
        brng = np.random.default_rng(route_seq)
        # the behaviour's route: sector profiles and command profiles as functions of s in [0, 1]
        freq = brng.uniform(0.3, 1.5, size=(3, 20))
        phase = brng.uniform(0, 2 * np.pi, size=(3, 20))
        amp = brng.uniform(0.5, 3.0, size=(3, 20))
        level = brng.uniform(2.0, 9.0, size=20)
        ang_f, ang_p = brng.uniform(0.5, 2.0), brng.uniform(0, 2 * np.pi)
        for rep_rng in (np.random.default_rng(s) for s in reps_seq.spawn(per_context)):
            T = int(rep_rng.integers(400, 701))
            # a smooth time warp: the operator's speed varies along the route
            v = 1.0 + 0.3 * np.sin(2 * np.pi * (rep_rng.uniform(0.5, 1.5) * np.linspace(0, 1, T) + rep_rng.uniform(0, 1)))
            s = np.cumsum(v)
            s = (s - s[0]) / (s[-1] - s[0])
            laser = level + np.einsum("kj,tkj->tj", amp, np.sin(2 * np.pi * freq[None] * s[:, None, None] + phase[None]))
            laser += rep_rng.normal(0, 0.01, size=laser.shape)
            u_lin = 0.5 * v + 0.1 * np.sin(2 * np.pi * 2 * s) + rep_rng.normal(0, 0.003, T)
            u_ang = 0.8 * np.sin(2 * np.pi * ang_f * s + ang_p) + rep_rng.normal(0, 0.003, T)
            ev = np.empty((T, 22))
            ev[:, 0] = np.clip(u_ang, -1.5, 1.5)
            ev[:, 1] = np.clip(u_lin, -1.0, 1.0)
            ev[:, 2:] = np.clip(laser, 0.0, 16.0)
            ev[0, :2] = 0.0  # e_0 has a zero previous command
            demos.append((ctx, ev))
    return demos


def _train(demos, seed: int, epochs: int = 8) -> tuple[PSL, list, float]:
    contexts = tuple(dict.fromkeys(c for c, _ in demos))
    psl = PSL(PSLParams.text(widths=WIDTHS), contexts, random_state=seed)  # every event taught, as before
    t0 = time.perf_counter()
    recs = psl.fit(demos, epochs=epochs).records_
    return psl, recs, time.perf_counter() - t0


def _predict_times(psl: PSL, demos, seed: int, n: int) -> tuple[np.ndarray, float]:
    """Per-step predict() times (µs) for overt-style histories, and the mean number of matches.

    The history is a sliding 40-event window over a perturbed replay of one demonstration,
    as the robot would see it in closed loop.
    """
    rng = np.random.default_rng(seed + 1)
    lam = {c: (1.0 if c == demos[1][0] else 0.1) for c in psl.contexts}
    ev = demos[1][1] + np.random.default_rng(seed + 2).normal(0, 0.05, demos[1][1].shape)
    T = ev.shape[0]
    matches = []

    def step(i: int) -> None:
        t = 1 + i % (T - 1)
        matches.append(psl.predict(ev[max(0, t - 40) : t], lam, rng).n_matching)

    return timings_us(step, n), float(np.mean(matches))


def report_training(psl: PSL, recs, secs: float, label: str) -> None:
    s = psl.summary()
    print(f"training on {label}, {len(recs)} epochs: {secs:.1f} s  ->  {s['n_hypotheses']} hypotheses "
          f"({s['n_roots']} roots, mean length {s['mean_length']:.2f}, max {s['max_length']})")
    print("  per epoch: " + ", ".join(f"{r.n_hypotheses} ({r.correct_fraction:.0%})" for r in recs))
    print(f"  length histogram: {s['length_histogram']}")


def run_synthetic(seed: int = 0, quick: bool = False, part=print) -> None:
    """Training and prediction on the synthetic set, and growth with more training data."""
    epochs = 2 if quick else 8
    n = 300 if quick else 2000
    part("synthetic set: training and prediction")
    base = synthetic_demos(seed)
    steps = sum(len(e) - 1 for _, e in base)
    print(f"synthetic set: {len(base)} demonstrations, {steps} teach steps per epoch, 22 dimensions")
    psl, recs, secs = _train(base, seed, epochs)
    report_training(psl, recs, secs, "the synthetic set")
    t, nm = _predict_times(psl, base, seed, n)
    print(f"predict step ({len(psl)} hypotheses, {nm:.0f} matching on average): " + describe_us(t))
    factors = (1, 2) if quick else (1, 2, 4)
    # Two ways a library grows. New routes: more places to match against, each query still
    # matches about as many hypotheses. More replays of the same routes: every replay adds
    # hypotheses that match, so the work per prediction grows with them (it is the algorithm).
    series = {
        "new routes": lambda f: [d for k in range(f) for d in synthetic_demos(seed + 1000 * k)],
        "more replays": lambda f: synthetic_demos(seed, per_context=4 * f),
    }
    if quick:  # the quick bench keeps one series (under a minute in all); --full measures both
        series = {"new routes": series["new routes"]}
    for name, make in series.items():
        part(f"synthetic set: growth, {name}")
        print(f"growth with training data, {name} ({epochs} epochs each):")
        print(f"  {'data':>5} {'hypotheses':>11} {'train s':>8} {'matching':>9} {'predict median µs':>18} {'p95 µs':>8}")
        for f in factors:
            lib, tsec = (psl, secs) if f == 1 else _train(make(f), seed, epochs)[0::2]
            t, nm = _predict_times(lib, base, seed, n)
            print(f"  {f:>4}x {len(lib):>11} {tsec:>8.1f} {nm:>9.0f} {np.median(t):>18.1f} {np.percentile(t, 95):>8.1f}", flush=True)


def run(seed: int = 0, quick: bool = True, part=print) -> None:
    from psl_repro.demos.record import demo_training_set, record_demonstrations
    from psl_repro.experiment import train_model
    from psl_repro.world.floorplan import load_map

    epochs = 2 if quick else 8
    part("simulated demonstrations: recording and training")
    demos = record_demonstrations(load_map(), seed=seed)
    training = demo_training_set(demos)
    steps = sum(len(e) - 1 for _, e in training)
    print(f"simulated demonstrations: {len(training)}, {steps} teach steps per epoch")
    psl, recs, secs = train_model(demos, epochs, seed)
    report_training(psl, recs, secs, "the simulated demonstrations")
    part("simulated demonstrations: prediction")
    t, nm = _predict_times(psl, training, seed, 300 if quick else 2000)
    print(f"predict step ({len(psl)} hypotheses, {nm:.0f} matching on average, perturbed replay of a "
          f"{training[1][0]} demonstration, 40-event history): " + describe_us(t))
    run_synthetic(seed, quick, part)
