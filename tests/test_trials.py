"""Conditions, seeding, goal detection, the sensory classifier, the fallback and covert replay."""

from __future__ import annotations

import numpy as np
import pytest

from psl_repro.errors import UsageError
from psl_repro.trials.conditions import MODES, Profile, conditions, get_condition, trial_list, trial_seed
from psl_repro.trials.goals import GoalWatch, SensoryClassifier, first_goal, goal_prototypes, outcome
from psl_repro.trials.fallback import Fallback, avoid_command
from psl_repro.trials.runner import TrialSettings, run_trial
from psl_repro.world.floorplan import load_map
from psl_repro.world.kinematics import Unicycle

GOALS = {"kitchen": (0.0, 0.0, 0.7), "tv": (5.0, 0.0, 0.7)}


def test_nine_conditions_with_contexts_from_goals():
    plan = load_map()
    conds = conditions(plan)
    assert len(conds) == 9 and len({c.name for c in conds}) == 9
    by_name = {c.name: c for c in conds}
    assert by_name["bed-kitchen"].context == "ToKitchen"
    assert by_name["storage-tv"].context == "ToTV"
    assert by_name["bathroom-elevator"].context == "GoOut"
    with pytest.raises(UsageError, match="unknown condition 'bedd-kitchen'"):
        get_condition(plan, "bedd-kitchen")


def test_trial_seeds_depend_on_identity_not_order():
    plan = load_map()
    one = trial_list(plan, Profile("x", 1, repetitions=1), run_seed=5)
    three = trial_list(plan, Profile("x", 1, repetitions=3), run_seed=5)
    assert [s.trial_id for s in three] == list(range(2 * 9 * 3))
    seeds3 = {(s.condition.name, s.mode, s.repetition): s.seed for s in three}
    for s in one:  # the same trial gets the same seed in a longer list
        assert seeds3[(s.condition.name, s.mode, s.repetition)] == s.seed
    assert len(set(seeds3.values())) == len(seeds3)
    assert trial_seed(5, "bed-tv", "overt", 0) != trial_seed(6, "bed-tv", "overt", 0)
    assert trial_seed(5, "bed-tv", "overt", 0) != trial_seed(5, "bed-tv", "covert", 0)
    assert all(0 <= s < 2**63 for s in seeds3.values())
    assert set(MODES) == {s.mode for s in three}


def test_first_goal_on_synthetic_paths():
    x = np.linspace(-3, 6, 10)  # passes kitchen (x = 0 at step 3) then tv
    y = np.zeros(10)
    assert first_goal(x, y, GOALS) == ("kitchen", 3)
    assert first_goal(x[::-1], y, GOALS) == ("tv", 1)
    assert first_goal(x, y + 2.0, GOALS) == (None, None)
    # the rim counts as inside
    assert first_goal(np.array([0.7]), np.array([0.0]), GOALS) == ("kitchen", 0)


def test_goal_watch_ends_forty_steps_after_the_first_goal():
    w = GoalWatch(GOALS)
    path = [(-3.0 + 0.25 * t, 0.0) for t in range(200)]
    ended = [t for t, (x, y) in enumerate(path) if w.update(t, x, y)]
    # x reaches -0.7 at t = 9.2 -> first inside at t = 10; the trial ends at 10 + 40
    assert w.goal == "kitchen" and w.step == 10
    assert ended[0] == 50
    assert outcome("kitchen", w.goal) == "correct"
    assert outcome("tv", w.goal) == "wrong_goal"
    assert outcome("tv", None) == "failed"


