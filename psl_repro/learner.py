"""The learner contract: what a run needs from PSL and from the kNN baseline (docs/baselines.md).

``Learner`` is the one interface the trial runner, the experiment and the model files use;
``psl_repro.psl.PSL``, ``psl_repro.baselines.knn.KNN`` and ``psl_repro.baselines.gru.GRU`` are its
implementations, and
:func:`check_conformance` (in the spirit of Gymnasium's environment checker) verifies that a
fitted model keeps it. Fitting, saving and loading by name: ``psl_repro/learners.py``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping, Protocol, Sequence, runtime_checkable

import numpy as np

#: The learners a run can use (``--learner``), in the order of docs/baselines.md.
LEARNERS = ("psl", "knn", "gru")

#: Where a learner's imagined place comes from (``place_estimate``, a learner's class attribute,
#: "source" when it has none): the demonstration step its predicted event was recorded at, or,
#: for a generated event, the sensory place estimate (psl_repro/trials/places.py).
PLACE_ESTIMATES = ("source", "sensory")


def place_estimate(model) -> str:
    return getattr(model, "place_estimate", "source")


#: Keys every ``summary()`` has; a learner may add its own (PSL: ``n_roots``, ``n_nodes``).
SUMMARY_KEYS = ("n_hypotheses", "hypotheses_per_context", "length_histogram", "mean_length", "max_length")


def context_names(contexts: Sequence[str]) -> tuple[str, ...]:
    """The contexts of a learner as a tuple; ValueError when there are none or a name repeats."""
    contexts = tuple(contexts)
    if not contexts or len(set(contexts)) != len(contexts):
        raise ValueError(f"contexts: need unique names, got {list(contexts)}")
    return contexts


def responsibilities(lam, contexts: Sequence[str], positive_sum: bool = False) -> np.ndarray:
    """λ as one value per context, in ``contexts`` order, from a mapping (a missing context is 0)
    or a sequence; ValueError naming the bad value for an unknown context, a wrong length, a
    negative or non-finite value (and, with ``positive_sum``, all zero)."""
    if isinstance(lam, Mapping):
        unknown = [k for k in lam if k not in contexts]
        if unknown:
            raise ValueError(f"lam: unknown context {unknown[0]!r} (known: {', '.join(contexts)})")
        v = np.array([float(lam.get(c, 0.0)) for c in contexts])
    else:
        v = np.asarray(lam, dtype=float)
    if v.shape != (len(contexts),) or not np.isfinite(v).all() or (v < 0).any() or (positive_sum and v.sum() <= 0):
        need = "finite values >= 0" + (" with a positive sum" if positive_sum else "")
        raise ValueError(f"lam: need {len(contexts)} {need}, got {v.tolist()}")
    return v


@runtime_checkable
class Learner(Protocol):
    """A next-event predictor over named contexts, driven by the responsibilities λ (Section 4).

    Its implementations (``PSL``, ``KNN``, ``GRU``) are built as ``Cls(params, contexts,
    random_state=None)``; a prediction asked without ``rng`` draws from the model's own
    generator, and asking one before ``fit`` (or ``load``) raises ``NotFittedError``.
    """

    contexts: tuple[str, ...]
    params: object  # has ``widths``: the membership width per event dimension, and ``to_json()``
    random_state: object  # an int seed, None or a numpy Generator

    @property
    def history_length(self) -> int:
        """How many of the latest events a prediction reads."""

    def __len__(self) -> int:
        """Number of hypotheses (kNN: stored successors; GRU: 1, the network)."""

    def fit(self, demos: Sequence[tuple[str, np.ndarray]], epochs: int, progress=None) -> "Learner":
        """Learn from (context, events) pairs, replacing what was learned; returns the model,
        with one ``EpochRecord`` per epoch in ``records_``. ``progress`` is called with each."""

    def predict_with_contexts(self, history, lam: Mapping[str, float], rng=None):
        """(prediction under ``lam``, each context's own prediction or None); ``rng``: a Generator,
        a seed or None (the model's own)."""

    def sources(self) -> np.ndarray:
        """(n, 2) provenance of every target: (training sequence, step), -1 where unknown."""

    def summary(self) -> dict:
        """At least ``SUMMARY_KEYS``."""

    def save(self, path: str | Path) -> Path:
        """A ``.npz`` whose bytes depend only on the contents."""

    @classmethod
    def load(cls, path: str | Path) -> "Learner":
        """The model saved at ``path``, fitted."""


class ConformanceError(AssertionError):
    """A learner that breaks the contract; the message names the part. Raised explicitly, so the
    check also works under ``python -O`` (which drops ``assert`` statements)."""


def _require(ok, message: str) -> None:
    if not ok:
        raise ConformanceError(message)


def check_conformance(model, history: np.ndarray, tmp_dir: str | Path, rng_seed: int = 0) -> None:
    """Raise ConformanceError naming the first part of the contract a fitted ``model`` breaks.

    ``history``: a few events (T, D) to predict from. Checks the attributes, the prediction's
    fields and per-context predictions, that ``sources()`` covers every hypothesis id a
    prediction names, that ``summary()`` has ``SUMMARY_KEYS``, and that save/load round-trips
    to a model with the same predictions.
    """
    _require(isinstance(model, Learner), f"{type(model).__name__}: does not have the Learner methods")
    contexts = tuple(model.contexts)
    _require(contexts and all(isinstance(c, str) for c in contexts), f"contexts: {contexts!r}")
    widths = np.asarray(model.params.widths, dtype=float)
    _require(widths.ndim == 1 and widths.size == history.shape[1], f"params.widths: {widths.shape} vs {history.shape}")
    _require(isinstance(model.history_length, int) and model.history_length >= 1,
             f"history_length: {model.history_length!r}")
    records = getattr(model, "records_", None)
    _require(isinstance(records, list), f"records_: a fitted model has a list, got {records!r}")
    lam = {c: (1.0 if i == 0 else 0.1) for i, c in enumerate(contexts)}
    window = history[-model.history_length:]
    pred, per = model.predict_with_contexts(window, lam, np.random.default_rng(rng_seed))
    _require(set(per) == set(contexts), f"per-context predictions: {sorted(per)} vs {sorted(contexts)}")
    for c, e in per.items():
        _require(e is None or np.shape(e) == (widths.size,), f"context {c}: prediction of shape {np.shape(e)}")
    _require(isinstance(pred.n_matching, (int, np.integer)) and pred.n_matching >= 0, f"n_matching: {pred.n_matching!r}")
    src = model.sources()
    _require(src.ndim == 2 and src.shape == (len(model), 2), f"sources(): shape {src.shape}, {len(model)} hypotheses")
    if pred.event is not None:
        _require(np.shape(pred.event) == (widths.size,), f"prediction event: shape {np.shape(pred.event)}")
        _require(0 <= pred.hypothesis_id < len(model), f"hypothesis_id {pred.hypothesis_id} of {len(model)}")
        if pred.source is not None:
            _require(tuple(src[pred.hypothesis_id]) == tuple(pred.source), "prediction source vs sources()")
    s = model.summary()
    missing = [k for k in SUMMARY_KEYS if k not in s]
    _require(not missing, f"summary(): missing {missing}")
    _require(s["n_hypotheses"] == len(model), "summary()['n_hypotheses'] vs len()")
    path = model.save(Path(tmp_dir) / "model.npz")
    again = type(model).load(path)
    _require(tuple(again.contexts) == contexts, "load(): contexts")
    p2, _ = again.predict_with_contexts(window, lam, np.random.default_rng(rng_seed))
    same = (pred.event is None and p2.event is None) or (
        pred.event is not None and p2.event is not None and np.array_equal(pred.event, p2.event, equal_nan=True))
    _require(same, "load(): predictions differ from the saved model's")
