"""The laser against hand-computed answers on small hand-made maps, and the sector reduction."""

import math

import numpy as np
import pytest

from psl_repro.world.laser import (BEAM_ANGLES, BEAM_SECTOR, N_BEAMS, Laser, cast_rays, cast_rays_dense,
                                   sector_means)
from tests.world_helpers import room_plan, wall

CENTRE = 135  # beam index straight ahead
RIGHT = 45  # the beam at -90°


def exact_laser(plan):
    return Laser.for_plan(plan, noise_sigma=0.0)


def test_beam_layout():
    assert N_BEAMS == 271 == len(BEAM_ANGLES)
    assert math.isclose(BEAM_ANGLES[0], math.radians(-135))
    assert math.isclose(BEAM_ANGLES[CENTRE], 0.0, abs_tol=1e-15)
    assert math.isclose(BEAM_ANGLES[-1], math.radians(135))
    assert np.allclose(np.diff(BEAM_ANGLES), math.radians(1))


def test_facing_a_wall_2m_away_reads_2m_on_the_centre_beam():
    plan = room_plan(wall(2, -3, 2, 3))
    r = exact_laser(plan).ranges((0.0, 0.0, 0.0))
    assert r[CENTRE] == pytest.approx(2.0, abs=1e-12)
    # beams 30° off centre still meet the same wall, at 2 / cos 30°
    assert r[CENTRE + 30] == pytest.approx(2.0 / math.cos(math.radians(30)), abs=1e-12)
    assert r[CENTRE - 30] == pytest.approx(2.0 / math.cos(math.radians(30)), abs=1e-12)


def test_heading_rotates_the_scan():
    plan = room_plan(wall(-3, 2.5, 3, 2.5))
    r = exact_laser(plan).ranges((0.0, 0.5, math.pi / 2))  # facing +y, wall 2 m ahead
    assert r[CENTRE] == pytest.approx(2.0, abs=1e-12)
    assert r[RIGHT] == pytest.approx(5.0, abs=1e-12)  # -90° from +y is +x: the room's east wall


def test_beam_at_minus_90_sees_the_side_wall_at_its_true_distance():
    plan = room_plan(wall(-4, -1.5, 4, -1.5))
    pose = (0.3, 0.0, 0.0)
    r = exact_laser(plan).ranges(pose)
    assert r[RIGHT] == pytest.approx(1.5, abs=1e-12)
    assert r[CENTRE] == pytest.approx(5.0 - 0.3, abs=1e-12)  # the room's east wall
    assert r[CENTRE + 90] == pytest.approx(5.0, abs=1e-12)  # +90°: the room's north wall


def test_furniture_is_seen_and_hides_the_wall_behind_it():
    plan = room_plan("""
[[furniture]]
name = "box"
rect = [1.0, -0.5, 2.0, 0.5]
""")
    r = exact_laser(plan).ranges((0.0, 0.0, 0.0))
    assert r[CENTRE] == pytest.approx(1.0, abs=1e-12)
    # the beam at +45° passes above the box (it reaches y = 0.5 at x = 0.5 < 1) to the north wall
    assert r[CENTRE + 45] == pytest.approx(5.0 * math.sqrt(2), abs=1e-9)


def test_empty_world_reads_max_range_everywhere():
    assert np.array_equal(Laser(np.zeros((0, 4))).ranges((0.0, 0.0, 0.3)), np.full(271, 16.0))
    far = np.array([[30.0, -40.0, 30.0, 40.0], [-40.0, 25.0, 40.0, 25.0]])  # all beyond 16 m
    r, sectors = Laser(far, noise_sigma=0.01).scan((0.0, 0.0, 0.0), np.random.default_rng(0))
    assert np.array_equal(r, np.full(271, 16.0))  # no return: exactly 16, no noise
    assert np.array_equal(sectors, np.full(20, 16.0))


def test_sector_means_match_a_manual_computation():
    rng = np.random.default_rng(3)
    ranges = rng.uniform(0.0, 16.0, 271)
    manual = []
    for s in range(20):
        lo, hi = -135 + 13.5 * s, -135 + 13.5 * (s + 1)
        members = [i for i in range(271) if lo <= -135 + i < hi or (s == 19 and -135 + i == 135)]
        manual.append(np.mean(ranges[members]))
    assert np.allclose(sector_means(ranges), manual, rtol=0, atol=1e-12)
    counts = np.bincount(BEAM_SECTOR)
    assert counts.sum() == 271 and len(counts) == 20
    assert list(counts[:4]) == [14, 13, 14, 13] and counts[-1] == 14  # the last one takes +135°


