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


def test_split_reproduces_only_when_every_share_covers_the_paper():
    ok = {"correct": (0.6, 0.55, 0.7), "wrong_goal": (0.3, 0.2, 0.35), "failed": (0.08, 0.04, 0.12)}
    assert V.split_rule(ok, REF)[0] == V.REPRODUCES
    # seed 1 of issue 17: the correct share covers the paper's, failed (15 %) does not
    bad_failed = {**ok, "failed": (0.15, 0.11, 0.2)}
    v, why = V.split_rule(bad_failed, REF)
    assert v == V.PARTLY and "failed misses" in why
    none = {"correct": (0.1, 0.05, 0.15), "wrong_goal": (0.8, 0.75, 0.85), "failed": (0.1, 0.07, 0.14)}
    assert V.split_rule(none, REF)[0] == V.DOES_NOT
    assert V.split_rule({**ok, "failed": (0.1, np.nan, np.nan)}, REF)[0] == V.NOT_MEASURABLE


def test_threshold_rule_needs_every_condition():
    assert V.threshold_rule({"a": 0.9, "b": 0.5}, 0.5)[0] == V.REPRODUCES
    v, why = V.threshold_rule({"a": 0.9, "b": 0.05}, 0.5)  # one run of 20 is not enough
    assert v == V.PARTLY and "below: b" in why and "our threshold" in why
    assert V.threshold_rule({"a": 0.1, "b": 0.05}, 0.5)[0] == V.DOES_NOT
    assert V.threshold_rule({}, 0.5)[0] == V.NOT_MEASURABLE


def test_difference_counts_only_with_the_papers_sign():
    assert V.difference_rule(0.2, 1e-4, +1, 0.005)[0] == V.REPRODUCES
    # issue 17, item 4: p = 1.5e-5 with δ lower in the room does not agree with "larger in the room"
    v, why = V.difference_rule(-0.02, 1.5e-5, +1, 0.005)
    assert v == V.DOES_NOT and "other way" in why
    assert V.difference_rule(0.2, 0.01, +1, 0.005)[0] == V.PARTLY
    assert V.difference_rule(0.2, 0.3, +1, 0.005)[0] == V.DOES_NOT
    assert V.difference_rule(-3.0, 1e-3, 0, 0.005)[0] == V.REPRODUCES  # two-tailed, no direction claimed
    assert V.difference_rule(np.nan, np.nan, 0, 0.005)[0] == V.NOT_MEASURABLE


def test_no_difference_rule():
    assert V.no_difference_rule(0.01, 0.24)[0] == V.REPRODUCES
    v, why = V.no_difference_rule(0.22, 5.5e-8)
    assert v == V.DOES_NOT and "positive" in why
    assert V.no_difference_rule(np.nan, np.nan)[0] == V.NOT_MEASURABLE


def test_ordering_rule_needs_a_clear_interval_and_the_ratio():
    assert V.ordering_rule(13.5, 10.0, 16.0, +1, ratio=4.4, min_ratio=2.0)[0] == V.REPRODUCES
    v, why = V.ordering_rule(0.1, -0.3, 0.5, +1, ratio=1.03, min_ratio=2.0)  # seed 0: 3.0 s against 2.9 s
    assert v == V.PARTLY and "reaches 0" in why and "falls short" in why
    assert V.ordering_rule(-1.8, -4.0, 0.5, -1)[0] == V.PARTLY  # shorter, interval reaches 0
    assert V.ordering_rule(-11.0, -14.0, -8.0, -1)[0] == V.REPRODUCES
    assert V.ordering_rule(7.1, 3.0, 10.0, -1)[0] == V.DOES_NOT  # covert longer where the paper has shorter
    assert V.ordering_rule(np.nan, np.nan, np.nan, -1)[0] == V.NOT_MEASURABLE
    v, why = V.ordering_rule(-8.5, -13.8, -4.2, -1, n=(2, 12))  # seed 0: 2 correct overt bed → elevator runs
    assert v == V.NOT_MEASURABLE and "only 2 runs" in why
    assert V.ordering_rule(-8.5, -13.8, -4.2, -1, n=(5, 12))[0] == V.REPRODUCES


