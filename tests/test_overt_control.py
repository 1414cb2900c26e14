"""The paper's demonstration check, the demonstrations' spread, and the lost-match diagnostic."""

from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd
import pytest

from analysis import lost_match as L
from psl_repro import events as E
from psl_repro import verification as V
from psl_repro.demos.record import route_spread

RUNS = 3  # the first 3 of the check's 10 runs (same seeds): enough to tell pass from fail here


def test_required_scales_nine_of_ten():
    assert [V.required(n) for n in (1, 3, 10, 20)] == [1, 3, 9, 18]


def test_a_behaviour_that_drives_its_route_passes(default_plan, default_demos):
    # ToKitchen's 4 demonstrations (seed 0), check seed 1: its first 3 runs reach the kitchen
    # (the full check's score differs from seed to seed: see docs/world.md)
    b = default_plan.behavior("ToKitchen")
    v = V.verify_behavior(default_plan, b, default_demos, epochs=8, run_seed=1, runs=RUNS)
    assert v.runs == RUNS and v.correct == RUNS and v.passed
    assert V.failure_message([v]) is None


def test_a_behaviour_trained_on_another_route_fails_with_its_score(default_plan, default_demos):
    # ToKitchen's demonstrations relabelled as GoOut: PSL knows the storage room, not the bathroom
    fake = [dataclasses.replace(d, behavior="GoOut", context="GoOut") for d in default_demos if d.behavior == "ToKitchen"]
    b = default_plan.behavior("GoOut")
    v = V.verify_behavior(default_plan, b, fake, epochs=2, run_seed=0, runs=RUNS)
    assert not v.passed and v.correct < RUNS
    msg = V.failure_message([v])
    assert msg.startswith("demonstration check failed: GoOut ") and f"{v.correct}/{RUNS}" in msg and "\n" not in msg


SMALL_PLAN = """
name = "two corridors"
goal_radius = 0.6

[[walls]]
points = [[0, 0], [16, 0], [16, 2], [0, 2]]
closed = true

[[walls]]
points = [[0, 4], [10, 4], [10, 12], [8, 12], [8, 6], [0, 6]]
closed = true

[areas.west]
x = 1.0
y = 1.0

[areas.east]
x = 15.0
y = 1.0

[areas.corner_start]
x = 1.0
y = 5.0

[areas.corner_end]
x = 9.0
y = 11.0

[behaviors.GoEast]
start = "west"
goal = "east"
route = [[8.0, 1.0]]

[behaviors.TurnLeft]
start = "corner_start"
goal = "corner_end"
route = [[9.0, 5.0]]
"""


def test_the_check_on_a_small_floor_plan_passes_and_fails_with_its_score():
    from psl_repro.demos.record import record_demonstrations
    from psl_repro.world.floorplan import load_map_from_source

    plan = load_map_from_source(SMALL_PLAN, "corridor.toml")
    demos = record_demonstrations(plan, seed=0)
    ok = V.verify_behavior(plan, plan.behavior("GoEast"), demos, epochs=8, run_seed=0, runs=3)
    assert (ok.runs, ok.correct, ok.passed) == (3, 3, True)
    # TurnLeft checked with GoEast's demonstrations: PSL never saw the corner, so it drives on
    straight = [dataclasses.replace(d, behavior="TurnLeft", context="TurnLeft") for d in demos if d.behavior == "GoEast"]
    bad = V.verify_behavior(plan, plan.behavior("TurnLeft"), straight, epochs=2, run_seed=0, runs=2)
    assert not bad.passed
    assert V.failure_message([ok, bad]).startswith(f"demonstration check failed: TurnLeft {bad.correct}/2")


def test_verification_rows_round_trip_through_the_log(tmp_path):
    from psl_repro.eventlog import open_log

    rows = [V.Verification("A", 10, 9, 0.05, 1, 2.0), V.Verification("B", 10, 4, 0.3, 6, 3.0)]
    con = open_log(tmp_path / "log.duckdb")
    V.write_verifications(con, "run-x", rows, epochs=8)
    assert V.read_verifications(con, "run-x") == rows
    assert [v.passed for v in V.read_verifications(con)] == [True, False]
    con.close()


