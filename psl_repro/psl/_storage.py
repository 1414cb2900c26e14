"""Append-only array storage and indexes for the PSL library.

The library grows one hypothesis at a time during training, so all storage is growable.
The root index is an "indexed prefix + unindexed tail": the prefix is rebuilt when the
tail grows past a fraction of it, and the tail is scanned directly. Lookups return the
same *sets* whatever the rebuild timing; callers sort where order matters.
"""

from __future__ import annotations

import numpy as np


class Grow:
    """A growable array with amortised O(1) appends along axis 0."""

    __slots__ = ("buf", "n")

    def __init__(self, tail: tuple[int, ...] = (), dtype=float, capacity: int = 1024):
        self.buf = np.zeros((capacity,) + tuple(tail), dtype=dtype)
        self.n = 0

    def append(self, row) -> int:
        if self.n == self.buf.shape[0]:
            new = np.zeros((2 * self.buf.shape[0],) + self.buf.shape[1:], dtype=self.buf.dtype)
            new[: self.n] = self.buf[: self.n]
            self.buf = new
        self.buf[self.n] = row
        self.n += 1
        return self.n - 1

    @property
    def a(self) -> np.ndarray:
        return self.buf[: self.n]

    @classmethod
    def from_array(cls, arr: np.ndarray) -> "Grow":
        g = cls(arr.shape[1:], arr.dtype, capacity=max(1024, 2 * len(arr)))
        g.buf[: len(arr)] = arr
        g.n = len(arr)
        return g


class Columns:
    """A growable column-major (D, n) array: one column per appended vector.

    Matching gathers columns and reduces over axis 0, which numpy does far faster than a
    reduction along short contiguous rows.
    """

    __slots__ = ("buf", "n")

    def __init__(self, dims: int, capacity: int = 1024):
        self.buf = np.zeros((dims, capacity))
        self.n = 0

    def append(self, col) -> int:
        if self.n == self.buf.shape[1]:
            new = np.zeros((self.buf.shape[0], 2 * self.buf.shape[1]))
            new[:, : self.n] = self.buf[:, : self.n]
            self.buf = new
        self.buf[:, self.n] = col
        self.n += 1
        return self.n - 1

    @classmethod
    def from_rows(cls, rows: np.ndarray) -> "Columns":
        c = cls(rows.shape[1], capacity=max(1024, 2 * len(rows)))
        c.buf[:, : len(rows)] = rows.T
        c.n = len(rows)
        return c