def test_sensory_classifier_rules():
    P = {"kitchen": np.full((3, 20), 2.0), "tv": np.full((2, 20), 8.0)}
    clf = SensoryClassifier(P, width=1.6, threshold=0.8, dwell=5)
    far = np.full(20, 12.0)
    near_k = np.full(20, 2.2)  # membership 1 - 0.2/1.6 = 0.875 >= 0.8
    weak_k = np.full(20, 2.5)  # 1 - 0.5/1.6 = 0.69 < 0.8
    tv = np.full(20, 8.1)
    r = clf.resemblance(np.array([near_k, weak_k]))
    np.testing.assert_allclose(r["kitchen"], [0.875, 1 - 0.5 / 1.6])
    assert r["tv"].max() == 0.0
    four = np.array([far] * 3 + [near_k] * 4 + [far] * 3)
    assert clf.classify(four) == (None, None)  # too short a dwell
    five = np.array([far] * 3 + [near_k] * 5 + [far] * 3)
    assert clf.classify(five) == ("kitchen", 3)
    both = np.array([tv] * 6 + [far] + [near_k] * 6)
    assert clf.classify(both) == ("tv", 0)
    broken = np.array([near_k] * 3 + [weak_k] + [near_k] * 3)
    assert clf.classify(broken) == (None, None)


def test_goal_prototypes_are_percepts_inside_goal_circles():
    x = np.array([0.0, 0.5, 3.0, 5.0])
    y = np.zeros(4)
    laser = np.arange(4)[:, None] * np.ones((4, 20))
    P = goal_prototypes(x, y, laser, GOALS)
    np.testing.assert_array_equal(P["kitchen"][:, 0], [0, 1])
    np.testing.assert_array_equal(P["tv"][:, 0], [3])


def test_avoid_goes_straight_on_and_turns_only_from_near_obstacles():
    open_ahead = np.full(20, 6.0)
    assert avoid_command(open_ahead, 0.85) == (0.85, 0.0)  # the last speed, no seeking of openings
    assert avoid_command(open_ahead, None) == (0.5, 0.0)
    one_side_open = np.full(20, 6.0)
    one_side_open[3:8] = 1.0  # right side closer than the left but not near: still straight on
    assert avoid_command(one_side_open, 0.6)[1] == 0.0
    blocked = np.full(20, 6.0)
    blocked[8:12] = 0.5
    blocked[3:8] = 1.0  # the right side is closer: turn left on the spot
    u_lin, u_ang = avoid_command(blocked, 0.8)
    assert u_lin <= 0.1 and u_ang > 0
    wall_left = np.full(20, 6.0)
    wall_left[12:17] = 0.5
    assert avoid_command(wall_left, 0.6)[1] < 0


def test_fallback_keeps_the_last_command_for_half_a_second_then_avoids():
    fb = Fallback(hold_steps=10, search=False)
    open_ahead = np.full(20, 6.0)
    assert fb.command(open_ahead) == (0.5, 0.0)  # nothing predicted yet
    fb.predicted(0.7, -0.4)
    held = [fb.command(open_ahead) for _ in range(10)]
    assert held == [(0.7, -0.4)] * 10
    assert fb.command(open_ahead) == (0.7, 0.0)  # step 11: straight on at the last speed
    fb.predicted(0.6, 0.2)  # a prediction resets the hold
    assert fb.command(open_ahead) == (0.6, 0.2)
    blocked = np.full(20, 6.0)
    blocked[8:12] = 0.5
    assert fb.command(blocked)[0] <= 0.1  # never holds into an obstacle ahead


def test_fallback_search_turns_the_way_of_the_last_turn_then_the_other_way_then_drives_on():
    from psl_repro.trials.fallback import DRIVE_STEPS, SEARCH_CREEP, SEARCH_RATE, SWEEP_STEPS

    fb = Fallback(hold_steps=2)
    for u_ang in (-0.1, -0.3, -0.4):  # turning right when the match is lost
        fb.predicted(0.8, u_ang)
    open_ahead = np.full(20, 6.0)
    cmds = [fb.command(open_ahead) for _ in range(2 + 4 * SWEEP_STEPS + DRIVE_STEPS + 1)]
    assert cmds[:2] == [(0.8, -0.4)] * 2  # the hold
    search = cmds[2:2 + 4 * SWEEP_STEPS]
    angles = np.cumsum([w * 0.05 for _, w in search])
    assert all(v == SEARCH_CREEP for v, _ in search)
    assert angles[SWEEP_STEPS - 1] == pytest.approx(-SWEEP_STEPS * SEARCH_RATE * 0.05)  # first to the right
    assert angles.max() == pytest.approx(SWEEP_STEPS * SEARCH_RATE * 0.05)  # then as far to the left
    assert angles[-1] == pytest.approx(0.0)  # and back to the heading it was lost at
    assert SWEEP_STEPS * SEARCH_RATE * 0.05 == pytest.approx(0.8, abs=0.05)  # about 45 degrees each way
    drive = cmds[2 + 4 * SWEEP_STEPS:2 + 4 * SWEEP_STEPS + DRIVE_STEPS]
    assert drive == [(0.8, 0.0)] * DRIVE_STEPS  # straight on at the last speed
    assert cmds[-1] == (SEARCH_CREEP, -SEARCH_RATE)  # then it looks again
    blocked = np.full(20, 6.0)
    blocked[8:12] = 0.5
    fb.predicted(0.8, 0.3)
    fb.command(blocked)  # no hold into an obstacle
    lost = [fb.command(blocked) for _ in range(3)]
    assert all(v == 0.0 for v, _ in lost[1:])  # turns on the spot, no creep, when blocked


