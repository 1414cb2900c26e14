"""numpy's summation order, for kernels that must sum as numpy sums (psl_repro/kernels): shared
by δ (psl/_compiled.py) and the laser's sector means (world/_compiled.py)."""

from __future__ import annotations

from psl_repro.kernels import jit


@jit(inline=True)
def pairwise_sum(a, n):
    """numpy's sum of a contiguous float64 array of n <= 128 elements, in numpy's order: a
    plain loop under 8 elements, else 8 running sums combined as a tree, then the rest."""
    if n < 8:
        res = 0.0
        for i in range(n):
            res += a[i]
        return res
    r0, r1, r2, r3, r4, r5, r6, r7 = a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7]
    i = 8
    while i < n - (n % 8):
        r0 += a[i]
        r1 += a[i + 1]
        r2 += a[i + 2]
        r3 += a[i + 3]
        r4 += a[i + 4]
        r5 += a[i + 5]
        r6 += a[i + 6]
        r7 += a[i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[i]
        i += 1
    return res
