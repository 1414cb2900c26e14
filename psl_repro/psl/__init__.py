"""Predictive Sequence Learning (PSL), Billing et al. 2016, Section 4.

A library of fuzzy rules ("hypotheses") that map a short history of sensory-motor events
to the next event, learned under named contexts and driven by a responsibility signal
lambda. Depends on numpy only (numba, when installed, compiles its matching: psl/_compiled.py);
use it on your own (T, D) event arrays.

    from psl_repro.psl import PSL, PSLParams
    psl = PSL(PSLParams(widths=[0.15, 0.2] + [1.6] * 20), contexts=["A", "B"], random_state=0)
    psl.fit([("A", events_a), ("B", events_b)], epochs=8)   # returns psl; psl.records_: the epochs
    pred = psl.predict(history, {"A": 1.0, "B": 0.1})
    pred.source  # (index into the list given to fit, step): where the predicted event came from

``PSL`` is a scikit-learn-like estimator (docs/psl.md, "Using it: the API"); ``PSLParams``'
defaults are the paper's as run (the authors' trainer); ``PSLParams.text(widths)``
follows the paper's text.

``docs/psl.md`` describes the exact semantics and where they follow the authors' reference
implementation rather than the paper's text.
"""

from psl_repro.errors import NotFittedError
from psl_repro.psl.library import PSL, EpochRecord, Match, Prediction, Simulation
from psl_repro.psl.membership import alpha_columns, dim_membership, membership
from psl_repro.psl.params import PSLParams
from psl_repro.psl.signals import ContextConfidence, prediction_error, prediction_errors

__all__ = [
    "PSL",
    "PSLParams",
    "NotFittedError",
    "Prediction",
    "Match",
    "EpochRecord",
    "Simulation",
    "membership",
    "dim_membership",
    "alpha_columns",
    "prediction_error",
    "prediction_errors",
    "ContextConfidence",
]
