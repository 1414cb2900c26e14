"""The learner contract (psl_repro/learner.py) holds for both implementations, and the check can fail."""

from __future__ import annotations

import numpy as np
import pytest

from psl_repro.baselines.knn import KNN, KNNParams
from psl_repro.learner import Learner, check_conformance
from psl_repro.psl import PSL, PSLParams

SEQ_A = np.array([[0.0, 0.0], [1.0, 0.5], [2.0, 1.0], [3.0, 1.5]])
SEQ_B = np.array([[10.0, 5.0], [11.0, 5.5], [12.0, 6.0]])


def _psl():
    return PSL(PSLParams.text(widths=(1.0, 1.0)), ["A", "B"], random_state=0).fit([("A", SEQ_A), ("B", SEQ_B)], epochs=3)


def _knn():
    return KNN(KNNParams(widths=(1.0, 1.0)), ["A", "B"]).fit([("A", SEQ_A), ("B", SEQ_B)])


@pytest.mark.parametrize("make", [_psl, _knn], ids=["psl", "knn"])
def test_both_learners_keep_the_contract(make, tmp_path):
    model = make()
    assert isinstance(model, Learner)
    check_conformance(model, SEQ_A[:2], tmp_path)


def test_the_check_catches_a_broken_learner(tmp_path):
    class NoSources(KNN):
        def sources(self):
            return np.zeros((0, 2), dtype=int)

    model = NoSources(KNNParams(widths=(1.0, 1.0)), ["A", "B"])
    model.fit([("A", SEQ_A), ("B", SEQ_B)])
    with pytest.raises(AssertionError, match="sources"):
        check_conformance(model, SEQ_A[:2], tmp_path)
    assert not isinstance(object(), Learner)
