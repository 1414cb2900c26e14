"""The H1/H2 verdicts, the closest judgement, the place-track diagnostics and report
formatting, on hand-made tables."""

from __future__ import annotations

import numpy as np
import pytest
import pandas as pd

from analysis import distortions, metrics, paper
from analysis.results import p_text
from analysis.verdicts import closest_split, h1_verdict, h2_verdict

NINE = [f"c{i}" for i in range(9)]


def conds(correct, n=20, names=NINE):
    return pd.DataFrame({"condition": names, "n": n, "correct": correct})


def test_h1_needs_every_condition_at_our_threshold():
    # one run of 20 reaching the goal is not a reenacted condition (issue 17, item 2)
    v, why = h1_verdict(conds([0.05] + [0.8] * 8))
    assert v == "does not hold in 1 of 9 conditions" and "below the threshold: c0" in why and "our threshold" in why
    v, why = h1_verdict(conds([0.5] + [0.8] * 8))
    assert v == "holds: all 9 conditions reenacted" and "weakest is c0 with 50 % of 20 runs" in why
    v, why = h1_verdict(conds([0.0, 0.0] + [1.0] * 7))
    assert v == "does not hold in 2 of 9 conditions" and why.endswith("below the threshold: c0, c1")
    v, _ = h1_verdict(conds([0.5] * 3, names=NINE[:3]))
    assert v == "holds in the 3 conditions run (the paper has 9)"
    assert h1_verdict(conds([0.5] * 9, n=0))[0] == "not testable"


def t(p_student, p_welch, n=50):
    return {"student_p": p_student, "welch_p": p_welch, "mean_a": 20.0, "mean_b": 15.0, "n_a": n, "n_b": n}


def test_h2_by_the_papers_test_and_level():
    assert h2_verdict(t(1e-4, 2e-3))[0] == f"rejected, as in the paper (p < {paper.TIME_TEST_P_BELOW} by both tests)"
    assert h2_verdict(t(1e-4, 0.01))[0].startswith("undecided")  # Welch not below the paper's level
    assert h2_verdict(t(0.3, 0.06))[0] == "not rejected (unlike the paper): no difference at the 5 % level"
    v, why = h2_verdict(t(np.nan, np.nan))
    assert v == "not testable"
    assert "overt 20.0 s (n = 50), covert 15.0 s (n = 50), covert shorter" in h2_verdict(t(0.3, 0.3))[1]


def test_closest_split_is_the_smallest_total_difference():
    ref = {"correct": 0.75, "wrong_goal": 0.07, "failed": 0.18}
    splits = {"path": {"correct": 0.10, "wrong_goal": 0.07, "failed": 0.83},
              "place": {"correct": 0.66, "wrong_goal": 0.03, "failed": 0.31},
              "sensory": {"correct": np.nan, "wrong_goal": 0.1, "failed": 0.2}}
    best, dist = closest_split(splits, ref)
    assert best == "place" and set(dist) == {"path", "place"}
    np.testing.assert_allclose(dist["place"], 0.09 + 0.04 + 0.13)
    np.testing.assert_allclose(dist["path"], 0.65 + 0.0 + 0.65)
    assert metrics.distance_to(ref, ref) == 0.0


def test_place_jumps_directions():
    # remaining route: 10, 9.98, then a forward skip to 6, a back-jump to 9, a lateral jump
    # (remaining unchanged), an off-route place, and a NaN place
    x = np.array([0.0, 0.02, 4.0, 1.0, 1.0, 5.0, np.nan])
    y = np.array([0.0, 0.00, 0.0, 0.0, 3.0, 3.0, np.nan])
    rem = np.array([10.0, 9.98, 6.0, 9.0, 9.0, np.nan, np.nan])
    j = distortions.place_jumps(x, y, rem, jump_m=0.5)
    np.testing.assert_array_equal(j, [np.nan, np.nan, 1.0, -1.0, 0.0, 0.0, np.nan])