def test_settings_validation():
    with pytest.raises(ValueError, match="overt_history"):
        TrialSettings(overt_history="laser")
    with pytest.raises(ValueError, match="max_steps"):
        TrialSettings(max_steps=0)
    with pytest.raises(ValueError, match="fallback: unknown value 'wander'"):
        TrialSettings(fallback="wander")
    with pytest.raises(ValueError, match="overt_first_event: unknown value 'zero'"):
        TrialSettings(overt_first_event="zero")


# ---------------------------------------------------------------- with the quick run's model
@pytest.fixture(scope="module")
def ctx(quick_log):
    from psl_repro.single import context_from_log

    return context_from_log(quick_log, TrialSettings(max_steps=300))


def test_covert_path_is_dead_reckoned_from_the_true_start(ctx):
    from psl_repro.trials.conditions import TrialSpec

    cond = get_condition(ctx.plan, "bed-tv")
    r = run_trial(TrialSpec(0, cond, "covert", 0, seed=123), ctx)
    ev, row = r.events, r.row
    assert (ev["x"][0], ev["y"][0], ev["theta"][0]) == (row["start_x"], row["start_y"], row["start_theta"])
    u = Unicycle(row["start_x"], row["start_y"], row["start_theta"])
    n = len(ev["x"])
    poses = [u.pose] + [u.step(a, b) for a, b in zip(ev["u_lin"][: n - 1], ev["u_ang"][: n - 1])]
    np.testing.assert_allclose(np.array(poses), np.column_stack([ev["x"], ev["y"], ev["theta"]]), atol=1e-12)
    assert not ev["fallback"].any()  # covert mode never drives the fallback
    # generated percepts: every step after the first is the laser part of a hypothesis target
    hid = ev["hypothesis_id"]
    for t in range(1, min(n, 50)):
        target = ctx.psl.hypothesis(int(hid[t - 1]))["target"]
        np.testing.assert_allclose(ev["laser"][t], target[2:], rtol=1e-6)


def test_overt_trial_starts_at_jittered_start_and_logs_consistently(ctx):
    from psl_repro.trials.conditions import TrialSpec

    cond = get_condition(ctx.plan, "storage-kitchen")
    r = run_trial(TrialSpec(0, cond, "overt", 0, seed=7), ctx)
    ev, row = r.events, r.row
    x0, y0, th0 = ctx.plan.area_pose("storage")
    assert abs(row["start_x"] - x0) <= 0.15 and abs(row["start_y"] - y0) <= 0.15
    assert abs(row["start_theta"] - th0) <= np.radians(10) + 1e-12
    n = row["n_steps"]
    assert len(ev["step"]) == n and list(ev["step"]) == list(range(n))
    fb = ev["fallback"]
    assert np.all(np.ma.getmaskarray(ev["hypothesis_id"]) == fb)  # NULL hypothesis exactly when falling back
    assert row["fallback_steps"] == int(fb.sum())
    # context signals: one row per step and context, gamma sums to 1 at every step
    C = len(ctx.psl.contexts)
    assert len(r.signals["step"]) == n * C
    np.testing.assert_allclose(r.signals["gamma"].reshape(n, C).sum(axis=1), 1.0)
    assert np.isnan(r.signals["delta"][:C]).all() and not np.isnan(r.signals["delta"][C:]).any()
    # the same seed gives the same trial
    again = run_trial(TrialSpec(0, cond, "overt", 0, seed=7), ctx)
    for k, v in ev.items():
        np.testing.assert_array_equal(np.ma.getdata(again.events[k]), np.ma.getdata(v))


