"""The numba kernels (imported only when numba is installed; psl_repro/kernels/__init__.py).

Each mirrors a numpy reference line for line in its arithmetic: the same subtractions,
absolute values, maxima, products and quotients, in the same order, with no fast-math and
numpy's error model (a division by zero gives inf or NaN, as numpy does), and sums in
numpy's order, so the results are bit-identical. Each docstring names its numpy reference;
docs/performance.md lists them, and tests/test_kernels.py compares each with it.
"""

from __future__ import annotations

import math

import numba
import numpy as np

_JIT = dict(cache=True, nogil=True, error_model="numpy")


@numba.njit(inline="always")
def _membership(rows, node, Q, k):
    """``1 - max_d |rows[node, d] - Q[k, d]|`` over dimensions present in both (NaN: missing);
    0 when none is (membership.alpha_columns). Once a dimension is off by a whole width the
    result is <= 0, no match, and the rest are not looked at: only its sign is used."""
    m = 0.0
    seen = False
    for d in range(rows.shape[1]):
        q = Q[k, d]
        x = rows[node, d]
        if q != q or x != x:
            continue
        v = abs(x - q)
        if v >= 1.0:
            return 1.0 - v
        if not seen or v > m:
            m = v
            seen = True
    if not seen:
        return 0.0
    return 1.0 - m


@numba.njit(inline="always")
def _push(buf_i, buf_f, n, i, f):
    if n == buf_i.shape[0]:
        new_i = np.empty(2 * n, dtype=buf_i.dtype)
        new_f = np.empty(2 * n, dtype=buf_f.dtype)
        new_i[:n] = buf_i
        new_f[:n] = buf_f
        buf_i, buf_f = new_i, new_f
    buf_i[n] = i
    buf_f[n] = f
    return buf_i, buf_f


@numba.njit(**_JIT)
def match(cand, rows, Q, children, hyps_of, mark, alpha_of):
    """Eq. 6 over the LHS forest: candidate roots against ``Q[0]``, then the children of
    matched nodes against ``Q[1]`` and so on, ``alpha = min(alpha_parent, mu)``.

    ``rows`` (n, D) width-scaled node events; ``Q`` (K, D) the width-scaled history, row
    k = e_{t-k}; ``children`` and ``hyps_of`` the padded adjacency matrices (-1 = none).
    Returns (hypothesis ids ascending, their alpha, matched roots in candidate order, their
    alpha).
    """
    K = Q.shape[0]
    nc = cand.shape[0]
    roots = np.empty(nc, dtype=np.int64)
    ra = np.empty(nc)
    nr = 0
    for i in range(nc):
        a = _membership(rows, cand[i], Q, 0)
        if a > 0:
            roots[nr] = cand[i]
            ra[nr] = a
            nr += 1
    nodes = np.empty(max(64, 4 * nr), dtype=np.int64)
    alpha = np.empty(nodes.shape[0])
    nodes[:nr] = roots[:nr]
    alpha[:nr] = ra[:nr]
    n = nr
    lo, hi = 0, nr  # the current level's slice of nodes
    k = 1
    W = children.shape[1]
    while hi > lo and k < K:
        for i in range(lo, hi):
            p = nodes[i]
            ap = alpha[i]
            for j in range(W):
                ch = children[p, j]
                if ch < 0:
                    break
                a = _membership(rows, ch, Q, k)
                if ap < a:
                    a = ap
                if a > 0:
                    nodes, alpha = _push(nodes, alpha, n, ch, a)
                    n += 1
        lo, hi = hi, n
        k += 1
    H, aH = _hypotheses(nodes, alpha, n, hyps_of, mark, alpha_of)
    return H, aH, roots[:nr].copy(), ra[:nr].copy()


@numba.njit(inline="always")
def _hypotheses(nodes, alpha, n, hyps_of, mark, alpha_of):
    """The hypotheses on ``nodes[:n]``, ids ascending, each with its node's alpha. ``mark``
    (bool) and ``alpha_of`` (float) have a slot per hypothesis; ``mark`` is left all False."""
    nh = 0
    WH = hyps_of.shape[1]
    for i in range(n):
        for j in range(WH):
            if hyps_of[nodes[i], j] < 0:
                break
            nh += 1
    H = np.empty(nh, dtype=np.int64)
    aH = np.empty(nh)
    if nh * 32 < mark.shape[0]:  # few: sort them
        k = 0
        for i in range(n):
            for j in range(WH):
                h = hyps_of[nodes[i], j]
                if h < 0:
                    break
                H[k] = h
                aH[k] = alpha[i]
                k += 1
        order = np.argsort(H)
        return H[order], aH[order]
    for i in range(n):  # many: one pass over every hypothesis id
        for j in range(WH):
            h = hyps_of[nodes[i], j]
            if h < 0:
                break
            mark[h] = True
            alpha_of[h] = alpha[i]
    k = 0
    for h in range(mark.shape[0]):
        if mark[h]:
            mark[h] = False
            H[k] = h
            aH[k] = alpha_of[h]
            k += 1
    return H, aH