def test_place_gap_compares_each_place_with_the_next_pose_and_part_ways():
    x, y = np.arange(5.0), np.zeros(5)
    px, py = np.arange(5.0) + 1.0, np.array([0.0, 0.0, 2.0, 2.0, 2.0])
    np.testing.assert_allclose(distortions.place_gap(x, y, px, py), [0.0, 0.0, 2.0, 2.0, np.nan])
    assert distortions.part_ways_index([0.0, 0.0, 2.0, 2.0, np.nan], threshold=1.0, dwell=2) == 2
    assert distortions.part_ways_index([0.0, 2.0, 0.0, 2.0], threshold=1.0, dwell=2) is None


def test_p_values_below_the_double_range_print_as_a_bound():
    assert p_text(0.0) == "< 1e-300" and p_text(1e-320) == "< 1e-300"
    assert p_text(3.2e-12) == "3.2e-12" and p_text(0.012) == "0.012" and p_text(np.nan) == "n/a"


def test_time_tests_use_each_judgements_outcome_and_time():
    tr = pd.DataFrame({"mode": ["overt"] * 3 + ["covert"] * 3,
                       "outcome": ["correct", "correct", "failed", "failed", "correct", "failed"],
                       "goal_time_s": [10.0, 12.0, np.nan, np.nan, 30.0, np.nan],
                       "place_outcome": [None] * 3 + ["correct", "wrong_goal", "failed"],
                       "place_time_s": [np.nan] * 3 + [20.0, 22.0, np.nan],
                       "sensory_outcome": ["correct"] * 6, "sensory_time_s": [1.0] * 6})
    r = metrics.time_tests(tr, judgement="place")
    assert (r["n_a"], r["n_b"], r["mean_a"], r["mean_b"]) == (2, 2, 11.0, 21.0)
    assert metrics.time_tests(tr, ("correct",), judgement="place")["n_b"] == 1
    assert metrics.time_tests(tr, judgement="path")["n_b"] == 1


def test_run_time_line_names_each_part_once():
    from psl_repro.report import run_time_parts

    run = {"run_seconds": 100.0, "trials_seconds": 80.0, "trial_wall_seconds": 150.0, "n_trials": 4, "trial_steps": 9}
    parts = run_time_parts(run, {"analysis": 2.0, "figures": 3.0})
    assert parts == ["whole run: 100.0 s", "trials (wall clock): 80.0 s", "4 trials, 9 steps, 150.0 s of worker time",
                     "analysis: 2.0 s", "figures: 3.0 s"]
    assert run_time_parts(run, {"analysis": None})[-1].startswith("4 trials")


# ------------------------------------------------------------------ the claims table's rules (issue 17)
from analysis import verdicts as V  # noqa: E402

REF = {"correct": 0.65, "wrong_goal": 0.29, "failed": 0.06}


def test_share_rule_needs_the_whole_interval_within_the_margin():
    assert V.share_rule(-0.07, -0.09, -0.01)[0] == V.REPRODUCES  # within ±10 points
    v, why = V.share_rule(-0.07, -0.17, 0.04)  # seed 0 overt correct: the interval reaches past −10
    assert v == V.NOT_SHOWN and "reaches past ±10" in why
    assert V.share_rule(-0.69, -0.76, -0.62)[0] == V.DOES_NOT  # covert by the path: wholly beyond
    assert V.share_rule(0.16, 0.11, 0.21)[0] == V.DOES_NOT  # beyond on the upper side too
    assert V.share_rule(-0.07, -0.17, 0.04, margin=0.20)[0] == V.REPRODUCES  # the margin is a parameter
    assert V.share_rule(-0.07, -0.09, -0.01, margin=0.05)[0] == V.NOT_SHOWN
    assert V.share_rule(np.nan, np.nan, np.nan)[0] == V.NOT_MEASURABLE


