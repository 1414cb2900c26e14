"""PSL against small hand-computed cases (the paper's Section 4; docs/psl.md)."""

from __future__ import annotations

import numpy as np
import pytest

from psl_repro.psl import PSL, PSLParams, membership

A, B, C = np.array([0.0]), np.array([5.0]), np.array([10.0])


def lib1d(contexts=("ctx",), random_state=0, **kw) -> PSL:
    """A 1-D library with the paper's text's training (every event taught, shuffled epochs)."""
    return PSL(PSLParams.text(widths=(1.0,), **kw), contexts, random_state=random_state)


def rng(seed=0):
    return np.random.default_rng(seed)


# ---------------------------------------------------------------- membership (eqs. 3-5)
def test_membership_hand_computed():
    w = np.array([1.0, 2.0])
    # mu_1 = 1 - 0.3/1 = 0.7, mu_2 = 1 - 0.5/2 = 0.75 -> min = 0.7
    assert membership([0.0, 0.0], [0.3, 0.5], w) == pytest.approx(0.7)
    # beyond the width in one dimension: 0
    assert membership([0.0, 0.0], [1.2, 0.0], w) == 0.0
    assert membership([3.0, -1.0], [3.0, -1.0], w) == 1.0


def test_membership_skips_missing_dimensions():
    w = np.array([1.0, 2.0])
    assert membership([0.0, np.nan], [0.3, 100.0], w) == pytest.approx(0.7)
    assert membership([0.0, 0.0], [np.nan, 1.0], w) == pytest.approx(0.5)
    # no dimension present in both events
    assert membership([np.nan, 0.0], [0.0, np.nan], w) == 0.0


def test_membership_broadcasts_over_rows():
    w = np.array([1.0])
    got = membership(np.array([[0.0], [0.5], [2.0]]), np.array([0.0]), w)
    np.testing.assert_allclose(got, [1.0, 0.5, 0.0])


# ---------------------------------------------------------------- matching (eq. 6)
def test_match_root_alpha_and_missing_dimension():
    psl = PSL(PSLParams.text(widths=(1.0, 2.0)), ["ctx"])
    a, b = np.array([0.0, 0.0]), np.array([4.0, 4.0])
    psl.teach(a[None], b, "ctx", rng())  # empty library: a new root a, hypothesis a => b
    assert len(psl) == 1 and psl.n_nodes == 1
    m = psl.match(np.array([[0.3, 0.5]]))
    np.testing.assert_array_equal(m.ids, [0])
    np.testing.assert_allclose(m.alpha, [0.7])
    # the second dimension is missing in the query: only the first counts
    m = psl.match(np.array([[0.3, np.nan]]))
    np.testing.assert_allclose(m.alpha, [0.7])
    # too far in the second dimension: no match
    assert psl.match(np.array([[0.0, 2.5]])).n_matching == 0


def second_order_library(selection="max", epochs=6) -> PSL:
    """B A C A B A C A ...: after A comes C if B came before, else B (not first-order Markov)."""
    seq = np.array([B, A, C, A] * 6)
    psl = lib1d(selection=selection, random_state=1)
    psl.fit([("ctx", seq)], epochs=epochs)
    return psl


def test_match_depth_two_alpha_is_min_over_levels():
    psl = second_order_library()
    lengths = psl.hypothesis_lengths()
    assert (lengths >= 2).any()
    # history (B + 0.4, A + 0.1): roots at A match with 0.9, B at depth 2 with 0.6
    m = psl.match(np.array([[5.4], [0.1]]))
    by_len = {int(L): float(a) for L, a in zip(m.length, m.alpha)}
    assert by_len[1] == pytest.approx(0.9)
    assert by_len[2] == pytest.approx(0.6)


# ---------------------------------------------------------------- learning and replay
def test_repeating_sequence_is_replayed_exactly_in_covert_mode():
    cycle = np.array([[0.0, 0.0], [3.0, 1.0], [6.0, 2.0], [9.0, 1.0], [12.0, 0.0]])
    seq = np.tile(cycle, (6, 1))
    psl = PSL(PSLParams.text(widths=(1.0, 0.5)), ["ctx"], random_state=3)
    psl.fit([("ctx", seq)], epochs=3)
    sim = psl.simulate(seq[0], {"ctx": 1.0}, steps=len(seq) - 1, rng=rng(4))
    assert not sim.ended_early
    np.testing.assert_array_equal(sim.events, seq)