def test_the_demonstrations_spread_is_above_its_floor(default_plan, default_demos):
    # floor (docs/world.md): the four runs of a behaviour are not one replayed path; median
    # spread across the route >= 1 cm, and somewhere (90th percentile) >= 3 cm
    spread = route_spread(default_plan, default_demos)
    assert set(spread) == {"ToKitchen", "ToTV", "GoOut"}
    for name, s in spread.items():
        assert s["stations"] >= 10, name
        assert s["median"] >= 0.01 and s["p90"] >= 0.03, (name, s)


def test_route_spread_by_hand(default_plan, default_demos):
    # two copies of one demonstration, one shifted 0.2 m sideways on a straight stretch: spread 0.2 m there
    d = next(d for d in default_demos if d.behavior == "ToKitchen")
    shifted = dataclasses.replace(d, demo_id=99, y=d.y + 0.2)
    s = route_spread(default_plan, [d, shifted])["ToKitchen"]
    assert s["median"] == pytest.approx(0.2, abs=0.03)


# ---------------------------------------------------------------- lost-match diagnostic
W = E.default_widths()


def _event(u_lin, u_ang, laser_value, **sectors):
    e = E.make_event(u_lin, u_ang, np.full(E.N_SECTORS, laser_value))
    for k, v in sectors.items():
        e[E.LASER.start + int(k[1:])] = v
    return e


def test_nearest_skips_missing_dimensions():
    stored = np.vstack([_event(0.5, 0.0, 2.0), _event(0.9, 0.0, 2.0)])
    e = _event(0.9, 0.0, 2.0)
    e[E.MOTOR] = np.nan  # no motor part: only the laser counts, both are at distance 0
    i, dist, gaps = L.nearest(e, stored, W)
    assert dist == 0.0 and i == 0 and np.isnan(gaps[E.U_LIN])


def _straight_demo():
    """Three demonstrated events (laser 2.0 everywhere at 0.5 m/s) along x, heading 0."""
    demo = np.vstack([_event(0.5, 0.0, 2.0)] * 3)
    keys = pd.DataFrame({"demo_id": [1, 1, 1], "step": [0, 1, 2], "x": [0.0, 0.1, 0.2], "y": 0.0, "theta": 0.0})
    return demo, keys


def test_first_losses_on_a_hand_made_log():
    # demonstrated: laser 2.0 everywhere at 0.5 m/s; trial 7 sees sector 3 at 4.0 m at step 2 (2 m off: 1.25 widths)
    demo, demo_keys = _straight_demo()
    laser = np.full((8, E.N_SECTORS), 2.0)
    laser[2, 3] = 4.0
    steps = pd.DataFrame({
        "trial_id": [7, 7, 7, 7, 8, 8, 8, 8], "step": [0, 1, 2, 3, 0, 1, 2, 3], "t": [0, .05, .1, .15] * 2,
        "x": [0, .1, .2, .3] * 2, "y": 0.0, "theta": 0.0, "u_lin": 0.5, "u_ang": 0.0,
        "fallback": [False, False, True, True, False, False, False, False]})
    lo = L.first_losses(steps, laser, demo, demo_keys, W)
    assert lo["trial_id"].tolist() == [7]  # trial 8 never lost its match
    r = lo.iloc[0]
    assert (r["step"], r["x"], r["missed_dims"], r["n_missed"], r["lost_steps"]) == (2, 0.2, "laser_3", 1, 2)
    assert r["worst_excess"] == pytest.approx(0.25) and not r["motor_missed"]
    assert np.isnan(r["place_lag_m"])  # no imagined places in this log


def test_first_losses_measure_how_far_the_imagined_place_lags_behind():
    # the robot is at x = 0.6 heading 10 deg when it loses its match; the last step PSL drove had
    # drawn a target recorded at demo 1 step 1: (0.1, 0), heading 0 -> lag 0.5 m, 10 deg
    demo, demo_keys = _straight_demo()
    laser = np.full((3, E.N_SECTORS), 2.0)
    laser[2, 3] = 4.0
    steps = pd.DataFrame({
        "trial_id": 7, "step": [0, 1, 2], "t": [0, .05, .1], "x": [0.4, 0.5, 0.6], "y": 0.0,
        "theta": [0.0, 0.0, np.radians(10.0)], "u_lin": 0.5, "u_ang": 0.0, "fallback": [False, False, True],
        "place_x": [0.0, 0.1, np.nan], "place_y": [0.0, 0.0, np.nan],
        "source_demo_id": [1, 1, np.nan], "source_step": [0, 1, np.nan]})
    r = L.first_losses(steps, laser, demo, demo_keys, W).iloc[0]
    assert r["place_lag_m"] == pytest.approx(0.5) and r["heading_lag_deg"] == pytest.approx(10.0)
    at_rest = L.trial_events_as_psl([0.5] * 3, [0.0] * 3, laser, [False] * 3, first_at_rest=True)
    assert (at_rest[0, E.MOTOR] == 0.0).all()


