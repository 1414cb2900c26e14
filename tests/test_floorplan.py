"""The default apartment and floor-plan validation: each class of bad map gets its error."""

import math
from pathlib import Path

import numpy as np
import pytest

from psl_repro.errors import MapError, UsageError
from psl_repro.world.floorplan import ROUTE_CLEARANCE, load_map, load_map_from_source
from psl_repro.world.geometry import shared_stretch
from tests.world_helpers import GOOD

PACKAGED = Path(__file__).resolve().parents[1] / "psl_repro" / "data" / "apartment.toml"

def load(text, name="map.toml"):
    return load_map_from_source(text, name)


def test_good_small_map_loads():
    plan = load(GOOD)
    assert plan.name == "flat" and len(plan.segments) == 4 + 1 + 1 + 4
    b = plan.behavior("ToTV")
    assert b.context == "ToTV" and b.start == "bed" and b.goal == "tv"
    assert np.allclose(b.route, [[2.5, 3], [4, 3], [6, 3], [8, 3]])  # start and goal centres added
    assert plan.area("bed").label == 3 and plan.area("tv").heading == 0.0


def test_default_apartment_loads_and_passes(default_plan):
    plan = default_plan
    assert plan.name == "apartment" and plan.goal_radius == 0.7
    labels = {a.name: a.label for a in plan.areas.values()}
    assert labels == {"storage": 1, "kitchen": 2, "bed": 3, "tv": 4, "bathroom": 5, "elevator": 6}
    for name, (x, y) in {"tv": (8.17, 8.32), "kitchen": (6.45, 0.73), "elevator": (-1.77, -7.13)}.items():
        assert plan.goal_circle(name) == (x, y, 0.7)
    got = {(b.name, b.context, b.start, b.goal) for b in plan.behaviors}
    assert got == {("ToKitchen", "ToKitchen", "storage", "kitchen"), ("ToTV", "ToTV", "bed", "tv"),
                   ("GoOut", "GoOut", "bathroom", "elevator")}
    assert plan.behavior_for_goal("kitchen").name == "ToKitchen"
    assert plan.segments.shape[1] == 4 and len(plan.segments) == len(plan.segment_owner)
    assert plan.one_sided.sum() == sum(len(f.polygon) for f in plan.furniture)
    assert len(plan.map_id) == 12 and plan.source.startswith("# psl_repro floor plan")
    x, y, th = plan.area_pose("bed")
    assert (x, y) == (plan.areas["bed"].x, plan.areas["bed"].y) and math.isclose(th, math.radians(-95))


def test_packaged_default_and_an_explicit_path_are_the_same_map(default_plan, tmp_path):
    copy = tmp_path / "mine.toml"
    copy.write_text(PACKAGED.read_text())
    mine = load_map(copy)
    assert mine.map_id == default_plan.map_id and np.array_equal(mine.segments, default_plan.segments)
    rebuilt = load_map_from_source(default_plan.source, "from the log")
    assert rebuilt.map_id == default_plan.map_id
    assert [b.route.tolist() for b in rebuilt.behaviors] == [b.route.tolist() for b in default_plan.behaviors]


def test_default_routes_pairwise_share_at_least_2m_with_similar_heading(default_plan):
    bs = default_plan.behaviors
    for i in range(len(bs)):
        for j in range(i + 1, len(bs)):
            assert shared_stretch(bs[i].route, bs[j].route, tol=0.1) >= 2.0, (bs[i].name, bs[j].name)


def test_default_doors_are_about_a_metre_and_routes_keep_clear(default_plan):
    for b in default_plan.behaviors:
        assert default_plan.clearance(b.route).min() >= ROUTE_CLEARANCE


def test_map_errors_are_usage_errors():
    assert issubclass(MapError, UsageError)