def test_non_markov_sequence_forces_second_order_hypotheses():
    psl = second_order_library(selection="max")
    s = psl.summary()
    assert s["length_histogram"].get(2, 0) >= 2, s
    lam = {"ctx": 1.0}
    # first order is ambiguous after A; the event before A decides
    np.testing.assert_array_equal(psl.predict(np.array([B, A]), lam, rng()).event, C)
    np.testing.assert_array_equal(psl.predict(np.array([C, A]), lam, rng()).event, B)
    pred = psl.predict(np.array([C, A]), lam, rng())
    assert pred.length >= 2
    # and roulette draws get it right most of the time
    psl_r = second_order_library(selection="roulette")
    g = rng(7)
    right = sum(np.array_equal(psl_r.predict(np.array([B, A]), lam, g).event, C) for _ in range(400))
    assert right / 400 > 0.7


def test_a_first_order_library_cannot_disambiguate():
    """With hypotheses capped at length 1, the same data stay ambiguous (the mechanism matters)."""
    seq = np.array([B, A, C, A] * 6)
    psl = lib1d(max_length=1, random_state=1)
    psl.fit([("ctx", seq)], epochs=6)
    assert set(psl.summary()["length_histogram"]) == {1}
    g = rng(7)
    right = sum(np.array_equal(psl.predict(np.array([B, A]), {"ctx": 1.0}, g).event, C) for _ in range(400))
    assert 0.3 < right / 400 < 0.7


# ---------------------------------------------------------------- contexts and lambda
def context_library(**kw) -> PSL:
    P, X, Y = np.array([0.0]), np.array([5.0]), np.array([-5.0])
    psl = lib1d(contexts=("A", "B"), random_state=2, **kw)
    psl.fit([("A", np.array([P, X])), ("B", np.array([P, Y]))], epochs=4)
    return psl


def test_lambda_selects_the_context_successor():
    psl = context_library(selection="max")
    P = np.array([[0.0]])
    assert psl.predict(P, {"A": 1.0, "B": 0.1}, rng()).event[0] == 5.0
    assert psl.predict(P, {"A": 0.1, "B": 1.0}, rng()).event[0] == -5.0


def test_lambda_point_one_only_reduces_the_other_context():
    psl = context_library()
    P = np.array([[0.0]])
    g = rng(11)
    n = 4000
    other = sum(psl.predict(P, {"A": 1.0, "B": 0.1}, g).event[0] == -5.0 for _ in range(n)) / n
    # the B-successor keeps a small, non-zero share; with lambda_B = 0 it has none
    assert 0.02 < other < 0.2
    assert all(psl.predict(P, {"A": 1.0, "B": 0.0}, g).event[0] == 5.0 for _ in range(200))


# ---------------------------------------------------------------- confidence and selection (eqs. 7-9)
def two_hypothesis_library(confidence: str, selection: str = "roulette") -> PSL:
    """P => X with (hits 2, misses 1) and P => Y with (hits 1, misses 0), by hand-made teach steps."""
    P, X, Y = np.array([[0.0]]), np.array([5.0]), np.array([-5.0])
    psl = lib1d(confidence=confidence, selection=selection)
    g = rng()
    psl.teach(P, X, "ctx", g)  # new root P, h0: P => X, prior hit
    psl.teach(P, X, "ctx", g)  # h0 predicts X: a hit
    psl.teach(P, Y, "ctx", g)  # h0 predicts X: a miss; h1: P => Y on the same root
    assert len(psl) == 2 and psl.n_nodes == 1
    h0, h1 = psl.hypothesis(0), psl.hypothesis(1)
    assert (h0["hits"]["ctx"], h0["misses"]["ctx"]) == (2.0, 1.0)
    assert (h1["hits"]["ctx"], h1["misses"]["ctx"]) == (1.0, 0.0)
    return psl