def test_split_rule_needs_every_share():
    ok = {"correct": (0.02, -0.05, 0.08), "wrong_goal": (0.0, -0.06, 0.06), "failed": (0.01, -0.03, 0.05)}
    assert V.split_rule(ok)[0] == V.REPRODUCES
    assert V.split_rule({**ok, "failed": (0.09, 0.04, 0.15)})[0] == V.NOT_SHOWN
    v, why = V.split_rule({**ok, "correct": (-0.69, -0.76, -0.62)})
    assert v == V.DOES_NOT and "correct: ours − paper -69 points" in why
    assert V.split_rule({**ok, "failed": (np.nan, np.nan, np.nan)})[0] == V.NOT_MEASURABLE
    assert V.split_rule({})[0] == V.NOT_MEASURABLE


def test_share_difference_takes_the_papers_runs_as_a_second_sample():
    rng = np.random.default_rng(1)
    hits = np.r_[np.ones(117), np.zeros(63)]  # 65 % of 180, the paper's own overt correct
    d, lo, hi = metrics.share_difference(hits, np.ones(180), 0.65, 180, rng)
    assert d == pytest.approx(0.0)
    # two samples of 180: the interval of the difference is about sqrt(2) × 1.96 × sqrt(.65 · .35 / 180) ≈ ±0.098
    assert -0.12 < lo < -0.08 and 0.08 < hi < 0.12
    # the same share from 10 000 runs: only the paper's sampling error is left (≈ ±0.07)
    big = np.r_[np.ones(6500), np.zeros(3500)]
    _, lo2, hi2 = metrics.share_difference(big, np.ones(len(big)), 0.65, 180, np.random.default_rng(1))
    assert -0.085 < lo2 < -0.055 and 0.055 < hi2 < 0.085
    # clusters (seeds): resampled whole, so two identical seeds give no seed-to-seed spread on our side
    d3, lo3, hi3 = metrics.share_difference([117, 117], [180, 180], 0.65, 180, np.random.default_rng(1))
    assert d3 == pytest.approx(0.0) and -0.09 < lo3 < -0.05


def test_directional_rule_sign_and_interval():
    assert V.directional_rule(-7.8, -13.6, -1.1, -1)[0] == V.REPRODUCES
    v, why = V.directional_rule(-4.1, -6.5, -2.7, +1)  # storage → TV at seed 0: covert shorter, not longer
    assert v == V.DOES_NOT and "other way" in why
    assert V.directional_rule(0.25, 0.0, 0.55, +1)[0] == V.NOT_SHOWN  # reaches 0
    assert V.directional_rule(-3.3, -5.1, -1.4, 0)[0] == V.REPRODUCES  # two-tailed: either side
    assert V.directional_rule(3.3, 1.4, 5.1, 0)[0] == V.REPRODUCES
    assert V.directional_rule(0.1, -0.9, 0.4, 0)[0] == V.NOT_SHOWN
    v, why = V.directional_rule(13.5, 10.0, 16.0, +1, extra=(False, "the ratio 1.5 falls short of 2"))
    assert v == V.PARTLY and "falls short" in why
    assert V.directional_rule(13.5, 10.0, 16.0, +1, extra=(True, "the ratio 4.4 reaches 2"))[0] == V.REPRODUCES
    assert V.directional_rule(np.nan, np.nan, np.nan, +1)[0] == V.NOT_MEASURABLE


def test_null_rule_is_equivalence_not_absence_of_evidence():
    assert V.null_rule(0.05, -0.2, 0.3, -0.25, 0.35)[0] == V.REPRODUCES  # the 90 % interval inside ±0.5 sd
    # issue 30 item 2: p = 0.052 but the interval [0.003, 0.12] is no evidence of no difference
    v, why = V.null_rule(0.45, -0.01, 0.9, -0.05, 0.95)
    assert v == V.NOT_SHOWN and "neither" in why
    v, why = V.null_rule(1.0, 0.64, 1.4, 0.55, 1.5)  # seed 0, overt δ in the room
    assert v == V.DOES_NOT and "excludes 0" in why
    # a significant but tiny difference is still equivalent
    assert V.null_rule(0.1, 0.05, 0.15, 0.04, 0.16)[0] == V.REPRODUCES
    assert V.null_rule(np.nan, 0, 0, 0, 0)[0] == V.NOT_MEASURABLE


