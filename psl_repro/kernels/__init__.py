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
    return _numba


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