@pytest.mark.parametrize("form,expected", [("squared", (2 / 3) ** 2), ("linear", 2 / 3)])
def test_confidence_forms(form, expected):
    psl = two_hypothesis_library(form)
    conf = psl.context_confidence(np.array([0, 1]))
    np.testing.assert_allclose(conf[:, 0], [expected, 1.0])


@pytest.mark.parametrize("form,p_y", [("squared", 1 / (1 + 4 / 9)), ("linear", 1 / (1 + 2 / 3))])
def test_roulette_draws_follow_power(form, p_y):
    psl = two_hypothesis_library(form)
    g = rng(123)
    n = 6000
    k = sum(psl.predict(np.array([[0.0]]), {"ctx": 1.0}, g).hypothesis_id == 1 for _ in range(n))
    sd = np.sqrt(n * p_y * (1 - p_y))
    assert abs(k - n * p_y) < 4 * sd


def test_fuzzy_records_and_alpha_squared_power():
    # roots 0 and 0.6 (width 1); the second teach step matches root 0 with alpha 0.4 and a
    # wrong target, so h0 gets misses += 0.4^2 * (1 - 0) = 0.16 (docs/psl.md, Learning)
    psl = lib1d()
    g = rng()
    psl.teach(np.array([[0.0]]), np.array([5.0]), "ctx", g)
    psl.teach(np.array([[0.6]]), np.array([-5.0]), "ctx", g)  # 0.4 < alpha-hat: a new root
    assert psl.n_nodes == 2
    h0 = psl.hypothesis(0)
    assert h0["hits"]["ctx"] == 1.0 and h0["misses"]["ctx"] == pytest.approx(0.16)
    # query 0.2: alpha 0.8 and 0.6; p = alpha^2 |h| C~ = 0.64 (1/1.16)^2 : 0.36 * 1
    m = psl.match(np.array([[0.2]]))
    np.testing.assert_allclose(m.alpha, [0.8, 0.6])
    p_h0, p_h1 = 0.64 / 1.16**2, 0.36
    n, p0 = 6000, p_h0 / (p_h0 + p_h1)
    k = sum(psl.predict(np.array([[0.2]]), {"ctx": 1.0}, g).hypothesis_id == 0 for _ in range(n))
    assert abs(k - n * p0) < 4 * np.sqrt(n * p0 * (1 - p0))


def test_max_selection_is_deterministic_argmax():
    psl = two_hypothesis_library("squared", selection="max")
    ids = {psl.predict(np.array([[0.0]]), {"ctx": 1.0}, rng(s)).hypothesis_id for s in range(20)}
    assert ids == {1}


def test_parent_record_fallback():
    """A context with no record for h uses h's parent's record (docs/psl.md)."""
    psl = second_order_library()
    L = psl.hypothesis_lengths()
    child = int(np.flatnonzero(L == 2)[0])
    parent = psl.hypothesis(child)["parent"]
    assert parent >= 0
    own = psl.context_confidence(np.array([child, parent]))
    assert own[0, 0] > 0
    # wipe the child's record: its confidence becomes its parent's
    psl._hits.buf[child] = 0.0
    psl._misses.buf[child] = 0.0
    conf = psl.context_confidence(np.array([child, parent]))
    assert conf[0, 0] == conf[1, 0] > 0
    # a length-1 hypothesis without a record has confidence 0
    root_h = int(np.flatnonzero(L == 1)[0])
    psl._hits.buf[root_h] = 0.0
    psl._misses.buf[root_h] = 0.0
    assert psl.context_confidence(np.array([root_h]))[0, 0] == 0.0


def test_no_prediction_is_explicit():
    psl = lib1d().fit([("ctx", np.array([[0.0], [5.0]]))], epochs=0)  # fitted, and empty
    pred = psl.predict(np.array([[0.0]]), {"ctx": 1.0}, rng())
    assert pred.event is None and pred.n_matching == 0 and not pred.matched
    psl.teach(np.array([[0.0]]), np.array([5.0]), "ctx", rng())
    assert psl.predict(np.array([[3.0]]), {"ctx": 1.0}, rng()).event is None
    sim = psl.simulate(np.array([3.0]), {"ctx": 1.0}, steps=10, rng=rng())
    assert sim.ended_early and sim.events.shape == (1, 1)


