"""The compiled twin of the kNN baseline's nearest keys (``knn.KNN``; docs/baselines.md).

Bit-identical to their numpy reference, by the rules of ``psl_repro/kernels`` (its docstring;
docs/performance.md, "Compiled kernels"; tests/test_kernels.py).
"""

from __future__ import annotations

import numpy as np

from psl_repro import kernels
from psl_repro.kernels import jit

load = kernels.loader(__name__)


@jit
def nearest_by_context(P, offsets, q):
    """The kNN baseline's nearest key per context (``baselines.knn.KNN``; its reference is
    scipy's cKDTree with ``p=inf``): for context ``c``, rows ``offsets[c]:offsets[c+1]`` of the
    scaled keys ``P``, the smallest ``max_s |P[r, s] - q[s]|``, the first row at it, and how
    many rows share it (the caller asks the tree whenever more than one does, so that a tie
    goes the tree's way). A row is left once it is farther than the best so far, which keeps
    the count exact. The keys hold no NaN (the caller checks). On the paper's 6000 keys this
    plain scan beat a walk along a sorted column."""
    C = offsets.shape[0] - 1
    S = q.shape[0]
    bd = np.full(C, np.inf)
    bj = np.full(C, -1, dtype=np.int64)
    nt = np.zeros(C, dtype=np.int64)
    for c in range(C):
        best = np.inf
        for r in range(offsets[c], offsets[c + 1]):
            m = 0.0
            for s in range(S):
                v = abs(P[r, s] - q[s])
                if v > m:
                    m = v
                if m > best:
                    break
            if m < best:
                best = m
                bj[c] = r
                nt[c] = 1
            elif m == best:
                nt[c] += 1
        bd[c] = best
    return bd, bj, nt