@numba.njit(**_JIT)
def match_frozen(cand, pos_of_node, end, depth, rows, node_at, Q, hyps_of, nodes, alpha, stack, mark, alpha_of):
    """``match`` over the frozen preorder layout (psl/_storage.py, FrozenForest): each matched
    root's subtree is one block of ``rows`` (width-scaled events in preorder), scanned in
    order, and a node that does not match skips its whole subtree. ``nodes``, ``alpha``
    (a slot per node), ``stack`` (one per depth), ``mark`` and ``alpha_of`` (one per
    hypothesis) are scratch."""
    K = Q.shape[0]
    nr = 0
    n = 0
    roots = np.empty(cand.shape[0], dtype=np.int64)
    ra = np.empty(cand.shape[0])
    for c in range(cand.shape[0]):
        p = pos_of_node[cand[c]]
        a = _membership(rows, p, Q, 0)
        if not a > 0:
            continue
        roots[nr] = cand[c]
        ra[nr] = a
        nr += 1
        nodes[n] = cand[c]
        alpha[n] = a
        n += 1
        stack[0] = a
        i = p + 1
        stop = end[p]
        while i < stop:
            d = depth[i]
            if d > K:  # deeper than the history reaches
                i = end[i]
                continue
            a = _membership(rows, i, Q, d - 1)
            ap = stack[d - 2]
            if ap < a:
                a = ap
            if a > 0:
                stack[d - 1] = a
                nodes[n] = node_at[i]
                alpha[n] = a
                n += 1
                i += 1
            else:
                i = end[i]
    H, aH = _hypotheses(nodes, alpha, n, hyps_of, mark, alpha_of)
    return H, aH, roots[:nr].copy(), ra[:nr].copy()


@numba.njit(**_JIT)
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


@numba.njit(**_JIT)
def root_candidates(q, w, clip_lo, clip_hi, base, tol, flat, sorted_ids, mark, tail, all_ids):
    """``RootIndex.candidates`` after its rebuild check: the roots inside the two narrowest
    per-dimension windows ``(q_d - w_d, q_d + w_d)`` (widened by ``tol``), plus the unindexed
    ``tail``; a superset of the matching roots, in no particular order. A NaN ``q_d`` is
    missing and gives no window; with none present, every root is a candidate."""
    D = q.shape[0]
    R = sorted_ids.shape[1]
    start = np.empty(D, dtype=np.int64)
    count = np.empty(D, dtype=np.int64)
    d1 = -1
    d2 = -1
    for d in range(D):
        if q[d] != q[d]:
            count[d] = R + 1
            start[d] = 0
        else:
            qlo = min(max(q[d] - w[d], clip_lo), clip_hi) + base[d] - tol
            qhi = min(max(q[d] + w[d], clip_lo), clip_hi) + base[d] + tol
            a = np.searchsorted(flat, qlo)
            b = np.searchsorted(flat, qhi)
            count[d] = b - a
            start[d] = a - d * R
        # the two smallest counts, ties to the lower dimension
        if d1 < 0 or count[d] < count[d1]:
            d2 = d1
            d1 = d
        elif d2 < 0 or count[d] < count[d2]:
            d2 = d
    if count[d1] == R + 1:
        return all_ids.copy()
    n1 = count[d1]
    win1 = sorted_ids[d1, start[d1] : start[d1] + n1]
    nt = tail.shape[0]
    if d2 >= 0 and n1 > 32 and count[d2] <= R:
        win2 = sorted_ids[d2, start[d2] : start[d2] + count[d2]]
        for i in range(n1):
            mark[win1[i]] = True
        out = np.empty(min(n1, count[d2]) + nt, dtype=np.int64)
        n = 0
        for i in range(win2.shape[0]):
            if mark[win2[i]]:
                out[n] = win2[i]
                n += 1
        for i in range(n1):
            mark[win1[i]] = False
    else:
        out = np.empty(n1 + nt, dtype=np.int64)
        out[:n1] = win1
        n = n1
    out[n : n + nt] = tail
    return out[: n + nt]