def test_covert_imagined_place_is_the_source_demonstration_pose(ctx, quick_log):
    from psl_repro import eventlog
    from psl_repro.demos.record import load_demos
    from psl_repro.trials.conditions import TrialSpec

    con = eventlog.open_log(quick_log, read_only=True)
    try:
        demos = {d.demo_id: d for d in load_demos(con)}
    finally:
        con.close()
    r = run_trial(TrialSpec(0, get_condition(ctx.plan, "bed-kitchen"), "covert", 0, seed=11), ctx)
    ev = r.events
    n = len(ev["step"])
    drove = ~np.ma.getmaskarray(ev["hypothesis_id"])
    assert np.array_equal(~np.ma.getmaskarray(ev["source_demo_id"]), drove) and drove[: n - 1].all()
    for t in np.flatnonzero(drove):
        d, k = demos[int(ev["source_demo_id"][t])], int(ev["source_step"][t])
        assert (ev["place_x"][t], ev["place_y"][t]) == (d.x[k], d.y[k])
        if t + 1 < n:  # the next percept is the source's recorded percept, bit for bit as logged
            np.testing.assert_array_equal(ev["laser"][t + 1], d.laser[k].astype(np.float32))
    assert np.isnan(ev["place_x"][~drove]).all()


def test_covert_trial_ends_only_by_rest_no_prediction_or_the_step_limit(ctx):
    from psl_repro.trials.conditions import TrialSpec

    s = ctx.settings
    for seed in (1, 2, 3):
        r = run_trial(TrialSpec(0, get_condition(ctx.plan, "bathroom-tv"), "covert", 0, seed=seed), ctx)
        row, ev = r.row, r.events
        assert row["end_reason"] in ("rest", "no_prediction", "step_limit")
        if row["end_reason"] == "rest":
            u = np.abs(np.column_stack([ev["u_lin"], ev["u_ang"]]))
            assert (u[-s.rest_steps:] < s.rest_speed).all() and (u[:-s.rest_steps] >= s.rest_speed).any()
        if row["end_reason"] == "step_limit":
            assert row["n_steps"] == s.max_steps


def test_first_event_has_no_motor_part_in_both_modes(ctx):
    from dataclasses import replace

    from psl_repro.trials.conditions import TrialSpec

    class Spy:
        def __init__(self, psl):
            self._psl, self.histories = psl, []

        def __getattr__(self, name):
            return getattr(self._psl, name)

        def predict_with_contexts(self, history, lam, rng):
            self.histories.append(np.array(history))
            return self._psl.predict_with_contexts(history, lam, rng)

    events = replace(ctx.settings, overt_history="events")  # Section 4's event, command included
    for mode in ("overt", "covert"):
        spy = Spy(ctx.psl)
        run_trial(TrialSpec(0, get_condition(ctx.plan, "bed-tv"), mode, 0, seed=5), replace(ctx, psl=spy, settings=events))
        first = spy.histories[0]
        assert first.shape[0] == 1 and np.isnan(first[0, :2]).all() and np.isfinite(first[0, 2:]).all()
        assert np.isfinite(spy.histories[1][-1, :2]).all()  # later events carry the command
    # the paper profile's overt history holds the laser only, as the authors' code ran it (docs/psl.md, row 4)
    spy = Spy(ctx.psl)
    run_trial(TrialSpec(0, get_condition(ctx.plan, "bed-tv"), "overt", 0, seed=5),
              replace(ctx, psl=spy, settings=replace(ctx.settings, overt_history="sensors")))
    assert all(np.isnan(h[:, :2]).all() and np.isfinite(h[:, 2:]).all() for h in spy.histories[:20])
    # the option: an overt run may start from the zero command of a robot at rest; covert never does
    for mode, motor_missing in (("overt", False), ("covert", True)):
        spy = Spy(ctx.psl)
        rest = replace(ctx, psl=spy, settings=replace(ctx.settings, overt_first_event="at_rest"))
        run_trial(TrialSpec(0, get_condition(ctx.plan, "bed-tv"), mode, 0, seed=5), rest)
        first = spy.histories[0][0]
        assert np.isnan(first[:2]).all() if motor_missing else (first[:2] == 0.0).all()


