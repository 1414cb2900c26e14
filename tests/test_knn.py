"""The nearest-neighbour baseline learner on hand-made sequences, and through the runner."""

from __future__ import annotations

import duckdb
import numpy as np
import pytest

from psl_repro.baselines.knn import KNN, KNNParams
from psl_repro.learners import load_model

RNG = np.random.default_rng(0)


def two_context_knn(k=1, radius=1.0, selection="max"):
    # 2-D events, widths (1, 1). Context A: 0 -> 10 -> 20; context B: 0.5 -> 30 (key 0.5 is nearer to 0.4)
    knn = KNN(KNNParams(widths=(1.0, 1.0), k=k, radius=radius, selection=selection), ["A", "B"])
    knn.fit([("A", np.array([[0.0, 0.0], [10.0, 10.0], [20.0, 20.0]])),
             ("B", np.array([[0.5, 0.5], [30.0, 30.0]]))])
    return knn


def test_returns_the_successor_of_the_nearest_event():
    knn = two_context_knn()
    pred, per = knn.predict_with_contexts(np.array([[9.6, 10.2]]), {"A": 1.0, "B": 1.0}, RNG)
    np.testing.assert_array_equal(pred.event, [20.0, 20.0])
    assert pred.source == (0, 2) and pred.length == 1 and pred.n_matching == 1
    assert pred.alpha == pytest.approx(0.6)  # scaled Chebyshev distance 0.4
    assert per["B"] is None


def test_lambda_weights_the_choice_between_contexts():
    knn = two_context_knn()
    h = np.array([[0.4, 0.4]])  # A's key 0 at distance 0.4 (weight 0.6 lam_A), B's key 0.5 at 0.1 (0.9 lam_B)
    equal, per = knn.predict_with_contexts(h, {"A": 1.0, "B": 1.0}, RNG)
    np.testing.assert_array_equal(equal.event, [30.0, 30.0])  # the nearer one
    assert equal.n_matching == 2
    np.testing.assert_array_equal(per["A"], [10.0, 10.0])
    np.testing.assert_array_equal(per["B"], [30.0, 30.0])
    goal_a, _ = knn.predict_with_contexts(h, {"A": 1.0, "B": 0.1}, RNG)  # 0.6 > 0.09
    np.testing.assert_array_equal(goal_a.event, [10.0, 10.0])
    assert goal_a.power == pytest.approx(0.6)
    only_b, _ = knn.predict_with_contexts(h, {"A": 0.0, "B": 1.0}, RNG)
    np.testing.assert_array_equal(only_b.event, [30.0, 30.0])
    assert only_b.n_matching == 1


def test_roulette_draws_in_proportion_to_weight():
    knn = two_context_knn(selection="roulette")
    h = np.array([[0.4, 0.4]])
    rng = np.random.default_rng(1)
    got = [knn.predict_with_contexts(h, {"A": 1.0, "B": 1.0}, rng)[0].event[0] for _ in range(3000)]
    assert np.mean(np.array(got) == 30.0) == pytest.approx(0.9 / 1.5, abs=0.03)


def test_no_prediction_past_the_distance_limit():
    knn = two_context_knn()
    pred, per = knn.predict_with_contexts(np.array([[5.0, 5.0]]), {"A": 1.0, "B": 1.0}, RNG)
    assert pred.event is None and pred.n_matching == 0 and pred.hypothesis_id == -1
    assert per == {"A": None, "B": None}
    # exactly at the limit is outside (scaled distance must be < radius)
    assert knn.predict_with_contexts(np.array([[11.0, 10.0]]), {"A": 1.0}, RNG)[0].event is None
    wide = two_context_knn(radius=5.5)  # (6, 6) is 4 from key (10, 10): inside 5.5, not inside 1
    assert knn.predict_with_contexts(np.array([[6.0, 6.0]]), {"A": 1.0}, RNG)[0].event is None
    np.testing.assert_array_equal(wide.predict_with_contexts(np.array([[6.0, 6.0]]), {"A": 1.0}, RNG)[0].event,
                                  [20.0, 20.0])


def test_nan_dimensions_are_skipped():
    knn = two_context_knn()
    # dimension 0 missing (as the first event's command may be): search on dimension 1 alone
    pred, _ = knn.predict_with_contexts(np.array([[np.nan, 10.3]]), {"A": 1.0, "B": 1.0}, RNG)
    np.testing.assert_array_equal(pred.event, [20.0, 20.0])
    assert pred.source == (0, 2)
    assert knn.predict_with_contexts(np.array([[np.nan, 5.0]]), {"A": 1.0, "B": 1.0}, RNG)[0].event is None
    with pytest.raises(ValueError):
        knn.predict_with_contexts(np.array([[np.nan, np.nan]]), {"A": 1.0}, RNG)


