"""Optional [rooms.<name>] in the floor-plan format: parsing, validation, look-ups."""

import numpy as np
import pytest

from psl_repro.errors import MapError
from psl_repro.world.floorplan import load_map, load_map_from_source
from tests.world_helpers import GOOD


def load(extra: str):
    return load_map_from_source(GOOD + extra, "map.toml")


def test_map_without_rooms_has_none():
    plan = load("")
    assert plan.rooms == {}
    assert list(plan.room_of([[1.0, 1.0]])) == [None]


def test_rect_and_polygon_rooms():
    plan = load("""
[rooms.west]
rect = [0, 0, 5, 6]

[rooms.east]
polygon = [[10, 0], [10, 6], [5, 6], [5, 0]]   # clockwise: stored counter-clockwise
""")
    assert set(plan.rooms) == {"west", "east"}
    east = plan.rooms["east"].polygon
    assert np.sum(east[:, 0] * np.roll(east[:, 1], -1) - np.roll(east[:, 0], -1) * east[:, 1]) > 0
    pts = [[1, 1], [7, 5], [-1, 3]]
    assert list(plan.room_of(pts)) == ["west", "east", None]
    assert list(plan.in_room("east", pts)) == [False, True, False]
    with pytest.raises(MapError, match="unknown room 'attic'"):
        plan.in_room("attic", pts)


@pytest.mark.parametrize("extra, message", [
    ("[rooms.a]\n", "rooms.a: needs exactly one of rect"),
    ("[rooms.a]\nrect = [0, 0, 1, 1]\npolygon = [[0, 0], [1, 0], [1, 1]]\n", "rooms.a: needs exactly one"),
    ("[rooms.a]\nrect = [2, 0, 1, 1]\n", "rooms.a.rect: needs xmin < xmax"),
    ("[rooms.a]\nrect = [0, 0, 1]\n", "rooms.a.rect: expected [xmin, ymin, xmax, ymax]"),
    ("[rooms.a]\npolygon = [[0, 0], [1, 1], [2, 2]]\n", "rooms.a.polygon: has zero area"),
    ("[rooms.a]\nrect = [0, 0, 20, 1]\n", "rooms.a: corner (20, 0) lies outside the walls"),
    ("[rooms.a]\nrect = [0, 0, 1, 1]\ncolour = 'red'\n", "rooms.a.colour: unknown key"),
    ("rooms = 3\n", "rooms: expected a table"),
])
def test_bad_rooms_get_one_clear_error(extra, message):
    # a top-level key must come before the first table; rooms = 3 is prepended
    text = extra + GOOD if extra.startswith("rooms =") else GOOD + extra
    with pytest.raises(MapError) as err:
        load_map_from_source(text, "map.toml")
    assert message in str(err.value)
    assert str(err.value).startswith("map.toml: ")


def test_default_apartment_rooms_hold_their_areas():
    plan = load_map()
    assert {"storage", "bedroom", "bathroom", "hall", "kitchen", "living_room", "corridor", "lobby"} <= set(plan.rooms)
    assert np.allclose(plan.rooms["storage"].polygon.min(axis=0), [-4.2, -1.8])
    assert np.allclose(plan.rooms["storage"].polygon.max(axis=0), [-0.9, 0.6])
    where = {a.name: plan.room_of([[a.x, a.y]])[0] for a in plan.areas.values()}
    assert where == {"storage": "storage", "kitchen": "kitchen", "bed": "bedroom", "tv": "living_room",
                     "bathroom": "bathroom", "elevator": "lobby"}
    # rooms do not overlap: sample the plan and count the rooms holding each point
    xmin, ymin, xmax, ymax = plan.bounds
    gx, gy = np.meshgrid(np.linspace(xmin + 0.013, xmax - 0.017, 80), np.linspace(ymin + 0.011, ymax - 0.019, 80))
    pts = np.column_stack([gx.ravel(), gy.ravel()])
    count = sum(plan.in_room(n, pts).astype(int) for n in plan.rooms)
    assert count.max() == 1
