"""Provenance of hypothesis targets, the imagined place and the covert end rule."""

from __future__ import annotations

import io
import json
import zipfile

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from psl_repro.psl import PSL, PSLParams
from psl_repro.trials.goals import RestWatch
from psl_repro.trials.places import PlaceTable

SEQ_A = np.array([[0.0], [5.0], [10.0]])
SEQ_B = np.array([[20.0], [25.0]])


def fitted(epochs=1, seed=0) -> PSL:
    return PSL(PSLParams.text(widths=(1.0,)), ["A", "B"], random_state=seed).fit([("A", SEQ_A), ("B", SEQ_B)], epochs)


def test_each_target_knows_its_sequence_and_step():
    psl = fitted()
    # 0 => 5 (A, step 1), 5 => 10 (A, step 2; 5 is not within width 1 of root 0), 20 => 25 (B, step 1)
    by_target = {float(psl.hypothesis(h)["target"][0]): psl.hypothesis(h)["source"] for h in range(len(psl))}
    assert by_target == {5.0: (0, 1), 10.0: (0, 2), 25.0: (1, 1)}
    g = np.random.default_rng(0)
    assert psl.predict([[5.0]], {"A": 1.0, "B": 0.1}, g).source == (0, 2)
    assert psl.predict([[20.0]], {"A": 1.0, "B": 0.1}, g).source == (1, 1)
    miss = psl.predict([[100.0]], {"A": 1.0}, g)
    assert miss.event is None and miss.source is None


def test_simulate_reports_sources_and_accepts_a_missing_dimension():
    psl = PSL(PSLParams.text(widths=(1.0, 1.0)), ["A"], random_state=0)
    seq = np.array([[0.0, 0.0], [1.0, 5.0], [1.0, 10.0], [1.0, 15.0]])
    psl.fit([("A", seq)], epochs=2)
    sim = psl.simulate([np.nan, 0.0], {"A": 1.0}, 5, np.random.default_rng(0))  # e_1 = (∅, y_1)
    assert sim.ended_early and len(sim.events) == 4
    np.testing.assert_array_equal(sim.sources, [[0, 1], [0, 2], [0, 3]])
    for (i, t), ev in zip(sim.sources, sim.events[1:]):
        np.testing.assert_array_equal(ev, seq[t])


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(1, 3))
def test_every_target_is_the_recorded_event_at_its_source(seed, n_seqs):
    g = np.random.default_rng(seed)
    demos = [(c, np.round(np.cumsum(g.normal(0, 1, (int(g.integers(3, 30)), 2)), axis=0), 1)) for c in "AB"[:1] * n_seqs]
    psl = PSL(PSLParams.text(widths=(1.0, 1.5)), ["A"], random_state=seed)
    psl.fit(demos, epochs=3)
    src = psl.sources()
    assert (src[:, 0] >= 0).all() and (src[:, 1] >= 1).all()  # a target is never the first event
    for h, (i, t) in enumerate(src):
        np.testing.assert_array_equal(psl.hypothesis(h)["target"], demos[i][1][t])


def test_provenance_survives_save_and_load(tmp_path):
    psl = fitted(epochs=2)
    back = PSL.load(psl.save(tmp_path / "m.npz"))
    np.testing.assert_array_equal(back.sources(), psl.sources())
    g1, g2 = np.random.default_rng(3), np.random.default_rng(3)
    assert back.predict([[0.0]], {"A": 1.0}, g1).source == psl.predict([[0.0]], {"A": 1.0}, g2).source == (0, 1)


def _rewrite(path, out, meta_update, drop=()):
    with np.load(path) as z:
        data = {k: z[k] for k in z.files}
    meta = json.loads(bytes(data["meta"]).decode())
    meta.update(meta_update)
    data["meta"] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
    with zipfile.ZipFile(out, "w") as zf:
        for k, v in data.items():
            if k in drop:
                continue
            buf = io.BytesIO()
            np.lib.format.write_array(buf, v)
            zf.writestr(f"{k}.npy", buf.getvalue())
    return out


def test_format_1_files_load_without_provenance_and_unknown_formats_are_refused(tmp_path):
    psl = fitted()
    p = psl.save(tmp_path / "m.npz")
    old = PSL.load(_rewrite(p, tmp_path / "old.npz", {"format": "psl_repro.psl/1"}, drop=("hyp_source",)))
    assert len(old) == len(psl) and (old.sources() == -1).all()
    assert old.predict([[0.0]], {"A": 1.0}, np.random.default_rng(0)).source is None
    with pytest.raises(ValueError, match="unsupported PSL file format 'psl_repro.psl/9'"):
        PSL.load(_rewrite(p, tmp_path / "new.npz", {"format": "psl_repro.psl/9"}))


def test_teach_validates_source():
    psl = PSL(PSLParams(widths=(1.0,)), ["A"])
    assert not psl.teach([[0.0]], [5.0], "A", np.random.default_rng(0), source=(3, 7))
    assert psl.hypothesis(0)["source"] == (3, 7)
    psl.teach([[9.0]], [1.0], "A", np.random.default_rng(0))
    assert psl.hypothesis(1)["source"] is None
    with pytest.raises(ValueError, match="source"):
        psl.teach([[0.0]], [5.0], "A", np.random.default_rng(0), source=(1, -2))


# ---------------------------------------------------------------- place table
def test_place_table_maps_sequence_and_step_to_demo_pose():
    pt = PlaceTable.from_tracks([(7, [0.0, 1.0, 2.0], [5.0, 6.0, 7.0]), (3, [10.0, 11.0], [20.0, 21.0])])
    demo, x, y = pt.lookup(np.array([0, 1, -1, 0]), np.array([2, 1, -1, 0]))
    assert demo.tolist() == [7, 3, None, 7]
    np.testing.assert_array_equal(x, [2.0, 11.0, np.nan, 0.0])
    np.testing.assert_array_equal(y, [7.0, 21.0, np.nan, 5.0])
    pt.check_sources(np.array([[0, 2], [1, 1], [-1, -1]]))
    with pytest.raises(ValueError, match="step 2 of training sequence 1, which has 2 steps"):
        pt.check_sources(np.array([[1, 2]]))
    with pytest.raises(ValueError, match="from 3 training sequences"):
        pt.check_sources(np.array([[2, 0]]))


# ---------------------------------------------------------------- covert end rule
def test_rest_watch_ends_after_one_second_at_rest_once_moved():
    w = RestWatch(0.02, 20)
    assert not any(w.update(0.0, 0.0) for _ in range(50))  # at rest from the start: never
    assert not w.update(0.3, 0.0)
    assert [w.update(0.01, -0.019) for _ in range(20)] == [False] * 19 + [True]
    w = RestWatch(0.02, 20)
    w.update(0.0, 0.5)  # turning on the spot is moving
    for _ in range(19):
        assert not w.update(0.0, 0.0)
    assert not w.update(0.02, 0.0)  # the dead zone is open: 0.02 moves, and restarts the count
    assert not any(w.update(0.0, 0.0) for _ in range(19))
    assert w.update(0.0, 0.0)


def test_rest_speed_is_the_teleoperators_dead_zone():
    from psl_repro.demos.teleop import DEAD_ZONE
    from psl_repro.trials.runner import TrialSettings

    assert TrialSettings().rest_speed == DEAD_ZONE and TrialSettings().rest_steps == 20
