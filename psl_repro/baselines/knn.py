"""Behaviour cloning by nearest neighbour: the baseline against PSL (docs/baselines.md).

Each demonstration step's event ``e_t`` is a key and its successor ``e_{t+1}`` the value. The
distance between events is PSL's width-scaled Chebyshev distance ``max_d |a_d - b_d| / w_d``
(the paper's epsilon per laser sector, Section 4.2), so a key at distance < 1 lies inside
every membership cone. Per context, the ``k`` nearest keys within ``radius`` are candidates;
a candidate's weight is ``lambda_C (1 - distance)``, and the value of the heaviest one
(``selection="max"``) or of one drawn in proportion to weight (``"roulette"``) is the
prediction. No key within ``radius`` in any context with lambda > 0: no prediction, and the
runners' fallback and covert end rules apply as for PSL.

The object offers the part of PSL's interface the trial runner uses (``contexts``,
``params.widths``, ``history_length``, ``predict_with_contexts``) plus ``fit``, ``save``,
``load`` and ``summary``. numpy and scipy only.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
from scipy.spatial import cKDTree

from psl_repro.errors import NotFittedError
from psl_repro import kernels
from psl_repro.baselines import _compiled
from psl_repro.learner import context_names, responsibilities
from psl_repro.psl.npzfile import load_npz, save_npz
from psl_repro.psl.library import Prediction
from psl_repro.seeding import as_generator

FILE_FORMAT = "psl_repro.knn/1"
SELECTIONS = ("max", "roulette")


@dataclass(frozen=True)
class KNNParams:
    """widths: PSL's membership widths per dimension; k: neighbours per context; radius: the
    largest scaled distance (exclusive) a neighbour may have; selection: max or roulette.

    ``selection`` defaults to "max", not PSL's "roulette": a run's ``selection`` override, when
    given, applies to both learners; without it kNN takes the heaviest neighbour
    (docs/baselines.md)."""

    widths: tuple[float, ...]
    k: int = 1
    radius: float = 1.0
    selection: str = "max"

    def __post_init__(self):
        w = np.asarray(self.widths, dtype=float)
        if w.ndim != 1 or w.size == 0 or not (np.isfinite(w) & (w > 0)).all():
            raise ValueError(f"widths: must be a non-empty sequence of positive numbers, got {self.widths!r}")
        object.__setattr__(self, "widths", tuple(float(x) for x in w))
        if isinstance(self.k, bool) or not isinstance(self.k, (int, np.integer)) or self.k < 1:
            raise ValueError(f"k: must be an integer >= 1, got {self.k!r}")
        object.__setattr__(self, "k", int(self.k))
        if not (np.isfinite(self.radius) and self.radius > 0):
            raise ValueError(f"radius: must be a positive number, got {self.radius!r}")
        if self.selection not in SELECTIONS:
            raise ValueError(f"selection: unknown rule {self.selection!r} (known: {', '.join(SELECTIONS)})")

    def to_json(self) -> str:
        return json.dumps({"learner": "knn", **asdict(self)}, sort_keys=True)


# A kNN prediction is PSL's Prediction: ``hypothesis_id`` is the chosen key's index and ``source``
# the (training sequence, step) of the value it predicts.
_NONE = Prediction(None, 0, -1, 0, 0.0, 0.0, None)


class KNN(kernels.Backed):
    """Nearest-neighbour next-event predictor over named contexts.

    >>> import numpy as np
    >>> knn = KNN(KNNParams(widths=(1.0,)), contexts=["A"])
    >>> knn = knn.fit([("A", np.array([[0.0], [5.0], [10.0]]))])
    >>> knn.predict_with_contexts(np.array([[4.6]]), {"A": 1.0})[0].event
    array([10.])

    ``random_state`` (a seed, None or a Generator) draws the roulette of a prediction asked
    without its own ``rng``.
    """

    history_length = 1

    def __init__(self, params: KNNParams, contexts: Sequence[str], random_state=None):
        contexts = context_names(contexts)
        self.random_state = random_state
        self._random = as_generator(random_state)
        self._fitted = False
        self.params = params
        self.contexts = contexts
        self._w = np.asarray(params.widths)
        D = self._w.size
        self._keys = np.zeros((0, D))
        self._values = np.zeros((0, D))
        self._ctx = np.zeros(0, dtype=np.int64)
        self._seq = np.zeros(0, dtype=np.int64)
        self._step = np.zeros(0, dtype=np.int64)
        self._trees: dict[bytes, list] = {}
        self._blocks: dict[bytes, tuple | None] = {}
        self._kernels = _compiled.load()  # None: the trees alone (baselines/_compiled.py)

    def __len__(self) -> int:
        return int(self._keys.shape[0])

    # ------------------------------------------------------------------ training
    def fit(self, demos: Sequence[tuple[str, np.ndarray]], epochs: int = 1, progress=None, skip: int = 0) -> "KNN":
        """Store every (event, successor) pair of ``demos`` = [(context, events (T, D)), ...]
        (what was stored before is replaced); returns the model.

        ``skip`` leaves out the pairs whose successor is one of the first ``skip`` events after
        e_1, exactly the targets PSL with ``PSLParams(train_skip=skip)`` does not teach (the authors'
        trainer skipped 20, docs/psl.md "Paper versus reference", row 5), so both learners are
        trained on the same targets. ``epochs`` is accepted for PSL's signature and unused (one
        pass, no draws).
        ``records_`` then holds one EpochRecord whose correct fraction is the share of steps for
        which the learner, asked at the step's own event under its own context, predicts the
        stored successor within every width (below 1 where equal keys have different successors).
        """
        from psl_repro.psl import EpochRecord

        if isinstance(skip, bool) or not isinstance(skip, (int, np.integer)) or skip < 0:
            raise ValueError(f"skip: must be an integer >= 0, got {skip!r}")
        t0 = time.perf_counter()
        idx = {c: i for i, c in enumerate(self.contexts)}
        keys, values, ctx, seq, step = [], [], [], [], []
        for i, (c, ev) in enumerate(demos):
            if c not in idx:
                raise ValueError(f"demos[{i}]: unknown context {c!r} (known: {', '.join(self.contexts)})")
            ev = np.asarray(ev, dtype=float)
            if ev.ndim != 2 or ev.shape[1] != self._w.size or ev.shape[0] < 2 or not np.isfinite(ev).all():
                raise ValueError(f"demos[{i}]: events must be finite with shape (T >= 2, {self._w.size}), got {ev.shape}")
            first = 1 + int(skip)  # the first successor kept: e_{first} (0-based), as PSL's first target
            n = max(0, ev.shape[0] - first)
            keys.append(ev[first - 1:-1])
            values.append(ev[first:])
            ctx.append(np.full(n, idx[c]))
            seq.append(np.full(n, i))
            step.append(np.arange(first, first + n))
        self._set(np.concatenate(keys), np.concatenate(values), np.concatenate(ctx), np.concatenate(seq),
                  np.concatenate(step))
        correct = self._self_consistency()
        rec = EpochRecord(1, len(self), correct, time.perf_counter() - t0)
        if progress is not None:
            progress(rec)
        self.records_ = [rec]
        return self

    def _set(self, keys, values, ctx, seq, step) -> None:
        self._fitted = True
        self._keys, self._values = keys.astype(float), values.astype(float)
        self._ctx, self._seq, self._step = (np.asarray(a, dtype=np.int64) for a in (ctx, seq, step))
        self._trees, self._blocks = {}, {}

    def _self_consistency(self) -> float:
        if not len(self):
            return 0.0
        hits = 0
        for c in range(len(self.contexts)):
            rows = np.flatnonzero(self._ctx == c)
            if not rows.size:
                continue
            tree, members = self._tree(np.ones(self._w.size, dtype=bool), c)
            _, j = tree.query(self._keys[rows] / self._w, k=1, p=np.inf)
            got = self._values[members[j]]
            hits += int((np.abs(got - self._values[rows]) < self._w).all(axis=1).sum())
        return hits / len(self)

    # ------------------------------------------------------------------ search
    def _tree(self, mask: np.ndarray, c: int):
        """The KD-tree of context ``c``'s keys over the dimensions in ``mask`` (built once)."""
        key = mask.tobytes()
        trees = self._trees.get(key)
        if trees is None:
            trees = []
            for ci in range(len(self.contexts)):
                members = np.flatnonzero(self._ctx == ci)
                pts = self._keys[members][:, mask] / self._w[mask]
                trees.append((cKDTree(pts) if members.size else None, members))
            self._trees[key] = trees
        return trees[c]

    def _block(self, mask: np.ndarray):
        """For the compiled search: the scaled keys over ``mask`` (the trees' points, in the
        same arithmetic), context by context; the context offsets and each row's key index;
        None when a key is NaN there (the trees alone then)."""
        key = mask.tobytes()
        if key not in self._blocks:
            order = np.argsort(self._ctx, kind="stable")
            pts = np.ascontiguousarray(self._keys[order][:, mask] / self._w[mask])
            offsets = np.searchsorted(self._ctx[order], np.arange(len(self.contexts) + 1)).astype(np.int64)
            self._blocks[key] = (pts, offsets, order) if np.isfinite(pts).all() else None
        return self._blocks[key]

    def _nearest(self, e: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """Per context, ``_neighbours(e, c)``; with k = 1 and the kernels loaded, one compiled
        pass over all keys, asking a context's tree only when its nearest distance is shared
        (docs/performance.md, "Compiled kernels")."""
        C = len(self.contexts)
        mask = np.isfinite(e)
        block = self._block(mask) if self._kernels is not None and self.params.k == 1 else None
        if block is None:
            return [self._neighbours(e, c) for c in range(C)]
        pts, offsets, order = block
        bd, bj, nt = self._kernels.nearest_by_context(pts, offsets, e[mask] / self._w[mask])
        out = []
        for c in range(C):
            if nt[c] > 1:  # a tie: the tree decides, as without the kernels
                out.append(self._neighbours(e, c))
            elif nt[c] == 1 and bd[c] < self.params.radius:
                out.append((bd[c:c + 1].copy(), order[bj[c:c + 1]]))
            else:
                out.append((np.zeros(0), np.zeros(0, dtype=np.int64)))
        return out

    def _neighbours(self, e: np.ndarray, c: int) -> tuple[np.ndarray, np.ndarray]:
        """Scaled distances and key indices of context c's k nearest keys within the radius."""
        mask = np.isfinite(e)
        tree, members = self._tree(mask, c)
        if tree is None:
            return np.zeros(0), np.zeros(0, dtype=np.int64)
        k = min(self.params.k, members.size)
        d, j = tree.query(e[mask] / self._w[mask], k=k, p=np.inf, distance_upper_bound=self.params.radius)
        d, j = np.atleast_1d(d), np.atleast_1d(j)
        ok = d < self.params.radius
        return d[ok], members[j[ok]]

    def _lam(self, lam) -> np.ndarray:
        return responsibilities(lam, self.contexts, positive_sum=True)

    def predict_with_contexts(self, history, lam, rng=None) -> tuple[Prediction, dict[str, np.ndarray | None]]:
        """The prediction from the last event of ``history`` under ``lam``, and per context the
        value of that context's nearest key (None when none lies within the radius). ``rng``
        draws the roulette (None: the model's own generator)."""
        if not self._fitted:
            raise NotFittedError("KNN: not fitted yet: call fit first, or KNN.load a saved one")
        rng = self._random if rng is None else as_generator(rng, "rng")
        e = np.asarray(history, dtype=float)[-1]
        if e.shape != self._w.shape or not np.isfinite(e).any():
            raise ValueError(f"history: last event must have {self._w.size} dimensions, not all NaN")
        lv = self._lam(lam)
        per: dict[str, np.ndarray | None] = {}
        dist, ids, weight = [], [], []
        for c, (name, (d, j)) in enumerate(zip(self.contexts, self._nearest(e))):
            per[name] = self._values[j[0]].copy() if j.size else None
            if lv[c] > 0 and j.size:
                dist.append(d)
                ids.append(j)
                weight.append(lv[c] * (1.0 - d))
        if not ids:
            return _NONE, per
        d, j, w = np.concatenate(dist), np.concatenate(ids), np.concatenate(weight)
        if self.params.selection == "roulette" and rng is not None and w.sum() > 0:
            cs = np.cumsum(w)
            i = min(int(np.searchsorted(cs, rng.random() * cs[-1], side="right")), w.size - 1)
        else:  # heaviest; ties: the nearer, then the lower key index
            i = int(np.lexsort((j, d, -w))[0])
        h = int(j[i])
        pred = Prediction(self._values[h].copy(), int(j.size), h, 1, float(1.0 - d[i]), float(w[i]),
                             (int(self._seq[h]), int(self._step[h])))
        return pred, per

    # ------------------------------------------------------------------ facts, save / load
    def sources(self) -> np.ndarray:
        """(n_values, 2) provenance (training sequence, step) of every value, as ``PSL.sources``."""
        return np.column_stack([self._seq, self._step])

    def summary(self) -> dict:
        n = len(self)
        return {
            "learner": "knn",
            "n_hypotheses": n,  # stored (event, next event) pairs; no tree, so no roots or nodes
            "hypotheses_per_context": {c: int((self._ctx == i).sum()) for i, c in enumerate(self.contexts)},
            "length_histogram": {1: n} if n else {},
            "mean_length": 1.0 if n else 0.0,
            "max_length": 1 if n else 0,
        }

    def save(self, path: str | Path) -> Path:
        """A ``.npz`` whose bytes depend only on the contents."""
        meta = {"format": FILE_FORMAT, "params": json.loads(self.params.to_json()), "contexts": list(self.contexts)}
        return save_npz(path, meta, {"keys": self._keys, "values": self._values, "ctx": self._ctx,
                                     "seq": self._seq, "step": self._step})

    @classmethod
    def load(cls, path: str | Path) -> "KNN":
        meta, data = load_npz(path, "kNN model", FILE_FORMAT)
        p = {k: v for k, v in meta["params"].items() if k != "learner"}
        knn = cls(KNNParams(**{**p, "widths": tuple(p["widths"])}), meta["contexts"])
        knn._set(data["keys"], data["values"], data["ctx"], data["seq"], data["step"])
        knn.records_ = []
        return knn