BAD = [
    # (replace this, with this, expected message part)
    ('start = "bed"', 'start = "bedd"', "map.toml: behaviors.ToTV.start: unknown area 'bedd'"),
    ('goal = "tv"', 'goal = "bed"', "behaviors.ToTV.goal: is the same area as the start"),
    ('goal_radius = 0.7', 'goal_radius = -1', "goal_radius: must be > 0"),
    ('goal_radius = 0.7', 'goal_radius = "big"', "goal_radius: expected a number, got 'big'"),
    ('name = "flat"', 'name = "flat"\nwals = 3', "map.toml: wals: unknown key"),
    ('route = [[4.0, 3.0], [6.0, 3.0]]', 'route = [[4.0, 3.0], [6.0, 5.0]]', "crosses a wall"),
    ('route = [[4.0, 3.0], [6.0, 3.0]]', 'route = [[4.0, 3.0], [5.0, 3.3], [6.0, 3.0]]', "passes 0.20 m from wall"),
    ('route = [[4.0, 3.0], [6.0, 3.0]]', 'route = [[4.0, 3.0], [12.0, 3.0]]', "leaves the walls"),
    ('route = [[4.0, 3.0], [6.0, 3.0]]', 'route = [[4.0, 3.0], ["a", 3.0]]', "behaviors.ToTV.route[1]: expected a number"),
    ('route = [[4.0, 3.0], [6.0, 3.0]]', 'route = [[4.0, 3.0, 1.0]]', "behaviors.ToTV.route[0]: expected [x, y]"),
    ("x = 2.5\ny = 3.0", "x = 1.0\ny = 5.0", "areas.bed: centre (1, 5) is inside furniture 'bed'"),
    ("x = 2.5\ny = 3.0", "x = 0.1\ny = 3.0", "areas.bed: centre (0.1, 3) is 0.10 m from a wall"),
    ("x = 2.5\ny = 3.0", "x = 2.5\ny = 30.0", "areas.bed: centre (2.5, 30) lies outside the walls"),
    ("x = 2.5\ny = 3.0", "y = 3.0", "areas.bed.x: missing"),
    ("label = 4", "label = 3", "areas.tv.label: label 3 is already used by area 'bed'"),
    ("label = 4", "label = 0", "areas.tv.label: expected a positive integer"),
    ('rect = [0.2, 4.0, 2.0, 5.8]', 'rect = [2.0, 4.0, 0.2, 5.8]', "furniture[0].rect: needs xmin < xmax"),
    ('rect = [0.2, 4.0, 2.0, 5.8]', 'rect = [0.2, 4.0, 2.0, 5.8]\npolygon = [[0, 0], [1, 0], [1, 1]]',
     "furniture[0]: needs exactly one of rect"),
    ('rect = [0.2, 4.0, 2.0, 5.8]', 'polygon = [[0.2, 4.0], [1.0, 4.0], [2.0, 4.0]]', "furniture[0].polygon: has zero area"),
    ('points = [[5, 0], [5, 2.5]]', 'points = [[5, 0]]', "walls[1].points: needs at least 2 points"),
    ('points = [[5, 0], [5, 2.5]]', 'points = [[5, 0], [5, 0]]', "walls[1].points: repeated point"),
    ('closed = true', 'closed = "yes"', "walls[0].closed: expected true or false"),
    ('[behaviors.ToTV]\nstart = "bed"', '[behaviors.ToTV]\ncontext = ""\nstart = "bed"',
     "behaviors.ToTV.context: expected a non-empty string"),
    ('[behaviors.ToTV]\nstart = "bed"', '[behaviors.ToTV]\nspeed = 3\nstart = "bed"',
     "behaviors.ToTV.speed: unknown key"),
    ('[areas.bed]', '[areas.bed]\nradius = 0', "areas.bed.radius: must be > 0"),
    ('name = "flat"', 'name = "flat" = 3', "map.toml: not valid TOML"),
]


@pytest.mark.parametrize("old,new,message", BAD, ids=[b[2][:40] for b in BAD])
def test_each_class_of_bad_map_gets_its_error(old, new, message):
    assert old in GOOD
    with pytest.raises(MapError) as exc:
        load(GOOD.replace(old, new, 1))
    text = str(exc.value)
    assert message in text and "\n" not in text
    assert text.startswith("map.toml: ")


def test_missing_sections_and_duplicate_goals():
    no_walls = GOOD[GOOD.index("[[furniture]]"):]
    with pytest.raises(MapError, match="map.toml: walls: missing"):
        load(no_walls)
    two = GOOD + '\n[behaviors.Again]\nstart = "tv"\ngoal = "tv"\n'
    with pytest.raises(MapError, match="same area as the start"):
        load(two)
    dup = GOOD + '\n[behaviors.Again]\nstart = "tv"\ngoal = "bed"\ncontext = "ToTV"\n'
    with pytest.raises(MapError, match="behaviors.Again.context: context 'ToTV' is already used by 'ToTV'"):
        load(dup)
    dup_goal = GOOD + '\n[areas.sofa]\nx = 7.0\ny = 1.5\n[behaviors.Again]\nstart = "sofa"\ngoal = "tv"\n'
    with pytest.raises(MapError, match="behaviors.Again.goal: area 'tv' is already the goal of 'ToTV'"):
        load(dup_goal)


def test_unreadable_files(tmp_path):
    with pytest.raises(MapError, match="no such map file"):
        load_map(tmp_path / "nope.toml")
    bad = tmp_path / "bin.toml"
    bad.write_bytes(b"\xff\xfe\x00")
    with pytest.raises(MapError, match="bin.toml: cannot read map file"):
        load_map(bad)


def test_unknown_lookups_name_the_known_ones(default_plan):
    with pytest.raises(MapError, match="unknown area 'attic'.*storage"):
        default_plan.area("attic")
    with pytest.raises(MapError, match="no behavior has goal 'bed'"):
        default_plan.behavior_for_goal("bed")
