"""The sweep report's "Where PSL and replay differ" (psl_repro/sweep/differ.py) on made-up trials."""

from __future__ import annotations

import pandas as pd
import pytest

from psl_repro.sweep import differ

CONDS = [f"c{i}" for i in range(9)]


def _data():
    """2 learners x 2 dropout levels x 2 seeds; PSL always correct; kNN correct except at
    dropout 0.2 in conditions c0-c3 (overt), where it fails."""
    points, trials = [], []
    for learner in ("psl", "knn"):
        for lv in (0.0, 0.2):
            for seed in (0, 1):
                pid = f"learner={learner},laser_dropout={lv},seed={seed}"
                points.append({"point_id": pid, "learner": learner, "laser_dropout": lv, "seed": seed,
                               "status": "finished"})
                tid = 0
                for mode in ("overt", "covert"):
                    for c in CONDS:
                        bad = learner == "knn" and lv == 0.2 and mode == "overt" and c in CONDS[:4]
                        trials.append({"point_id": pid, "trial_id": tid, "mode": mode, "condition": c,
                                       "seed": 1000 * seed + tid, "outcome": "failed" if bad else "correct",
                                       "place_outcome": "correct"})
                        tid += 1
    return pd.DataFrame(points), pd.DataFrame(trials)


@pytest.fixture(scope="module")
def levels():
    """``level_rows`` of the made-up trials by dropout level, computed once (its bootstraps take
    seconds); the tests that read it do not change it."""
    points, trials = _data()
    return differ.level_rows(trials, points, ["laser_dropout"])


def test_rates_and_paired_tests_hand_computed(levels):
    rates, pairs = levels
    r = rates.set_index(["x", "learner"])
    assert r.loc[(0.2, "knn"), "correct"].estimate == pytest.approx(5 / 9)
    assert r.loc[(0.2, "knn"), "failed"].estimate == pytest.approx(4 / 9)
    assert r.loc[(0.0, "knn"), "correct"].estimate == 1.0 and r.loc[(0.2, "psl"), "correct"].lo == 1.0
    assert r.loc[(0.2, "psl"), "overt trials"] == 18 and r.loc[(0.2, "psl"), "seeds"] == 2
    p = pairs.set_index("x")
    m = p.loc[0.2, "mcnemar"]
    assert (m.a_only, m.b_only, m.both, m.n) == (8, 0, 10, 18)
    assert m.p_exact == pytest.approx(2 / 2 ** 8)
    # P(PSL > kNN): 1 in the 4 conditions kNN fails (both seeds), 1/2 (ties) in the other 5
    assert p.loc[0.2, "poi"].estimate == pytest.approx((4 * 1 + 5 * 0.5) / 9)
    assert p.loc[0.0, "poi"].estimate == pytest.approx(0.5) and p.loc[0.0, "mcnemar"].p_exact == 1.0


def test_reaching_some_goal_is_paired_apart_from_reaching_the_right_one():
    """PSL reaching another goal in c0 (both seeds, dropout 0.2), where kNN fails: not correct,
    but reached; in c4, where kNN is correct, PSL's other goal is a kNN-only correct trial."""
    points, trials = _data()
    psl = trials["point_id"].str.startswith("learner=psl,laser_dropout=0.2")
    other = psl & (trials["mode"] == "overt") & trials["condition"].isin(["c0", "c4"])
    trials.loc[other, "outcome"] = "wrong_goal"
    _, pairs = differ.level_rows(trials, points, ["laser_dropout"])
    p = pairs.set_index("x")
    m, reached = p.loc[0.2, "mcnemar"], p.loc[0.2, "mcnemar_reached"]
    assert (m.a_only, m.b_only) == (6, 2)  # c1-c3 only PSL correct; c4 only kNN
    assert (reached.a_only, reached.b_only, reached.both) == (8, 0, 10)  # c0-c3: only PSL reached a goal
    table = differ.pairs_table(pairs).set_index("level")
    assert table.loc["laser_dropout = 0.2", "PSL only reached a goal"] == 8


