"""The compiled twins of goal membership (``goals.best_membership``, the sensory classifier's
and the analysis'; docs/psl.md, Trials).

Bit-identical to their numpy reference, by the rules of ``psl_repro/kernels`` (its docstring;
docs/performance.md, "Compiled kernels"; tests/test_kernels.py).
"""

from __future__ import annotations

import numpy as np

from psl_repro import kernels
from psl_repro.kernels import jit

load = kernels.loader(__name__)


@jit(inline=True)
def _best_membership(P, Q, width, zero, one, inf):
    """For each percept ``P[i]`` the prototype ``Q[j]`` with the smallest
    ``max_s |P[i, s] - Q[j, s]|`` (ties: the first) and its membership ``max(0, 1 - d / width)``,
    all in the type of ``zero``, ``one``, ``inf`` and ``width`` (numpy's float32 arithmetic for
    float32 inputs). A prototype stops being compared once its distance cannot be the smallest;
    the inputs hold no NaN (the caller checks)."""
    T, S = P.shape
    n = Q.shape[0]
    best = np.zeros(T)
    arg = np.full(T, -1, dtype=np.int64)
    if n == 0:
        return best, arg
    for i in range(T):
        bd = inf
        bj = -1
        for j in range(n):
            m = abs(P[i, 0] - Q[j, 0])
            for s in range(1, S):
                v = abs(P[i, s] - Q[j, s])
                if v > m:
                    m = v
                if m >= bd:
                    break
            if m < bd or bj < 0:
                bd = m
                bj = j
        arg[i] = bj
        best[i] = max(zero, one - bd / width)
    return best, arg


@jit
def best_membership(P, Q, width):
    """``trials.goals.best_membership`` in float64 (the classifier's)."""
    return _best_membership(P, Q, width, 0.0, 1.0, np.inf)


@jit
def best_membership32(P, Q, width):
    """``trials.goals.best_membership`` in float32 (the analysis'): the distances, the quotient
    and the difference in single precision, as numpy computes them for float32 arrays."""
    w = np.float32(width)
    return _best_membership(P, Q, w, np.float32(0.0), np.float32(1.0), np.float32(np.inf))