def _rebuild_due(n_tail: int, n_indexed: int, floor: int) -> bool:
    return n_tail > max(floor, n_indexed // 16)


class Adjacency:
    """key (a node id) -> its items (child nodes, or hypotheses), as a padded matrix.

    Row ``k`` lists the items under key ``k``, padded with -1; the width grows (doubling) to
    the largest fan-out seen. PSL trees fan out very little (a node rarely has more than a
    few children or hypotheses), so gathering whole rows is the cheapest vectorised lookup.
    """

    def __init__(self, width: int = 4, capacity: int = 1024) -> None:
        self._mat = np.full((capacity, width), -1, dtype=np.int64)
        self._fill = np.zeros(capacity, dtype=np.int64)

    @property
    def width(self) -> int:
        return self._mat.shape[1]

    def _resize(self, cap: int, width: int) -> None:
        old_cap, old_w = self._mat.shape
        mat = np.full((cap, width), -1, dtype=np.int64)
        mat[:old_cap, :old_w] = self._mat
        fill = np.zeros(cap, dtype=np.int64)
        fill[:old_cap] = self._fill
        self._mat, self._fill = mat, fill

    def reserve(self, n_keys: int) -> None:
        """Make rows for keys ``0 .. n_keys-1`` (every node gets a row, even without items)."""
        if n_keys > self._mat.shape[0]:
            self._resize(max(n_keys, 2 * self._mat.shape[0]), self._mat.shape[1])

    def add(self, key: int, item: int) -> None:
        self.reserve(key + 1)
        if self._fill[key] == self._mat.shape[1]:
            self._resize(self._mat.shape[0], 2 * self._mat.shape[1])
        self._mat[key, self._fill[key]] = item
        self._fill[key] += 1

    def items(self, key: int) -> np.ndarray:
        if key >= self._mat.shape[0]:
            return np.zeros(0, dtype=np.int64)
        return self._mat[key, : self._fill[key]].copy()

    def lookup(self, keys: np.ndarray, vals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """All items under ``keys`` and, for each, the val of its key."""
        rows = self._mat[keys].ravel()
        ok = rows >= 0
        return rows[ok], vals.repeat(self._mat.shape[1])[ok]


class RootIndex:
    """Root node ids with a pruning index for the first matching level (eq. 6; docs/psl.md, Speed).

    The prefix keeps, for every dimension, the roots sorted by their value there, laid out
    as one flat array with a per-dimension offset so that a single ``searchsorted`` finds
    each dimension's window ``(q_d - w_d, q_d + w_d)``. A query intersects the two narrowest
    windows (widened by a tolerance, so nothing that matches is ever missed) and adds the
    tail; the caller computes the exact membership of those candidates, so results are
    identical to a full scan.
    """

    def __init__(self, widths: np.ndarray) -> None:
        self.ids = Grow(dtype=np.int64)
        self._w = np.asarray(widths, dtype=float)
        self._n_idx = 0
        self._usable = False
        self._mark = np.zeros(0, dtype=bool)

    def add(self, node_id: int) -> None:
        self.ids.append(node_id)

    def rebuild(self, node_event: np.ndarray) -> None:
        ids = self.ids.a.copy()
        E = node_event[ids]
        self._n_idx = len(ids)
        self._usable = bool(np.isfinite(E).all()) and len(ids) > 0
        if not self._usable:
            return
        D = E.shape[1]
        order = np.argsort(E, axis=0, kind="stable")
        sv = np.take_along_axis(E, order, axis=0)
        lo, hi = float(E.min()), float(E.max())
        span = hi - lo + 2.0  # blocks are >= 1 apart beyond the clip margin of 0.5
        self._lo, self._hi = lo - 0.5, hi + 0.5
        self._base = np.arange(D) * span - lo
        self._flat = (sv + self._base).T.ravel()
        self._tol = 1e-9 * (abs(float(self._base[-1])) + span + 1.0)
        self._sorted_ids = ids[order].T.copy()  # (D, R)
        self._sorted_rank = order.T.copy()  # the same as positions in ids (the compiled path)
        self._R = len(ids)
        self._offsets = np.arange(D) * self._R
        # the compiled path's coarse histogram: per dimension, the roots below each of 256 bins
        # of the clip range, to pick the two narrowest windows before searching them exactly
        self._grid = 256 / (self._hi - self._lo)
        edges = self._lo + np.arange(257) / self._grid
        self._cdf = np.stack([np.searchsorted(sv[:, d], edges, side="left") for d in range(D)]).astype(np.int64)

    def compiled_args(self, node_event: np.ndarray) -> tuple | None:
        """The index's arguments of ``root_candidates`` after the query (psl/_compiled.py), as
        :meth:`candidates` passes them, after the same rebuild check; None when the index is
        not usable (every root is then a candidate)."""
        n = self.ids.n
        if _rebuild_due(n - self._n_idx, self._n_idx, 64):
            self.rebuild(node_event)
        if not self._usable:
            return None
        if self._mark.shape[0] < node_event.shape[0]:
            self._mark = np.zeros(2 * node_event.shape[0], dtype=bool)
        return (self._w, self._lo, self._hi, self._base, self._tol, self._flat, self._sorted_rank, self._mark,
                self.ids.buf[self._n_idx : n], self.ids.a, self._cdf, self._grid)

    def candidates(self, q: np.ndarray, q_present: np.ndarray | None, node_event: np.ndarray,
                   kernels=None) -> np.ndarray:
        """A superset of the roots that match ``q``; ``kernels`` (psl/_compiled.py) computes the
        same set compiled, ids ascending (the frozen layout's order, which its walk reads
        front to back)."""
        if kernels is not None:
            args = self.compiled_args(node_event)
            return self.ids.a if args is None else kernels.root_candidates(q, *args)
        n = self.ids.n
        if _rebuild_due(n - self._n_idx, self._n_idx, 64):
            self.rebuild(node_event)
        if not self._usable:
            return self.ids.a
        tail = self.ids.buf[self._n_idx : n]
        qlo = np.clip(q - self._w, self._lo, self._hi) + self._base - self._tol
        qhi = np.clip(q + self._w, self._lo, self._hi) + self._base + self._tol
        D = q.shape[0]
        bounds = np.searchsorted(self._flat, np.concatenate([qlo, qhi]))
        count = bounds[D:] - bounds[:D]
        if q_present is not None:
            if not q_present.any():
                return self.ids.a
            count = np.where(q_present, count, self._R + 1)
        d1, d2 = np.argpartition(count, 1)[:2] if D > 1 else (0, 0)
        if count[d1] > count[d2]:
            d1, d2 = d2, d1
        lo1 = bounds[d1] - self._offsets[d1]
        win = self._sorted_ids[d1, lo1 : lo1 + count[d1]]
        if d2 != d1 and count[d1] > 32 and count[d2] <= self._R:
            lo2 = bounds[d2] - self._offsets[d2]
            win2 = self._sorted_ids[d2, lo2 : lo2 + count[d2]]
            if self._mark.shape[0] < node_event.shape[0]:
                self._mark = np.zeros(2 * node_event.shape[0], dtype=bool)
            win1 = win
            self._mark[win1] = True
            win = win2[self._mark[win2]]
            self._mark[win1] = False
        return np.concatenate([win, tail]) if tail.size else win


class FrozenForest:
    """A read-only preorder layout of the LHS forest, for fast matching after training.

    In preorder every subtree is one contiguous block, so all descendants of the matched
    roots are gathered at once, their memberships computed in one pass (each against the
    history event its depth looks at), and ``alpha = min(alpha_parent, mu)`` (eq. 6)
    resolved by pointer jumping: after j rounds each node holds the minimum over its
    2^j nearest ancestors. A node under an unmatched ancestor inherits that ancestor's
    ``mu <= 0`` and drops out, so the result is identical to level-by-level matching.
    """

    def __init__(self, node_parent: np.ndarray, node_depth: np.ndarray, node_cols: np.ndarray, children: "Adjacency"):
        n = len(node_parent)
        order = np.empty(n, dtype=np.int64)
        end = np.empty(n, dtype=np.int64)
        pos = 0
        roots = np.flatnonzero(node_parent < 0)[::-1].tolist()
        stack = [(r, False) for r in roots]
        start_of = {}
        while stack:  # iterative DFS: (node, finished?)
            node, done = stack.pop()
            if done:
                end[start_of[node]] = pos
                continue
            start_of[node] = pos
            order[pos] = node
            pos += 1
            stack.append((node, True))
            for ch in children.items(node)[::-1].tolist():
                stack.append((ch, False))
        self.node = order  # preorder position -> node id
        self.pos_of_node = np.empty(n, dtype=np.int64)
        self.pos_of_node[order] = np.arange(n)
        self.end = end  # exclusive end of each position's subtree block
        self.depth = node_depth[order]
        par = node_parent[order]
        self.parent_pos = np.where(par >= 0, self.pos_of_node[np.maximum(par, 0)], -1)
        self.cols = np.ascontiguousarray(node_cols[:, order])
        self._slot = np.zeros(n, dtype=np.int64)
        # for the compiled matching (psl/_compiled.py): the same events row-major, and scratch
        self.rows = np.ascontiguousarray(self.cols.T)
        self.rows_nan = bool(np.isnan(self.rows).any())
        self.scratch_nodes = np.empty(n, dtype=np.int64)
        self.scratch_alpha = np.empty(n)
        self.scratch_stack = np.empty(int(self.depth.max()) if n else 1)

    def descendants_alpha(self, roots: np.ndarray, root_alpha: np.ndarray, Q: np.ndarray, K: int, present):
        """Matched non-root nodes (ids) and their alpha, given matched roots and their alpha.

        ``Q`` (D, K) holds the width-scaled history, column k-1 = e_{t-k+1}.
        """
        rp = self.pos_of_node[roots]
        starts = rp + 1
        cnt = self.end[rp] - starts
        tot = int(cnt.sum())
        if tot == 0:
            return np.zeros(0, dtype=np.int64), np.zeros(0)
        idx = np.repeat(starts - (np.cumsum(cnt) - cnt), cnt)
        idx += np.arange(tot)
        depth = self.depth[idx]
        if int(depth.max()) > K:  # deeper than the history reaches: cannot match
            keep = depth <= K
            idx, depth = idx[keep], depth[keep]
            if idx.size == 0:
                return np.zeros(0, dtype=np.int64), np.zeros(0)
        n, r = idx.size, rp.size
        X = self.cols.take(idx, axis=1)
        X -= Q.take(depth - 1, axis=1)
        np.abs(X, out=X)
        if present is not None:
            X = X[present]
        alpha = np.empty(n + r)
        np.subtract(1.0, X.max(axis=0), out=alpha[:n])
        alpha[n:] = root_alpha
        slot = self._slot
        slot[idx] = np.arange(n)
        slot[rp] = np.arange(n, n + r)
        anc = np.empty(n + r, dtype=np.int64)
        anc[:n] = slot[self.parent_pos[idx]]
        anc[n:] = np.arange(n, n + r)  # roots point at themselves
        span = int(depth.max()) - 1  # longest chain below a root
        while span > 0:
            np.minimum(alpha, alpha[anc], out=alpha)
            anc = anc[anc]
            span >>= 1
        ok = np.flatnonzero(alpha[:n] > 0)
        return self.node[idx[ok]], alpha[ok]
