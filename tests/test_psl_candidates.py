"""Matching is exact: the root index's candidates and the subtree walk never lose a match
that a scan of every node finds (docs/psl.md, "Speed"; psl/_storage.py, psl/_compiled.py).

Random libraries (random walks taught in a few contexts, some dimensions missing, matched
both while the root index has an unindexed tail and after ``freeze``) and random event
streams: for every step, the candidates hold every matching root, and ``_match`` gives the
hypotheses and alphas of the full scan, to the last bit, on either backend."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from psl_repro import kernels
from psl_repro.psl import PSL, PSLParams, _compiled


def _full_scan(psl: PSL, hist: np.ndarray) -> tuple[dict[int, float], set[int]]:
    """alpha of every node by eq. 6 over the whole forest (no index, no pruning): a node at
    depth d against e_{t-d+1}, ``alpha = min(alpha_parent, mu)``, from the width-scaled
    events the library stores. Returns {hypothesis: alpha} of the matching ones and the
    matching roots."""
    n = psl.n_nodes
    cols = psl._node_cols.buf[:, :n]
    depth = psl._node_depth.a
    parent = psl._node_parent.a
    Q = hist[::-1] * psl._invw  # row k: e_{t-k}
    alpha = np.full(n, -np.inf)
    for node in np.argsort(depth, kind="stable"):  # parents first
        d = int(depth[node])
        if d > len(hist):
            continue
        diff = np.abs(cols[:, node] - Q[d - 1])
        ok = ~np.isnan(diff)
        mu = 1.0 - diff[ok].max() if ok.any() else 0.0
        p = int(parent[node])
        alpha[node] = mu if p < 0 else min(alpha[p], mu)
    matched = {int(h): float(alpha[psl._hyp_node.buf[h]]) for h in range(len(psl))
               if alpha[psl._hyp_node.buf[h]] > 0}
    roots = {int(r) for r in np.flatnonzero((parent < 0) & (alpha > 0))}
    return matched, roots


def _library(seed: int, D: int, nan_share: float, contexts=("a", "b")) -> tuple[PSL, np.random.Generator]:
    g = np.random.default_rng(seed)
    psl = PSL(PSLParams(widths=tuple(g.uniform(0.5, 2.0, D))), list(contexts))
    psl._kernels = None
    for s in range(4):
        walk = np.cumsum(g.integers(-1, 2, (int(g.integers(20, 60)), D)), axis=0) + g.normal(0, 0.2, (1, D))
        walk = np.round(walk, 1)  # coarse values: ties and near-misses at the window edges
        walk[g.random(walk.shape) < nan_share] = np.nan
        walk[np.isnan(walk).all(axis=1), 0] = 0.0  # no event with every dimension missing
        for t in range(1, len(walk)):
            psl.teach(walk[max(0, t - 8) : t], walk[t], contexts[s % 2], g)
    return psl, g


def _stream(g: np.random.Generator, D: int, T: int, nan_share: float) -> np.ndarray:
    ev = np.round(np.cumsum(g.integers(-1, 2, (T, D)), axis=0) + g.normal(0, 0.3, (T, D)), 1)
    ev[g.random(ev.shape) < nan_share] = np.nan
    ev[np.isnan(ev).all(axis=1), -1] = 0.0
    return ev


def _check(psl: PSL, ev: np.ndarray, backends) -> int:
    found = 0
    for t in range(1, len(ev) + 1):
        hist = ev[max(0, t - psl.history_length - 1) : t]
        want, want_roots = _full_scan(psl, hist)
        for kern in backends:
            psl._kernels = kern
            q = hist[-1]
            present = None if not np.isnan(q).any() else ~np.isnan(q)
            cand = set(psl._roots.candidates(q, present, psl._node_event.a, kern).tolist())
            assert want_roots <= cand, f"step {t}: the candidates lost roots {sorted(want_roots - cand)}"
            m = psl._match(hist)
            assert dict(zip(m.ids.tolist(), m.alpha.tolist())) == want, f"step {t}"
            assert m.ids.tolist() == sorted(want)
            assert set(m.root_ids.tolist()) == want_roots
        found += len(want)
    return found


def _backends():
    return [None] + ([_compiled.load("numba")] if kernels.active() == "numba" else [])


@given(st.integers(0, 2**31), st.integers(1, 4), st.sampled_from([0.0, 0.15]))
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_the_fast_matching_finds_every_match_of_the_full_scan(seed, D, nan_share):
    psl, g = _library(seed, D, nan_share)
    ev = _stream(g, D, 25, nan_share)
    _check(psl, ev, _backends())  # before freeze: the root index has an unindexed tail
    psl.freeze()
    _check(psl, ev, _backends())  # the frozen preorder layout


def test_the_random_streams_do_match_a_lot():
    """The property above is not vacuous: on these libraries and streams most steps match."""
    total = 0
    for seed in range(3):
        psl, g = _library(seed, 3, 0.1)
        psl.freeze()
        total += _check(psl, _stream(g, 3, 30, 0.1), _backends())
    assert total > 300


@pytest.mark.skipif(kernels.active() != "numba", reason="numba is not installed")
def test_the_candidates_prune_most_roots():
    """The index is worth having: on a library of many roots, a query gets a small share."""
    psl, g = _library(7, 3, 0.0)
    psl.freeze()
    q = psl._node_event.a[psl._roots.ids.a[0]]
    cand = psl._roots.candidates(q, None, psl._node_event.a, _compiled.load("numba"))
    assert psl._roots.ids.n > 100 and len(cand) < psl._roots.ids.n / 2
