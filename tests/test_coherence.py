"""Issue 37: the covert-coherence instruments (analysis/coherence.py) on hand-computed cases and a
small log, and the study's settings (covert_end, start_poses, demo_standing, demo_laser_noise, the
storage-room map variants)."""

from __future__ import annotations

import math
import shutil
import sys
from pathlib import Path

import duckdb
import numpy as np
import pytest

from analysis import coherence as C

ROOT = Path(__file__).resolve().parents[1]


# ------------------------------------------------------------------ small pure functions
def test_matching_events_is_psl_positive_membership():
    y1 = np.full(20, 2.0)
    d = np.stack([y1, y1 + 0.8, y1 + 1.6, y1.copy()])
    d[3, 5] += 2.0  # one sector off by more than ε
    assert C.matching_events(y1, d, eps=1.6).tolist() == [True, True, False, False]
    assert C.matching_events(y1, d, eps=0.5).tolist() == [True, False, False, False]


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_matching_events_of_many_runs_is_each_runs(backend, monkeypatch):
    """The batched form equals matching_events row by row, with the compiled kernel or numpy:
    random percepts, a distance exactly at ε (no match: membership 0), more than 256 rows, and
    NaN (the per-row path)."""
    if backend == "numba":
        pytest.importorskip("numba")
        from psl_repro.trials import _compiled

        kern = _compiled.load("numba")
        monkeypatch.setattr(C._kernels, "loaded", lambda: kern)
    else:
        monkeypatch.setattr(C._kernels, "loaded", lambda: None)
    rng = np.random.default_rng(0)
    d = rng.uniform(0.0, 6.0, (300, 20))
    y1s = np.vstack([d[:40] + rng.uniform(-1.0, 1.0, (40, 20)), rng.uniform(0.0, 6.0, (230, 20)), d[:3]])
    y1s[-1] = d[7]
    y1s[-1, 4] = d[7, 4] + 1.5  # exactly at ε in one sector
    for eps in (0.5, 1.5, 3.0):
        got = C.matching_events_of(y1s, d, eps)
        assert got.shape == (273, 300)
        assert np.array_equal(got, np.array([C.matching_events(y, d, eps) for y in y1s]))
    assert not C.matching_events_of(y1s, d, 1.5)[-1, 7]
    d[5, 3] = np.nan  # a missing sector is skipped, as eq. 5 skips it
    y1s[0, 2] = np.nan
    assert np.array_equal(C.matching_events_of(y1s, d, 1.5), np.array([C.matching_events(y, d, 1.5) for y in y1s]))
    assert C.matching_events_of(y1s, d[:0], 1.5).shape == (273, 0)


def test_start_room_share_jumps_and_exit():
    inside = [True] * 4 + [False] * 20
    assert C.start_room_share(inside) == pytest.approx(0.4)
    assert C.exit_s(inside) == pytest.approx(4 * 0.05)
    assert np.isnan(C.exit_s([True] * 5)) and np.isnan(C.exit_s([False, True]))
    px = [0.0, 0.1, 3.0, 3.1, np.nan, 3.1, 0.0]
    assert C.count_jumps(px, [0.0] * 7) == 2  # 0.1 -> 3.0 and 3.1 -> 0.0; NaN rows are no move
    assert C.count_jumps(px, [0.0] * 7, jump_m=0.05) == 4


def test_rigid_align_and_aligned_route():
    x, y = C.rigid_align([1.0, 2.0], [0.0, 0.0], (1.0, 0.0, 0.0), (0.0, 0.0, math.pi / 2))
    assert np.allclose(x, [0.0, 0.0]) and np.allclose(y, [0.0, 1.0])
    k = np.arange(60)
    px, py, th = 0.05 * k, np.zeros(60), np.zeros(60)
    goals = {"a": (0.05, 2.0, 0.5), "b": (2.0, 0.0, 0.5)}
    src = np.full((60, 3), np.nan)
    src[0] = (0.05, 0.0, math.pi / 2)  # the first imagined place: recorded heading north
    g, turn, shift = C.aligned_route(px, py, th, src, goals)
    assert g == "a" and turn == pytest.approx(math.pi / 2) and shift == pytest.approx(0.0)
    src[0] = (0.05, 0.0, 0.0)  # no heading error: judged as the path itself
    assert C.aligned_route(px, py, th, src, goals)[0] == "b"
    assert C.aligned_route(px, py, th, np.full((60, 3), np.nan), goals)[0] is None


def test_prolongation_rule():
    assert C.prolongation(8.0, 4.0) and not C.prolongation(7.9, 4.0)
    assert not C.prolongation(np.nan, 4.0) and not C.prolongation(8.0, 0.0)