def test_tost_by_hand_and_against_scipy():
    from scipy import stats

    rng = np.random.default_rng(3)
    a, b = rng.normal(0, 1, 400), rng.normal(0.02, 1, 400)
    t = metrics.tost(a, b, margin_sd=0.5)
    assert t["p_tost"] < 0.05 and -0.5 * t["sd"] < t["eq_lo"] < t["eq_hi"] < 0.5 * t["sd"]
    assert t["p_diff"] == pytest.approx(stats.ttest_ind(a, b, equal_var=False).pvalue)
    m = 0.5 * t["sd"]
    p_lower = stats.ttest_ind(a + m, b, equal_var=False, alternative="greater").pvalue
    assert t["p_tost"] >= p_lower
    far = metrics.tost(a + 1.0, b, margin_sd=0.5)
    assert far["p_tost"] > 0.5 and far["p_diff"] < 1e-6
    few = metrics.tost(a[:5], b[:5], margin_sd=0.5)  # five runs cannot show equivalence
    assert few["p_tost"] > 0.05
    paired = metrics.tost(np.array([0.1, -0.1, 0.05, -0.05, 0.0] * 20), None)
    assert paired["p_tost"] < 0.05 and paired["d"] == pytest.approx(0.0)
    assert np.isnan(metrics.tost([1.0], [2.0, 3.0])["p_tost"])


def test_pattern_rule_over_seeds():
    assert V.pattern_rule(1.0, 1.0, 1.0, 10)[0] == V.REPRODUCES
    assert V.pattern_rule(0.0, 0.0, 0.0, 10)[0] == V.DOES_NOT
    assert V.pattern_rule(0.5, 0.2, 0.8, 10)[0] == V.NOT_SHOWN
    assert V.pattern_rule(1.0, np.nan, np.nan, 1)[0] == V.NOT_MEASURABLE


def test_threshold_and_all_passed_rules():
    assert V.threshold_rule({"a": 0.9, "b": 0.5}, 0.5)[0] == V.REPRODUCES
    v, why = V.threshold_rule({"a": 0.9, "b": 0.05}, 0.5)
    assert v == V.PARTLY and "below: b" in why and "our threshold" in why
    assert V.threshold_rule({"a": 0.1, "b": 0.05}, 0.5)[0] == V.DOES_NOT
    assert V.threshold_rule({}, 0.5)[0] == V.NOT_MEASURABLE
    assert V.all_passed_rule({"ToKitchen": True, "ToTV": True})[0] == V.REPRODUCES
    v, why = V.all_passed_rule({"ToKitchen": True, "GoOut": False})  # seed 0: GoOut 7 of 10
    assert v == V.PARTLY and "GoOut" in why
    assert V.all_passed_rule({"GoOut": False})[0] == V.DOES_NOT
    assert V.all_passed_rule({})[0] == V.NOT_MEASURABLE


def test_top_differences_every_and_all_of():
    exp = {"storage-tv": +1, "bed-elevator": -1}
    assert V.top_differences_rule({"storage-tv": 12.0, "bed-elevator": -11.0, "x": 2.0}, exp)[0] == V.REPRODUCES
    assert V.top_differences_rule({"storage-tv": 12.0, "bed-elevator": 1.0, "x": 5.0}, exp)[0] == V.PARTLY
    assert V.top_differences_rule({"storage-tv": -12.0, "bed-elevator": 1.0, "x": 5.0}, exp)[0] == V.DOES_NOT
    assert V.top_differences_rule({"x": 1.0}, exp)[0] == V.NOT_MEASURABLE
    assert V.every([V.REPRODUCES, V.REPRODUCES]) == V.REPRODUCES
    assert V.every([V.REPRODUCES, V.NOT_SHOWN]) == V.NOT_SHOWN
    assert V.every([V.REPRODUCES, V.DOES_NOT]) == V.DOES_NOT
    assert V.all_of(V.REPRODUCES, V.REPRODUCES) == V.REPRODUCES
    assert V.all_of(V.REPRODUCES, V.DOES_NOT) == V.PARTLY
    assert V.all_of(V.NOT_SHOWN, V.DOES_NOT) == V.NOT_SHOWN
    assert V.all_of(V.DOES_NOT, V.DOES_NOT) == V.DOES_NOT


