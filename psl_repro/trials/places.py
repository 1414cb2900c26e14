"""Where a predicted event was recorded: the *imagined place* of a trial step.

Every hypothesis's target is an event of a demonstration step (PSL records the provenance
``(sequence index, step)`` of each target, see ``docs/psl.md``). A :class:`PlaceTable` maps
that provenance to the demonstration's id and the robot's pose at that step, so a trial can
log, beside its true or dead-reckoned path, the place whose recorded percept it predicted.
Built once per run from the demonstrations in the order they were given to ``PSL.fit``.

A generated percept (the recurrent baseline's, ``place_estimate = "sensory"``) has no
recorded source: its imagined place is the *sensory place estimate*, the pose of the
demonstration step whose recorded percept it resembles most (:func:`sensory_places`, the
sensory classifier's membership, ``trials/goals.py``). The analysis applies the same estimate
to every learner's covert percepts (``analysis/reenactment.py``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable

import numpy as np

from psl_repro.trials import _compiled as _kernels
from psl_repro.trials.goals import best_membership


def sensory_places(percepts, demo_laser, demo_x, demo_y, membership: bool = False) -> tuple[np.ndarray, ...]:
    """Per percept (T, 20): the pose (x, y) of the demonstration step whose recorded percept is
    nearest by PSL's membership (the sensory classifier's, ``goals.best_membership``; ties the
    first step); NaN for a percept with a NaN sector. Percepts and recorded percepts are taken at
    the log's float32 precision, so the runner and the analysis get the same places. With
    ``membership``, also that membership (0: the percept lies a width or more from every recorded one
    in some sector; NaN where there is no place)."""
    P = np.asarray(percepts, dtype=np.float32).astype(np.float64).reshape(-1, np.shape(demo_laser)[-1])
    Q = np.asarray(demo_laser, dtype=np.float32).astype(np.float64)
    x, y, m = np.full(len(P), np.nan), np.full(len(P), np.nan), np.full(len(P), np.nan)
    ok = np.isfinite(P).all(axis=1)
    if ok.any() and len(Q):
        m[ok], j = best_membership(P[ok], Q, dtype=np.float64, kernels=_kernels.load())
        x[ok], y[ok] = np.asarray(demo_x, float)[j], np.asarray(demo_y, float)[j]
    return (x, y, m) if membership else (x, y)


@dataclass(frozen=True)
class PlaceTable:
    """Training sequence index -> demo id, and (sequence index, step) -> pose (x, y)."""

    demo_ids: np.ndarray  # (S,) demo id of training sequence i
    offsets: np.ndarray  # (S + 1,) start of sequence i in x, y
    x: np.ndarray  # (N,) every step of every sequence, concatenated
    y: np.ndarray
    laser: np.ndarray | None = None  # (N, 20) the recorded percepts: the sensory place estimate

    @classmethod
    def from_tracks(cls, tracks: Iterable[tuple]) -> "PlaceTable":
        """From ``(demo_id, x, y)`` or ``(demo_id, x, y, laser)`` per training sequence, in
        training order (the lasers of all or none)."""
        ids, xs, ys, ls = [], [], [], []
        for demo_id, x, y, *laser in tracks:
            ls.extend(laser)
            x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
            if x.shape != y.shape or x.ndim != 1:
                raise ValueError(f"demo {demo_id}: x and y must be 1-D of one length, got {x.shape} and {y.shape}")
            ids.append(int(demo_id))
            xs.append(x)
            ys.append(y)
        lengths = np.array([len(x) for x in xs], dtype=np.int64)
        offsets = np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64)
        cat = (lambda a: np.concatenate(a) if a else np.zeros(0))
        if ls and len(ls) != len(xs):
            raise ValueError("tracks: the lasers of all sequences or of none")
        laser = np.concatenate([np.asarray(a, dtype=np.float32).reshape(len(x), -1) for a, x in zip(ls, xs)]) if ls else None
        return cls(np.array(ids, dtype=np.int64), offsets, cat(xs), cat(ys), laser)

    def sensory(self, percepts) -> tuple[np.ndarray, np.ndarray]:
        """:func:`sensory_places` over this table's recorded percepts (NaN without them)."""
        if self.laser is None:
            n = len(np.atleast_2d(percepts))
            return np.full(n, np.nan), np.full(n, np.nan)
        return sensory_places(percepts, self.laser, self.x, self.y)

    @property
    def n_sequences(self) -> int:
        return len(self.demo_ids)

    def check_sources(self, sources: np.ndarray) -> None:
        """Refuse provenance that points outside the table (a model trained on other data)."""
        s = np.asarray(sources, dtype=np.int64).reshape(-1, 2)
        s = s[s[:, 0] >= 0]
        if not len(s):
            return
        if s[:, 0].max() >= self.n_sequences:
            raise ValueError(f"the model's hypotheses come from {s[:, 0].max() + 1} training sequences, "
                             f"the place table has {self.n_sequences}")
        length = np.diff(self.offsets)[s[:, 0]]
        bad = s[:, 1] >= length
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise ValueError(f"a hypothesis comes from step {s[i, 1]} of training sequence {s[i, 0]}, "
                             f"which has {length[i]} steps")

    def lookup(self, seq: np.ndarray, step: np.ndarray) -> tuple[np.ma.MaskedArray, np.ndarray, np.ndarray]:
        """Demo id (masked where ``seq < 0``), x and y (NaN there) for each (seq, step)."""
        seq, step = np.asarray(seq, dtype=np.int64), np.asarray(step, dtype=np.int64)
        ok = seq >= 0
        if not ok.any():
            return np.ma.masked_all(seq.shape, dtype=np.int32), np.full(seq.shape, np.nan), np.full(seq.shape, np.nan)
        idx = np.where(ok, self.offsets[np.where(ok, seq, 0)] + step, 0)
        demo = np.ma.masked_array(np.where(ok, self.demo_ids[np.where(ok, seq, 0)], 0).astype(np.int32), mask=~ok)
        x = np.where(ok, self.x[idx], np.nan)
        y = np.where(ok, self.y[idx], np.nan)
        return demo, x, y
