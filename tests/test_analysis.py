"""Metric functions against hand-computed values, and the analysis of a real quick-run log."""

import shutil

import duckdb
import numpy as np
import pandas as pd
import pytest
from scipy import stats

from analysis import distortions, install_views, metrics, results
from psl_repro.eventlog import open_log


def trials_frame():
    return pd.DataFrame({
        "trial_id": range(8),
        "mode": ["overt"] * 4 + ["covert"] * 4,
        "condition": ["a-x", "a-x", "b-x", "b-x"] * 2,
        "outcome": ["correct", "correct", "wrong_goal", "failed", "failed", "failed", "failed", "failed"],
        "reached_goal": ["x", "x", "y", None, None, None, None, None],
        "sensory_goal": ["x", None, "y", None, "x", None, None, None],
        "sensory_outcome": ["correct", "failed", "wrong_goal", "failed", "correct", "failed", "failed", "failed"],
        "goal_time_s": [10.0, 12.0, 20.0, np.nan, np.nan, np.nan, np.nan, np.nan],
    })


def test_goal_rates_by_hand():
    r = metrics.goal_rates(trials_frame(), ("mode",))
    assert list(r["mode"]) == ["overt", "covert"]
    o, c = r.iloc[0], r.iloc[1]
    assert (o["n"], o["correct"], o["wrong_goal"], o["failed"]) == (4, 0.5, 0.25, 0.25)
    assert (c["correct"], c["failed"]) == (0.0, 1.0)
    assert (c["failed_lo"], c["failed_hi"]) == (1.0, 1.0)  # constant data: a degenerate interval
    assert 0.0 <= o["correct_lo"] <= 0.5 <= o["correct_hi"] <= 1.0
    per = metrics.goal_rates(trials_frame(), ("mode", "condition"))
    assert per.set_index(["mode", "condition"]).loc[("overt", "a-x"), "correct"] == 1.0
    assert per.set_index(["mode", "condition"]).loc[("overt", "b-x"), "failed"] == 0.5
    sens = metrics.goal_rates(trials_frame(), ("mode",), outcome="sensory_outcome")
    assert sens.iloc[1]["correct"] == 0.25


def test_bootstrap_interval_is_seeded_and_matches_scipy():
    x = np.array([1, 0, 1, 1, 0, 1, 0, 1, 1, 1], float)
    a = metrics.proportion_ci(x, seed=7)
    assert a == metrics.proportion_ci(x, seed=7)
    ref = stats.bootstrap((x,), np.mean, n_resamples=metrics.N_RESAMPLES, method="percentile",
                          rng=np.random.default_rng(7)).confidence_interval
    assert np.allclose(a, (ref.low, ref.high))
    assert a[0] < 0.7 < a[1]
    assert np.isnan(metrics.proportion_ci([1.0])).all()  # one run gives no interval


def test_ttests_match_scipy_student_and_welch():
    a, b = [10.0, 12.0, 20.0, 14.0, 17.0], [8.0, 9.5, 9.0, 11.0]
    t = metrics.ttests(a, b)
    s, w = stats.ttest_ind(a, b, equal_var=True), stats.ttest_ind(a, b, equal_var=False)
    assert t["student_p"] == pytest.approx(s.pvalue) and t["student_t"] == pytest.approx(s.statistic)
    assert t["welch_p"] == pytest.approx(w.pvalue) and t["welch_df"] == pytest.approx(w.df)
    assert t["student_df"] == 7 and t["student_p"] != pytest.approx(t["welch_p"])
    assert np.isnan(metrics.ttests([1.0], b)["welch_p"])
    tt = metrics.time_tests(trials_frame())
    assert tt["n_a"] == 3 and tt["n_b"] == 0 and np.isnan(tt["student_p"])


def test_classifier_agreement_counts_no_goal_as_agreement():
    a = metrics.classifier_agreement(trials_frame()).set_index("mode")
    assert a.loc["overt", "agree"] == 3  # x=x, y=y, none=none; x/none disagrees
    assert a.loc["overt", "path_only"] == 1
    assert a.loc["covert", "agree"] == 3 and a.loc["covert", "sensory_only"] == 1
    tab = metrics.outcome_crosstab(trials_frame(), "covert")
    assert tab.loc["failed", "correct"] == 1 and tab.loc["failed", "failed"] == 3 and tab.shape == (3, 3)


def test_room_exit_dwell_and_skip():
    assert metrics.room_exit_index([True, True, False, True]) == 2
    assert metrics.room_exit_index([False, True]) is None
    assert metrics.room_exit_index([True, True]) is None
    assert metrics.first_dwell([0, 1, 1, 0, 1, 1, 1], 3) == 4
    assert metrics.first_dwell([1, 1], 3) is None
    prog = np.array([10, 9.95, 9.9, 5.0, 4.95, 4.9, 4.85, 4.8, 4.7])
    assert distortions.find_skip(prog, skip_m=1.5, dwell=5) == 3
    assert distortions.find_skip(np.array([10, 5.0, 10, 10, 10, 10]), dwell=3) is None  # a one-step flicker
    assert np.allclose(metrics.path_length_to_end([0, 3, 3], [0, 0, 4]), [7, 4, 0])



