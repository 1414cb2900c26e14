"""The compiled twins of PSL's matching (eq. 6), prediction, teaching and δ (Section 4.1,
eq. 14): ``library.PSL``, ``_storage.RootIndex`` and ``signals.prediction_errors``.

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


@jit(inline=True)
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


@jit(inline=True)
def _membership_present(rows, node, Q, k, present, n_present):
    """``_membership`` for a stored event without NaN: the dimensions of ``Q[k]`` that are
    present are listed in ``present[k, :n_present[k]]``, so only they are read, with no NaN
    test. The same value where it matters: the maximum is the same whatever the order, and a
    dimension off by a whole width again ends the loop with a value <= 0."""
    m = 0.0
    for j in range(n_present[k]):
        d = present[k, j]
        v = abs(rows[node, d] - Q[k, d])
        if v >= 1.0:
            return 1.0 - v
        if v > m:
            m = v
    if n_present[k] == 0:
        return 0.0
    return 1.0 - m


@jit(inline=True)
def _present_dims(Q):
    """Per row of ``Q``, its non-NaN dimensions (``present[k, :n[k]]``, ascending)."""
    K = Q.shape[0]
    D = Q.shape[1]
    present = np.empty((K, D), dtype=np.int64)
    n = np.zeros(K, dtype=np.int64)
    for k in range(K):
        for d in range(D):
            if Q[k, d] == Q[k, d]:
                present[k, n[k]] = d
                n[k] += 1
    return present, n


@jit(inline=True)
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


@jit
def match(cand, rows, Q, children, hyps_of, alpha_of):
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
    H, aH = _hypotheses(nodes, alpha, n, hyps_of, alpha_of)
    return H, aH, roots[:nr].copy(), ra[:nr].copy()


@jit(inline=True)
def _hypotheses(nodes, alpha, n, hyps_of, alpha_of):
    """The hypotheses on ``nodes[:n]``, ids ascending, each with its node's alpha; ``alpha_of``
    (float) has a slot per hypothesis. Each hypothesis hangs on one node, so the ids are
    unique: a radix sort, a byte per pass (two passes below 65536 hypotheses), costs
    ``O(passes (matches + 256))``, not the size of the library."""
    nh = 0
    WH = hyps_of.shape[1]
    for i in range(n):
        for j in range(WH):
            if hyps_of[nodes[i], j] < 0:
                break
            nh += 1
    A = np.empty(nh, dtype=np.int64)
    k = 0
    for i in range(n):
        for j in range(WH):
            h = hyps_of[nodes[i], j]
            if h < 0:
                break
            A[k] = h
            alpha_of[h] = alpha[i]
            k += 1
    top = alpha_of.shape[0] - 1
    if nh > 1 and top > 0:
        B = np.empty(nh, dtype=np.int64)
        count = np.empty(257, dtype=np.int64)
        shift = 0
        while (top >> shift) > 0:
            count[:] = 0
            for i in range(nh):
                count[((A[i] >> shift) & 255) + 1] += 1
            for b in range(256):
                count[b + 1] += count[b]
            for i in range(nh):
                key = (A[i] >> shift) & 255
                B[count[key]] = A[i]
                count[key] += 1
            A, B = B, A
            shift += 8
    aH = np.empty(nh)
    for i in range(nh):
        aH[i] = alpha_of[A[i]]
    return A, aH


@jit
def match_frozen(cand, pos_of_node, end, depth, rows, node_at, Q, hyps_of, nodes, alpha, stack, alpha_of,
                 rows_nan):
    """``match`` over the frozen preorder layout (psl/_storage.py, FrozenForest): each matched
    root's subtree is one block of ``rows`` (width-scaled events in preorder), scanned in
    order, and a node that does not match skips its whole subtree. ``nodes``, ``alpha``
    (a slot per node), ``stack`` (one per depth) and ``alpha_of`` (one per hypothesis) are
    scratch. ``rows_nan``: whether any stored event has a NaN (else each membership reads
    only the history's present dimensions, ``_membership_present``)."""
    K = Q.shape[0]
    present, n_present = _present_dims(Q)
    nr = 0
    n = 0
    roots = np.empty(cand.shape[0], dtype=np.int64)
    ra = np.empty(cand.shape[0])
    for c in range(cand.shape[0]):
        p = pos_of_node[cand[c]]
        if rows_nan:
            a = _membership(rows, p, Q, 0)
        else:
            a = _membership_present(rows, p, Q, 0, present, n_present)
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
            if rows_nan:
                a = _membership(rows, i, Q, d - 1)
            else:
                a = _membership_present(rows, i, Q, d - 1, present, n_present)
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
    H, aH = _hypotheses(nodes, alpha, n, hyps_of, alpha_of)
    return H, aH, roots[:nr].copy(), ra[:nr].copy()


@jit
def root_candidates(q, w, clip_lo, clip_hi, base, tol, flat, sorted_rank, mark, tail, all_ids, cdf, grid):
    """``RootIndex.candidates`` after its rebuild check: the roots inside the two narrowest
    per-dimension windows ``(q_d - w_d, q_d + w_d)`` (widened by ``tol``), plus the unindexed
    ``tail``; a superset of the matching roots, ids ascending. A NaN ``q_d`` is missing and
    gives no window; with none present, every root is a candidate. ``sorted_rank`` holds, per
    dimension, the indexed roots' ranks (positions in ``all_ids``) in value order; ``mark``
    (a slot per rank) is scratch, left all False. The two dimensions are picked by the window
    sizes a coarse histogram ``cdf`` (roots below each of ``grid`` bins per unit of value)
    estimates, and only they are searched exactly: any two windows give a superset, so the
    pick changes the work, never the matches."""
    D = q.shape[0]
    R = sorted_rank.shape[1]
    G = cdf.shape[1] - 1
    d1 = -1
    d2 = -1
    e1 = R + 1
    e2 = R + 1
    for d in range(D):
        if q[d] != q[d]:
            continue
        vlo = min(max(q[d] - w[d], clip_lo), clip_hi)
        vhi = min(max(q[d] + w[d], clip_lo), clip_hi)
        blo = min(max(int(math.floor((vlo - clip_lo) * grid)), 0), G)
        bhi = min(max(int(math.ceil((vhi - clip_lo) * grid)), 0), G)
        est = cdf[d, bhi] - cdf[d, blo]
        # the two smallest estimates, ties to the lower dimension
        if d1 < 0 or est < e1:
            d2, e2 = d1, e1
            d1, e1 = d, est
        elif d2 < 0 or est < e2:
            d2, e2 = d, est
    if d1 < 0:
        return all_ids.copy()
    start = np.empty(2, dtype=np.int64)
    count = np.empty(2, dtype=np.int64)
    for j in range(2 if d2 >= 0 else 1):
        d = d1 if j == 0 else d2
        qlo = min(max(q[d] - w[d], clip_lo), clip_hi) + base[d] - tol
        qhi = min(max(q[d] + w[d], clip_lo), clip_hi) + base[d] + tol
        lo = np.searchsorted(flat, qlo)
        count[j] = np.searchsorted(flat, qhi) - lo
        start[j] = lo - d * R
    if d2 >= 0 and count[1] < count[0]:  # the narrower exact window first
        d1, d2 = d2, d1
        start[0], start[1] = start[1], start[0]
        count[0], count[1] = count[1], count[0]
    n1 = count[0]
    win1 = sorted_rank[d1, start[0] : start[0] + n1]
    nt = tail.shape[0]
    if d2 >= 0 and n1 > 32:
        win2 = sorted_rank[d2, start[1] : start[1] + count[1]]
        for i in range(n1):
            mark[win1[i]] = True
        buf = np.empty(min(n1, count[1]), dtype=np.int64)
        n = 0
        for i in range(win2.shape[0]):
            if mark[win2[i]]:
                buf[n] = win2[i]
                n += 1
        for i in range(n1):
            mark[win1[i]] = False
    else:
        buf = win1.copy()
        n = n1
    out = np.empty(n + nt, dtype=np.int64)
    # ascending ids, which is the roots' order in the frozen preorder layout: the walk then
    # reads the node rows front to back (the set is the same in any order)
    if n * 16 < R:
        buf = np.sort(buf[:n])
        for i in range(n):
            out[i] = all_ids[buf[i]]
    else:
        for i in range(n):
            mark[buf[i]] = True
        j = 0
        for r in range(R):
            if mark[r]:
                mark[r] = False
                out[j] = all_ids[r]
                j += 1
    out[n : n + nt] = tail
    return out


@jit
def powers(alpha, length, ids, combined, confidence, p, cs, best):
    """The powers of the matching hypotheses (Section 4.1; ``PSL._predict`` and
    ``PSL._context_predictions``): ``p = alpha^2 |h| C~(h)`` and its running sum ``cs``
    for the roulette draw, and per context c the index of the max-power hypothesis under
    ``confidence[:, c]`` (ties: the longer, then the first), -1 when no power is positive."""
    n = ids.shape[0]
    C = confidence.shape[1]
    bp = np.zeros(C)
    for c in range(C):
        best[c] = -1
    acc = 0.0
    for i in range(n):  # one walk of the matched set for the draw and every context
        base = alpha[i] * alpha[i] * length[i]
        p[i] = base * combined[ids[i]]
        acc = p[i] if i == 0 else acc + p[i]
        cs[i] = acc
        h = ids[i]
        for c in range(C):
            pc = base * confidence[h, c]
            bi = best[c]
            if bi < 0 or pc > bp[c] or (pc == bp[c] and length[i] > length[bi]):
                best[c] = i
                bp[c] = pc
    for c in range(C):
        if not bp[c] > 0:
            best[c] = -1


@jit
def predict_frozen(q, w, clip_lo, clip_hi, base, tol, flat, sorted_rank, mark, tail, all_ids, cdf, grid,
                   pos_of_node, end, depth, rows, node_at, Qr, hyps_of, nodes, alpha, stack, alpha_of, rows_nan,
                   hyp_len, combined, confidence, best):
    """One prediction step's compiled part in one call (``PSL.predict_with_contexts``):
    ``root_candidates`` for the newest event ``q``, ``match_frozen`` over them, then
    ``powers`` of the matches; the arguments are theirs, in their order. Returns the matching
    hypotheses (ids ascending), their alpha and length, their powers and the running sum,
    with ``best`` filled as ``powers`` fills it (untouched when nothing matches)."""
    cand = root_candidates(q, w, clip_lo, clip_hi, base, tol, flat, sorted_rank, mark, tail, all_ids, cdf, grid)
    H, aH, roots, ra = match_frozen(cand, pos_of_node, end, depth, rows, node_at, Qr, hyps_of, nodes, alpha, stack,
                                    alpha_of, rows_nan)
    n = H.shape[0]
    L = np.empty(n, dtype=hyp_len.dtype)
    for i in range(n):
        L[i] = hyp_len[H[i]]
    p = np.empty(n)
    cs = np.empty(n)
    if n > 0:
        powers(aH, L, H, combined, confidence, p, cs, best)
    return H, aH, L, p, cs


@jit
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


@jit
def delta_and_exponent(event, predicted, has, widths, two_sigma2, delta, arg):
    """``psl.signals.prediction_errors`` for the rows of ``predicted`` (k, D <= 128; 1 where
    ``has`` is False: no prediction): the mean over dimensions present in both of
    ``1 - max(0, 1 - |e_d - p_d| / w_d)``, summed in numpy's order, 1 when no dimension is
    present; and the exponent ``-δ² / (2σ²)`` of eq. 15 (``ContextConfidence.update``), whose
    exponential numpy takes."""
    D = event.shape[0]
    buf = np.empty(D)
    for k in range(predicted.shape[0]):
        if has[k]:
            n = 0
            for d in range(D):
                v = 1.0 - abs(event[d] - predicted[k, d]) / widths[d]
                if v != v:
                    continue
                buf[n] = v if v > 0.0 else 0.0
                n += 1
            delta[k] = 1.0 - pairwise_sum(buf, n) / n if n > 0 else 1.0
        else:
            delta[k] = 1.0
        arg[k] = -(delta[k] * delta[k]) / two_sigma2


@jit
def gamma_step(gamma, e, floor, out):
    """The rest of ``ContextConfidence.update`` (eq. 15) for C <= 128 contexts: ``gamma * e``,
    normalised (uniform when the sum is not positive), floored at ``floor`` (NaN stays NaN,
    as in ``np.maximum``) and normalised again, each sum in numpy's order."""
    C = gamma.shape[0]
    for c in range(C):
        out[c] = gamma[c] * e[c]
    s = pairwise_sum(out, C)
    for c in range(C):
        out[c] = out[c] / s if s > 0 else 1.0 / C
        if out[c] != out[c]:
            continue
        if not out[c] > floor:
            out[c] = floor
    s = pairwise_sum(out, C)
    for c in range(C):
        out[c] = out[c] / s


@jit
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
