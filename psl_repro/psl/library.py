"""The PSL library: hypotheses, matching, prediction, learning, save/load.

Implements the paper's Section 4 (Billing et al. 2016, eqs. 3-15) as ``docs/psl.md``
describes it, including where it follows the authors' reference implementation.

Storage. LHS nodes form a forest: a root holds one event ``E_1``; a child adds one element
further back in time. Hypotheses hang on nodes (several targets may share one LHS). Nodes
and hypotheses live in growable numpy arrays; the matching is vectorised one tree level at
a time (eq. 6).

Provenance. Every hypothesis remembers where its target came from: the index of the
training sequence given to :meth:`PSL.fit` and the step within it (``(-1, -1)`` when it was
taught without one). Every predicted event is therefore a recorded one with a known origin.
"""

from __future__ import annotations

import dataclasses
import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np

from psl_repro.errors import NotFittedError
from psl_repro import kernels
from psl_repro.psl import _compiled
from psl_repro.psl._storage import Adjacency, Columns, FrozenForest, Grow, RootIndex
from psl_repro.psl.membership import alpha_columns
from psl_repro.psl.npzfile import load_npz, save_npz
from psl_repro.psl.params import TEXT_TRAINING, PSLParams
from psl_repro.seeding import as_generator

FILE_FORMAT = "psl_repro.psl/2"
#: Older formats :meth:`PSL.load` still reads (version 1 had no provenance).
READABLE_FORMATS = ("psl_repro.psl/1", FILE_FORMAT)
NO_SOURCE = (-1, -1)


@dataclass(frozen=True)
class Prediction:
    """The result of one prediction step (Section 4.1, eq. 9).

    ``event`` is the target of the drawn hypothesis, or ``None`` when no matching hypothesis
    has positive power; ``n_matching`` counts hypotheses with alpha > 0. ``source`` is the
    provenance of the target, ``(sequence index, step)`` in the list given to
    :meth:`PSL.fit`, or ``None`` (no prediction, or a hypothesis taught without a source).
    """

    event: np.ndarray | None
    n_matching: int
    hypothesis_id: int
    length: int
    alpha: float
    power: float
    source: tuple[int, int] | None = None

    @property
    def matched(self) -> bool:
        return self.event is not None


@dataclass(frozen=True)
class Match:
    """All matching hypotheses for one history (eq. 6), ids ascending."""

    ids: np.ndarray  # hypothesis ids, ascending
    alpha: np.ndarray  # alpha_t(h) > 0
    length: np.ndarray  # |h|
    root_ids: np.ndarray  # matched root nodes and their alpha, for learning (in no particular order)
    root_alpha: np.ndarray

    @property
    def n_matching(self) -> int:
        return int(self.ids.shape[0])


@dataclass(frozen=True)
class EpochRecord:
    epoch: int
    n_hypotheses: int
    correct_fraction: float
    seconds: float


@dataclass(frozen=True)
class Simulation:
    """A covert rollout (Section 4.3): ``events[0]`` is the first event, then the predictions.

    ``sources[i]`` is the provenance ``(sequence index, step)`` of ``events[i + 1]``.
    """

    events: np.ndarray
    hypothesis_ids: np.ndarray
    n_matching: np.ndarray
    ended_early: bool
    sources: np.ndarray | None = None