def test_k_nearest_within_a_context():
    knn = KNN(KNNParams(widths=(1.0,), k=2), ["A"])
    knn.fit([("A", np.array([[0.0], [0.3], [5.0], [6.0]]))])
    pred, _ = knn.predict_with_contexts(np.array([[0.2]]), {"A": 1.0}, RNG)
    assert pred.n_matching == 2  # keys 0.0 and 0.3 are both within 1
    np.testing.assert_array_equal(pred.event, [5.0])  # successor of the nearer key 0.3


def test_save_load_roundtrip_and_fit_record(tmp_path):
    knn = KNN(KNNParams(widths=(1.0, 1.0), k=2), ["A", "B"])
    # in A, key (0, 0) occurs twice with successors (1, 1) and (2, 2): the second is not reproduced
    rec = knn.fit([("A", np.array([[0.0], [1.0], [0.0], [2.0]]).repeat(2, axis=1)), ("B", np.array([[0.0, 0.0], [5.0, 5.0]]))]).records_
    assert len(rec) == 1 and rec[0].correct_fraction == pytest.approx(3 / 4)
    p = knn.save(tmp_path / "m.npz")
    assert p.read_bytes() == knn.save(tmp_path / "m2.npz").read_bytes()
    back = load_model(p)
    assert isinstance(back, KNN) and back.params == knn.params and back.contexts == knn.contexts
    h = np.array([[1.2, 1.1]])
    a, b = knn.predict_with_contexts(h, {"A": 1.0, "B": 1.0}, RNG), back.predict_with_contexts(h, {"A": 1.0, "B": 1.0}, RNG)
    np.testing.assert_array_equal(a[0].event, b[0].event)
    assert knn.summary()["n_hypotheses"] == 4
    assert knn.summary()["hypotheses_per_context"] == {"A": 3, "B": 1}
    assert "n_roots" not in knn.summary() and "n_nodes" not in knn.summary()  # no tree: nothing to count


def test_runner_gives_identical_logs_for_one_and_two_workers(tmp_path, default_plan, default_demos):
    from psl_repro import eventlog
    from psl_repro.events import default_widths
    from psl_repro.experiment import demo_classifier, run_trials
    from psl_repro.learners import fit_knn
    from psl_repro.trials.conditions import get_profile, trial_list
    from psl_repro.trials.runner import TrialContext, TrialSettings

    plan, demos = default_plan, default_demos  # the session's (tests/conftest.py)
    knn, recs, secs = fit_knn(demos, default_widths())
    path = knn.save(tmp_path / "model.npz")
    ctx = TrialContext(plan, load_model(path), demo_classifier(demos, plan), TrialSettings(max_steps=120), "r", "m")
    specs = [s for s in trial_list(plan, get_profile("quick"), 3)][::3]
    logs = []
    for workers in (1, 2):
        con = duckdb.connect(str(tmp_path / f"w{workers}.duckdb"))
        eventlog.create_schema(con)
        run_trials(con, specs, ctx, path, workers, show=False)
        logs.append(con)
    for name, key in (("trials", "trial_id"), ("trial_events", "trial_id, step"), ("context_signals", "trial_id, step, context")):
        a, b = (c.execute(f"SELECT * FROM {name} ORDER BY {key}").df() for c in logs)
        assert len(a) == len(b) > 0
        for col in a.columns:
            if col == "wall_seconds":
                continue
            if col == "laser":
                np.testing.assert_array_equal(np.stack(a[col]), np.stack(b[col]))
            else:
                assert a[col].equals(b[col]), col
    tr = logs[0].execute("SELECT count(*), sum(n_steps), sum(fallback_steps) FROM trials").fetchone()
    assert tr[0] == len(specs) and tr[1] > tr[2]  # the baseline drove most steps itself
    for c in logs:
        c.close()


def test_the_training_skip_leaves_out_the_same_targets_as_psl():
    """skip = 1: the successor e_1 (0-based) is not a target, as PSL with train_skip=1 does not teach it;
    the key e_1 -> e_2 stays (e_1 still forms the history)."""
    from psl_repro.psl import PSL, PSLParams

    seq = np.array([[0.0], [5.0], [10.0], [15.0]])
    knn = KNN(KNNParams(widths=(1.0,)), ["A"])
    knn.fit([("A", seq)], skip=1)
    assert len(knn) == 2
    pred, _ = knn.predict_with_contexts(np.array([[0.2]]), {"A": 1.0}, RNG)
    assert pred.event is None  # the pair 0 -> 5 is gone
    pred, _ = knn.predict_with_contexts(np.array([[5.1]]), {"A": 1.0}, RNG)
    np.testing.assert_array_equal(pred.event, [10.0])
    assert pred.source == (0, 2)  # provenance: the target's index, as PSL's
    psl = PSL(PSLParams.text(widths=(1.0,), train_skip=1), ["A"], random_state=0)
    psl.fit([("A", seq)], epochs=1)
    assert sorted(int(s[1]) for s in psl.sources()) == [2, 3]  # PSL's targets: e_2 and e_3 too
    knn.fit([("A", seq)], skip=5)
    assert len(knn) == 0
    with pytest.raises(ValueError, match="skip"):
        knn.fit([("A", seq)], skip=-1)