def test_paired_shares_need_the_values_and_the_order():
    ref = {"overt": 0.94, "covert": 0.82}
    good = {"overt": (0.93, 0.9, 0.96), "covert": (0.84, 0.78, 0.89)}
    assert V.paired_shares_rule(good, ref, "covert")[0] == V.REPRODUCES
    same = {"overt": (0.89, 0.85, 0.93), "covert": (0.89, 0.84, 0.93)}  # issue 17 item 12, seed 0
    assert V.paired_shares_rule(same, ref, "covert")[0] == V.DOES_NOT
    lowish = {"overt": (0.89, 0.85, 0.93), "covert": (0.84, 0.79, 0.89)}
    assert V.paired_shares_rule(lowish, ref, "covert")[0] == V.PARTLY


def test_better_and_specific_rules():
    assert V.better_rule((150, 180), (110, 180))[0] == V.REPRODUCES
    assert V.better_rule((120, 180), (117, 180))[0] == V.PARTLY
    assert V.better_rule((100, 180), (117, 180))[0] == V.DOES_NOT
    assert V.better_rule((1, 0), (1, 1))[0] == V.NOT_MEASURABLE
    assert V.specific_rule((20, 20), (1, 20))[0] == V.REPRODUCES
    v, why, _ = V.specific_rule((20, 20), (11, 20))  # issue 17 item 6: the detector fires on overt runs too
    assert v == V.PARTLY and "not specific" in why
    assert V.specific_rule((10, 20), (16, 20))[0] == V.DOES_NOT


def test_top_differences_and_all_of():
    exp = {"storage-tv": +1, "bed-elevator": -1}
    assert V.top_differences_rule({"storage-tv": 12.0, "bed-elevator": -11.0, "x": 2.0}, exp)[0] == V.REPRODUCES
    assert V.top_differences_rule({"storage-tv": 12.0, "bed-elevator": 1.0, "x": 5.0}, exp)[0] == V.PARTLY
    assert V.top_differences_rule({"storage-tv": -12.0, "bed-elevator": 1.0, "x": 5.0}, exp)[0] == V.DOES_NOT
    assert V.top_differences_rule({"x": 1.0}, exp)[0] == V.NOT_MEASURABLE
    assert V.all_of(V.REPRODUCES, V.REPRODUCES) == V.REPRODUCES
    assert V.all_of(V.REPRODUCES, V.DOES_NOT) == V.PARTLY
    assert V.all_of(V.DOES_NOT, V.DOES_NOT) == V.DOES_NOT
    assert V.all_of(V.REPRODUCES, V.NOT_MEASURABLE) == V.PARTLY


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
    tr = hand_trials({"correct": 65, "wrong_goal": 29, "failed": 6}, {"correct": 75, "wrong_goal": 7, "failed": 18},
                     n_steps=(400, 600))
    c = {x.key: x for x in claims.compute(tr, none, none)}
    assert c["overt_split"].verdict == V.REPRODUCES and c["covert_split"].verdict == V.REPRODUCES
    assert c["h2_times"].verdict == V.REPRODUCES and "covert longer" in c["h2_times"].ours
    assert c["storage_exit"].verdict == V.NOT_MEASURABLE and "not in this log" in c["storage_exit"].rule
    assert c["covert_better"].verdict == V.PARTLY  # 75 against 65 of 100: higher, Fisher p > 0.05
    assert c["elevator_total"].verdict == V.NOT_MEASURABLE  # no bed-elevator runs in this log
    # the same claims fail on another log: failed 15 % overt, equal durations, covert worse
    tr = hand_trials({"correct": 61, "wrong_goal": 24, "failed": 15}, {"correct": 50, "wrong_goal": 30, "failed": 20})
    c = {x.key: x for x in claims.compute(tr, none, none)}
    assert c["overt_split"].verdict == V.PARTLY and "failed" in c["overt_split"].rule
    assert c["h2_times"].verdict == V.DOES_NOT
    assert c["covert_better"].verdict == V.DOES_NOT
    assert c["h1"].verdict == V.REPRODUCES  # 50 % correct meets our threshold
    assert claims.compute(tr.iloc[0:0], none, none) == []
