"""The compiled twins of the laser (Section 5): ``laser.cast_rays`` after its arctangents,
and ``laser.Laser.scan``'s noise and sector means.

Bit-identical to their numpy reference, by the rules of ``psl_repro/kernels`` (its docstring;
docs/performance.md, "Compiled kernels"; tests/test_kernels.py).
"""

from __future__ import annotations

import math

import numpy as np

from psl_repro import kernels
from psl_repro.kernels import jit
from psl_repro.kernels.sums import pairwise_sum

load = kernels.loader(__name__)


@jit
def cast_spans(rel, pos, one_sided, cos_t, sin_t, period, B, step, a0, back, max_range, span_eps):
    """The span-limited cast of ``laser.cast_rays`` after its arctangents: ``rel`` (n, 4) the
    segments relative to the origin, ``pos`` (n, 2) ``arctan2`` of their ends, ``cos_t`` and
    ``sin_t`` of every beam angle of one turn. Returns the ``B`` beams' ranges."""
    out = np.full(period, max_range)
    two_pi = 2.0 * math.pi
    inv_step = 1.0 / step
    shift = (a0 - back) / step
    has_sides = one_sided.shape[0] > 0
    for s in range(rel.shape[0]):
        ex = rel[s, 2] - rel[s, 0]
        ey = rel[s, 3] - rel[s, 1]
        cross = rel[s, 0] * ey - rel[s, 1] * ex
        if has_sides and one_sided[s] and not cross < 0:
            continue  # a back edge of furniture
        p0 = pos[s, 0] - back
        p1 = pos[s, 1] - back
        p0 = p0 % two_pi
        p1 = p1 % two_pi
        p0 = p0 * inv_step
        p1 = p1 * inv_step
        p0 = p0 - shift
        p1 = p1 - shift
        lo = min(p0, p1)
        hi = max(p0, p1)
        if (hi - lo) > 0.5 * period:
            first = int(math.ceil((hi - period) - span_eps))
            last = int(math.floor(lo + span_eps))
        else:
            first = int(math.ceil(lo - span_eps))
            last = int(math.floor(hi + span_eps))
        for b in range(first, last + 1):
            kb = b % period
            denom = cos_t[kb] * ey - sin_t[kb] * ex
            t = cross / denom
            if not t > 0:
                continue
            if t < out[kb]:
                out[kb] = t
    return out[:B].copy()


@jit
def noisy_sectors(r, noise, max_range, starts, counts, sectors):
    """``laser.Laser.scan`` after the cast and the noise draw: ``noise`` added to the beams that
    hit something (clipped to [0, max_range]; ``r`` is overwritten), then the sector means,
    each summed as ``np.add.reduceat`` sums: its first beam plus numpy's pairwise sum of the
    rest."""
    if noise.shape[0]:
        for i in range(r.shape[0]):
            if r[i] < max_range:
                v = r[i] + noise[i]
                r[i] = min(max(v, 0.0), max_range)
    B = r.shape[0]
    S = starts.shape[0]
    for s in range(S):
        a = starts[s]
        b = starts[s + 1] if s + 1 < S else B
        sectors[s] = (r[a] + pairwise_sum(r[a + 1 : b], b - a - 1)) / counts[s]
