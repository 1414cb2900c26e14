"""Laws, determinism, equivalence with a naive implementation, save/load and bad input."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from psl_repro.psl import PSL, PSLParams, membership
from psl_repro.benches.psl import CONTEXTS, WIDTHS, synthetic_demos
from tests.psl_reference import NaivePSL

finite = st.floats(-50, 50, allow_nan=False)
settings.register_profile("psl", deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("psl")


def random_walk_demos(seed: int, n_demos: int, T: int, D: int, contexts) -> list:
    """Noisy replays of one coarse random walk per context, like repeated demonstrations."""
    g = np.random.default_rng(seed)
    base = {c: np.cumsum(g.integers(-1, 2, size=(T, D)), axis=0).astype(float) for c in contexts}
    return [(c, base[c] + g.normal(0, 0.04, (T, D))) for c in (contexts[i % len(contexts)] for i in range(n_demos))]


@pytest.fixture(scope="module")
def small_lib():
    demos = [(c, e[:150]) for c, e in synthetic_demos(5)]
    psl = PSL(PSLParams.text(widths=WIDTHS), CONTEXTS, random_state=0)
    psl.fit(demos, epochs=3)
    return psl, demos


# ---------------------------------------------------------------- laws
@given(
    arrays(float, 5, elements=finite),
    arrays(float, 5, elements=finite),
    arrays(float, 5, elements=st.floats(0.01, 20)),
)
def test_membership_in_unit_interval_and_symmetric(a, b, w):
    m = membership(a, b, w)
    assert 0.0 <= m <= 1.0
    assert m == membership(b, a, w)
    assert membership(a, a, w) == 1.0


@given(st.integers(0, 10_000), st.integers(1, 30), st.sampled_from([0.0, 0.3, 1.0]))
@settings(max_examples=60)
def test_prediction_is_target_of_a_matching_hypothesis(small_lib, seed, t, noise):
    psl, demos = small_lib
    g = np.random.default_rng(seed)
    ctx, ev = demos[seed % len(demos)]
    hist = ev[:t] + g.normal(0, noise, (t, ev.shape[1]))
    lam = {c: float(g.choice([0.0, 0.1, 1.0])) for c in CONTEXTS}
    lam[CONTEXTS[seed % 3]] = 1.0
    m = psl.match(hist)
    assert np.all(m.alpha > 0) and np.all(m.alpha <= 1)
    assert np.all(np.diff(m.ids) > 0)
    pred = psl.predict(hist, lam, g)
    assert pred.n_matching == m.n_matching
    if pred.event is not None:
        assert pred.hypothesis_id in set(m.ids.tolist())
        np.testing.assert_array_equal(pred.event, psl.hypothesis(pred.hypothesis_id)["target"])
        assert pred.length == len(psl.hypothesis(pred.hypothesis_id)["lhs"])


@given(st.integers(0, 10_000))
@settings(max_examples=15)
def test_save_load_round_trip(tmp_path_factory, seed):
    demos = random_walk_demos(seed, 3, 40, 2, ["x", "y"])
    psl = PSL(PSLParams.text(widths=(1.5, 1.5), confidence="linear"), ["x", "y"], random_state=seed)
    psl.fit(demos, epochs=2)
    path = tmp_path_factory.mktemp("rt") / "lib.npz"
    psl.save(path)
    back = PSL.load(path)
    assert back.params == psl.params and back.contexts == psl.contexts
    for k, v in psl._arrays().items():
        np.testing.assert_array_equal(back._arrays()[k], v)
    assert back.summary() == psl.summary()
    hist = demos[0][1][:10]
    a = psl.predict(hist, {"x": 1.0, "y": 0.1}, np.random.default_rng(1))
    b = back.predict(hist, {"x": 1.0, "y": 0.1}, np.random.default_rng(1))
    assert a.hypothesis_id == b.hypothesis_id and a.n_matching == b.n_matching
    assert (a.event is None and b.event is None) or np.array_equal(a.event, b.event)


# ---------------------------------------------------------------- equivalence
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_library_identical_to_naive_spec_implementation(seed):
    """The indexed, vectorised learner builds exactly what a line-by-line reading of docs/psl.md builds (tests/psl_reference.py)."""
    demos = random_walk_demos(seed, 4, 45, 3, ["x", "y"])
    fast = PSL(PSLParams.text(widths=(1.5, 1.5, 2.5)), ["x", "y"], random_state=seed)
    fast.fit(demos, epochs=4)
    naive = NaivePSL((1.5, 1.5, 2.5), ["x", "y"])
    naive.fit(demos, epochs=4, rng=np.random.default_rng(seed))
    assert len(fast) == len(naive.hyps) and fast.n_nodes == len(naive.nodes)
    assert max(fast.hypothesis_lengths()) >= 3  # the case exercises deep hypotheses
    arr = fast._arrays()
    np.testing.assert_array_equal(arr["hyp_node"], [h.node.id for h in naive.hyps])
    np.testing.assert_array_equal(arr["hyp_parent"], [-1 if h.parent is None else h.parent.id for h in naive.hyps])
    np.testing.assert_array_equal(arr["hyp_target"], [h.target for h in naive.hyps])
    np.testing.assert_array_equal(arr["hits"], [h.hits for h in naive.hyps])
    np.testing.assert_array_equal(arr["misses"], [h.misses for h in naive.hyps])
    np.testing.assert_array_equal(arr["node_event"], [n.event for n in naive.nodes])
    # and the same draws from the same generator
    g1, g2 = np.random.default_rng(9), np.random.default_rng(9)
    for t in range(1, 40, 3):
        hist = demos[1][1][:t]
        a = fast.predict(hist, {"x": 0.1, "y": 1.0}, g1).event
        b = naive.predict(hist, [0.1, 1.0], g2)
        assert (a is None and b is None) or np.array_equal(a, b)


def test_frozen_matching_equals_level_by_level(small_lib):
    psl, demos = small_lib
    g = np.random.default_rng(4)
    checked = 0
    for _ctx, ev in demos:
        for t in range(1, len(ev), 11):
            hist = ev[max(0, t - 30) : t] + g.normal(0, g.choice([0.0, 0.05, 0.3]), (min(t, 30), ev.shape[1]))
            if g.random() < 0.3:
                hist[:, :2] = np.nan  # a laser-only history (the reference's overt history, docs/psl.md)
            fast = psl.match(hist)
            frozen, psl._frozen = psl._frozen, None
            try:
                slow = psl.match(hist)
            finally:
                psl._frozen = frozen
            np.testing.assert_array_equal(fast.ids, slow.ids)
            np.testing.assert_array_equal(fast.alpha, slow.alpha)
            checked += fast.n_matching > 0
    assert checked > 20


# ---------------------------------------------------------------- determinism
def test_same_seed_same_library_bytes_and_predictions(tmp_path):
    demos = [(c, e[:60]) for c, e in synthetic_demos(2)]
    paths, preds = [], []
    for i in range(2):
        psl = PSL(PSLParams.text(widths=WIDTHS), CONTEXTS, random_state=42)
        psl.fit(demos, epochs=2)
        paths.append(psl.save(tmp_path / f"lib{i}.npz"))
        g = np.random.default_rng(7)
        preds.append([psl.predict(demos[0][1][: t + 1], {"ToTV": 1.0, "ToKitchen": 0.1, "GoOut": 0.1}, g).hypothesis_id for t in range(40)])
    assert paths[0].read_bytes() == paths[1].read_bytes()
    assert preds[0] == preds[1]
    other = PSL(PSLParams.text(widths=WIDTHS), CONTEXTS, random_state=43)
    other.fit(demos, epochs=2)
    assert other.save(tmp_path / "other.npz").read_bytes() != paths[0].read_bytes()


# ---------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    "kwargs,field",
    [
        ({"widths": (1.0, 0.0)}, "widths"),
        ({"widths": (1.0, -2.0)}, "widths"),
        ({"widths": (1.0, float("nan"))}, "widths"),
        ({"widths": (1.0, float("inf"))}, "widths"),
        ({"widths": ()}, "widths"),
        ({"widths": (1.0,), "alpha_hat": 0.0}, "alpha_hat"),
        ({"widths": (1.0,), "alpha_hat": 1.5}, "alpha_hat"),
        ({"widths": (1.0,), "confidence": "cubic"}, "confidence"),
        ({"widths": (1.0,), "selection": "best"}, "selection"),
        ({"widths": (1.0,), "growth_hits": -1}, "growth_hits"),
        ({"widths": (1.0,), "max_length": 0}, "max_length"),
    ],
)
def test_params_validation_names_the_field(kwargs, field):
    with pytest.raises(ValueError, match=f"^{field}:"):
        PSLParams(**kwargs)


def test_bad_input_raises_clear_value_errors(small_lib):
    psl, demos = small_lib
    g = np.random.default_rng(0)
    good = demos[0][1][:5]
    lam = {"ToTV": 1.0}
    with pytest.raises(ValueError, match="history: expected shape"):
        psl.predict(good[:, :5], lam, g)
    with pytest.raises(ValueError, match="history: expected shape"):
        psl.predict(good[0], lam, g)
    with pytest.raises(ValueError, match="history: expected shape"):
        psl.predict(np.zeros((0, 22)), lam, g)
    bad = good.copy()
    bad[-1] = np.nan
    with pytest.raises(ValueError, match="every dimension NaN"):
        psl.predict(bad, lam, g)
    bad[-1] = np.inf
    with pytest.raises(ValueError, match="infinite"):
        psl.predict(bad, lam, g)
    with pytest.raises(ValueError, match="unknown context 'ToBed'"):
        psl.predict(good, {"ToBed": 1.0}, g)
    with pytest.raises(ValueError, match=">= 0"):
        psl.predict(good, {"ToTV": 1.0, "GoOut": -0.1}, g)
    with pytest.raises(ValueError, match="at least one context"):
        psl.predict(good, {"ToTV": 0.0}, g)
    with pytest.raises(ValueError, match="finite"):
        psl.predict(good, {"ToTV": float("nan")}, g)
    with pytest.raises(ValueError, match="rng"):
        psl.predict(good, lam, "3")
    with pytest.raises(ValueError, match="rng"):
        psl.predict(good, lam, -1)
    fresh = PSL(PSLParams(widths=WIDTHS), CONTEXTS)
    with pytest.raises(ValueError, match=r"demos\[0\]: unknown context 'ToBed'"):
        fresh.fit([("ToBed", good)], 1)
    with pytest.raises(ValueError, match=r"demos\[0\]: events must have shape"):
        fresh.fit([("ToTV", good[:, :3])], 1)
    nan_demo = good.copy()
    nan_demo[2, 4] = np.nan
    with pytest.raises(ValueError, match=r"demos\[0\]: events must be finite"):
        fresh.fit([("ToTV", nan_demo)], 1)
    with pytest.raises(ValueError, match="epochs"):
        fresh.fit([("ToTV", good)], -1)
    assert len(fresh) == 0  # nothing was learned from bad input
    with pytest.raises(ValueError, match="contexts"):
        PSL(PSLParams(widths=(1.0,)), ["a", "a"])
    with pytest.raises(ValueError, match="first_event"):
        psl.simulate(good[0, :4], lam, 5, g)


def test_load_rejects_foreign_files(tmp_path):
    p = tmp_path / "x.npz"
    p.write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="not a PSL library file"):
        PSL.load(p)
    np.savez(tmp_path / "y.npz", a=np.zeros(3))
    with pytest.raises(ValueError, match="not a PSL library file"):
        PSL.load(tmp_path / "y.npz")
