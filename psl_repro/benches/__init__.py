"""``python -m psl_repro bench [NAME ...] [--full]``: benchmarks that print their figures.

Performance targets live here, not in timed unit tests. The benches sit at the experiment
layer (they use the world, PSL, the trial runners and ``experiment.train_model``), so the
lower layers import none of this. Each benchmark is a module with ``run(seed, quick, part)``
that prints its own figures; ``part(text)`` prints one progress line per part. The default
is the quick sizes (under a minute on 2 cores); ``--full`` runs the full sizes (about 10
minutes). A figure printed beside a target is marked ``ok`` or ``MISSED``.
"""

from __future__ import annotations

import importlib
import time

import numpy as np

from psl_repro.errors import UsageError

#: name -> module under psl_repro.benches
BENCHMARKS: dict[str, str] = {
    "psl": "psl_repro.benches.psl",
    "trial": "psl_repro.benches.trial",
    "laser": "psl_repro.benches.laser",
    "knn": "psl_repro.benches.knn",
    "gru": "psl_repro.benches.gru",
    "sweep": "psl_repro.benches.sweep",
    "explore": "psl_repro.benches.explore",
    "env": "psl_repro.benches.env",
    "start": "psl_repro.benches.start",
}


def timings_us(fn, n: int, warmup: int = 5) -> np.ndarray:
    """Per-call wall times of ``fn(i)`` in microseconds, after a warm-up."""
    for i in range(warmup):
        fn(i)
    out = np.empty(n)
    for i in range(n):
        t0 = time.perf_counter()
        fn(i)
        out[i] = time.perf_counter() - t0
    return out * 1e6


def calibrate(repeats: int = 15) -> float:
    """Median µs of a fixed workload shaped like a trial step (small numpy reductions, a gather
    and a short Python loop), timed in this process: the unit the benches' ratios are in, so
    that figures from a machine that is busier or slower today stay comparable (±30 % drift
    in absolute times is common on shared VMs)."""
    rng = np.random.default_rng(0)
    X = rng.random((22, 4000))
    q = rng.random((22, 1))
    idx = rng.integers(0, 4000, 1500)

    def work(_i):
        a = X.take(idx, axis=1)
        a -= q
        np.abs(a, out=a)
        m = a.max(axis=0)
        s = 0.0
        for v in m[:300].tolist():
            s += v
        return s + float(np.cumsum(m)[-1])

    return float(np.median(timings_us(work, repeats, warmup=3)))


def in_units(us: float, unit_us: float | None) -> str:
    """``= N.NN units`` of the calibration workload, or nothing without one."""
    return "" if not unit_us else f" = {us / unit_us:.2f} units"


def describe_us(samples: np.ndarray) -> str:
    return f"median {np.median(samples):8.1f} µs   p95 {np.percentile(samples, 95):8.1f} µs   (n={len(samples)})"


#: the targets missed in this process since ``main`` started (``bench --enforce`` fails on any)
MISSED: list[str] = []


def target(value: float, limit: float, unit: str = "µs") -> str:
    """``target <= limit unit`` with the verdict: ``ok``, or ``MISSED`` when ``value`` exceeds it."""
    if value > limit:
        MISSED.append(f"{value:g} > {limit:g} {unit}")
    return f"target <= {limit:g} {unit}: {'ok' if value <= limit else 'MISSED'}"


def main(names: list[str], seed: int = 0, quick: bool = True, learner: str = "psl", profile: bool = False,
         enforce: bool = False) -> int:
    """Run the benchmarks ``names`` (all by default); 0, or with ``enforce`` a CheckFailed naming the
    targets missed."""
    if learner in ("knn", "gru"):  # ``bench trial --learner knn``: the baseline's steps (kNN's beside PSL's)
        names = [learner if n == "trial" else n for n in names] or [learner]
    unknown = [n for n in names if n not in BENCHMARKS]
    if unknown:
        raise UsageError(f"unknown benchmark {unknown[0]!r} (known: {', '.join(BENCHMARKS)})")
    if profile and any(n != "trial" for n in names):
        raise UsageError(f"--cprofile: only bench trial has a profile, not {next(n for n in names if n != 'trial')!r}")
    chosen = names or (["trial"] if profile else list(BENCHMARKS))
    size = "quick sizes; --full runs the full sizes, about 10 minutes" if quick else "full sizes"
    print(f"bench: {', '.join(chosen)} ({size})", flush=True)
    unit = calibrate()
    print(f"calibration unit: {unit:.1f} µs (a fixed numpy and Python workload timed now, in this process; "
          "ratios to it travel between machines and busy days better than absolute times)", flush=True)
    t_all = time.perf_counter()
    MISSED.clear()
    for name in chosen:
        t0 = time.perf_counter()
        print(f"== bench {name} ==", flush=True)

        def part(text: str, _name=name, _t0=t0) -> None:
            print(f"-- [{_name} {time.perf_counter() - _t0:5.1f} s] {text}", flush=True)

        extra = {"profile": True} if profile else {}
        if name == "trial":
            extra["unit_us"] = unit
        if name == "explore" and name in names:  # asked for by name: it must run, not skip
            extra["required"] = True
        importlib.import_module(BENCHMARKS[name]).run(seed=seed, quick=quick, part=part, **extra)
        print(f"== bench {name}: {time.perf_counter() - t0:.1f} s ==", flush=True)
        print(flush=True)
    print(f"bench: done in {time.perf_counter() - t_all:.1f} s", flush=True)
    if enforce and MISSED:
        from psl_repro.errors import CheckFailed

        raise CheckFailed(f"bench --enforce: {len(MISSED)} target(s) MISSED ({'; '.join(MISSED)})")
    return 0