def test_events_after_a_fallback_step_have_no_motor_part():
    ev = L.trial_events_as_psl([0.5, 0.3, 0.5], [0.0, 0.1, 0.0], np.full((3, 20), 2.0), [False, True, False])
    assert np.isnan(ev[0, E.MOTOR]).all() and np.isnan(ev[2, E.MOTOR]).all()
    assert ev[1, E.U_LIN] == 0.5


def test_control_by_condition_counts():
    trials = pd.DataFrame({"trial_id": [1, 2, 3], "mode": "overt", "condition": ["a-b", "a-b", "c-d"],
                           "outcome": ["correct", "failed", "correct"], "fallback_steps": [0, 50, 10],
                           "n_steps": [100, 100, 100], "n_collisions": [0, 3, 0]})
    losses = pd.DataFrame({"trial_id": [2, 3], "x": [1.0, 5.0], "y": [2.0, 6.0]})
    c = L.control_by_condition(trials, losses).set_index("condition")
    assert c.loc["a-b", "fallback_share"] == 0.25 and c.loc["a-b", "runs_with_collisions"] == 1
    assert c.loc["a-b", "runs_losing_match"] == 1 and c.loc["c-d", "first_loss_x"] == 5.0
    assert c.loc["a-b", "correct"] == 0.5


def test_a_failed_check_is_a_warning_or_with_strict_an_error():
    from psl_repro.errors import CheckFailed

    rows = [V.Verification("ToKitchen", 10, 10, 0.0, 0, 1.0), V.Verification("GoOut", 10, 5, 0.3, 5, 1.0)]
    said = []
    V.announce(rows, False, said.append)
    assert any(line.startswith("warning: demonstration check failed: GoOut 5/10") for line in said)
    with pytest.raises(CheckFailed, match=r"GoOut 5/10 correct \(needs 9/10"):
        V.announce(rows, True, said.append)
    said.clear()
    V.announce(rows[:1], True, said.append)  # all pass: the table only
    assert not any("warning" in line for line in said)


def test_teleoperator_own_lines_and_lapses_widen_the_spread(default_plan, default_demos, monkeypatch):
    # the style fields that stay off by default (docs/world.md): on, they spread the demonstrations
    import psl_repro.demos.record as R
    import psl_repro.demos.teleop as T

    base = route_spread(default_plan, default_demos)
    orig = T.draw_style
    monkeypatch.setattr(R, "draw_style", lambda rng, *a: dataclasses.replace(
        orig(rng, *a), line_sigma=0.18, line_length=2.2, lapse_rate=0.17, lapse_bias=0.22, lapse_duration=1.0))
    plan = default_plan
    demos = [R.record_demonstration(plan, "ToKitchen", rep, seed=0) for rep in range(4)]  # verified: no contact
    wide = route_spread(plan, demos)["ToKitchen"]
    assert wide["median"] > 3 * base["ToKitchen"]["median"] and wide["median"] >= 0.1


def test_lapses_off_draw_nothing(default_plan, default_demos):
    # with the fields off, a demonstration is exactly what the teleoperator drove before them
    import psl_repro.demos.teleop as T

    st = T.draw_style(np.random.default_rng(5))
    assert st.line_sigma == 0.0 and st.lapse_rate == 0.0
    route = T.RoutePreview.build(default_plan, default_plan.behavior("GoOut").route)
    rng = np.random.default_rng(0)
    state = rng.bit_generator.state
    assert np.array_equal(T.driver_line(default_plan, route, st, rng), route.points)
    assert rng.bit_generator.state == state


@pytest.mark.parametrize("bad", [-1, 1001, 2.5, True])
def test_run_config_refuses_bad_verify_runs(bad):
    from psl_repro.errors import UsageError
    from psl_repro.experiment import RunConfig

    with pytest.raises(UsageError, match=r"^--verify-runs: must be an integer in 0\.\.1000"):
        RunConfig(verify_runs=bad)