def test_section_renders_a_table_and_a_figure_per_axis(tmp_path):
    from psl_repro.report import Doc

    points, trials = _data()
    d = Doc()
    grid = {"grid": {"learner": ["psl", "knn"], "laser_dropout": [0.0, 0.2], "seed": [0, 1]}}
    differ.section(d, points, trials, ["learner", "laser_dropout", "seed"], grid, tmp_path)
    md = d.markdown(tmp_path)
    assert "Where PSL and replay differ" in md and "### laser_dropout" in md and "56 % [" in md
    assert (tmp_path / "sweep_differ_laser_dropout.png").is_file()
    one = Doc()
    differ.section(one, points[points.learner == "psl"], trials, ["laser_dropout", "seed"], grid, tmp_path)
    assert "Where PSL" not in one.markdown(tmp_path)  # one learner: no section


def test_axes_of_a_combined_grid():
    grid = {"grid": {"learner": ["psl", "knn"], "laser_dropout": [0.1], "drive_bias": [0.05], "seed": [0]}}
    assert differ.axes_of(["learner", "laser_dropout", "drive_bias", "seed"], grid) == \
        [("combined", ["laser_dropout", "drive_bias"])]


def test_seed_level_tests_holm_and_verdicts(levels):
    """Issue 30 item 6: seeds as strata, Holm over the report's levels, equivalence for "no difference"."""
    points, trials = _data()
    _, pairs = levels
    p = differ.adjust(pairs).set_index("x")
    assert p.loc[0.2, "mh"].strata == 2 and p.loc[0.2, "diff"].estimate == pytest.approx(4 / 9)
    assert p.loc[0.2, "p_holm"] >= p.loc[0.2, "mh"].p  # Holm never lowers a p
    assert p.loc[0.2, "verdict"] == "PSL better"
    # at dropout 0 both are always right: no stratum carries information, p = 1, and the seeds agree exactly
    assert p.loc[0.0, "mh"].p == 1.0 and p.loc[0.0, "verdict"] == "equivalent within ±10 points"
    t = differ.pairs_table(p.reset_index()).set_index("level")
    assert t.loc["laser_dropout = 0.2", "verdict"] == "PSL better" and "CMH p, Holm" in t.columns
    label, ct = differ.condition_table(trials, points, ["laser_dropout"])
    assert label == "laser_dropout = 0" and len(ct) == 9 and set(ct["seeds"]) == {2}


def test_verdict_needs_equivalence_not_a_large_p():
    from analysis.paired import Interval

    wide = Interval(-0.05, -0.2, 0.12, 90)
    assert differ.verdict(0.15, wide, wide) == "not shown"  # p = 0.15 is no "as good as"
    tight = Interval(0.01, -0.04, 0.06, 900)
    assert differ.verdict(0.6, tight, tight) == "equivalent within ±10 points"
    assert differ.verdict(0.001, Interval(-0.15, -0.2, -0.1, 90), wide) == "kNN better"


@pytest.mark.slow
def test_a_grid_with_the_gru_shows_its_rates_beside_the_pair(tmp_path):
    """gru in the learner key: its rows join the table and the figure; the pairs stay PSL against kNN."""
    points, trials = _data()
    g_points = points[points.learner == "psl"].assign(learner="gru")
    g_points["point_id"] = g_points["point_id"].str.replace("learner=psl", "learner=gru")
    g_trials = trials[trials.point_id.str.startswith("learner=psl")].copy()
    g_trials["point_id"] = g_trials["point_id"].str.replace("learner=psl", "learner=gru")
    g_trials.loc[g_trials["mode"] == "overt", "outcome"] = "failed"
    points, trials = pd.concat([points, g_points]), pd.concat([trials, g_trials])
    rates, pairs = differ.level_rows(trials, points, ["laser_dropout"])
    r = rates.set_index(["x", "learner"])
    assert list(rates["learner"].drop_duplicates()) == ["psl", "knn", "gru"]
    assert r.loc[(0.0, "gru"), "failed"].estimate == 1.0 and r.loc[(0.2, "knn"), "correct"].estimate == pytest.approx(5 / 9)
    assert (pairs.set_index("x").loc[0.2, "mcnemar"].a_only, len(pairs)) == (8, 2)
    differ.figure(rates, "laser_dropout", tmp_path / "f.png")
    assert (tmp_path / "f.png").is_file()