class PSL(kernels.Backed):
    """Predictive Sequence Learning over named contexts (Section 4; docs/psl.md).

    Parameters
    ----------
    params : PSLParams
        Membership widths and the learning and prediction rules; its defaults are the paper's
        as run (``PSLParams.text`` for the paper's text).
    contexts : list of str
        The context names (the paper's behaviours), unique; a responsibility λ and every
        training sequence name one of them. A single string is refused (``"AB"`` is not
        ``["A", "B"]``).
    random_state : int, numpy.random.Generator or None, default None
        Where training draws (epoch order, the roulette of Section 4.1) and predictions asked
        without their own ``rng`` come from: a seed (each :meth:`fit` starts from it again), a
        Generator (its draws continue) or None (fresh OS entropy, not reproducible).

    Attributes
    ----------
    records_ : list of EpochRecord
        One record per training epoch since the last :meth:`fit`; set by :meth:`fit` and
        :meth:`partial_fit` (empty after :meth:`load`).
    history_length : int
        How many of the newest events can affect a prediction (the longest hypothesis).

    Examples
    --------
    >>> import numpy as np
    >>> psl = PSL(PSLParams.text(widths=(1.0,)), contexts=["A"], random_state=0)
    >>> seq = np.array([[0.0], [5.0], [10.0]] * 4)
    >>> psl.fit([("A", seq)], epochs=3)
    PSL(PSLParams.text(widths=<1 dims>), contexts=['A'], random_state=0): 3 hypotheses, 3 epochs
    >>> psl.predict(seq[:2], {"A": 1.0}).event
    array([10.])
    """

    def __init__(self, params: PSLParams, contexts: Sequence[str], random_state=None):
        if not isinstance(params, PSLParams):
            raise ValueError(f"params: expected PSLParams, got {type(params).__name__}")
        if isinstance(contexts, str):
            raise ValueError(f"contexts: expected a list of context names, got the string {contexts!r} "
                             f"(one context: [{contexts!r}])")
        try:
            contexts = tuple(contexts)
        except TypeError:
            raise ValueError(f"contexts: expected a list of context names, got {contexts!r}") from None
        if not contexts:
            raise ValueError("contexts: at least one context is needed")
        for c in contexts:
            if not isinstance(c, str) or not c:
                raise ValueError(f"contexts: names must be non-empty strings, got {c!r}")
        if len(set(contexts)) != len(contexts):
            raise ValueError(f"contexts: names must be unique, got {list(contexts)}")
        self.params = params
        self.contexts = contexts
        self._ctx = {c: i for i, c in enumerate(contexts)}
        self.n_dims = params.n_dims
        self._w = np.asarray(params.widths, dtype=float)
        self._invw = 1.0 / self._w
        self._squared = params.confidence == "squared"
        D, C = self.n_dims, len(contexts)
        # LHS nodes (events also kept width-scaled and column-major for matching)
        self._node_event = Grow((D,), float)
        self._node_cols = Columns(D)
        self._node_rows = Grow((D,), float)  # the same width-scaled events, row-major (compiled matching)
        self._node_parent = Grow((), np.int64)
        self._node_depth = Grow((), np.int64)
        # hypotheses
        self._hyp_node = Grow((), np.int64)
        self._hyp_target = Grow((D,), float)
        self._target_cols = Columns(D)
        self._target_rows = Grow((D,), float)  # the same, row-major (compiled teach step)
        self._hyp_parent = Grow((), np.int64)
        self._hits = Grow((C,), float)
        self._misses = Grow((C,), float)
        self._hyp_len = Grow((), np.int64)
        self._hyp_source = Grow((2,), np.int64)
        self._kernels = _compiled.load()  # None: the numpy path (psl/_compiled.py)
        self._init_indexes()
        self.random_state = random_state
        self._random = as_generator(random_state)
        self._fitted = False

    def _init_indexes(self) -> None:
        self._roots = RootIndex(self._w)
        self._children = Adjacency()  # node -> its child nodes
        self._hyps_of = Adjacency()  # node -> the hypotheses on it
        self._max_depth = 0
        self._stored_nan = False
        self._version = 0  # bumped whenever records or hypotheses change
        self._conf_cache: tuple[int, np.ndarray] | None = None
        self._comb_cache: dict[tuple, tuple[int, np.ndarray]] = {}
        self._lam_key: tuple | None = None
        self._lam_val: np.ndarray | None = None
        self._frozen: FrozenForest | None = None
        self._hyp_alpha = np.zeros(0)  # scratch of the compiled matching, a slot per hypothesis

    def freeze(self) -> None:
        """Build the read-only matching indexes (done by :meth:`fit` and :meth:`load`).

        Predictions are identical with or without them; they are only faster. Teaching after
        a freeze is allowed: matching falls back to the level-by-level path until the next
        freeze.
        """
        self._roots.rebuild(self._node_event.a)
        n = self._node_event.n
        self._frozen = FrozenForest(self._node_parent.a, self._node_depth.a, self._node_cols.buf[:, :n], self._children) if n else None

    # ------------------------------------------------------------------ structure
    def __len__(self) -> int:
        return self._hyp_node.n

    @property
    def n_nodes(self) -> int:
        return self._node_event.n

    @property
    def history_length(self) -> int:
        """How many of the newest events can affect a prediction (the longest hypothesis)."""
        return max(1, self._max_depth)

    def _add_node(self, event: np.ndarray, parent: int) -> int:
        depth = 1 if parent < 0 else int(self._node_depth.buf[parent]) + 1
        nid = self._node_event.append(event)
        scaled = event * self._invw
        self._node_cols.append(scaled)
        self._node_rows.append(scaled)
        self._node_parent.append(parent)
        self._node_depth.append(depth)
        self._children.reserve(nid + 1)
        self._hyps_of.reserve(nid + 1)
        if np.isnan(event).any():
            self._stored_nan = True
        if parent < 0:
            self._roots.add(nid)
        else:
            self._children.add(parent, nid)
        self._max_depth = max(self._max_depth, depth)
        return nid

    def _add_hypothesis(self, node: int, target: np.ndarray, parent: int, context: int, source) -> int:
        hid = self._hyp_node.append(node)
        self._hyp_source.append(source)
        self._hyp_target.append(target)
        scaled = target * self._invw
        self._target_cols.append(scaled)
        self._target_rows.append(scaled)
        self._hyp_parent.append(parent)
        rec = np.zeros(len(self.contexts))
        rec[context] = 1.0  # a prior hit in the active context (the reference's rule, docs/psl.md)
        self._hits.append(rec)
        self._misses.append(np.zeros(len(self.contexts)))
        self._hyp_len.append(self._node_depth.buf[node])
        self._hyps_of.add(node, hid)
        self._version += 1
        if np.isnan(target).any():
            self._stored_nan = True
        return hid

    def hypothesis_lengths(self) -> np.ndarray:
        return self._hyp_len.a.copy()

    def hypothesis(self, hid: int) -> dict:
        """One hypothesis as plain data: LHS events newest first, target, records."""
        if not 0 <= hid < len(self):
            raise ValueError(f"hypothesis id {hid} out of range (library has {len(self)})")
        lhs = []
        node = int(self._hyp_node.buf[hid])
        while node >= 0:
            lhs.append(self._node_event.buf[node].copy())
            node = int(self._node_parent.buf[node])
        return {
            "id": hid,
            "lhs": np.array(lhs),
            "target": self._hyp_target.buf[hid].copy(),
            "parent": int(self._hyp_parent.buf[hid]),
            "source": self.source_of(hid),
            "hits": dict(zip(self.contexts, self._hits.buf[hid].tolist())),
            "misses": dict(zip(self.contexts, self._misses.buf[hid].tolist())),
        }

    def source_of(self, hid: int) -> tuple[int, int] | None:
        """Provenance ``(sequence index, step)`` of hypothesis ``hid``'s target, or None."""
        s = self._hyp_source.buf[hid]
        return None if s[0] < 0 else (int(s[0]), int(s[1]))

    def sources(self) -> np.ndarray:
        """(n_hypotheses, 2) provenance of every target, ``-1`` rows where unknown."""
        return self._hyp_source.a.copy()

    def summary(self) -> dict:
        """Library size, roots, hypotheses per context (those holding a record there), lengths."""
        lengths = self.hypothesis_lengths()
        rec = (self._hits.a + self._misses.a) > 0
        hist = np.bincount(lengths) if lengths.size else np.zeros(1, dtype=int)
        return {
            "n_hypotheses": len(self),
            "n_roots": self._roots.ids.n,
            "n_nodes": self.n_nodes,
            "hypotheses_per_context": {c: int(rec[:, i].sum()) for i, c in enumerate(self.contexts)},
            "length_histogram": {int(k): int(v) for k, v in enumerate(hist) if v},
            "mean_length": float(lengths.mean()) if lengths.size else 0.0,
            "max_length": int(lengths.max()) if lengths.size else 0,
        }

    # ------------------------------------------------------------------ validation
    def _check_history(self, history, name: str = "history") -> np.ndarray:
        h = history if type(history) is np.ndarray and history.dtype == np.float64 else np.asarray(history, dtype=float)
        if h.ndim != 2 or h.shape[0] == 0 or h.shape[1] != self.n_dims:
            raise ValueError(f"{name}: expected shape (t >= 1, {self.n_dims}), got {h.shape}")
        used = h[-(self._max_depth + 1) :]
        if self._kernels is not None:
            bad = self._kernels.history_problem(used)  # 0: fine, 1: an inf, 2: an event all NaN
            if bad == 1:
                raise ValueError(f"{name}: infinite values are not allowed")
            if bad == 2:
                raise ValueError(f"{name}: an event with every dimension NaN")
        elif not np.isfinite(used).all():
            if np.isinf(used).any():
                raise ValueError(f"{name}: infinite values are not allowed")
            if np.isnan(used).all(axis=1).any():
                raise ValueError(f"{name}: an event with every dimension NaN")
        return h

    def lam_vector(self, lam) -> np.ndarray:
        """Responsibility signal lambda (a mapping context -> value, or an array) as a vector."""
        return self._lam(lam).copy()

    def _lam(self, lam) -> np.ndarray:
        if isinstance(lam, Mapping):
            key = tuple(lam.items())
            if key == self._lam_key:
                return self._lam_val
            v = self._lam_from_mapping(lam)
            self._lam_key, self._lam_val = key, v
            return v
        v = np.asarray(lam, dtype=float)
        if v.shape != (len(self.contexts),):
            raise ValueError(f"lam: expected {len(self.contexts)} values, got shape {v.shape}")
        return self._check_lam(v)

    def _lam_from_mapping(self, lam: Mapping) -> np.ndarray:
        v = np.zeros(len(self.contexts))
        for k, x in lam.items():
            if k not in self._ctx:
                raise ValueError(f"lam: unknown context {k!r} (known: {', '.join(self.contexts)})")
            try:
                v[self._ctx[k]] = x
            except (TypeError, ValueError):
                raise ValueError(f"lam: value for {k!r} is not a number: {x!r}") from None
        return self._check_lam(v)

    @staticmethod
    def _check_lam(v: np.ndarray) -> np.ndarray:
        if not np.isfinite(v).all():
            raise ValueError(f"lam: values must be finite, got {v.tolist()}")
        if (v < 0).any():
            raise ValueError(f"lam: values must be >= 0, got {v.tolist()}")
        if v.sum() <= 0:
            raise ValueError("lam: at least one context needs lambda > 0")
        return v

    def _rng(self, rng) -> np.random.Generator:
        """A call's generator: ``rng`` (a Generator, or an int seed), or the model's own for None."""
        if type(rng) is np.random.Generator:
            return rng
        return self._random if rng is None else as_generator(rng, "rng")

    def _check_fitted(self) -> None:
        if not self._fitted:
            raise NotFittedError("this PSL is not fitted yet: call fit, partial_fit or teach first, or PSL.load a "
                                 "saved one")

    def __repr__(self) -> str:
        p = self.params
        text = all(getattr(p, k) == v for k, v in TEXT_TRAINING.items())  # shown as PSLParams.text(...)
        base = PSLParams.text(p.widths) if text else PSLParams(p.widths)
        changed = [f"{f.name}={getattr(p, f.name)!r}" for f in dataclasses.fields(p)
                   if f.name != "widths" and getattr(p, f.name) != getattr(base, f.name)]
        head = (f"PSL(PSLParams{'.text' if text else ''}(widths=<{p.n_dims} dims>{''.join(', ' + c for c in changed)}), "
                f"contexts={list(self.contexts)!r}, random_state={self.random_state!r})")
        if not self._fitted:
            return head + ": not fitted"
        epochs = len(getattr(self, "records_", []))  # none after load or teach alone
        return head + f": {len(self)} hypotheses" + (f", {epochs} epochs" if epochs else "")

    # ------------------------------------------------------------------ matching (eq. 6)
    def match(self, history) -> Match:
        """All hypotheses whose LHS matches the end of ``history`` (oldest first), eq. 6."""
        return self._match(self._check_history(history))

    def _match(self, hist: np.ndarray) -> Match:
        """Eq. 6, one tree level at a time: roots against ``e_t``, then the children of matched
        nodes against ``e_{t-1}``, and so on, ``alpha = min(alpha_parent, mu)``."""
        if self._node_event.n == 0:
            e_i, e_f = np.zeros(0, dtype=np.int64), np.zeros(0)
            return Match(e_i, e_f, e_i, e_i, e_f)
        recent = self._recent(hist)
        K = recent.shape[0]
        kern = self._kernels
        if kern is not None:  # the same matching, compiled (psl/_compiled.py); roots in another order
            cand = self._roots.candidates(hist[-1], None, self._node_event.a, kern)  # the kernel skips NaN
            alpha_of = self._alpha_scratch()
            Qr = recent[::-1] * self._invw
            fz = self._frozen_now()
            if fz is not None:
                H, aH, roots, ra = kern.match_frozen(cand, fz.pos_of_node, fz.end, fz.depth, fz.rows, fz.node, Qr,
                                                     self._hyps_of._mat, fz.scratch_nodes, fz.scratch_alpha,
                                                     fz.scratch_stack, alpha_of, fz.rows_nan)
            else:
                H, aH, roots, ra = kern.match(cand, self._node_rows.buf, Qr, self._children._mat, self._hyps_of._mat,
                                              alpha_of)
            return Match(H, aH, self._hyp_len.buf[H], roots, ra)
        Q = (recent[::-1] * self._invw).T  # column k-1: e_{t-k+1}, width-scaled
        nan = np.isnan(recent[::-1]).any(axis=1).tolist() if np.isnan(recent).any() else None
        cols, sn = self._node_cols.buf, self._stored_nan

        q0 = hist[-1]
        present = ~np.isnan(q0) if nan and nan[0] else None
        cand = self._roots.candidates(q0, present, self._node_event.a)
        a = alpha_columns(cols.take(cand, axis=1), Q[:, 0:1], present, sn)
        keep = a > 0
        roots, ra = cand[keep], a[keep]
        fz = self._frozen_now()
        if fz is not None and not sn and K > 1 and roots.size:
            uniform = None
            if nan:
                masks = np.isnan(recent)
                uniform = ~masks[0] if (masks == masks[0]).all() else False
            if uniform is not False:
                dn, da = fz.descendants_alpha(roots, ra, Q, K, uniform)
                H, aH = self._hyps_of.lookup(np.concatenate([roots, dn]), np.concatenate([ra, da]))
                order = np.argsort(H)
                H, aH = H[order], aH[order]
                return Match(H, aH, self._hyp_len.buf[H], roots, ra)
        nodes, alphas = [roots], [ra]
        P, aP = roots, ra
        k = 2
        while P.size and k <= K:
            C, ap = self._children.lookup(P, aP)
            if C.size == 0:
                break
            present = ~np.isnan(Q[:, k - 1]) if nan and nan[k - 1] else None
            a = alpha_columns(cols.take(C, axis=1), Q[:, k - 1 : k], present, sn)
            np.minimum(a, ap, out=a)
            keep = a > 0
            P, aP = C[keep], a[keep]
            nodes.append(P)
            alphas.append(aP)
            k += 1
        allnodes = np.concatenate(nodes) if len(nodes) > 1 else roots
        allalpha = np.concatenate(alphas) if len(alphas) > 1 else ra
        H, aH = self._hyps_of.lookup(allnodes, allalpha)
        order = np.argsort(H)
        H, aH = H[order], aH[order]
        return Match(H, aH, self._hyp_len.buf[H], roots, ra)

    def _recent(self, hist: np.ndarray) -> np.ndarray:
        """The newest events of ``hist`` that an LHS can reach (at most the deepest node's depth)."""
        return hist[hist.shape[0] - min(hist.shape[0], self._max_depth) :]

    def _frozen_now(self) -> FrozenForest | None:
        """The frozen layout if it holds every node (a library taught after its freeze has none)."""
        fz = self._frozen
        return fz if fz is not None and fz.node.shape[0] == self._node_event.n else None

    def _alpha_scratch(self) -> np.ndarray:
        """The compiled matching's scratch: a slot per hypothesis (grown by doubling)."""
        n_h = self._hyp_node.n
        if self._hyp_alpha.shape[0] < n_h:
            self._hyp_alpha = np.empty(2 * n_h)
        return self._hyp_alpha[:n_h]

    def _mu_scaled(self, cols: Columns, ids: np.ndarray, event: np.ndarray) -> np.ndarray:
        """``mu(event, x)`` for the stored vectors ``ids`` of ``cols``, floored at 0."""
        q = (event * self._invw)[:, None]
        present = None if not np.isnan(event).any() else ~np.isnan(event)
        mu = alpha_columns(np.take(cols.buf, ids, axis=1), q, present, self._stored_nan)
        return np.maximum(mu, 0.0, out=mu)

    # ------------------------------------------------------------------ confidence (eqs. 7-8)
    def _ratio(self, hits: np.ndarray, misses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        tot = hits + misses
        has = tot > 0
        r = np.divide(hits, tot, out=np.zeros_like(tot), where=has)
        return (r * r if self._squared else r), has

    def context_confidence(self, H: np.ndarray) -> np.ndarray:
        """``C_C(h)`` per context (columns); without a record in C, the parent's record
        (the hypothesis it was extended from), as in the reference implementation."""
        own, has = self._ratio(self._hits.buf[H], self._misses.buf[H])
        if has.all():
            return own
        par = self._hyp_parent.buf[H]
        has_par = par >= 0
        pidx = np.where(has_par, par, 0)
        pc, phas = self._ratio(self._hits.buf[pidx], self._misses.buf[pidx])
        fallback = np.where(phas & has_par[:, None], pc, 0.0)
        return np.where(has, own, fallback)

    def _record_in(self, h: int, c: int) -> tuple[float, float]:
        """h's hits and misses in context c, else its parent's there, else (0, 0): the record the
        growth rule reads (the taught context's; the parent's when h has none, as in the
        reference implementation)."""
        hits, misses = self._hits.buf[h, c], self._misses.buf[h, c]
        if hits + misses > 0:
            return float(hits), float(misses)
        p = int(self._hyp_parent.buf[h])
        if p >= 0:
            hits, misses = self._hits.buf[p, c], self._misses.buf[p, c]
            if hits + misses > 0:
                return float(hits), float(misses)
        return 0.0, 0.0

    # ------------------------------------------------------------------ prediction (Section 4.1)
    def _choose(self, p: np.ndarray, m: Match, rng: np.random.Generator | None) -> int:
        """Index into ``m`` of the selected hypothesis, or -1 when the total power is 0."""
        if p.size == 0:
            return -1
        if rng is None or self.params.selection == "max":
            best = p.max()
            if best <= 0:
                return -1
            tied = np.flatnonzero(p == best)
            if tied.size == 1:
                return int(tied[0])
            # ties: the longer hypothesis, then the lower id (ids are ascending)
            return int(tied[np.argmax(m.length[tied])])
        cs = np.cumsum(p)
        total = cs[-1]
        if total <= 0:
            return -1
        i = int(np.searchsorted(cs, rng.random() * total, side="right"))
        return min(i, p.size - 1)

    def _power(self, m: Match, conf_combined: np.ndarray) -> np.ndarray:
        return m.alpha * m.alpha * m.length * conf_combined

    def predict(self, history, lam, rng=None) -> Prediction:
        """Predict the next event ``e_{t+1}`` (Section 4.1, eqs. 8-9).

        Combined confidence (eq. 8) ``C~(h) = sum_C lam_C C_C(h) / sum_C lam_C``; power
        ``p(h) = alpha_t(h)^2 |h| C~(h)``; one hypothesis is drawn with probability
        ``p / sum p`` (``selection="roulette"``) or the max-power one (``"max"``), and its
        target is the prediction.

        Parameters
        ----------
        history : array_like, shape (t, D)
            The events up to ``e_t``, oldest first; NaN marks a missing dimension.
        lam : mapping of str to float, or array_like of shape (n_contexts,)
            The responsibilities λ (>= 0, at least one > 0); a context left out of a mapping is 0.
        rng : numpy.random.Generator, int or None, default None
            The roulette's draw; None: the model's own generator (``random_state``).

        Returns
        -------
        Prediction
            ``event`` is None when no matching hypothesis has positive power.

        Raises
        ------
        NotFittedError
            Before :meth:`fit`, :meth:`partial_fit`, :meth:`teach` or :meth:`load`.
        """
        self._check_fitted()
        hist = self._check_history(history)
        lv = self._lam(lam)
        return self._predict(self._match(hist), lv, self._rng(rng))

    def predict_batch(self, histories, lam, rng=None) -> list[Prediction]:
        """:meth:`predict` for each of ``histories`` (a sequence of (t, D) arrays, or one
        (n, t, D) array), in order, the draws from one generator; a list of Predictions."""
        self._check_fitted()
        if isinstance(histories, np.ndarray) and histories.ndim != 3:
            raise ValueError(f"histories: expected (n, t, {self.n_dims}) or a list of (t, {self.n_dims}) arrays, "
                             f"got shape {histories.shape}")
        lv = self._lam(lam)
        rng = self._rng(rng)
        return [self._predict(self._match(self._check_history(h, f"histories[{i}]")), lv, rng)
                for i, h in enumerate(histories)]

    def powers(self, history, lam) -> tuple[Match, np.ndarray]:
        """The matching hypotheses of ``history`` and the power ``p(h) = alpha^2 |h| C~(h)``
        of each under ``lam`` (eq. 8), the weights of :meth:`predict`'s draw."""
        self._check_fitted()
        hist = self._check_history(history)
        m = self._match(hist)
        return m, self._power(m, self._combined(self._lam(lam))[m.ids])

    def _all_confidence(self) -> np.ndarray:
        """``C_C(h)`` for every hypothesis, cached until the library changes."""
        if self._conf_cache is None or self._conf_cache[0] != self._version:
            self._conf_cache = (self._version, self.context_confidence(np.arange(len(self))))
        return self._conf_cache[1]

    def _combined(self, lv: np.ndarray) -> np.ndarray:
        """Combined confidence (eq. 8) for every hypothesis under ``lv``, cached."""
        key = tuple(lv.tolist())
        hit = self._comb_cache.get(key)
        if hit is None or hit[0] != self._version:
            if len(self._comb_cache) > 16:
                self._comb_cache.clear()
            hit = (self._version, self._all_confidence() @ (lv / lv.sum()))
            self._comb_cache[key] = hit
        return hit[1]

    def _predict(self, m: Match, lv: np.ndarray, rng) -> Prediction:
        if m.n_matching == 0:
            return Prediction(None, 0, -1, 0, 0.0, 0.0)
        p = self._power(m, self._combined(lv)[m.ids])
        j = self._choose(p, m, rng)
        if j < 0:
            return Prediction(None, m.n_matching, -1, 0, 0.0, 0.0)
        h = int(m.ids[j])
        s0, s1 = self._hyp_source.buf[h].tolist()
        return Prediction(self._hyp_target.buf[h].copy(), m.n_matching, h, int(m.length[j]), float(m.alpha[j]),
                          float(p[j]), None if s0 < 0 else (s0, s1))

    def predict_with_contexts(self, history, lam, rng=None) -> tuple[Prediction, dict[str, np.ndarray | None]]:
        """:meth:`predict` and :meth:`context_predictions` from one matching pass (the trial runners).

        Returns
        -------
        prediction : Prediction
            As :meth:`predict` under ``lam``, drawn from ``rng`` (None: the model's generator).
        per_context : dict of str to ndarray or None
            Each context's own prediction (:meth:`context_predictions`).
        """
        self._check_fitted()
        hist = self._check_history(history)
        lv = self._lam(lam)
        if self._kernels is not None and self.params.selection == "roulette":
            got = self._predict_fused(hist, lv, rng)
            if got is not None:
                return got
        m = self._match(hist)
        rng = self._rng(rng)
        if self._kernels is not None and m.n_matching and self.params.selection == "roulette":
            return self._predict_compiled(m, lv, rng)
        return self._predict(m, lv, rng), self._context_predictions(m)

    def _predict_fused(self, hist: np.ndarray, lv: np.ndarray, rng) -> tuple[Prediction, dict] | None:
        """``_match`` and ``_predict_compiled`` on the frozen layout in one compiled call
        (``predict_frozen``, psl/_compiled.py): the same matches, powers and draw; None when
        the layout or the root index is not there (the caller then takes the two steps)."""
        fz = self._frozen_now()
        if fz is None:
            return None
        index = self._roots.compiled_args(self._node_event.a)
        if index is None:
            return None
        recent = self._recent(hist)
        best = np.empty(len(self.contexts), dtype=np.int64)
        H, aH, L, p, cs = self._kernels.predict_frozen(
            hist[-1], *index, fz.pos_of_node, fz.end, fz.depth, fz.rows, fz.node, recent[::-1] * self._invw,
            self._hyps_of._mat, fz.scratch_nodes, fz.scratch_alpha, fz.scratch_stack, self._alpha_scratch(),
            fz.rows_nan, self._hyp_len.buf, self._combined(lv), self._all_confidence(), best)
        if H.shape[0] == 0:
            return Prediction(None, 0, -1, 0, 0.0, 0.0), dict.fromkeys(self.contexts)
        return self._drawn(H, aH, L, p, cs, best, rng)

    def _predict_compiled(self, m: Match, lv: np.ndarray, rng) -> tuple[Prediction, dict[str, np.ndarray | None]]:
        """``_predict`` and ``_context_predictions`` with the powers from one compiled pass
        (psl/_compiled.py); the draw is the same ``rng.random()``, taken only when some power
        is positive."""
        n = m.n_matching
        p, cs = np.empty(n), np.empty(n)
        best = np.empty(len(self.contexts), dtype=np.int64)
        self._kernels.powers(m.alpha, m.length, m.ids, self._combined(lv), self._all_confidence(), p, cs, best)
        return self._drawn(m.ids, m.alpha, m.length, p, cs, best, rng)

    def _drawn(self, ids, alpha, length, p, cs, best, rng) -> tuple[Prediction, dict[str, np.ndarray | None]]:
        """The prediction and per-context targets from the compiled powers of a non-empty match
        (``p``, its running sum ``cs``, each context's ``best`` index): the roulette draw is one
        ``rng.random()``, taken only when some power is positive."""
        n = ids.shape[0]
        targets = self._hyp_target.buf
        cpreds = {c: (None if b < 0 else targets[ids[b]].copy()) for c, b in zip(self.contexts, best.tolist())}
        total = cs[n - 1]
        if total <= 0:
            return Prediction(None, n, -1, 0, 0.0, 0.0), cpreds
        j = min(int(cs.searchsorted(self._rng(rng).random() * total, side="right")), n - 1)
        h = int(ids[j])
        s0, s1 = self._hyp_source.buf[h].tolist()
        return (Prediction(targets[h].copy(), n, h, int(length[j]), float(alpha[j]), float(p[j]),
                           None if s0 < 0 else (s0, s1)), cpreds)

    def context_predictions(self, history) -> dict[str, np.ndarray | None]:
        """Per context C, the target of the max-power hypothesis under C's own confidence
        ``C_C`` (deterministic; used for the prediction error, eq. 14), or None when nothing
        under C has positive power."""
        self._check_fitted()
        return self._context_predictions(self._match(self._check_history(history)))

    def _context_predictions(self, m: Match) -> dict[str, np.ndarray | None]:
        out: dict[str, np.ndarray | None] = {c: None for c in self.contexts}
        if m.n_matching == 0:
            return out
        conf = self._all_confidence()[m.ids]
        base = m.alpha * m.alpha * m.length
        for i, c in enumerate(self.contexts):
            j = self._choose(base * conf[:, i], m, None)
            if j >= 0:
                out[c] = self._hyp_target.buf[m.ids[j]].copy()
        return out

    def simulate(self, first_event, lam, steps: int, rng=None) -> Simulation:
        """Covert rollout (Section 4.3, eqs. 12-13): each predicted event is appended to the
        history as the next event. Ends early when nothing matches.

        Parameters
        ----------
        first_event : array_like, shape (D,)
            ``e_1``; a NaN dimension is missing (``e_1 = (∅, y_1)`` leaves the motor part out).
        lam : mapping of str to float, or array_like
            The responsibilities λ, as in :meth:`predict`.
        steps : int
            Predictions to make at most.
        rng : numpy.random.Generator, int or None, default None
            The roulette's draws; None: the model's own generator.

        Returns
        -------
        Simulation
        """
        self._check_fitted()
        first = np.asarray(first_event, dtype=float)
        if first.shape != (self.n_dims,):
            raise ValueError(f"first_event: expected shape ({self.n_dims},), got {first.shape}")
        if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 0:
            raise ValueError(f"steps: must be an integer >= 0, got {steps!r}")
        self._check_history(first[None, :], "first_event")
        lv = self._lam(lam)
        rng = self._rng(rng)
        ev = np.empty((steps + 1, self.n_dims))
        ev[0] = first
        ids = np.full(steps, -1, dtype=np.int64)
        nm = np.zeros(steps, dtype=np.int64)
        src = np.full((steps, 2), -1, dtype=np.int64)
        t = 0
        ended = False
        while t < steps:
            lo = max(0, t + 1 - (self._max_depth + 1))
            pr = self._predict(self._match(ev[lo : t + 1]), lv, rng)
            nm[t] = pr.n_matching
            if pr.event is None:
                ended = True
                break
            ids[t] = pr.hypothesis_id
            src[t] = self._hyp_source.buf[pr.hypothesis_id]
            ev[t + 1] = pr.event
            t += 1
        return Simulation(ev[: t + 1].copy(), ids[:t].copy(), nm[: t + (1 if ended else 0)].copy(), ended,
                          src[:t].copy())

    # ------------------------------------------------------------------ learning (Section 4.1)
    def teach(self, history, target, context: str, rng=None, source: tuple[int, int] | None = None) -> bool:
        """One teach step (Section 4.1): ``history`` up to ``e_t`` and the true next event
        ``e_{t+1}``, with λ = 1 for ``context``; the model counts as fitted afterwards.

        Parameters
        ----------
        history : array_like, shape (t, D)
        target : array_like, shape (D,)
        context : str
        rng : numpy.random.Generator, int or None, default None
            The roulette's draw; None: the model's own generator.
        source : (int, int) or None
            Two integers >= 0 stored as the provenance of a hypothesis this step creates.

        Returns
        -------
        bool
            Whether the prediction was correct.
        """
        hist = self._check_history(history)
        tgt = np.asarray(target, dtype=float)
        if tgt.shape != (self.n_dims,):
            raise ValueError(f"target: expected shape ({self.n_dims},), got {tgt.shape}")
        if context not in self._ctx:
            raise ValueError(f"context: unknown context {context!r} (known: {', '.join(self.contexts)})")
        if source is None:
            src = NO_SOURCE
        else:
            try:
                src = tuple(int(v) for v in source)
            except (TypeError, ValueError):
                raise ValueError(f"source: expected two integers, got {source!r}") from None
            if len(src) != 2 or min(src) < 0:
                raise ValueError(f"source: expected two integers >= 0, got {source!r}")
        correct = self._teach(hist, tgt, self._ctx[context], self._rng(rng), src)
        if not self._fitted:
            self._fitted, self.records_ = True, getattr(self, "records_", [])
        return correct

    def _teach(self, hist: np.ndarray, tgt: np.ndarray, c: int, rng: np.random.Generator, src=NO_SOURCE) -> bool:
        ahat = self.params.alpha_hat
        m = self._match(hist)
        M = m.n_matching
        if M and self._kernels is not None and self.params.selection == "roulette":
            H = m.ids
            p, cs, mu = np.empty(M), np.empty(M), np.empty(M)
            self._kernels.teach_records(H, m.alpha, m.length, c, self._hits.buf, self._misses.buf,
                                        self._hyp_parent.buf, self._squared, self._target_rows.buf,
                                        tgt * self._invw, p, cs, mu)
            self._version += 1
            total = cs[-1]
            j = min(int(cs.searchsorted(rng.random() * total, side="right")), M - 1) if total > 0 else -1
            if j >= 0 and mu[j] > ahat:  # step 3
                return True
            cand = np.flatnonzero((m.alpha >= ahat) & (mu >= ahat))
        elif M:
            H = m.ids
            own_c, has_c = self._ratio(self._hits.buf[H, c], self._misses.buf[H, c])
            if has_c.all():
                conf = own_c
            else:
                conf = self.context_confidence(H)[:, c]
            p = self._power(m, conf)
            j = self._choose(p, m, rng)
            # mu(e_{t+1}, target_h) for every matching h: fuzzy hit/miss (step 2)
            mu = self._mu_scaled(self._target_cols, H, tgt)
            a2 = m.alpha * m.alpha
            self._hits.buf[H, c] += a2 * mu
            self._misses.buf[H, c] += a2 * (1.0 - mu)
            self._version += 1
            if j >= 0 and mu[j] > ahat:  # step 3
                return True
            cand = np.flatnonzero((m.alpha >= ahat) & (mu >= ahat))
        else:
            cand = np.zeros(0, dtype=np.int64)
        if cand.size:
            self._extend(m, cand, hist, tgt, c, src)
        else:
            self._add_length_one(m, hist, tgt, c, src)
        return False

    def _extend(self, m: Match, cand: np.ndarray, hist: np.ndarray, tgt: np.ndarray, c: int, src) -> None:
        ahat = self.params.alpha_hat
        H = m.ids
        j = self._parent_of(m, cand, c)
        parent = int(H[j])
        Lp, ap = int(m.length[j]), float(m.alpha[j])
        # another matching hypothesis longer than the parent (the parent's own length is not
        # longer than itself) or with alpha at least the parent's (the parent's own counts once)
        if not ((m.length > Lp).any() or np.count_nonzero(m.alpha >= ap) > 1):
            return
        hits, misses = self._record_in(parent, c)
        if not (hits >= self.params.growth_hits or misses >= self.params.growth_misses):
            return
        if self.params.max_length is not None and Lp >= self.params.max_length:
            return
        if hist.shape[0] <= Lp:
            return  # the history is too short to add an older element
        older = hist[-1 - Lp]
        pnode = int(self._hyp_node.buf[parent])
        kids = self._children.items(pnode)
        node = -1
        if kids.size:
            mu = self._mu_scaled(self._node_cols, kids, older)
            best = int(np.argmax(mu))  # ties: the lowest id
            if mu[best] >= ahat:
                node = int(kids[best])
        if node < 0:
            node = self._add_node(older, pnode)
        self._add_hypothesis(node, tgt, parent, c, src)

    def _parent_of(self, m: Match, cand: np.ndarray, c: int) -> int:
        """The index (into the match) of the parent among the qualifying ``cand``
        (``params.parent_choice``; docs/psl.md, Learning and "Paper versus reference", row 14)."""
        H = m.ids
        if self.params.parent_choice == "best":
            conf = self.context_confidence(H[cand])[:, c]
            # the longest, then highest alpha, then highest C~, then lowest id
            order = np.lexsort((H[cand], -conf, -m.alpha[cand], -m.length[cand]))
            return int(cand[order[0]])
        # "last": the reference keeps the last qualifying hypothesis of its match order, which
        # runs by length, within a length in depth-first order of the forest (roots and
        # children in creation order), within a node over its hypotheses in creation order
        L = int(m.length[cand].max())
        top = cand[m.length[cand] == L]
        if top.size == 1:
            return int(top[0])
        chain = np.empty((L, top.size), dtype=np.int64)  # row 0: the roots, row L-1: the nodes
        node = self._hyp_node.buf[H[top]]
        for k in range(L - 1, -1, -1):
            chain[k] = node
            node = self._node_parent.buf[node]
        order = np.lexsort((H[top],) + tuple(chain[::-1]))  # the last key (the roots) sorts first
        return int(top[order[-1]])

    def _add_length_one(self, m: Match, hist: np.ndarray, tgt: np.ndarray, c: int, src) -> None:
        ahat = self.params.alpha_hat
        node = -1
        if m.root_ids.size:
            ok = np.flatnonzero(m.root_alpha >= ahat)
            if ok.size:
                # the best-matching root; ties: the lowest id
                order = np.lexsort((m.root_ids[ok], -m.root_alpha[ok]))
                node = int(m.root_ids[ok[order[0]]])
        if node < 0:
            node = self._add_node(hist[-1], -1)
        self._add_hypothesis(node, tgt, -1, c, src)

    def fit(self, demos: Sequence[tuple[str, np.ndarray]], epochs: int,
            progress: Callable[[EpochRecord], None] | None = None) -> "PSL":
        """Learn a new library from ``demos`` for ``epochs`` epochs (Section 5).

        Starts over, as scikit-learn's ``fit`` does: what the model had learned is dropped and
        the draws start again from ``random_state``. :meth:`partial_fit` adds to a library.

        Each epoch presents every sequence once, in the order ``params.train_order`` draws;
        within a sequence the history starts empty, and teach steps run for
        t = 1 + ``params.train_skip`` .. T-1 (the skipped events still form the history of
        later steps; docs/psl.md, "Paper versus reference", row 5). A hypothesis created at
        step t of ``demos[i]`` has provenance ``(i, t)``: its target is ``demos[i][1][t]``.

        Parameters
        ----------
        demos : sequence of (str, array_like of shape (T, D))
            (context, events) pairs, T >= 2, finite events.
        epochs : int
            Passes over ``demos`` (>= 0; the paper: 8).
        progress : callable, optional
            Called with each epoch's :class:`EpochRecord`.

        Returns
        -------
        PSL
            The model itself, fitted; its epochs are in ``records_``.
        """
        if self._fitted:
            backend = self._kernels
            PSL.__init__(self, self.params, self.contexts, self.random_state)  # an empty library
            self._kernels = backend
        self._random = as_generator(self.random_state)
        self.records_ = []
        return self.partial_fit(demos, epochs, progress)

    def partial_fit(self, demos: Sequence[tuple[str, np.ndarray]], epochs: int = 1,
                    progress: Callable[[EpochRecord], None] | None = None) -> "PSL":
        """Go on learning: :meth:`fit`'s epochs over ``demos``, added to the library as it is.

        Parameters
        ----------
        demos : sequence of (str, array_like of shape (T, D))
            As for :meth:`fit`; provenance indexes this call's list.
        epochs : int, default 1
        progress : callable, optional

        Returns
        -------
        PSL
            The model itself; the draws continued from its generator, the epochs appended
            to ``records_`` and numbered on.
        """
        rng = self._random
        skip = self.params.train_skip
        if isinstance(epochs, bool) or not isinstance(epochs, (int, np.integer)) or epochs < 0:
            raise ValueError(f"epochs: must be an integer >= 0, got {epochs!r}")
        checked = []
        for i, item in enumerate(demos):
            try:
                ctx, ev = item
            except (TypeError, ValueError):
                raise ValueError(f"demos[{i}]: expected a (context, events) pair") from None
            if ctx not in self._ctx:
                raise ValueError(f"demos[{i}]: unknown context {ctx!r} (known: {', '.join(self.contexts)})")
            ev = np.asarray(ev, dtype=float)
            if ev.ndim != 2 or ev.shape[1] != self.n_dims or ev.shape[0] < 2:
                raise ValueError(f"demos[{i}]: events must have shape (T >= 2, {self.n_dims}), got {ev.shape}")
            if not np.isfinite(ev).all():
                raise ValueError(f"demos[{i}]: events must be finite (no NaN or inf)")
            checked.append((self._ctx[ctx], np.ascontiguousarray(ev)))
        records = getattr(self, "records_", None)
        if records is None:
            records = self.records_ = []
        done = len(records)
        for epoch in range(done, done + int(epochs)):
            t0 = time.perf_counter()
            correct = steps = 0
            for i in self._epoch_order(checked, rng):
                c, ev = checked[i]
                for t in range(1 + int(skip), ev.shape[0]):
                    lo = max(0, t - (self._max_depth + 1))
                    correct += self._teach(ev[lo:t], ev[t], c, rng, (int(i), t))
                    steps += 1
            rec = EpochRecord(epoch + 1, len(self), correct / steps if steps else 0.0, time.perf_counter() - t0)
            records.append(rec)
            if progress is not None:
                progress(rec)
        self.freeze()
        self._fitted = True
        return self

    def _epoch_order(self, checked: list, rng: np.random.Generator) -> list[int]:
        """Indices of the training sequences in one epoch's order (``params.train_order``)."""
        if self.params.train_order == "shuffled":
            return [int(i) for i in rng.permutation(len(checked))]
        by_context: dict[int, list[int]] = {}
        for i, (c, _) in enumerate(checked):
            by_context.setdefault(c, []).append(i)
        groups = list(by_context.values())
        order = []
        for k in range(max(len(g) for g in groups) if groups else 0):
            for g in rng.permutation(len(groups)):
                if k < len(groups[g]):
                    order.append(groups[g][k])
        return order

    # ------------------------------------------------------------------ save / load
    def _arrays(self) -> dict[str, np.ndarray]:
        return {
            "node_event": self._node_event.a,
            "node_parent": self._node_parent.a,
            "hyp_node": self._hyp_node.a,
            "hyp_target": self._hyp_target.a,
            "hyp_parent": self._hyp_parent.a,
            "hyp_source": self._hyp_source.a,
            "hits": self._hits.a,
            "misses": self._misses.a,
        }

    def save(self, path: str | Path) -> Path:
        """Write the library to a compact ``.npz`` whose bytes depend only on its contents.

        Parameters
        ----------
        path : str or Path

        Returns
        -------
        Path
            The file written.
        """
        meta = {"format": FILE_FORMAT, "params": json.loads(self.params.to_json()), "contexts": list(self.contexts)}
        return save_npz(path, meta, self._arrays())

    @classmethod
    def load(cls, path: str | Path) -> "PSL":
        """Read a library written by :meth:`save` (format 1 files load without provenance).

        Parameters
        ----------
        path : str or Path

        Returns
        -------
        PSL
            Fitted (``records_`` empty), ``random_state`` None; a parameter the file predates
            takes the value of its time (:meth:`PSLParams.from_json`).
        """
        meta, data = load_npz(path, "PSL library", READABLE_FORMATS)
        params = PSLParams.from_json(json.dumps(meta["params"]))
        psl = cls(params, meta["contexts"])
        try:
            psl._restore(data)
        except ValueError as exc:
            raise ValueError(f"{path}: {exc}") from None
        psl._fitted, psl.records_ = True, []
        return psl

    def _restore(self, data: dict[str, np.ndarray]) -> None:
        ne, npar = data["node_event"], data["node_parent"]
        depth = np.zeros(len(npar), dtype=np.int64)
        for i, p in enumerate(npar):  # parents always precede their children
            depth[i] = 1 if p < 0 else depth[p] + 1
        self._node_event = Grow.from_array(ne.astype(float))
        self._node_rows = Grow.from_array(self._node_event.a * self._invw)
        self._node_cols = Columns.from_rows(self._node_rows.a)
        self._target_rows = Grow.from_array(data["hyp_target"].astype(float) * self._invw)
        self._target_cols = Columns.from_rows(self._target_rows.a)
        self._node_parent = Grow.from_array(npar.astype(np.int64))
        self._node_depth = Grow.from_array(depth)
        self._hyp_node = Grow.from_array(data["hyp_node"].astype(np.int64))
        self._hyp_target = Grow.from_array(data["hyp_target"].astype(float))
        self._hyp_parent = Grow.from_array(data["hyp_parent"].astype(np.int64))
        n_h = len(data["hyp_node"])
        src = data.get("hyp_source")
        if src is None:
            src = np.full((n_h, 2), -1, dtype=np.int64)
        elif src.shape != (n_h, 2):
            raise ValueError(f"hyp_source: expected shape ({n_h}, 2), got {src.shape}")
        self._hyp_source = Grow.from_array(src.astype(np.int64))
        self._hits = Grow.from_array(data["hits"].astype(float))
        self._misses = Grow.from_array(data["misses"].astype(float))
        self._init_indexes()
        self._children.reserve(len(npar))
        self._hyps_of.reserve(len(npar))
        for i, p in enumerate(npar.tolist()):
            if p < 0:
                self._roots.add(i)
            else:
                self._children.add(p, i)
        for h, n in enumerate(self._hyp_node.a.tolist()):
            self._hyps_of.add(n, h)
        self._max_depth = int(depth.max()) if depth.size else 0
        self._stored_nan = bool(np.isnan(ne).any() or np.isnan(data["hyp_target"]).any())
        self._hyp_len = Grow.from_array(depth[self._hyp_node.a])
        self.freeze()
