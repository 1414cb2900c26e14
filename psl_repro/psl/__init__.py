"""Predictive Sequence Learning (PSL), Billing et al. 2016, Section 4.

A library of fuzzy rules ("hypotheses") that map a short history of sensory-motor events
to the next event, learned under named contexts and driven by a responsibility signal
lambda. Depends on numpy only (numba, when installed, compiles its matching: psl/_compiled.py);
use it on your own (T, D) event arrays.

    from psl_repro.psl import PSL, PSLParams
    psl = PSL(PSLParams(widths=[0.15, 0.2] + [1.6] * 20), contexts=["A", "B"])
    psl.fit([("A", events_a), ("B", events_b)], epochs=8, rng=np.random.default_rng(0))
    pred = psl.predict(history, {"A": 1.0, "B": 0.1}, rng)
    pred.source  # (index into the list given to fit, step): where the predicted event came from

``docs/psl.md`` describes the exact semantics and where they follow the authors' reference
implementation rather than the paper's text.
"""

from psl_repro.psl.library import PSL, EpochRecord, Match, Prediction, Simulation
from psl_repro.psl.membership import alpha_columns, dim_membership, membership
from psl_repro.psl.params import PSLParams
from psl_repro.psl.signals import ContextConfidence, prediction_error, prediction_errors

__all__ = [
    "PSL",
    "PSLParams",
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