# ------------------------------------------------------------------ a small log, one run edited by hand
def test_instruments_on_an_edited_log(quick_log, tmp_path):
    db = shutil.copy(quick_log, tmp_path / "log.duckdb")
    con = duckdb.connect(str(db))
    tid, n = con.execute("SELECT trial_id, n_steps FROM trials WHERE mode = 'covert' AND start_area = 'storage' "
                         "AND n_steps >= 12 ORDER BY trial_id LIMIT 1").fetchone()
    # places: 4 rows in the storage room, then the kitchen for the rest (one jump of ~9 m)
    con.execute("UPDATE trial_events SET place_x = CASE WHEN step < 4 THEN -2.9 ELSE 6.45 END, "
                "place_y = CASE WHEN step < 4 THEN -0.8 ELSE 0.73 END WHERE trial_id = ?", [tid])
    con.close()
    con = duckdb.connect(str(db), read_only=True)
    try:
        c = C.compute(con)
    finally:
        con.close()
    row = c.runs.set_index("trial_id").loc[tid]
    assert row["start_room"] == "storage"
    assert row["start_room_share"] == pytest.approx(0.4)
    assert row["jumps"] == 1 and row["jumps_05"] == 1
    assert row["exit_place_s"] == pytest.approx(0.2)
    assert row["alias_matches"] >= 0 and 0 <= row["alias_in_room"] <= 1 or np.isnan(row["alias_in_room"])
    # every run appears once; the summaries cover every start and mode
    assert len(c.runs) == c.runs["trial_id"].nunique()
    assert set(c.by_start["start_area"]) == {"storage", "bed", "bathroom"}
    assert set(c.by_start["mode"]) <= {"overt", "covert"}
    assert "storage-tv" in C.text(c) and C.point_row(c)["storage-tv prolongation"] in (True, False)


def test_analyze_prints_the_instruments(quick_log):
    from tests.conftest import cli

    out = cli("analyze", "--db", str(quick_log)).stdout
    assert "covert coherence" in out and "aligned correct" in out and "storage exit overt" in out


# ------------------------------------------------------------------ the study's settings
def test_demo_standing_shifts_only_the_start_delay():
    from psl_repro.demos.teleop import START_DELAY_MEAN, draw_style

    a = draw_style(np.random.default_rng(7))
    b = draw_style(np.random.default_rng(7), START_DELAY_MEAN)
    c = draw_style(np.random.default_rng(7), 2.5)
    assert a == b
    assert c.start_delay == pytest.approx(a.start_delay + 2.1)
    assert {k: v for k, v in vars(c).items() if k != "start_delay"} == {k: v for k, v in vars(a).items() if k != "start_delay"}


def test_demonstrations_stand_longer_and_can_be_noise_free(default_plan):
    from psl_repro.demos.record import record_demonstration

    d0 = record_demonstration(default_plan, "ToKitchen", 0, seed=0)
    d1 = record_demonstration(default_plan, "ToKitchen", 0, seed=0, standing=2.5)
    first = lambda d: int(np.flatnonzero(np.hypot(d.u_lin, d.u_ang) > 0)[0])  # noqa: E731
    assert first(d1) - first(d0) == 42  # 2.1 s more at 20 Hz
    assert d1.verified
    q = record_demonstration(default_plan, "ToKitchen", 0, seed=0, laser_noise=0.0)
    assert np.array_equal(q.x, d0.x)  # the driver watches the pose, not the laser
    diff = np.abs(q.laser - d0.laser)
    assert diff.max() > 0 and diff.max() < 0.1  # only the 0.01 m range noise differs


def test_covert_end_steps_runs_past_the_rest(quick_log):
    from psl_repro.single import context_from_log
    from psl_repro.trials.conditions import TrialSpec, get_condition
    from psl_repro.trials.runner import TrialSettings, run_trial

    con = duckdb.connect(str(quick_log), read_only=True)
    try:
        got = con.execute("SELECT trial_id, condition, repetition, seed, n_steps FROM trials WHERE mode = 'covert' "
                          "AND end_reason = 'rest' ORDER BY trial_id LIMIT 1").fetchone()
    finally:
        con.close()
    assert got is not None, "the quick log has a covert run that ended at rest"
    tid, condition, rep, seed, n = got
    base = context_from_log(Path(quick_log), TrialSettings(max_steps=1000))
    cond = get_condition(base.plan, condition, "goal")
    spec = TrialSpec(tid, cond, "covert", rep, seed)
    rest = run_trial(spec, base)
    assert rest.row["end_reason"] == "rest" and rest.row["n_steps"] == n
    ctx = context_from_log(Path(quick_log), TrialSettings(max_steps=n + 40, covert_end="steps"))
    on = run_trial(spec, ctx)
    assert on.row["end_reason"] in ("step_limit", "no_prediction") and on.row["n_steps"] > n
    assert np.array_equal(on.events["u_lin"][:n], rest.events["u_lin"][:n])


def test_start_poses_demos(default_plan, default_demos):
    from psl_repro.trials.from_demos import demo_start_poses
    from psl_repro.trials.runner import TrialContext, TrialSettings

    poses = demo_start_poses(default_demos, default_plan)
    assert set(poses) == {"storage", "bed", "bathroom"} and all(len(v) == 4 for v in poses.values())
    tk = [d for d in default_demos if d.behavior == "ToKitchen"]
    assert poses["storage"][1] == (tk[1].x[0], tk[1].y[0], tk[1].theta[0])
    ctx = TrialContext(default_plan, None, None, TrialSettings(start_poses="demos"), start_poses=poses)
    assert ctx.start_pose("storage", 5) == poses["storage"][1]
    assert TrialContext(default_plan, None, None, TrialSettings(), start_poses=poses).start_pose("storage", 5) is None


def test_storage_variants_are_up_to_date_and_load():
    sys.path.insert(0, str(ROOT / "tools"))
    try:
        import storage_variants as SV
    finally:
        sys.path.pop(0)
    from psl_repro.world.floorplan import load_map

    base = (SV.DATA / "apartment.toml").read_text(encoding="utf-8")
    for name in SV.VARIANTS:
        path = SV.DATA / f"apartment-storage-{name}.toml"
        assert path.read_text(encoding="utf-8") == SV.variant_text(name, base), f"run tools/storage_variants.py ({name})"
        plan = load_map(path)
        assert set(plan.areas) == set(load_map().areas) and "storage" in plan.rooms
