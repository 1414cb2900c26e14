"""PSL's scikit-learn-like face and its one parameter definition (issue 32, items 1 and 2)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from psl_repro.config import PSL_OVERRIDES, PSLOverrides, RunConfig, SETTINGS, psl_params
from psl_repro.errors import NotFittedError
from psl_repro.events import default_widths
from psl_repro.psl import PSL, PSLParams
from psl_repro.settings import of

SEQ_A = np.array([[0.0], [5.0], [10.0]] * 4)
SEQ_B = np.array([[20.0], [25.0], [30.0]] * 3)
DEMOS = [("A", SEQ_A), ("B", SEQ_B)]
LAM = {"A": 1.0, "B": 0.1}


def text_psl(**kw) -> PSL:
    return PSL(PSLParams.text(widths=(1.0,)), ["A", "B"], **kw)


# ---------------------------------------------------------------- one parameter definition
def test_the_defaults_are_the_paper_as_run_and_text_is_one_call_away():
    p = PSLParams(widths=(1.0,))
    assert (p.train_skip, p.train_order, p.parent_choice, p.selection, p.confidence, p.alpha_hat) == (
        20, "rounds", "last", "roulette", "squared", 0.9)
    t = PSLParams.text(widths=(1.0,), alpha_hat=0.8)
    assert (t.train_skip, t.train_order, t.parent_choice, t.alpha_hat) == (0, "shuffled", "best", 0.8)
    # what train and run-all build is PSLParams with the robot's widths, nothing more
    assert psl_params() == psl_params(PSLOverrides()) == PSLParams(widths=tuple(default_widths()))


def test_overrides_are_typed_and_take_their_bounds_from_the_params():
    by_name = {s.name: s for s in of(PSLParams)}
    for s in SETTINGS["psl"]:
        if s.name in by_name:  # the same definition, made optional
            p = by_name[s.name]
            assert (s.kind, s.default, s.choices, s.lo, s.hi, s.lo_open) == (p.kind, p.default, p.choices, p.lo, p.hi,
                                                                               p.lo_open)
            assert s.optional
    o = PSLOverrides(train_skip=0, laser_width=1.2, selection="max")
    assert o.pairs() == (("laser_width", 1.2), ("selection", "max"), ("train_skip", 0))
    assert PSLOverrides.from_pairs(o.pairs()) == o
    pp = psl_params(o)
    assert (pp.train_skip, pp.selection, pp.widths[2], pp.widths[0]) == (0, "max", 1.2, 0.15)
    with pytest.raises(ValueError, match="alpha_hat"):
        PSLOverrides(alpha_hat=1.5)
    with pytest.raises(ValueError, match="unknown parameter 'widths'"):
        PSLOverrides.from_pairs([("widths", 1.0)])
    # config_json keeps the pairs, as logs before the typed object have them (--resume compares them)
    assert json.loads(RunConfig(psl_overrides=o).to_json("m"))["psl_overrides"] == [list(x) for x in o.pairs()]
    assert json.loads(RunConfig().to_json("m"))["psl_overrides"] == []
    assert sorted(PSL_OVERRIDES) == list(PSL_OVERRIDES)


def test_files_written_before_a_parameter_existed_load_with_the_value_of_their_time():
    d = json.loads(PSLParams(widths=(1.0,)).to_json())
    for k in ("train_skip", "train_order", "parent_choice"):
        d.pop(k, None)
    old = PSLParams.from_json(json.dumps(d))
    assert (old.train_skip, old.train_order, old.parent_choice) == (0, "shuffled", "best")
    for p in (PSLParams(widths=(1.0, 2.0)), PSLParams.text(widths=(1.0,), max_length=3)):
        assert PSLParams.from_json(p.to_json()) == p


# ---------------------------------------------------------------- the estimator
def test_contexts_must_be_a_list_not_a_string():
    with pytest.raises(ValueError, match=r"contexts: expected a list of context names, got the string 'AB'"):
        PSL(PSLParams(widths=(1.0,)), "AB")
    with pytest.raises(ValueError, match="contexts"):
        PSL(PSLParams(widths=(1.0,)), 3)
    assert PSL(PSLParams(widths=(1.0,)), ["AB"]).contexts == ("AB",)


def test_prediction_before_fitting_raises_not_fitted():
    psl = text_psl()
    for call in (lambda: psl.predict(SEQ_A[:2], LAM), lambda: psl.predict_with_contexts(SEQ_A[:2], LAM),
                 lambda: psl.predict_batch([SEQ_A[:2]], LAM), lambda: psl.simulate(SEQ_A[0], LAM, 3),
                 lambda: psl.context_predictions(SEQ_A[:2])):
        with pytest.raises(NotFittedError, match="not fitted"):
            call()
    assert issubclass(NotFittedError, ValueError)
    # an empty library that was fitted predicts nothing, explicitly
    assert text_psl().fit(DEMOS, epochs=0).predict(SEQ_A[:2], LAM).event is None


def test_fit_returns_the_model_starts_over_and_partial_fit_adds():
    a = text_psl(random_state=0)
    assert a.fit(DEMOS, epochs=2) is a and [r.epoch for r in a.records_] == [1, 2]
    first = {k: v.copy() for k, v in a._arrays().items()}
    assert a.fit(DEMOS, epochs=2) is a  # again from scratch and from the seed: the same library
    for k, v in a._arrays().items():
        np.testing.assert_array_equal(v, first[k])
    # partial_fit continues: a library after fit(1) + partial_fit(1) holds at least as much, epochs numbered on
    b = text_psl(random_state=0).fit(DEMOS, epochs=1)
    n1 = len(b)
    assert b.partial_fit(DEMOS, epochs=1) is b
    assert [r.epoch for r in b.records_] == [1, 2] and len(b) >= n1


def test_random_state_takes_a_seed_none_or_a_generator():
    by_seed = text_psl(random_state=3).fit(DEMOS, epochs=2)
    by_gen = text_psl(random_state=np.random.default_rng(3)).fit(DEMOS, epochs=2)
    for k, v in by_seed._arrays().items():
        np.testing.assert_array_equal(v, by_gen._arrays()[k])
    text_psl(random_state=None).fit(DEMOS, epochs=1)
    # a per-call rng may be a seed too (it used to refuse 0)
    a = by_seed.predict(SEQ_A[:2], LAM, 0)
    b = by_seed.predict(SEQ_A[:2], LAM, np.random.default_rng(0))
    assert a.hypothesis_id == b.hypothesis_id
    for bad in ("0", -1, 1.5, True):
        with pytest.raises(ValueError, match="random_state"):
            text_psl(random_state=bad)


def test_batch_predict_is_predict_in_a_row():
    psl = text_psl(random_state=0).fit(DEMOS, epochs=3)
    hists = [SEQ_A[:2], SEQ_B[:3], np.array([[99.0]])]
    batch = psl.predict_batch(hists, LAM, np.random.default_rng(5))
    g = np.random.default_rng(5)
    one = [psl.predict(h, LAM, g) for h in hists]
    assert [p.hypothesis_id for p in batch] == [p.hypothesis_id for p in one]
    assert batch[-1].event is None
    assert len(psl.predict_batch(np.stack([SEQ_A[:2], SEQ_A[1:3]]), LAM)) == 2
    with pytest.raises(ValueError, match="histories"):
        psl.predict_batch(SEQ_A[:2], LAM)  # one history is not a batch


def test_repr_names_params_contexts_and_state():
    psl = PSL(PSLParams(widths=(1.0, 2.0), alpha_hat=0.8), ["A", "B"], random_state=4)
    assert repr(psl) == "PSL(PSLParams(widths=<2 dims>, alpha_hat=0.8), contexts=['A', 'B'], random_state=4): not fitted"
    fitted = text_psl(random_state=0).fit(DEMOS, epochs=2)
    assert repr(fitted).startswith("PSL(PSLParams.text(widths=<1 dims>), contexts=['A', 'B'], random_state=0): ")
    assert repr(fitted).endswith(f"{len(fitted)} hypotheses, 2 epochs")


def test_a_loaded_model_is_fitted(tmp_path):
    psl = text_psl(random_state=0).fit(DEMOS, epochs=2)
    back = PSL.load(psl.save(tmp_path / "m.npz"))
    assert back.records_ == [] and back.predict(SEQ_A[:2], LAM, 1).event is not None


# ---------------------------------------------------------------- the contract under python -O
BROKEN = textwrap.dedent("""
    import sys, tempfile
    import numpy as np
    from psl_repro.baselines.knn import KNN, KNNParams
    from psl_repro.learner import ConformanceError, check_conformance

    assert False, "asserts are on"  # -O drops this line; without -O it stops the script here

    class NoSources(KNN):
        def sources(self):
            return np.zeros((0, 2), dtype=int)

    seq_a = np.array([[0.0, 0.0], [1.0, 0.5], [2.0, 1.0], [3.0, 1.5]])
    model = NoSources(KNNParams(widths=(1.0, 1.0)), ["A"]).fit([("A", seq_a)])
    try:
        check_conformance(model, seq_a[:2], tempfile.mkdtemp())
    except ConformanceError as exc:
        print("refused:", exc)
        sys.exit(3)
    print("passed")
""")


def test_the_conformance_check_fails_a_broken_learner_under_python_O():
    root = Path(__file__).resolve().parents[1]
    # the numpy path: under -O nothing has bytecode yet, and numba's hundreds of modules would
    # be compiled from source (seconds); the contract does not depend on the kernels
    env = {**os.environ, "PSL_REPRO_KERNELS": "numpy"}
    r = subprocess.run([sys.executable, "-O", "-c", BROKEN], cwd=root, capture_output=True, text=True, timeout=120,
                       env=env)
    assert r.returncode == 3, (r.stdout, r.stderr)
    assert "refused: sources()" in r.stdout
