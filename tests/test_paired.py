"""analysis/paired.py against hand-computed values."""

from __future__ import annotations

import numpy as np
import pytest

from analysis import paired as P


def test_iqm_is_the_mean_of_the_middle_half():
    assert P.iqm([1, 2, 3, 4, 5, 6, 7, 8]) == pytest.approx(4.5)  # mean of 3, 4, 5, 6
    assert P.iqm([0, 0, 0, 10]) == pytest.approx(0.0)  # the outlier is trimmed
    assert np.isnan(P.iqm([]))


def test_prob_greater_counts_ties_as_half():
    # pairs (1,1) tie, (1,0), (2,1), (2,0) wins: 3.5 of 4
    assert P.prob_greater([1, 2], [1, 0]) == pytest.approx(0.875)
    assert P.prob_greater([0], [1]) == 0.0
    assert P.prob_greater([1, 1], [1]) == 0.5


def test_probability_of_improvement_averages_over_tasks():
    x = {"a": [1, 2], "b": [0]}
    y = {"a": [1, 0], "b": [1], "c": [5]}  # c: only y has it, left out
    r = P.probability_of_improvement(x, y, n_resamples=200)
    assert r.estimate == pytest.approx((0.875 + 0.0) / 2)
    assert r.lo <= r.estimate <= r.hi and r.n == 6


def test_stratified_bootstrap_keeps_each_stratum_whole():
    # every resample draws two runs from each stratum, so the pooled mean is always 0.5
    r = P.stratified_bootstrap([[0, 0], [1, 1]], P.pooled_mean, n_resamples=300)
    assert (r.estimate, r.lo, r.hi, r.n) == (0.5, 0.5, 0.5, 4)
    rng = np.random.default_rng(0)
    s = {"a": rng.random(30), "b": rng.random(30) + 1}
    r = P.stratified_bootstrap(s, P.pooled_mean, n_resamples=500)
    assert r.lo < r.estimate < r.hi
    assert r == P.stratified_bootstrap(s, P.pooled_mean, n_resamples=500)  # seeded


def test_mcnemar_hand_computed():
    a = [1] * 8 + [0] * 1 + [1] * 5 + [0] * 6
    b = [0] * 8 + [1] * 1 + [1] * 5 + [0] * 6
    r = P.mcnemar(a, b)
    assert (r.a_only, r.b_only, r.both, r.neither, r.n) == (8, 1, 5, 6, 20)
    assert r.chi2 == pytest.approx((7 - 1) ** 2 / 9)  # 4.0
    assert r.p_chi2 == pytest.approx(0.0455, abs=1e-4)
    assert r.p_exact == pytest.approx(20 / 512)  # P(X <= 1) + P(X >= 8), X ~ Bin(9, 1/2)
    same = P.mcnemar([1, 0, 1], [1, 0, 1])
    assert same.p_exact == 1.0 and np.isnan(same.chi2)
    with pytest.raises(ValueError):
        P.mcnemar([1, 0], [1])


def test_mantel_haenszel_by_hand_and_cluster_intervals():
    import numpy as np

    from analysis import paired as P

    # one stratum (a: 8/10, b: 2/10): E = 10·10/20 = 5, Var = 10·10·10·10/(400·19), X² = (|8-5| - 0.5)² / Var
    m = P.mantel_haenszel([(8, 2, 2, 8)])
    var = 10 * 10 * 10 * 10 / (400 * 19)
    assert m.statistic == pytest.approx(2.5 ** 2 / var) and m.odds_ratio == pytest.approx(16.0)
    # two identical strata double the numerator and the variance
    m2 = P.mantel_haenszel([(8, 2, 2, 8)] * 2)
    assert m2.statistic == pytest.approx(5.5 ** 2 / (2 * var)) and m2.p < m.p
    # opposite strata cancel: no common effect
    assert P.mantel_haenszel([(8, 2, 2, 8), (2, 8, 8, 2)]).p > 0.5
    assert P.mantel_haenszel([(5, 0, 5, 0)]).p == 1.0  # every run a success: no information
    a = {0: np.ones(10), 1: np.r_[np.ones(5), np.zeros(5)]}
    b = {0: np.zeros(10), 1: np.zeros(10)}
    d = P.cluster_difference(a, b)
    assert d.estimate == pytest.approx(0.75) and 0.5 <= d.lo <= d.hi <= 1.0
    r = P.cluster_rate(a)
    assert r.estimate == pytest.approx(0.75) and r.lo == pytest.approx(0.5) and r.hi == pytest.approx(1.0)
    assert np.isnan(P.cluster_rate({0: np.ones(3)}).lo)  # one seed: no interval