def test_holm_and_cluster_mean():
    adj = metrics.holm([0.01, 0.04, 0.03, np.nan])
    assert adj[0] == pytest.approx(0.03) and adj[2] == pytest.approx(0.06) and adj[1] == pytest.approx(0.06)
    assert np.isnan(adj[3])
    # issue 30 item 6: p = 0.0037 of 18 levels does not pass at Holm
    assert metrics.holm([0.0037] + [0.5] * 17)[0] > 0.05
    e, lo, hi = metrics.cluster_mean_ci([1.0, 2.0, 3.0], np.random.default_rng(0))
    assert e == 2.0 and 1.0 <= lo < 2.0 < hi <= 3.0
    assert np.isnan(metrics.cluster_mean_ci([1.0], np.random.default_rng(0))[1])


def test_window_and_room_means_by_hand():
    st = pd.DataFrame({"trial_id": [1] * 4 + [2] * 4, "mode": ["overt"] * 4 + ["covert"] * 4,
                       "t": [0.0, 1.0, 3.9, 5.0] * 2, "delta": [9.0, 0.2, 0.4, 9.0, 9.0, 0.1, 0.3, 0.5],
                       "in_room": [True, True, False, False] * 2})
    w = distortions.window_means(st, {"overt": 4.0, "covert": 7.5}).set_index("trial_id")
    assert w.loc[1, "mean"] == pytest.approx(0.3) and w.loc[2, "mean"] == pytest.approx(0.3)  # t = 0 excluded
    m = distortions.room_means(st, "delta").set_index("trial_id")
    assert m.loc[1, "in_room"] == pytest.approx(4.6) and m.loc[1, "elsewhere"] == pytest.approx(4.7)


def test_difference_ci_and_paired_test():
    d, lo, hi = metrics.difference_ci([10, 11, 12, 13], [1, 2, 3, 4], "median")
    assert d == pytest.approx(9.0) and lo > 0
    d, lo, hi = metrics.difference_ci([1, 5, 2, 6], [2, 4, 3, 5], "median")
    assert lo < 0 < hi
    assert np.isnan(metrics.difference_ci([1.0], [2.0, 3.0])[1])
    pt = metrics.paired_test([1, 2, 3], [0, 0, 1])
    assert pt["diff"] == pytest.approx(5 / 3) and pt["p"] < 0.05
    assert np.isnan(metrics.paired_test([1.0], [0.0])["p"])


def hand_trials(overt, covert, n_steps=(400, 400)):
    """Trials of one condition: ``overt``/``covert`` map outcome -> runs (covert judged by the place)."""
    rows, tid = [], 0
    for mode, split, steps in (("overt", overt, n_steps[0]), ("covert", covert, n_steps[1])):
        for o, k in split.items():
            for _ in range(k):
                tid += 1
                rows.append({"trial_id": tid, "mode": mode, "condition": "bed-tv", "outcome": o if mode == "overt" else "failed",
                             "place_outcome": o, "n_steps": steps + tid % 7,
                             "goal_time_s": 0.05 * (steps + tid % 7) if mode == "overt" and o != "failed" else np.nan,
                             "place_time_s": 0.05 * (steps + tid % 7) if mode == "covert" and o != "failed" else np.nan})
    return pd.DataFrame(rows)