def test_epoch_records():
    seq = np.array([B, A, C, A] * 3)
    psl = lib1d()
    assert psl.fit([("ctx", seq)], epochs=3) is psl
    recs = psl.records_
    assert [r.epoch for r in recs] == [1, 2, 3]
    assert recs[-1].n_hypotheses == len(psl)
    assert all(0.0 <= r.correct_fraction <= 1.0 and r.seconds >= 0 for r in recs)
    # a memorised cycle is predicted better in the last epoch than in the first
    assert recs[-1].correct_fraction > recs[0].correct_fraction
    s = psl.summary()
    assert s["n_hypotheses"] == len(psl) == sum(s["length_histogram"].values())
    assert s["hypotheses_per_context"] == {"ctx": len(psl)}


def test_context_predictions_are_per_context_argmax():
    psl = context_library()
    preds = psl.context_predictions(np.array([[0.0]]))
    assert preds["A"][0] == 5.0 and preds["B"][0] == -5.0
    assert psl.context_predictions(np.array([[50.0]])) == {"A": None, "B": None}


def test_train_skip_leaves_the_first_targets_out_but_keeps_their_history():
    """The reference trainer's skip (docs/psl.md): no target from steps 1..skip."""
    rng = np.random.default_rng(0)
    seq = rng.uniform(0, 10, size=(30, 2))
    plain = PSL(PSLParams.text(widths=(0.5, 0.5)), ["A"], random_state=1)
    plain.fit([("A", seq)], epochs=1)
    steps = sorted({int(s[1]) for s in plain.sources() if s[0] >= 0})
    assert steps[0] == 1
    skipped = PSL(PSLParams.text(widths=(0.5, 0.5), train_skip=5), ["A"], random_state=1)
    skipped.fit([("A", seq)], epochs=1)
    steps = sorted({int(s[1]) for s in skipped.sources() if s[0] >= 0})
    assert steps[0] == 6 and len(skipped) < len(plain)
    # the skip is a parameter only: fit takes none
    with pytest.raises(TypeError):
        plain.fit([("A", seq)], epochs=1, skip=0)
    with pytest.raises(ValueError, match="train_skip"):
        PSLParams(widths=(1.0,), train_skip=-1)
    with pytest.raises(ValueError, match="train_skip"):
        PSLParams(widths=(1.0,), train_skip=1.5)
    # parameters of files written before the setting existed read as 0
    import json
    d = json.loads(PSLParams(widths=(1.0,)).to_json())
    d.pop("train_skip")
    assert PSLParams.from_json(json.dumps(d)).train_skip == 0


def test_train_order_rounds_presents_one_sequence_of_every_context_per_round():
    """The reference trainer's epoch (docs/psl.md): round k holds the k-th sequence of each context."""
    seqs = [("A", np.zeros((3, 1)))] * 3 + [("B", np.ones((3, 1)))] * 2 + [("C", np.full((3, 1), 2.0))]
    psl = PSL(PSLParams(widths=(1.0,)), ["A", "B", "C"])  # rounds: the default
    checked = [(psl.contexts.index(c), ev) for c, ev in seqs]
    for seed in range(5):
        order = psl._epoch_order(checked, np.random.default_rng(seed))
        assert sorted(order) == list(range(6))
        assert sorted(order[:3]) == [0, 3, 5] and sorted(order[3:5]) == [1, 4] and order[5] == 2
    shuffled = PSL(PSLParams.text(widths=(1.0,)), ["A", "B", "C"])._epoch_order(checked, np.random.default_rng(0))
    assert shuffled == [int(i) for i in np.random.default_rng(0).permutation(6)]  # unchanged draw
    with pytest.raises(ValueError, match="train_order"):
        PSLParams(widths=(1.0,), train_order="sorted")
