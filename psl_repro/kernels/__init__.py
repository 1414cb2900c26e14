"""The loader of the compiled kernels: which backend runs the per-step hot loops, and numba's
compiling of them (docs/performance.md, "Compiled kernels").

Matching (eq. 6) and the laser cast run about thirty small numpy calls per step, whose fixed
cost is most of a step. With numba installed (``pip install -e ".[fast]"``), each becomes one
compiled loop that does the same IEEE operations in the same order, so results are identical
to the last bit (``tests/test_kernels.py`` checks both paths against each other, and the
pinned digests of ``tests/test_performance.py`` hold with either). Sines, cosines and
arctangents stay in numpy, whose implementations a compiled loop need not match.

The kernels live beside the numpy code they mirror, each owner's in its ``_compiled.py``
(``psl/_compiled.py``, ``world/_compiled.py``, ``baselines/_compiled.py``,
``trials/_compiled.py``), as plain Python functions marked with :func:`jit`. Each mirrors its
numpy reference line for line in its arithmetic: the same operations in the same order, numpy's
error model, sums in numpy's order (``kernels/sums.py``). Importing them
imports no numba; ``load(module)`` compiles a module's marked functions with numba when the
backend is numba, and gives the module, or None for the numpy path.

``PSL_REPRO_KERNELS`` picks the backend: ``numba`` (the default when numba imports) or
``numpy``. It is read when a PSL library or a world is made, not per step.
"""

from __future__ import annotations

import os
import sys
from types import ModuleType

from psl_repro.errors import UsageError

BACKENDS = ("numba", "numpy")
ENV = "PSL_REPRO_KERNELS"
#: numba's options for a kernel: cached on disk, the GIL released, numpy's error model
#: (a division by zero gives inf or NaN), no fast-math.
JIT = dict(cache=True, nogil=True, error_model="numpy")

_MARK = "__psl_kernel__"
_owners: list[str] = []  # modules that define kernels, in import order
_built: dict[str, ModuleType] = {}  # those compiled with numba in this process
_dispatchers: dict = {}  # a marked function -> its numba dispatcher (one per function)


def jit(fn=None, *, inline: bool = False):
    """Mark ``fn`` as a kernel of its module: compiled by :func:`load` with :data:`JIT` (or
    inlined into the kernels that call it, ``inline=True``), a plain Python function until
    then. Usable bare (``@jit``) or with options (``@jit(inline=True)``)."""

    def mark(f):
        setattr(f, _MARK, dict(inline="always") if inline else JIT)
        if f.__module__ not in _owners:
            _owners.append(f.__module__)
        return f

    return mark(fn) if fn is not None else mark


def _numba_module():
    """numba, or None when it is not installed (the numpy path)."""
    try:
        import numba
    except ImportError:
        return None
    _note_compiles()
    return numba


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


def backend(name: str | None = None) -> str:
    """The backend that runs for ``name`` (default: the environment's choice): numba when it
    is asked for or unset and installed, else numpy. Asking for numba without numba is an
    error."""
    name = requested() if name is None else name
    if name is not None and name not in BACKENDS:
        raise UsageError(f"kernel backend {name!r}: expected one of {', '.join(BACKENDS)}")
    if name == "numpy":
        return "numpy"
    if _numba_module() is None:
        if name == "numba":
            raise UsageError(f"{ENV}=numba, but numba is not installed (pip install -e \".[fast]\")")
        return "numpy"
    return "numba"


def active(name: str | None = None) -> str:
    """The name of the backend ``load(module, name)`` gives."""
    return backend(name)


def _build(module: ModuleType) -> ModuleType:
    """Replace each marked function in ``module``'s namespace (its own and those it imports,
    such as :mod:`psl_repro.kernels.sums`) by its numba dispatcher, once. numba resolves a
    kernel's globals when it compiles it (on its first call), so the kernels call each other
    compiled."""
    if module.__name__ in _built:
        return module
    import numba

    ns = vars(module)
    for key, f in list(ns.items()):
        opts = getattr(f, _MARK, None)
        if opts is None or not callable(f):
            continue
        if f not in _dispatchers:
            _dispatchers[f] = numba.njit(**opts)(f)
        ns[key] = _dispatchers[f]
    _built[module.__name__] = module
    return module


def load(module: ModuleType | str, name: str | None = None) -> ModuleType | None:
    """The kernels of ``module`` (an owner's ``_compiled`` module, or its name) compiled for
    backend ``name`` (default: the environment's choice), or None for the numpy path."""
    if backend(name) == "numpy":
        return None
    if isinstance(module, str):
        import importlib

        module = importlib.import_module(module)
    return _build(module)


def loader(module_name: str):
    """``load`` for one owner's module, for its ``load = kernels.loader(__name__)`` line."""

    def load_owner(name: str | None = None) -> ModuleType | None:
        return load(sys.modules[module_name], name)

    load_owner.__doc__ = f"The kernels of {module_name}, compiled, or None for the numpy path (psl_repro.kernels.load)."
    return load_owner


class _Loaded:
    """Every owner's kernels by name (for :func:`loaded`): ``loaded().best_membership32``."""

    def __getattr__(self, attr: str):
        for owner in _owners:
            mod = sys.modules.get(owner)
            f = None if mod is None else vars(mod).get(attr)
            if getattr(getattr(f, "py_func", f), _MARK, None) is not None:
                return getattr(load(mod), attr)
        raise AttributeError(attr)


def loaded():
    """The compiled kernels (every owner's, by name) if this process has already compiled or
    loaded some (a run that trained or ran trials here), else None. For work done once per
    process, such as a report: importing numba and loading its cache there costs more (about
    0.8 s) than the kernel saves. Either way the results are the same bits."""
    if requested() == "numpy" or not _built:
        return None
    return _Loaded()


class Backed:
    """For an object holding its kernels in ``self._kernels`` (a PSL library, the kNN
    baseline; None: the numpy path): pickled by the kernels' module name, loaded again on the
    other side (a worker)."""

    _kernels = None

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state["_kernels"] = None if self._kernels is None else self._kernels.__name__
        return state

    def __setstate__(self, state: dict) -> None:
        module = state.pop("_kernels")
        self.__dict__.update(state)
        self._kernels = None if module is None else load(module, "numba")
