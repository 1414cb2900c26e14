"""PSL parameters (Sections 4 and 5 of the paper; docs/psl.md).

Each parameter is defined once, as a setting (``psl_repro/settings.py``): its type, default,
bounds or choices, help and the paper's reference. The run's overrides
(``psl_repro/config.py``, ``PSLOverrides``) and ``docs/settings.md`` take them from here.
The defaults are the parameters as run: the paper's values where its text gives them, the
authors' trainer where the text and their code differ (docs/psl.md, "Paper versus reference");
:meth:`PSLParams.text` gives the variant that follows the paper's text.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import asdict, dataclass

import numpy as np

from psl_repro.settings import MAX_COUNT, Setting, of, setting

CONFIDENCE_FORMS = ("squared", "linear")
TRAIN_ORDERS = ("shuffled", "rounds")
SELECTIONS = ("roulette", "max")
#: How training picks the hypothesis to extend (docs/psl.md, "Paper versus reference", row 14).
PARENT_CHOICES = ("best", "last")

#: What the paper's text has where it and the authors' trainer differ (rows 5 and 6); the text
#: gives no rule for the parent (row 14): "best", the library's choice before the authors' was known.
TEXT_TRAINING = {"train_skip": 0, "train_order": "shuffled", "parent_choice": "best"}


@dataclass(frozen=True)
class PSLParams:
    """Parameters of a PSL library; the defaults are those the paper's runs use.

    Parameters
    ----------
    widths : sequence of float
        Membership width ``w_d`` per event dimension: where the triangular membership
        ``mu_d(a, b) = max(0, 1 - |a - b| / w_d)`` reaches zero (the paper's epsilon, eq. 5).
        The robot's are ``psl_repro.events.default_widths()``.
    alpha_hat : float, default 0.9
        The match/prediction threshold alpha-hat (Section 4.2).
    confidence : {"squared", "linear"}, default "squared"
        The reference's ``(hits / (hits + misses))**2``, or the paper's eq. 7 (the unsquared ratio).
    selection : {"roulette", "max"}, default "roulette"
        Draw one matching hypothesis with probability proportional to its power (Section 4.1,
        the reference's ``SelectionWheel``), or take the max-power one (eq. 9).
    growth_hits, growth_misses : float, default 3.0
        A parent is only extended once its combined hits or misses reach these (docs/psl.md, Learning).
    max_length : int or None, default None
        A cap on hypothesis length; None: no cap.
    train_skip : int, default 20
        Events after e_1 of each training sequence not taught as targets (they still form the
        history). The authors' trainer skipped 20; the paper's text teaches every event (0).
    train_order : {"rounds", "shuffled"}, default "rounds"
        The sequences of an epoch: one of every context per round, contexts shuffled in each
        (the authors' trainer), or all in random order (the paper's Section 5).
    parent_choice : {"last", "best"}, default "last"
        Which qualifying hypothesis training extends: ``"last"``, the last in the reference's
        match order (``FPrediction.teachIncorrect``): the longest, then the last in depth-first
        order of the LHS forest, then the newest; or ``"best"``: the longest, then highest
        alpha, then highest C~, then lowest id.

    See Also
    --------
    PSLParams.text : the variant that follows the paper's text.

    Examples
    --------
    >>> PSLParams(widths=(1.0, 2.0)).train_skip
    20
    >>> PSLParams.text(widths=(1.0, 2.0)).train_skip
    0
    """

    widths: tuple[float, ...] = dataclasses.field(metadata={"setting": Setting(
        "", float, None, "membership width ε per event dimension, each > 0", "eq. 5; Section 5")})
    alpha_hat: float = setting(0.9, "match/prediction threshold α̂", "Section 4.2", lo=0.0, hi=1.0, lo_open=True)
    confidence: str = setting("squared", "confidence form: the reference's squared confidence, or the paper's "
                              "eq. 7 (linear)", "eq. 7; docs/psl.md, Paper versus reference, row 1",
                              choices=CONFIDENCE_FORMS)
    selection: str = setting("roulette", "which matching hypothesis predicts: drawn by power (roulette), or the "
                             "max-power one (eq. 9)", "Section 4.1; docs/psl.md, Paper versus reference, row 2",
                             choices=SELECTIONS)
    growth_hits: float = setting(3.0, "combined hits a parent needs before it is extended", "docs/psl.md, Learning",
                                 lo=0.0)
    growth_misses: float = setting(3.0, "combined misses a parent needs before it is extended",
                                   "docs/psl.md, Learning", lo=0.0)
    max_length: int | None = setting(None, "longest hypothesis (None: no cap)", kind=int, lo=1, optional=True)
    train_skip: int = setting(20, "events after e_1 of each demonstration not taught as targets: 20 as the authors' "
                              "trainer did, 0 teaches every event as the paper's text has it",
                              "docs/psl.md, Paper versus reference, row 5", lo=0, hi=MAX_COUNT, legacy=0)
    train_order: str = setting("rounds", "demonstrations in an epoch: rounds, one of every behaviour per round as the "
                               "authors' trainer did, or shuffled, all in random order as the paper's Section 5 "
                               "describes it", "docs/psl.md, Paper versus reference, row 6", choices=TRAIN_ORDERS,
                               legacy="shuffled")
    parent_choice: str = setting("last", "which qualifying hypothesis training extends: last, the last in the "
                                 "authors' match order, the longest, then the last in depth-first order, then the "
                                 "newest, as their trainer did (FPrediction.teachIncorrect), or best, ours before: "
                                 "the longest, then highest α, then highest C~, then lowest id",
                                 "docs/psl.md, Paper versus reference, row 14", choices=PARENT_CHOICES,
                                 legacy="best")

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
        for s in of(PSLParams)[1:]:
            v = getattr(self, s.name)
            if isinstance(v, np.generic):  # numpy scalars count as the Python number they hold
                v = v.item()
            if s.kind is float and isinstance(v, int) and not isinstance(v, bool):
                v = float(v)
            object.__setattr__(self, s.name, s.check(v))

    @classmethod
    def text(cls, widths, **kw) -> "PSLParams":
        """The parameters as the paper's text has them: every event taught (``train_skip=0``),
        epochs in random order (``"shuffled"``) and ``parent_choice="best"`` (the text gives no
        rule); ``kw`` sets any other parameter."""
        return cls(widths=widths, **{**TEXT_TRAINING, **kw})

    @property
    def n_dims(self) -> int:
        return len(self.widths)

    def to_json(self) -> str:
        d = asdict(self)
        if d["parent_choice"] == _LEGACY["parent_choice"]:
            del d["parent_choice"]  # files of this choice stay byte-identical to those written before it existed
        return json.dumps(d, sort_keys=True)

    @classmethod
    def from_json(cls, text: str) -> "PSLParams":
        """The parameters of :meth:`to_json`; a parameter a file predates takes the value the code
        of its time used (``Setting.legacy``)."""
        d = json.loads(text)
        d["widths"] = tuple(d["widths"])
        return cls(**{**_LEGACY, **d})


#: The value of each parameter that files written before it existed used.
_LEGACY = {s.name: s.legacy for s in of(PSLParams) if s.has_legacy}