def test_sector_means_of_a_scan_facing_a_wall():
    plan = room_plan(wall(2, -3, 2, 3))
    r, sectors = exact_laser(plan).scan((0.0, 0.0, 0.0), np.random.default_rng(0))
    # sectors 9 and 10 straddle the centre beam: their beams all hit x = 2 at 2 / cos(angle)
    for s in (9, 10):
        beams = np.flatnonzero(BEAM_SECTOR == s)
        assert sectors[s] == pytest.approx(np.mean(2.0 / np.cos(BEAM_ANGLES[beams])), abs=1e-12)


def test_noise_is_gaussian_with_the_configured_sigma_and_clipped():
    plan = room_plan(wall(2, -3, 2, 3))
    exact = exact_laser(plan).ranges((0.0, 0.0, 0.0))
    noisy = Laser.for_plan(plan, noise_sigma=0.01)
    rng = np.random.default_rng(7)
    diffs = np.concatenate([noisy.scan((0.0, 0.0, 0.0), rng)[0] - exact for _ in range(200)])
    assert abs(diffs.mean()) < 0.001
    assert 0.0095 < diffs.std() < 0.0105
    big = Laser.for_plan(plan, noise_sigma=5.0).scan((0.0, 0.0, 0.0), rng)[0]
    assert big.min() >= 0.0 and big.max() <= 16.0


def test_same_generator_state_gives_the_same_scan():
    plan = room_plan(wall(2, -3, 2, 3))
    las = Laser.for_plan(plan)
    a = las.scan((0.1, 0.2, 0.3), np.random.default_rng(11))
    b = las.scan((0.1, 0.2, 0.3), np.random.default_rng(11))
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])


def test_pruned_caster_matches_the_dense_reference_on_random_scenes():
    rng = np.random.default_rng(1)
    for _ in range(300):
        seg = rng.uniform(-8, 8, (int(rng.integers(1, 40)), 4))
        origin = rng.uniform(-5, 5, 2)
        angles = BEAM_ANGLES + rng.uniform(-4, 4)
        assert np.allclose(cast_rays(seg, origin, angles), cast_rays_dense(seg, origin, angles), atol=1e-9)


def test_back_face_culling_of_closed_polygons_changes_nothing():
    rng = np.random.default_rng(2)
    for _ in range(300):
        origin = rng.uniform(-5, 5, 2)
        segs, one_sided = [rng.uniform(-8, 8, 4)], [False]
        for _ in range(int(rng.integers(1, 10))):
            c, (w, h) = rng.uniform(-8, 8, 2), rng.uniform(0.1, 2, 2)
            if abs(origin[0] - c[0]) < w and abs(origin[1] - c[1]) < h:
                continue  # the origin must be outside furniture
            p = np.array([[c[0] - w, c[1] - h], [c[0] + w, c[1] - h], [c[0] + w, c[1] + h], [c[0] - w, c[1] + h]])
            segs += [np.r_[p[i], p[(i + 1) % 4]] for i in range(4)]
            one_sided += [True] * 4
        segs = np.array(segs)
        angles = BEAM_ANGLES + rng.uniform(-4, 4)
        got = cast_rays(segs, origin, angles, one_sided=np.array(one_sided))
        assert np.allclose(got, cast_rays_dense(segs, origin, angles), atol=1e-9)


def test_default_apartment_scans_agree_with_the_dense_reference(default_plan):
    rng = np.random.default_rng(4)
    pts = np.vstack([b.route for b in default_plan.behaviors])
    for x, y in pts:
        angles = BEAM_ANGLES + rng.uniform(-np.pi, np.pi)
        got = cast_rays(default_plan.segments, (x, y), angles, one_sided=default_plan.one_sided)
        assert np.allclose(got, cast_rays_dense(default_plan.segments, (x, y), angles), atol=1e-9)
        assert got.min() > 0.3  # the robot's disc fits where the routes go


def test_irregular_angle_sets_fall_back_to_the_dense_caster():
    seg = np.array([[2.0, -1.0, 2.0, 1.0]])
    assert cast_rays(seg, (0, 0), np.array([0.0]))[0] == pytest.approx(2.0)
    angles = np.array([-0.3, 0.0, 0.1])
    assert np.allclose(cast_rays(seg, (0, 0), angles), 2.0 / np.cos(angles))


def test_origin_on_a_segments_line_reads_past_it_like_the_reference():
    # standing in a doorway: the wall stubs either side lie on lines through the origin
    seg = np.array([[1.0, 0.0, 3.0, 0.0], [-3.0, 0.0, -1.0, 0.0], [5.0, -5.3, 5.0, 5.3], [-5.0, -5.3, -5.0, 5.3]])
    for heading in (0.0, math.pi / 2, -math.pi / 2, math.pi):
        angles = BEAM_ANGLES + heading
        got = cast_rays(seg, (0.0, 0.0), angles)
        assert np.all(np.isfinite(got)) and np.all(got > 0)
        assert np.allclose(got, cast_rays_dense(seg, (0.0, 0.0), angles))