def test_trial_reruns_take_the_settings_the_log_was_written_with(tmp_path):
    import json
    from types import SimpleNamespace

    from psl_repro import eventlog
    from psl_repro.cli import _settings
    from psl_repro.single import logged_settings

    def log_with(settings):
        path = tmp_path / f"log{len(list(tmp_path.iterdir()))}.duckdb"
        con = eventlog.open_log(path)
        con.execute("INSERT INTO meta VALUES ('config_json', ?)", [json.dumps({"settings": settings})])
        con.close()
        return path

    from psl_repro.config import SETTINGS

    none_given = SimpleNamespace(**{s.name: None for s in SETTINGS["trial"] if s.cli})  # every trial option absent
    old = logged_settings(log_with({"max_steps": 400, "overt_history": "sensors"}))  # before the fallback setting
    s = _settings(none_given, old)
    assert (s.max_steps, s.overt_history, s.fallback) == (400, "sensors", "straight")
    new = logged_settings(log_with({"max_steps": 1000, "fallback": "search", "lam_other": 0.0}))
    s = _settings(SimpleNamespace(**{**vars(none_given), "fallback": "straight"}), new)  # an option wins
    assert (s.fallback, s.lam_other) == ("straight", 0.0)
    assert _settings(none_given) == TrialSettings()  # run-all without options: the defaults


def test_reference_fallback_hand_computed():
    """The reference's vector sum of obstacle avoidance and 1 m/s straight on (trials/fallback.py)."""
    import math

    from psl_repro.trials.fallback import reference_command

    # one echo straight ahead at 2 m: both side weights (0.1 + pi/10) * 4, no turn,
    # brake 0.03 / weight; the mean with the 1 m/s target command
    w = (0.1 + math.pi / 10) * 4.0
    assert reference_command([2.0], [0.0]) == pytest.approx(((1 - 0.03 / w) / 2, 0.0))
    # one echo at +pi/10 (to the left) at 1 m: weights 0.1 + 2pi/10 and 0.1; it turns right
    left, right = 0.1 + 2 * math.pi / 10, 0.1
    u_lin, u_ang = reference_command([1.0], [math.pi / 10])
    assert u_ang == pytest.approx((0.08 / left - 0.08 / right) / 2) and u_ang < 0
    assert u_lin == pytest.approx((1 - 0.03 / right) / 2)
    # the brake is limited to 0.5 m/s: a wall 5 cm ahead still leaves 0.25 m/s
    assert reference_command([0.05], [0.0])[0] == pytest.approx(0.25)
    # echoes behind the scanner do not count; mirrored scans turn the other way
    assert reference_command([0.3, 2.0], [math.radians(120), 0.0]) == reference_command([2.0], [0.0])
    ranges = np.linspace(1.0, 5.0, 271)
    a, b = reference_command(ranges), reference_command(ranges[::-1])
    assert a[0] == pytest.approx(b[0]) and a[1] == pytest.approx(-b[1]) and a[1] != 0


def test_reference_fallback_drives_a_trial():
    from psl_repro.trials.fallback import ReferenceFallback, make_fallback

    fb = make_fallback("reference")
    assert isinstance(fb, ReferenceFallback)
    fb.predicted(0.7, 0.3)  # no memory: the reference takes the reactive command at once
    assert fb.command(np.full(20, 6.0), np.full(271, 6.0)) == pytest.approx(fb.command(None, np.full(271, 6.0)))
    with pytest.raises(ValueError, match="raw scan"):
        fb.command(np.full(20, 6.0))
    with pytest.raises(ValueError, match="fallback"):
        TrialSettings(fallback="wander")
