"""Prediction error delta and context confidence gamma (eqs. 14-15; docs/psl.md)."""

import numpy as np
import pytest

from psl_repro.psl import ContextConfidence, prediction_error


def test_prediction_error_hand_computed():
    w = np.array([1.0, 2.0])
    # 1 - mu_d = 0.3 and 0.25 -> mean 0.275
    assert prediction_error([0.0, 0.0], [0.3, 0.5], w) == pytest.approx(0.275)
    # beyond the width: 1 - mu_d = 1
    assert prediction_error([0.0, 0.0], [5.0, 0.0], w) == pytest.approx(0.5)
    assert prediction_error([0.0, 0.0], None, w) == 1.0  # no prediction
    assert prediction_error([0.0, np.nan], [0.3, 1.0], w) == pytest.approx(0.3)


def test_gamma_moves_towards_the_context_that_predicts_well():
    cc = ContextConfidence(["a", "b", "c"], sigma=0.25)
    np.testing.assert_allclose(cc.gamma, [1 / 3] * 3)
    g = cc.update({"a": 0.0, "b": 0.2, "c": 0.4})
    # hand-computed: gamma * exp(-d^2 / (2 sigma^2)), normalised (no floor reached yet)
    raw = np.array([1.0, np.exp(-0.04 / 0.125), np.exp(-0.16 / 0.125)]) / 3
    np.testing.assert_allclose(g, raw / raw.sum())
    # a large error: the context is floored at 0.005, then all are renormalised
    g2 = cc.update({"a": 0.0, "b": 0.0, "c": 1.0})
    raw2 = g * np.array([1.0, 1.0, np.exp(-8.0)])
    raw2 = np.maximum(raw2 / raw2.sum(), 0.005)
    np.testing.assert_allclose(g2, raw2 / raw2.sum())
    for _ in range(50):
        g = cc.update({"a": 0.0, "b": 0.5, "c": 1.0})
    assert g.sum() == pytest.approx(1.0)
    assert g[0] > 0.98
    assert g[2] >= 0.005 / (1 + 2 * 0.005) - 1e-12  # floored, then renormalised


def test_gamma_validation():
    with pytest.raises(ValueError, match="sigma"):
        ContextConfidence(["a"], sigma=0.0)


def test_prediction_errors_of_all_contexts_equal_the_one_by_one_errors_bit_for_bit():
    from psl_repro import kernels
    from psl_repro.psl import _compiled, prediction_errors

    compiled = _compiled.load() if kernels.active() == "numba" else None  # and the compiled errors
    rng = np.random.default_rng(0)
    widths = np.r_[0.15, 0.2, np.full(20, 1.6)]
    for trial in range(6000):
        e = rng.uniform(0.0, 5.0, 22) * rng.choice([1.0, 1e-3, 1e3])
        if trial % 2:
            e[:2] = np.nan  # the laser-only overt history
        preds = [None if rng.random() < 0.2 else e + rng.normal(0.0, rng.choice([0.01, 1.0, 10.0]), 22)
                 for _ in range(rng.integers(0, 5))]
        if preds and trial % 7 == 0 and preds[0] is not None:
            preds[0][5] = np.nan  # missing dimensions that differ between rows
        if trial % 5 == 0:
            e[rng.choice(22, int(rng.integers(1, 22)), replace=False)] = np.nan  # every count of dimensions
        if trial % 11 == 0:
            e[:] = np.nan
            e[0] = 1.0
            if preds and preds[-1] is not None:
                preds[-1][0] = np.nan  # nothing present in both: error 1
        want = np.array([prediction_error(e, p, widths) for p in preds])
        np.testing.assert_array_equal(prediction_errors(e, preds, widths), want)
        if compiled is not None:
            np.testing.assert_array_equal(prediction_errors(e, preds, widths, compiled), want)


def test_delta_and_gamma_from_one_pass_equal_the_two_steps_bit_for_bit():
    """``ContextConfidence.observe`` (δ and γ in one compiled pass) gives what
    ``prediction_errors`` and ``update`` give, with missing predictions and dimensions, a
    floor that bites and γ collapsing to the uniform restart."""
    from psl_repro import kernels
    from psl_repro.psl import _compiled, prediction_errors

    if kernels.active() != "numba":
        pytest.skip("numba is not installed")
    kern = _compiled.load("numba")
    rng = np.random.default_rng(1)
    widths = np.r_[0.15, 0.2, np.full(20, 1.6)]
    for trial in range(40):
        C = int(rng.integers(1, 6))
        names = [f"c{i}" for i in range(C)]
        sigma = float(rng.choice([0.05, 0.2, 1.0]))
        a = ContextConfidence(names, sigma=sigma, floor=float(rng.choice([0.0, 0.005, 0.1 / C])))
        b = ContextConfidence(names, sigma=sigma, floor=a.floor)
        for _step in range(30):
            e = rng.uniform(0.0, 5.0, 22)
            if rng.random() < 0.5:
                e[:2] = np.nan
            preds = [None if rng.random() < 0.2 else e + rng.normal(0.0, rng.choice([0.01, 0.5, 5.0]), 22)
                     for _ in range(C)]
            if preds[0] is not None and rng.random() < 0.3:
                preds[0][3] = np.nan
            da, ga = a.observe(e, preds, widths, kern)
            db = prediction_errors(e, preds, widths)
            gb = b.update(db)
            np.testing.assert_array_equal(da, db)
            np.testing.assert_array_equal(ga, gb)
            np.testing.assert_array_equal(a.gamma, b.gamma)
        da, ga = a.observe(e, preds, widths)  # without kernels: the two steps themselves
        np.testing.assert_array_equal(ga, b.update(prediction_errors(e, preds, widths)))
