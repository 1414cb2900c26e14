"""PSL parameters (Sections 4 and 5 of the paper; docs/psl.md)."""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass

import numpy as np

CONFIDENCE_FORMS = ("squared", "linear")
TRAIN_ORDERS = ("shuffled", "rounds")
SELECTIONS = ("roulette", "max")
#: How training picks the hypothesis to extend (docs/psl.md, "Paper versus reference", row 14).
PARENT_CHOICES = ("best", "last")
#: The parent choice of files written before the setting existed (left out of ``to_json``).
LEGACY_PARENT_CHOICE = "best"


@dataclass(frozen=True)
class PSLParams:
    """Parameters of a PSL library.

    widths
        Membership width ``w_d`` per event dimension: where the triangular membership
        ``mu_d(a, b) = max(0, 1 - |a - b| / w_d)`` reaches zero (the paper's epsilon).
    alpha_hat
        The match/prediction threshold alpha-hat of Section 4.2 (0.9 in the paper).
    confidence
        ``"squared"`` (the reference: ``(hits / (hits + misses))**2``) or ``"linear"``
        (the paper's eq. 7: the unsquared ratio).
    selection
        ``"roulette"``: draw one matching hypothesis with probability proportional to its
        power (Section 4.1, probabilistic defuzzification); ``"max"``: the max-power one.
    growth_hits, growth_misses
        A parent is only extended once its combined hits or misses reach these (docs/psl.md, Learning).
    max_length
        Optional cap on hypothesis length; ``None`` (default) means no cap.
    train_skip
        Events after e_1 of each training sequence that are not taught as targets (they still
        form the history). 0 (default) teaches every event, as the paper's text does; the
        reference trainer skipped 20 (docs/psl.md, "Paper versus reference").
    train_order
        ``"shuffled"`` (default) or ``"rounds"`` (the reference trainer's epoch).
    parent_choice
        Among the matching hypotheses that qualify as the parent of a new, longer one:
        ``"best"`` (default) the longest, then highest alpha, then highest C~, then lowest id;
        ``"last"`` the last one in the reference's match order (``FPrediction.teachIncorrect``):
        the longest, then the last in depth-first order of the LHS forest, then the newest.
    """

    widths: tuple[float, ...]
    alpha_hat: float = 0.9
    confidence: str = "squared"
    selection: str = "roulette"
    growth_hits: float = 3.0
    growth_misses: float = 3.0
    max_length: int | None = None
    train_skip: int = 0
    train_order: str = "shuffled"
    parent_choice: str = "best"

    def __post_init__(self) -> None:
        try:
            w = np.asarray(self.widths, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"widths: not a sequence of numbers: {self.widths!r}") from None
        if w.ndim != 1 or w.size == 0:
            raise ValueError(f"widths: must be a non-empty 1-D sequence, got shape {w.shape}")
        bad = ~(np.isfinite(w) & (w > 0))
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise ValueError(f"widths: must be positive and finite, got {float(w[i])} at dimension {i}")
        object.__setattr__(self, "widths", tuple(float(x) for x in w))
        a = _number("alpha_hat", self.alpha_hat)
        if not 0.0 < a <= 1.0:
            raise ValueError(f"alpha_hat: must lie in (0, 1], got {self.alpha_hat!r}")
        object.__setattr__(self, "alpha_hat", a)
        if self.confidence not in CONFIDENCE_FORMS:
            raise ValueError(f"confidence: unknown form {self.confidence!r} (known: {', '.join(CONFIDENCE_FORMS)})")
        if self.selection not in SELECTIONS:
            raise ValueError(f"selection: unknown rule {self.selection!r} (known: {', '.join(SELECTIONS)})")
        for name in ("growth_hits", "growth_misses"):
            v = _number(name, getattr(self, name))
            if v < 0:
                raise ValueError(f"{name}: must be >= 0, got {v!r}")
            object.__setattr__(self, name, v)
        if self.max_length is not None:
            if isinstance(self.max_length, bool) or not isinstance(self.max_length, (int, np.integer)) or self.max_length < 1:
                raise ValueError(f"max_length: must be None or an integer >= 1, got {self.max_length!r}")
            object.__setattr__(self, "max_length", int(self.max_length))
        if isinstance(self.train_skip, bool) or not isinstance(self.train_skip, (int, np.integer)) or self.train_skip < 0:
            raise ValueError(f"train_skip: must be an integer >= 0, got {self.train_skip!r}")
        object.__setattr__(self, "train_skip", int(self.train_skip))
        if self.train_order not in TRAIN_ORDERS:
            raise ValueError(f"train_order: unknown order {self.train_order!r} (known: {', '.join(TRAIN_ORDERS)})")
        if self.parent_choice not in PARENT_CHOICES:
            raise ValueError(f"parent_choice: unknown rule {self.parent_choice!r} (known: {', '.join(PARENT_CHOICES)})")

    @property
    def n_dims(self) -> int:
        return len(self.widths)

    def to_json(self) -> str:
        d = asdict(self)
        if d["parent_choice"] == LEGACY_PARENT_CHOICE:
            del d["parent_choice"]  # files of this choice stay byte-identical to those written before it existed
        return json.dumps(d, sort_keys=True)

    @classmethod
    def from_json(cls, text: str) -> "PSLParams":
        d = json.loads(text)
        d["widths"] = tuple(d["widths"])
        d.setdefault("parent_choice", LEGACY_PARENT_CHOICE)
        return cls(**d)


def _number(name: str, value) -> float:
    if isinstance(value, bool):
        raise ValueError(f"{name}: must be a number, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name}: must be finite, got {value!r}")
    return v
