"""Compiled kernels for the per-step hot loops, with the pure-numpy code as the reference
(docs/performance.md, "Compiled kernels").

Matching (eq. 6) and the laser cast run about thirty small numpy calls per step, whose fixed
cost is most of a step. With numba installed (``pip install -e ".[fast]"``), each becomes one
compiled loop that does the same IEEE operations in the same order, so results are identical
to the last bit (``tests/test_kernels.py`` checks both paths against each other, and the
pinned digests of ``tests/test_performance.py`` hold with either). Sines, cosines and
arctangents stay in numpy, whose implementations a compiled loop need not match.

``PSL_REPRO_KERNELS`` picks the backend: ``numba`` (the default when numba imports) or
``numpy``. It is read when a PSL library or a world is made, not per step.
"""

from __future__ import annotations

import os

from psl_repro.errors import UsageError

BACKENDS = ("numba", "numpy")
ENV = "PSL_REPRO_KERNELS"


def _numba_module():
    try:
        from psl_repro.kernels import _numba
    except ImportError:  # numba not installed: the numpy path
        return None
    _note_compiles()
    return _numba


_noted: list = []


def _note_compiles() -> None:
    """numba compiles a kernel on its first call and caches it on disk (``cache=True``): the
    first run after an install or an update pauses while it compiles (about 15 s of CPU), later
    runs load the cache. Say so on stderr, in the main process: a line when the first kernel
    compiles, and one with the time when the process ends."""
    import multiprocessing

    if _noted or multiprocessing.parent_process() is not None:
        return
    import atexit
    import sys
    import time

    from numba.core import event

    state = {"depth": 0, "n": 0, "seconds": 0.0, "t0": 0.0}

    class Note(event.Listener):
        def on_start(self, ev):
            if state["depth"] == 0:
                if state["n"] == 0:
                    print("kernels: compiling the numba kernels (once; later runs load them from numba's cache)",
                          file=sys.stderr, flush=True)
                state["t0"] = time.perf_counter()
            state["depth"] += 1

        def on_end(self, ev):
            state["depth"] -= 1
            if state["depth"] == 0:
                state["n"] += 1
                state["seconds"] += time.perf_counter() - state["t0"]

    def done():
        if state["n"]:
            print(f"kernels: compiled {state['n']} numba kernel(s) in {state['seconds']:.1f} s", file=sys.stderr,
                  flush=True)

    event.register("numba:compile", Note())
    atexit.register(done)
    _noted.append(True)


def requested() -> str | None:
    """The backend ``PSL_REPRO_KERNELS`` asks for, or None when it is unset or empty."""
    v = os.environ.get(ENV, "").strip()
    if not v:
        return None
    if v not in BACKENDS:
        raise UsageError(f"{ENV}={v!r}: expected one of {', '.join(BACKENDS)}")
    return v


def load(name: str | None = None):
    """The compiled kernels module for backend ``name`` (default: the environment's choice),
    or None for the numpy path. Asking for numba without numba installed is an error."""
    name = requested() if name is None else name
    if name is not None and name not in BACKENDS:
        raise UsageError(f"kernel backend {name!r}: expected one of {', '.join(BACKENDS)}")
    if name == "numpy":
        return None
    mod = _numba_module()
    if mod is None and name == "numba":
        raise UsageError(f"{ENV}=numba, but numba is not installed (pip install -e \".[fast]\")")
    return mod


def active(name: str | None = None) -> str:
    """The name of the backend ``load(name)`` gives."""
    return "numpy" if load(name) is None else "numba"


def loaded():
    """The compiled kernels if this process has already loaded them (a run that trained or ran
    trials here), else None. For work done once per process, such as a report: importing numba
    and loading its cache there costs more (about 0.8 s) than the kernel saves. Either way the
    results are the same bits."""
    import sys

    if requested() == "numpy" or "psl_repro.kernels._numba" not in sys.modules:
        return None
    return load()


class Backed:
    """For an object holding its backend in ``self._kernels`` (a PSL library, the kNN
    baseline): pickled by the backend's name, loaded again on the other side (a worker)."""

    _kernels = None

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state["_kernels"] = "numpy" if self._kernels is None else "numba"
        return state

    def __setstate__(self, state: dict) -> None:
        name = state.pop("_kernels")
        self.__dict__.update(state)
        self._kernels = load(name)