@numba.njit(**_JIT)
def powers(alpha, length, ids, combined, confidence, p, cs, best):
    """The powers of the matching hypotheses (Section 4.1; ``PSL._predict`` and
    ``PSL._context_predictions``): ``p = alpha^2 |h| C~(h)`` and its running sum ``cs``
    for the roulette draw, and per context c the index of the max-power hypothesis under
    ``confidence[:, c]`` (ties: the longer, then the first), -1 when no power is positive."""
    n = ids.shape[0]
    C = confidence.shape[1]
    for c in range(C):
        best[c] = -1
    acc = 0.0
    for i in range(n):
        base = alpha[i] * alpha[i] * length[i]
        p[i] = base * combined[ids[i]]
        acc = p[i] if i == 0 else acc + p[i]
        cs[i] = acc
    for c in range(C):
        bi = -1
        bp = 0.0
        for i in range(n):
            pc = alpha[i] * alpha[i] * length[i] * confidence[ids[i], c]
            if bi < 0 or pc > bp or (pc == bp and length[i] > length[bi]):
                bi = i
                bp = pc
        best[c] = bi if bp > 0 else -1


@numba.njit(inline="always")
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


@numba.njit(**_JIT)
def best_membership(P, Q, width):
    """``trials.goals.best_membership`` in float64 (the classifier's)."""
    return _best_membership(P, Q, width, 0.0, 1.0, np.inf)


@numba.njit(**_JIT)
def best_membership32(P, Q, width):
    """``trials.goals.best_membership`` in float32 (the analysis'): the distances, the quotient
    and the difference in single precision, as numpy computes them for float32 arrays."""
    w = np.float32(width)
    return _best_membership(P, Q, w, np.float32(0.0), np.float32(1.0), np.float32(np.inf))


@numba.njit(**_JIT)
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


@numba.njit(**_JIT)
def teach_records(H, alpha, length, c, hits, misses, hyp_parent, squared, target_rows, q, p, cs, mu):
    """The record part of one teach step (Section 4.1; ``PSL._teach``): the power ``p`` of each
    matching hypothesis under context ``c``'s confidence (its own record, else its parent's,
    else 0) and the running sum ``cs``; then ``mu`` = membership of the true next event ``q``
    (width-scaled) to each target, floored at 0, and the fuzzy hit and miss added to the
    records, ``alpha^2 mu`` and ``alpha^2 (1 - mu)``."""
    n = H.shape[0]
    acc = 0.0
    for i in range(n):
        h = H[i]
        tot = hits[h, c] + misses[h, c]
        if tot > 0:
            r = hits[h, c] / tot
        else:
            r = 0.0
            ph = hyp_parent[h]
            if ph >= 0:
                ptot = hits[ph, c] + misses[ph, c]
                if ptot > 0:
                    r = hits[ph, c] / ptot
        if squared:
            r = r * r
        p[i] = alpha[i] * alpha[i] * length[i] * r
        acc = p[i] if i == 0 else acc + p[i]
        cs[i] = acc
    for i in range(n):
        h = H[i]
        m = 0.0
        seen = False
        for d in range(q.shape[0]):
            x = target_rows[h, d]
            if q[d] != q[d] or x != x:
                continue
            v = abs(x - q[d])
            if not seen or v > m:
                m = v
                seen = True
        u = 1.0 - m if seen else 0.0
        mu[i] = u if u > 0.0 else 0.0
    for i in range(n):
        h = H[i]
        a2 = alpha[i] * alpha[i]
        hits[h, c] += a2 * mu[i]
        misses[h, c] += a2 * (1.0 - mu[i])


@numba.njit(inline="always")
def _pairwise_sum(a, n):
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


@numba.njit(**_JIT)
def prediction_errors(event, predicted, widths, out):
    """``psl.signals.prediction_errors`` for the rows of ``predicted`` (k, D <= 128): the mean
    over dimensions present in both of ``1 - max(0, 1 - |e_d - p_d| / w_d)``, summed in
    numpy's order; 1 when no dimension is present."""
    D = event.shape[0]
    buf = np.empty(D)
    for k in range(predicted.shape[0]):
        n = 0
        for d in range(D):
            v = 1.0 - abs(event[d] - predicted[k, d]) / widths[d]
            if v != v:
                continue
            buf[n] = v if v > 0.0 else 0.0
            n += 1
        out[k] = 1.0 - _pairwise_sum(buf, n) / n if n > 0 else 1.0


@numba.njit(**_JIT)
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
        sectors[s] = (r[a] + _pairwise_sum(r[a + 1 : b], b - a - 1)) / counts[s]


@numba.njit(**_JIT)
def history_problem(h):
    """What ``PSL._check_history`` refuses in the events it uses: 1 for an infinite value, 2
    for an event with every dimension NaN (an inf anywhere comes first), 0 for neither."""
    all_nan = False
    for i in range(h.shape[0]):
        row_nan = True
        for d in range(h.shape[1]):
            v = h[i, d]
            if v == v:
                row_nan = False
                if v - v != 0.0:
                    return 1
        all_nan = all_nan or row_nan
    return 2 if all_nan else 0