def test_find_skip_is_its_definition_step_by_step():
    """Property: the vectorised search gives what the definition's loop over t gives, with
    unknown (NaN) and infinite progress mixed in."""
    def by_definition(p, skip_m, dwell):
        for t in range(1, len(p) - dwell + 1):
            ahead = p[t:t + dwell]
            if np.isfinite(p[t - 1]) and np.all(np.isfinite(ahead)) and np.all(p[t - 1] - ahead > skip_m):
                return t
        return None

    rng = np.random.default_rng(5)
    for _ in range(3000):
        n = int(rng.integers(0, 25))
        p = np.round(rng.uniform(0, 8, n))
        p[rng.random(n) < 0.1] = np.nan
        p[rng.random(n) < 0.03] = np.inf
        skip_m, dwell = float(rng.choice([0.5, 1.5, 3.0])), int(rng.integers(0, 6))
        assert distortions.find_skip(p, skip_m, dwell) == by_definition(p, skip_m, dwell)


def test_best_membership_by_hand():
    q = np.zeros((3, 20))
    q[1] += 1.0
    q[2] += 5.0
    p = np.zeros((2, 20))
    p[0] += 0.8  # 0.2 from q[1] -> 1 - 0.2/1.6
    p[1, 0] = 10.0  # far from all
    best, arg = metrics.best_membership(p, q, width=1.6)
    assert arg[0] == 1 and best[0] == pytest.approx(1 - 0.2 / 1.6)
    assert best[1] == 0.0
    assert metrics.best_membership(p, np.zeros((0, 20)))[1].tolist() == [-1, -1]


def test_room_error_tests_match_scipy():
    rows = []
    for tid, (din, dout) in enumerate([(0.5, 0.2), (0.6, 0.25), (0.4, 0.3)]):
        rows += [{"mode": "covert", "trial_id": tid, "in_room": True, "delta": din + k * 0.01} for k in range(3)]
        rows += [{"mode": "covert", "trial_id": tid, "in_room": False, "delta": dout + k * 0.01} for k in range(4)]
    df = pd.DataFrame(rows)
    t = metrics.room_error_tests(df).iloc[0]
    per = df.groupby(["trial_id", "in_room"])["delta"].mean().unstack()
    assert t["paired_p"] == pytest.approx(stats.ttest_rel(per[True], per[False]).pvalue)
    w = stats.ttest_ind(df[df.in_room].delta, df[~df.in_room].delta, equal_var=False)
    assert t["welch_p"] == pytest.approx(w.pvalue) and t["runs_paired"] == 3


def _key_numbers(con):
    r = results.compute(con)
    return (r.rates_mode.round(12).to_dict(), r.rates_condition.round(12).to_dict(), r.time_test,
            r.agreement.to_dict(), r.abbreviation["runs"].to_dict() if r.abbreviation.get("available") else None)


def test_same_answers_twice_and_from_a_copy(quick_log, tmp_path):
    con = open_log(quick_log, read_only=True)
    try:
        assert install_views(con) == "temp"
        a, b = _key_numbers(con), _key_numbers(con)
        n = con.execute("SELECT count(*) FROM trials").fetchall()[0][0]
        overall = con.execute("SELECT mode, correct FROM goal_rates_overall").fetchall()
    finally:
        con.close()
    assert n > 0 and dict(overall)["overt"] == pytest.approx(a[0]["correct"][0])
    copy = tmp_path / "copy.duckdb"
    shutil.copy(quick_log, copy)
    con = open_log(copy, read_only=True)
    try:
        c = _key_numbers(con)
    finally:
        con.close()
    assert repr(a) == repr(b) == repr(c)


def test_views_persist_in_a_writable_log(quick_log, tmp_path):
    copy = tmp_path / "w.duckdb"
    shutil.copy(quick_log, copy)
    con = duckdb.connect(str(copy))
    try:
        assert install_views(con) == "persistent"
    finally:
        con.close()
    con = duckdb.connect(str(copy), read_only=True)
    try:
        names = {r[0] for r in con.execute("SELECT view_name FROM duckdb_views() WHERE NOT temporary").fetchall()}
        assert {"goal_rates", "execution_times", "classifier_agreement"} <= names
        assert con.execute("SELECT sum(runs) FROM goal_rates").fetchall()[0][0] == \
            con.execute("SELECT count(*) FROM trials").fetchall()[0][0]
    finally:
        con.close()
