"""Prediction error delta and context confidence gamma (paper eqs. 14-15; docs/psl.md).

These are logged during trials; they never feed back into the goal signal lambda.
"""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np

from psl_repro.psl.membership import dim_membership


def prediction_error(event, predicted, widths) -> float:
    """``delta_t(C)``: the mean over dimensions of ``1 - mu_d(e_t, e^_t^C)``; 1 without a prediction.

    Dimensions missing (NaN) in either event are left out of the mean.
    """
    if predicted is None:
        return 1.0
    mu = dim_membership(event, predicted, widths)
    present = ~np.isnan(mu)
    if not present.any():
        return 1.0
    return float(1.0 - mu[present].mean())


def prediction_errors(event, predicted, widths, kernels=None) -> np.ndarray:
    """``prediction_error`` for each of ``predicted`` (a list of events or None), in one pass.

    Means over the rows of a C-contiguous array equal the one-row means bit for bit (numpy
    sums each contiguous row pairwise, as it sums one row; over a strided axis it would not;
    tests/test_psl_signals.py). Rows whose missing dimensions differ are done one by one.
    ``kernels`` (psl/_compiled.py) computes the same compiled.
    """
    out = np.ones(len(predicted))
    rows = [i for i, p in enumerate(predicted) if p is not None]
    if not rows:
        return out
    if kernels is not None and len(event) <= 128:  # compiled, numpy's summation order (psl/_compiled.py)
        errs, arg = np.empty(len(rows)), np.empty(len(rows))
        kernels.delta_and_exponent(np.asarray(event, dtype=float),
                                   np.stack([predicted[i] for i in rows]).astype(float), np.ones(len(rows), dtype=bool),
                                   np.asarray(widths, dtype=float), 1.0, errs, arg)
        out[rows] = errs
        return out
    mu = dim_membership(event, np.stack([predicted[i] for i in rows]), widths)
    present = ~np.isnan(mu)
    if (present == present[0]).all():
        if present[0].any():
            out[rows] = 1.0 - np.ascontiguousarray(mu[:, present[0]]).mean(axis=1)
        return out
    for k, i in enumerate(rows):
        out[i] = 1.0 - mu[k, present[k]].mean() if present[k].any() else 1.0
    return out


class ContextConfidence:
    """``gamma_t(C) = gamma_{t-1}(C) * exp(-delta_t(C)^2 / (2 sigma^2))`` (eq. 15, with the decay
    sign the paper's print omits), normalised over contexts, floored at ``floor`` and
    renormalised. Starts uniform.
    """

    def __init__(self, contexts: Sequence[str], sigma: float, floor: float = 0.005):
        if not np.isfinite(sigma) or sigma <= 0:
            raise ValueError(f"sigma: must be positive and finite, got {sigma!r}")
        if not 0 <= floor < 1.0 / max(1, len(contexts)):
            raise ValueError(f"floor: must lie in [0, 1/len(contexts)), got {floor!r}")
        self.contexts = tuple(contexts)
        self.sigma = float(sigma)
        self.floor = float(floor)
        self.gamma = np.full(len(self.contexts), 1.0 / len(self.contexts))
        self._buf: tuple | None = None  # observe's scratch

    def update(self, delta: Mapping[str, float] | np.ndarray) -> np.ndarray:
        d = np.array([delta[c] for c in self.contexts], dtype=float) if isinstance(delta, Mapping) else np.asarray(delta, dtype=float)
        g = self.gamma * np.exp(-(d * d) / (2.0 * self.sigma**2))
        s = g.sum()
        g = g / s if s > 0 else np.full_like(g, 1.0 / len(g))
        g = np.maximum(g, self.floor)
        self.gamma = g / g.sum()
        return self.gamma.copy()

    def observe(self, event, predicted, widths, kernels=None) -> tuple[np.ndarray, np.ndarray]:
        """δ_t of every context's prediction ``predicted`` (a list of events or None, in the
        order of ``contexts``) against ``event`` (eq. 14), then γ_t from it (eq. 15): the
        same bits as ``prediction_errors`` and ``update``. ``kernels`` (psl/_compiled.py)
        computes both in one pass, numpy only taking the exponential."""
        C = len(self.contexts)
        if kernels is None or len(event) > 128 or C > 128:
            d = prediction_errors(event, predicted, widths, kernels)
            return d, self.update(d)
        event = np.asarray(event, dtype=float)
        D = event.shape[0]
        buf = self._buf
        if buf is None or buf[0].shape[1] != D:  # kept between steps: the kernel reads the rows ``has`` marks
            buf = self._buf = (np.empty((C, D)), np.zeros(C, dtype=bool), np.empty(C))
        P, has, arg = buf
        for k, p in enumerate(predicted):
            if p is None:
                has[k] = False
            else:
                P[k] = p
                has[k] = True
        d, g = np.empty(C), np.empty(C)
        kernels.delta_and_exponent(event, P, has, np.asarray(widths, dtype=float), 2.0 * self.sigma**2, d, arg)
        kernels.gamma_step(self.gamma, np.exp(arg), self.floor, g)
        self.gamma = g
        return d, g.copy()