def test_claims_follow_the_log_not_todays_numbers():
    from analysis import claims

    none = {"available": False, "note": "not in this log"}
    # the paper's own split over 400 runs a mode (judged covert by the place; the path fails them all)
    tr = hand_trials({"correct": 260, "wrong_goal": 116, "failed": 24}, {"correct": 300, "wrong_goal": 28, "failed": 72},
                     n_steps=(400, 600))
    c = {x.key: x for x in claims.compute(tr, none, none)}
    assert c["overt_split"].verdict == V.REPRODUCES and c["covert_split"].verdict == V.REPRODUCES
    assert c["covert_split_path"].verdict == V.DOES_NOT  # the paper's instrument first: it counts, the place does not
    assert c["covert_split_path"].counted and not c["covert_split"].counted and not c["h1"].counted
    assert c["h2_times"].verdict == V.REPRODUCES and "covert longer" in c["h2_times"].ours
    assert "durations" in c["h2_times"].ours  # the second, labelled line
    assert c["storage_exit"].verdict == V.NOT_MEASURABLE and "not in this log" in c["storage_exit"].rule
    assert c["covert_better"].verdict == V.REPRODUCES  # 75 % against 65 % of 400
    assert c["elevator_total"].verdict == V.NOT_MEASURABLE  # no bed-elevator runs in this log
    assert c["verification"].verdict == V.NOT_MEASURABLE  # no check in a hand-made log
    # the same claims fail on another log: failed 15 % overt, equal times, covert worse
    tr = hand_trials({"correct": 61, "wrong_goal": 24, "failed": 15}, {"correct": 50, "wrong_goal": 30, "failed": 20})
    c = {x.key: x for x in claims.compute(tr, none, none)}
    assert c["overt_split"].verdict == V.NOT_SHOWN and "failed" in c["overt_split"].rule
    assert c["covert_split"].verdict == V.DOES_NOT  # other goal 30 % against 7 %
    assert c["h2_times"].verdict == V.NOT_SHOWN
    assert c["covert_better"].verdict == V.NOT_SHOWN  # 50 against 61 of 100: lower, but the interval reaches 0
    assert c["h1"].verdict == V.REPRODUCES  # 50 % correct meets our threshold
    assert claims.compute(tr.iloc[0:0], none, none) == []


def test_seed_table_judges_with_the_seed_as_the_unit():
    from analysis import claims

    none = {"available": False, "note": "not in this log"}
    good = hand_trials({"correct": 130, "wrong_goal": 58, "failed": 12}, {"correct": 150, "wrong_goal": 14, "failed": 36},
                       n_steps=(400, 600))
    bad = hand_trials({"correct": 80, "wrong_goal": 60, "failed": 60}, {"correct": 150, "wrong_goal": 14, "failed": 36},
                      n_steps=(400, 600))
    per = {s: claims.compute(good, none, none) for s in range(4)}
    tab = claims.seed_table(per).set_index("key")
    assert list(tab.columns[3:7]) == ["seed 0", "seed 1", "seed 2", "seed 3"]
    assert tab.loc["overt_split", "seed-level verdict"] == V.REPRODUCES
    assert tab.loc["h2_times", "seed-level verdict"] == V.REPRODUCES
    assert tab.loc["verification", "seed-level verdict"] == V.NOT_MEASURABLE
    mixed = {0: per[0], 1: per[1], 2: claims.compute(bad, none, none), 3: claims.compute(bad, none, none)}
    t2 = claims.seed_table(mixed).set_index("key")
    assert t2.loc["overt_split", "seed 2"] == V.DOES_NOT and t2.loc["overt_split", "seed-level verdict"] != V.REPRODUCES
    one = claims.seed_table({0: per[0]}).set_index("key")
    assert one.loc["overt_split", "seed-level verdict"] == V.NOT_MEASURABLE  # one seed is no seed distribution
    n = claims.seed_tally(tab)
    assert sum(n.values()) == sum(c.counted for c in per[0])
