"""One instrument for every learner's covert runs (analysis/reenactment.py, trials/places.py):
the sensory place estimate and the coherence rule on hand-made cases; --learner gru without PyTorch."""

from __future__ import annotations

import numpy as np
import pytest

from analysis.reenactment import coherent_before, sensory_track
from psl_repro.trials.places import PlaceTable, sensory_places
from tests.conftest import cli

# three recorded percepts (2 sectors here) at three poses
DEMO_LASER = np.array([[1.0, 1.0], [3.0, 1.0], [3.0, 5.0]])
DEMO_X, DEMO_Y = np.array([0.0, 1.0, 2.0]), np.array([10.0, 11.0, 12.0])


def test_the_sensory_place_is_the_pose_of_the_nearest_recorded_percept():
    # (2.9, 1.2): Chebyshev 1.9 / 0.2 / 3.8 from the three; (1.0, 4.0): 3.0 / 3.0 / 2.0; a tie goes first
    x, y = sensory_places([[2.9, 1.2], [1.0, 4.0], [2.0, 1.0], [np.nan, 1.0]], DEMO_LASER, DEMO_X, DEMO_Y)
    np.testing.assert_array_equal(x[:3], [1.0, 2.0, 0.0])
    np.testing.assert_array_equal(y[:3], [11.0, 12.0, 10.0])
    assert np.isnan(x[3]) and np.isnan(y[3])
    far, _ = sensory_places([[40.0, 40.0]], DEMO_LASER, DEMO_X, DEMO_Y)  # membership 0 everywhere: still the nearest
    assert far[0] == 2.0


def test_the_place_table_estimates_from_its_recorded_percepts():
    pt = PlaceTable.from_tracks([(7, DEMO_X[:2], DEMO_Y[:2], DEMO_LASER[:2]), (3, DEMO_X[2:], DEMO_Y[2:], DEMO_LASER[2:])])
    x, _ = pt.sensory([[3.1, 4.0]])
    assert x[0] == 2.0
    bare = PlaceTable.from_tracks([(7, DEMO_X, DEMO_Y)])
    assert np.isnan(bare.sensory([[3.1, 4.0]])[0]).all()
    with pytest.raises(ValueError, match="lasers"):
        PlaceTable.from_tracks([(7, DEMO_X[:2], DEMO_Y[:2], DEMO_LASER[:2]), (3, DEMO_X[2:], DEMO_Y[2:])])


def test_row_t_holds_the_place_of_the_next_percept():
    x, y = sensory_track(np.array([[1.0, 1.0], [3.0, 5.0], [3.0, 1.0]]), DEMO_LASER, DEMO_X, DEMO_Y)
    np.testing.assert_array_equal(x[:2], [2.0, 1.0])
    assert np.isnan(x[2])


def test_a_coherent_reenactment_has_no_long_move_before_the_goal():
    px = np.array([0.0, 0.5, 1.0, 1.5, 5.0, 5.5])
    py = np.zeros(6)
    assert coherent_before(px, py, 4)  # rows 0-3: moves of 0.5 m
    assert not coherent_before(px, py, 5)  # the 3.5 m move from row 3 to row 4 comes before
    assert not coherent_before(px, py, None)  # never reached
    assert coherent_before(np.array([0.0, np.nan, 0.1]), np.zeros(3), 3)  # a missing place is no jump


def test_learner_gru_without_pytorch_is_one_line_and_exit_2(tmp_path, monkeypatch):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "torch" else real(name, *a))
    out = tmp_path / "run"
    p = cli("run-all", "--profile", "quick", "--learner", "gru", "--out", out, check=False)
    assert p.returncode == 2 and not out.exists()
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "PyTorch" in lines[0] and 'pip install -e ".[neural]"' in lines[0]
