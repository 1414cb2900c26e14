"""``python -m psl_repro bench start``: the kernels' cold and warm start (docs/performance.md,
"Compiled kernels").

A fresh process runs a small workload that calls every compiled kernel once (PSL training,
matching, prediction, δ and γ, the laser, goal membership, the kNN baseline), three times:
with an empty numba cache (``NUMBA_CACHE_DIR`` a new temporary folder: the cold start, which
compiles), again with that cache (the warm start, which loads it), and on the numpy path
(``PSL_REPRO_KERNELS=numpy``: the interpreter, the imports and the workload without numba).
Each figure is the process's wall time, start to exit.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import tempfile
import time

from psl_repro import kernels
from psl_repro.benches import target

#: s, a warm start's whole process (issue 38: a second run starts training within 2 s)
WARM_TARGET_S = 2.0


#: the parts of :func:`workload`, each calling its own kernels (the test suite compiles them in parallel)
PARTS = ("psl", "rest")


def workload(part: str | None = None) -> None:
    """Every compiled kernel, called once with the argument types a run uses; ``part`` (one of
    :data:`PARTS`) calls only PSL's kernels, or only the others (laser, goals, kNN)."""
    if part not in (None, *PARTS):
        raise ValueError(f"workload part {part!r}: expected one of {', '.join(PARTS)}")
    import numpy as np

    from psl_repro.benches.psl import CONTEXTS, WIDTHS, synthetic_demos

    demos = [(c, e[:60]) for c, e in synthetic_demos(0, per_context=1)]
    rng = np.random.default_rng(0)
    h = demos[0][1][:5]
    if part in (None, "psl"):
        from psl_repro.psl import PSL, ContextConfidence, PSLParams, _compiled

        psl = PSL(PSLParams.text(widths=WIDTHS), list(CONTEXTS), random_state=rng)
        psl.fit(demos, epochs=1)  # teaching: match, root_candidates, teach_records, history_problem
        lam = dict.fromkeys(CONTEXTS, 1.0)
        _, cpreds = psl.predict_with_contexts(h, lam, rng)  # predict_frozen
        psl.match(h)  # match_frozen (the analysis' matching)
        psl.teach(h[:-1], h[-1], CONTEXTS[0], rng)  # the frozen layout is now stale: the next prediction
        psl.predict_with_contexts(h, lam, rng)  # takes the two steps, match and powers
        gamma = ContextConfidence(CONTEXTS, sigma=0.2)
        gamma.observe(h[-1], [cpreds[c] for c in CONTEXTS], psl._w, _compiled.load())  # δ and γ
    if part in (None, "rest"):
        from psl_repro.baselines.knn import KNN, KNNParams
        from psl_repro.trials import _compiled as goal_kernels
        from psl_repro.trials.goals import best_membership
        from psl_repro.world import _compiled as world_kernels
        from psl_repro.world.floorplan import load_map
        from psl_repro.world.laser import Laser

        laser = Laser.for_plan(load_map(), kernels=world_kernels.load())
        _, sectors = laser.scan((1.0, 1.0, 0.3), rng)  # cast_spans, noisy_sectors
        protos = np.stack([sectors, sectors + 0.5])
        best_membership(sectors[None, :], protos, dtype=np.float64, kernels=goal_kernels.load())
        best_membership(sectors[None, :], protos, dtype=np.float32, kernels=goal_kernels.load())
        knn = KNN(KNNParams(widths=WIDTHS), CONTEXTS)
        knn.fit(demos)
        knn.predict_with_contexts(h, dict.fromkeys(CONTEXTS, 1.0), rng)  # nearest_by_context


def _process(env_extra: dict) -> tuple[float, str]:
    env = {**os.environ, **env_extra}
    code = "from psl_repro.benches.start import workload; workload()"
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=900)
    secs = time.perf_counter() - t0
    if r.returncode != 0:
        raise RuntimeError(f"bench start: the workload failed:\n{r.stderr}")
    return secs, r.stderr


def run(seed: int = 0, quick: bool = True, part=print) -> None:
    if kernels.active() != "numba":
        print("kernels: numpy (PSL_REPRO_KERNELS=numpy, or numba not installed): nothing compiles")
        return
    with tempfile.TemporaryDirectory(prefix="psl-repro-numba-cache-") as cache:
        part("cold start: a fresh process with an empty numba cache")
        cold, err = _process({"NUMBA_CACHE_DIR": cache, kernels.ENV: "numba"})
        said = re.findall(r"kernels: compiled (\d+) numba kernel\(s\) in ([0-9.]+) s", err)
        note = f"; it said it compiled {said[-1][0]} kernels in {said[-1][1]} s" if said else ""
        print(f"cold start: {cold:.1f} s (process start to exit){note}")
        part("warm start: the same, with the cache the cold start left")
        warm, err = _process({"NUMBA_CACHE_DIR": cache, kernels.ENV: "numba"})
        quiet = "" if "compil" not in err else " (it compiled again: the cache was not used)"
        print(f"warm start: {warm:.1f} s{quiet}   {target(warm, WARM_TARGET_S, 's')}")
    part("the numpy path: the same process without numba")
    base, _ = _process({kernels.ENV: "numpy"})
    print(f"numpy path: {base:.1f} s; numba's cache costs a warm start {warm - base:+.1f} s")
