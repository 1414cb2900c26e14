"""Floor plans: a human-editable TOML file -> a validated, immutable :class:`FloorPlan`.

The packaged default (``psl_repro/data/apartment.toml``) and a user's ``--map FILE`` go
through the same code path; ``load_map_from_source`` rebuilds a plan from the TOML text kept
in a log's ``maps`` table. The file format is documented at the top of the default file.

Novel routes (``[routes.<name>]``, docs/recognition.md) are driven only for ``recognize``. A
map may name them itself, or they come from a routes file checked against a map
(:func:`load_routes`); the default apartment's are in ``psl_repro/data/apartment-novel-routes.toml``,
because the map_id hashes the map's text and every logged run_id holds it.

Every problem raises :class:`psl_repro.errors.MapError` with one line that names the file,
the key and the problem, e.g. ``map.toml: behaviors.ToTV.start: unknown area 'bedd'``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from psl_repro.errors import MapError
from psl_repro.world import geometry as geo
from psl_repro.world.kinematics import ROBOT_RADIUS

DEFAULT_MAP = "apartment.toml"
#: the default apartment's novel routes (docs/recognition.md): a file of its own, so the map's text
#: and with it map_id and every logged run_id stay as they were
DEFAULT_ROUTES = "apartment-novel-routes.toml"
#: bounds on every number of a plan (docs/world.md): coordinates within +-COORD_LIMIT m,
#: radii in (0, RADIUS_LIMIT] m, headings within +-HEADING_LIMIT degrees
COORD_LIMIT = 1000.0
RADIUS_LIMIT = 10.0
HEADING_LIMIT = 360.0
#: a route must keep this far from walls and furniture: the robot's radius plus a margin
ROUTE_CLEARANCE = ROBOT_RADIUS + 0.05

_TOP_KEYS = {"name", "description", "goal_radius", "walls", "furniture", "areas", "behaviors", "rooms", "movable",
             "routes"}
_ROOM_KEYS = {"rect", "polygon"}
_WALL_KEYS = {"points", "closed"}
_FURNITURE_KEYS = {"name", "rect", "polygon"}
_AREA_KEYS = {"x", "y", "heading_deg", "radius", "label"}
_BEHAVIOR_KEYS = {"context", "start", "goal", "route"}
_ROUTE_KEYS = {"start", "goal", "route"}
_ROUTES_FILE_KEYS = {"description", "routes"}


@dataclass(frozen=True)
class Area:
    name: str
    x: float
    y: float
    radius: float
    heading: float  # rad, the start heading when a trial or demonstration starts here
    label: int  # the number printed on the map (paper, Figure 4)

    @property
    def pose(self) -> tuple[float, float, float]:
        return self.x, self.y, self.heading


@dataclass(frozen=True)
class Furniture:
    name: str
    polygon: np.ndarray = field(repr=False)  # (K, 2), counter-clockwise


@dataclass(frozen=True)
class Room:
    """A named region of the plan (for analysis only: rooms do not change the world)."""

    name: str
    polygon: np.ndarray = field(repr=False)  # (K, 2), counter-clockwise


@dataclass(frozen=True, eq=False)
class Behavior:
    name: str
    context: str
    start: str
    goal: str
    route: np.ndarray = field(repr=False)  # (K, 2): start centre, waypoints..., goal centre

    @property
    def length(self) -> float:
        return geo.path_length(self.route)


@dataclass(frozen=True, eq=False)
class Route(Behavior):
    """A novel route (``[routes.<name>]``): never demonstrated, only driven by the teleoperator
    for ``recognize`` (docs/recognition.md). It is driven exactly as a behaviour is, so it is
    one; its ``context`` is its truth for recognition: the context of the behaviour whose goal
    area is the route's goal."""


@dataclass(frozen=True, eq=False)
class FloorPlan:
    name: str
    source: str = field(repr=False)
    map_id: str
    path: Path | None
    walls: tuple[np.ndarray, ...] = field(repr=False)  # polylines (K, 2)
    furniture: tuple[Furniture, ...] = field(repr=False)
    areas: dict[str, Area] = field(repr=False)
    behaviors: tuple[Behavior, ...] = field(repr=False)
    goal_radius: float
    segments: np.ndarray = field(repr=False)  # (S, 4) every static segment: walls, then furniture
    segment_owner: tuple[str, ...] = field(repr=False)  # "wall" or "furniture '<name>'" per segment
    one_sided: np.ndarray = field(repr=False)  # (S,) True for furniture edges (closed, counter-clockwise)
    description: str = ""
    rooms: dict[str, Room] = field(default_factory=dict, repr=False)  # optional [rooms.<name>]
    movable: tuple[str, ...] = ()  # optional movable = [...]: furniture a trial may displace
    routes: tuple[Route, ...] = field(default=(), repr=False)  # optional [routes.<name>]: novel routes

    def displaced(self, offsets: dict[str, tuple[float, float]]) -> "FloorPlan":
        """This plan with furniture ``name`` shifted by ``offsets[name]`` (m); walls, areas and
        routes stay (a test world with furniture moved, docs/perturbations.md)."""
        if not offsets:
            return self
        furniture = tuple(Furniture(f.name, f.polygon + np.asarray(offsets[f.name], float)) if f.name in offsets else f
                          for f in self.furniture)
        n_wall = sum(o == "wall" for o in self.segment_owner)
        segs = np.vstack([self.segments[:n_wall]] + [geo.polyline_segments(f.polygon, closed=True) for f in furniture])
        segs.flags.writeable = False
        return dataclasses.replace(self, furniture=furniture, segments=segs)

    # -- look-ups -------------------------------------------------------------------------
    def area(self, name: str) -> Area:
        try:
            return self.areas[name]
        except KeyError:
            raise MapError(f"{self.name}: unknown area {name!r} (known: {', '.join(self.areas)})") from None

    def area_pose(self, name: str) -> tuple[float, float, float]:
        """(x, y, theta) of an area's centre and start heading."""
        return self.area(name).pose

    def behavior(self, name: str) -> Behavior:
        for b in self.behaviors:
            if b.name == name:
                return b
        raise MapError(f"{self.name}: unknown behavior {name!r} (known: {', '.join(self.behavior_names)})")

    def behavior_for_goal(self, goal_area: str) -> Behavior:
        for b in self.behaviors:
            if b.goal == goal_area:
                return b
        raise MapError(f"{self.name}: no behavior has goal {goal_area!r} (goals: {', '.join(self.goal_areas)})")

    @property
    def behavior_names(self) -> tuple[str, ...]:
        return tuple(b.name for b in self.behaviors)

    @property
    def contexts(self) -> tuple[str, ...]:
        return tuple(b.context for b in self.behaviors)

    @property
    def start_areas(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(b.start for b in self.behaviors))

    @property
    def goal_areas(self) -> tuple[str, ...]:
        return tuple(b.goal for b in self.behaviors)

    def goal_circle(self, name: str) -> tuple[float, float, float]:
        a = self.area(name)
        return a.x, a.y, a.radius

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        s = self.segments
        return (float(min(s[:, 0].min(), s[:, 2].min())), float(min(s[:, 1].min(), s[:, 3].min())),
                float(max(s[:, 0].max(), s[:, 2].max())), float(max(s[:, 1].max(), s[:, 3].max())))

    def clearance(self, points) -> np.ndarray:
        """Distance from each point (N, 2) to the nearest wall or furniture edge."""
        return geo.clearance(points, self.segments)

    def in_room(self, name: str, points) -> np.ndarray:
        """Whether each point (N, 2) lies in room ``name``."""
        try:
            room = self.rooms[name]
        except KeyError:
            raise MapError(f"{self.name}: unknown room {name!r} (known: {', '.join(self.rooms) or 'none'})") from None
        return geo.point_in_polygon(np.asarray(points, dtype=float).reshape(-1, 2), room.polygon)

    def room_of(self, points) -> np.ndarray:
        """The name of the room holding each point (N, 2), or None (first listed room wins)."""
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        out = np.full(len(pts), None, dtype=object)
        for name, room in reversed(list(self.rooms.items())):
            out[geo.point_in_polygon(pts, room.polygon)] = name
        return out

    def inside_furniture(self, points) -> np.ndarray:
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        out = np.zeros(len(pts), dtype=bool)
        for f in self.furniture:
            out |= geo.point_in_polygon(pts, f.polygon)
        return out


# -- loading ------------------------------------------------------------------------------
def default_map_source() -> str:
    return resources.files("psl_repro").joinpath("data", DEFAULT_MAP).read_text(encoding="utf-8")


def load_map(path: str | Path | None = None) -> FloorPlan:
    """Load and validate a floor plan; ``None`` loads the packaged default apartment."""
    if path is None:
        return load_map_from_source(default_map_source(), DEFAULT_MAP)
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise MapError(f"{path}: no such map file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise MapError(f"{path}: cannot read map file ({exc.__class__.__name__}: {exc})") from None
    return load_map_from_source(text, str(path), path=p)


def load_map_from_source(text: str, name: str = "map.toml", path: Path | None = None) -> FloorPlan:
    """Parse and validate TOML text; ``name`` labels error messages (usually the file name)."""
    from psl_repro.tomlfile import parse

    doc = parse(text, name, MapError)
    return _Builder(name, text, path).build(doc)


def load_routes(path: str | Path, plan: FloorPlan) -> tuple[Route, ...]:
    """A routes file (only ``[routes.<name>]`` tables, docs/recognition.md) checked against ``plan``."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise MapError(f"{path}: no such routes file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise MapError(f"{path}: cannot read routes file ({exc.__class__.__name__}: {exc})") from None
    return load_routes_from_source(text, plan, str(path))


def load_routes_from_source(text: str, plan: FloorPlan, name: str = "routes.toml") -> tuple[Route, ...]:
    from psl_repro.tomlfile import parse

    return _Builder(name, text, None).build_routes(parse(text, name, MapError), plan)


def default_routes(plan: FloorPlan) -> tuple[Route, ...]:
    """The packaged novel routes when ``plan`` is the default apartment (same map_id), else none."""
    if plan.map_id != load_map().map_id:
        return ()
    text = resources.files("psl_repro").joinpath("data", DEFAULT_ROUTES).read_text(encoding="utf-8")
    return load_routes_from_source(text, plan, DEFAULT_ROUTES)


class _Builder:
    def __init__(self, label: str, source: str, path: Path | None):
        self.label = label
        self.source = source
        self.path = path

    def fail(self, key: str, msg: str):
        raise MapError(f"{self.label}: {key}: {msg}" if key else f"{self.label}: {msg}")

    # -- typed getters --------------------------------------------------------------------
    def number(self, value, key: str, limit: float = COORD_LIMIT, unit: str = "m") -> float:
        """A finite number within +-limit."""
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            self.fail(key, f"expected a number, got {value!r}")
        if abs(value) > limit:
            self.fail(key, f"must lie within -{limit:g} .. {limit:g} {unit}, got {value!r}")
        return float(value)

    def positive(self, value, key: str, limit: float = RADIUS_LIMIT) -> float:
        v = self.number(value, key, limit=math.inf)
        if v <= 0:
            self.fail(key, f"must be > 0, got {value!r}")
        if v > limit:
            self.fail(key, f"must be <= {limit:g} m, got {value!r}")
        return v

    def circle_radius(self, value, key: str) -> float:
        """An area's circle: it must hold the robot, or no run could ever reach it (docs/failure.md)."""
        v = self.positive(value, key)
        if v < ROBOT_RADIUS:
            self.fail(key, f"must be >= {ROBOT_RADIUS:g} m (the robot's radius: the circle must hold the robot), "
                           f"got {value!r}")
        return v

    def string(self, value, key: str) -> str:
        if not isinstance(value, str) or not value.strip():
            self.fail(key, f"expected a non-empty string, got {value!r}")
        return value

    def table(self, value, key: str) -> dict:
        if not isinstance(value, dict):
            self.fail(key, f"expected a table, got {type(value).__name__}")
        return value

    def keys(self, d: dict, allowed: set[str], key: str, required: tuple[str, ...] = ()) -> None:
        for k in d:
            if k not in allowed:
                self.fail(f"{key}.{k}" if key else k, f"unknown key (expected one of: {', '.join(sorted(allowed))})")
        for k in required:
            if k not in d:
                self.fail(f"{key}.{k}" if key else k, "missing")

    def points(self, value, key: str, min_points: int) -> np.ndarray:
        if not isinstance(value, list):
            self.fail(key, f"expected a list of [x, y] points, got {type(value).__name__}")
        pts = []
        for i, p in enumerate(value):
            if not isinstance(p, list) or len(p) != 2:
                self.fail(f"{key}[{i}]", f"expected [x, y], got {p!r}")
            pts.append((self.number(p[0], f"{key}[{i}]"), self.number(p[1], f"{key}[{i}]")))
        if len(pts) < min_points:
            self.fail(key, f"needs at least {min_points} points, got {len(pts)}")
        return np.array(pts, dtype=float).reshape(-1, 2)

    # -- sections -------------------------------------------------------------------------
    def build(self, doc: dict) -> FloorPlan:
        self.keys(doc, _TOP_KEYS, "", required=("walls", "areas", "behaviors"))
        name = self.string(doc["name"], "name") if "name" in doc else Path(self.label).stem
        description = self.string(doc["description"], "description") if "description" in doc else ""
        goal_radius = self.circle_radius(doc.get("goal_radius", 0.7), "goal_radius")

        walls, wall_segs = self.walls(doc["walls"])
        furniture = self.furniture(doc.get("furniture", []))
        segs = [wall_segs] + [geo.polyline_segments(f.polygon, closed=True) for f in furniture]
        owners = ["wall"] * len(wall_segs)
        for f in furniture:
            owners += [f"furniture {f.name!r}"] * len(f.polygon)
        segments = np.vstack(segs)
        segments.flags.writeable = False
        one_sided = np.array([o != "wall" for o in owners], dtype=bool)
        one_sided.flags.writeable = False
        self._segments, self._owners, self._furniture = segments, owners, furniture

        areas = self.areas(doc["areas"], goal_radius)
        behaviors = self.behaviors(doc["behaviors"], areas)
        self.check_goal_circles(areas, behaviors)
        rooms = self.rooms(doc.get("rooms", {}))
        movable = self.movable(doc.get("movable", []), furniture)
        routes = self.routes(doc.get("routes", {}), areas, behaviors)
        map_id = hashlib.sha256(self.source.encode("utf-8")).hexdigest()[:12]
        return FloorPlan(name=name, source=self.source, map_id=map_id, path=self.path, walls=tuple(walls),
                         furniture=tuple(furniture), areas=areas, behaviors=tuple(behaviors),
                         goal_radius=goal_radius, segments=segments, segment_owner=tuple(owners), one_sided=one_sided,
                         description=description, rooms=rooms, movable=movable, routes=tuple(routes))

    def build_routes(self, doc: dict, plan: FloorPlan) -> tuple[Route, ...]:
        """A routes file's ``[routes.<name>]`` tables, checked against ``plan``'s walls, furniture,
        areas and behaviours."""
        self.keys(doc, _ROUTES_FILE_KEYS, "", required=("routes",))
        if "description" in doc:
            self.string(doc["description"], "description")
        self._segments, self._owners, self._furniture = plan.segments, list(plan.segment_owner), list(plan.furniture)
        routes = self.routes(doc["routes"], plan.areas, plan.behaviors, taken=tuple(r.name for r in plan.routes))
        if not routes:
            self.fail("routes", "needs at least one route ([routes.<name>] with start, goal and route)")
        return tuple(routes)

    def walls(self, value) -> tuple[list[np.ndarray], np.ndarray]:
        if not isinstance(value, list) or not value:
            self.fail("walls", "expected a non-empty array of tables ([[walls]] with points = [[x, y], ...])")
        lines, segs = [], []
        for i, w in enumerate(value):
            key = f"walls[{i}]"
            w = self.table(w, key)
            self.keys(w, _WALL_KEYS, key, required=("points",))
            pts = self.points(w["points"], f"{key}.points", 2)
            closed = w.get("closed", False)
            if not isinstance(closed, bool):
                self.fail(f"{key}.closed", f"expected true or false, got {closed!r}")
            s = geo.polyline_segments(pts, closed=closed)
            zero = np.hypot(s[:, 2] - s[:, 0], s[:, 3] - s[:, 1]) < 1e-9
            if zero.any():
                self.fail(f"{key}.points", f"repeated point {pts[int(np.argmax(zero))].tolist()}")
            lines.append(np.vstack([pts, pts[:1]]) if closed else pts)
            segs.append(s)
        for a in lines:
            a.flags.writeable = False
        return lines, np.vstack(segs)

    def furniture(self, value) -> list[Furniture]:
        if not isinstance(value, list):
            self.fail("furniture", "expected an array of tables ([[furniture]])")
        out, names = [], set()
        for i, f in enumerate(value):
            key = f"furniture[{i}]"
            f = self.table(f, key)
            self.keys(f, _FURNITURE_KEYS, key)
            name = self.string(f["name"], f"{key}.name") if "name" in f else f"item{i}"
            if name in names:
                self.fail(f"{key}.name", f"duplicate furniture name {name!r}")
            names.add(name)
            poly = self.shape(f, key)
            poly.flags.writeable = False
            out.append(Furniture(name=name, polygon=poly))
        return out

    def shape(self, f: dict, key: str) -> np.ndarray:
        """The polygon of a table with exactly one of rect or polygon (counter-clockwise)."""
        if ("rect" in f) == ("polygon" in f):
            self.fail(key, "needs exactly one of rect = [xmin, ymin, xmax, ymax] or polygon = [[x, y], ...]")
        if "rect" in f:
            r = f["rect"]
            if not isinstance(r, list) or len(r) != 4:
                self.fail(f"{key}.rect", f"expected [xmin, ymin, xmax, ymax], got {r!r}")
            x0, y0, x1, y1 = (self.number(v, f"{key}.rect") for v in r)
            if not (x0 < x1 and y0 < y1):
                self.fail(f"{key}.rect", f"needs xmin < xmax and ymin < ymax, got {r!r}")
            return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=float)
        poly = self.points(f["polygon"], f"{key}.polygon", 3)
        area = geo.polygon_area(poly)
        if abs(area) < 1e-6:
            self.fail(f"{key}.polygon", "has zero area")
        return poly[::-1].copy() if area < 0 else poly

    def movable(self, value, furniture: list[Furniture]) -> tuple[str, ...]:
        if not isinstance(value, list):
            self.fail("movable", f"expected a list of furniture names, got {value!r}")
        names = [f.name for f in furniture]
        for i, v in enumerate(value):
            if not isinstance(v, str) or v not in names:
                self.fail(f"movable[{i}]", f"unknown furniture {v!r} (known: {', '.join(names) or 'none'})")
        if len(set(value)) != len(value):
            self.fail("movable", f"repeated name in {value!r}")
        return tuple(value)

    def rooms(self, value) -> dict[str, Room]:
        value = self.table(value, "rooms")
        xmin, ymin, xmax, ymax = self._bounds()
        out: dict[str, Room] = {}
        for name, r in value.items():
            key = f"rooms.{name}"
            r = self.table(r, key)
            self.keys(r, _ROOM_KEYS, key)
            poly = self.shape(r, key)
            outside = (poly[:, 0] < xmin - 1e-9) | (poly[:, 0] > xmax + 1e-9) | (poly[:, 1] < ymin - 1e-9) | (poly[:, 1] > ymax + 1e-9)
            if outside.any():
                x, y = poly[int(np.argmax(outside))]
                self.fail(key, f"corner ({x:g}, {y:g}) lies outside the walls")
            poly.flags.writeable = False
            out[name] = Room(name=name, polygon=poly)
        return out

    def where(self, x: float, y: float) -> tuple[float, str]:
        """Clearance at a point and the owner of the nearest segment."""
        d = geo.point_segment_distance(np.array([[x, y]]), self._segments)[0]
        j = int(np.argmin(d))
        return float(d[j]), self._owners[j]

    def areas(self, value, goal_radius: float) -> dict[str, Area]:
        value = self.table(value, "areas")
        if not value:
            self.fail("areas", "needs at least one area")
        out: dict[str, Area] = {}
        labels: dict[int, str] = {}
        xmin, ymin, xmax, ymax = self._bounds()
        for name, a in value.items():
            key = f"areas.{name}"
            a = self.table(a, key)
            self.keys(a, _AREA_KEYS, key, required=("x", "y"))
            x, y = self.number(a["x"], f"{key}.x"), self.number(a["y"], f"{key}.y")
            heading = math.radians(self.number(a.get("heading_deg", 0.0), f"{key}.heading_deg",
                                               limit=HEADING_LIMIT, unit="degrees"))
            radius = self.circle_radius(a.get("radius", goal_radius), f"{key}.radius")
            if "label" in a:
                label = a["label"]
                if isinstance(label, bool) or not isinstance(label, int) or label < 1:
                    self.fail(f"{key}.label", f"expected a positive integer, got {label!r}")
            else:  # the smallest number no area claims
                taken = set(labels) | {v.get("label") for v in value.values() if isinstance(v, dict)}
                label = next(n for n in range(1, len(value) + len(taken) + 2) if n not in taken)
            if label in labels:
                self.fail(f"{key}.label", f"label {label} is already used by area {labels[label]!r}")
            labels[label] = name
            if not (xmin <= x <= xmax and ymin <= y <= ymax):
                self.fail(key, f"centre ({x:g}, {y:g}) lies outside the walls")
            for f in self._furniture:
                if geo.point_in_polygon(np.array([[x, y]]), f.polygon)[0]:
                    self.fail(key, f"centre ({x:g}, {y:g}) is inside furniture {f.name!r}")
            d, owner = self.where(x, y)
            if d < ROBOT_RADIUS:
                self.fail(key, f"centre ({x:g}, {y:g}) is {d:.2f} m from a {owner.split()[0]} "
                               f"({owner}); the robot (radius {ROBOT_RADIUS:.2f} m) does not fit")
            out[name] = Area(name=name, x=x, y=y, radius=radius, heading=heading, label=label)
        return out

    def _bounds(self) -> tuple[float, float, float, float]:
        s = self._segments
        return (min(s[:, 0].min(), s[:, 2].min()), min(s[:, 1].min(), s[:, 3].min()),
                max(s[:, 0].max(), s[:, 2].max()), max(s[:, 1].max(), s[:, 3].max()))

    def behaviors(self, value, areas: dict[str, Area]) -> list[Behavior]:
        value = self.table(value, "behaviors")
        if not value:
            self.fail("behaviors", "needs at least one behavior")
        out: list[Behavior] = []
        goals: dict[str, str] = {}
        contexts: dict[str, str] = {}
        xmin, ymin, xmax, ymax = self._bounds()
        for name, b in value.items():
            key = f"behaviors.{name}"
            b = self.table(b, key)
            self.keys(b, _BEHAVIOR_KEYS, key, required=("start", "goal"))
            context = self.string(b.get("context", name), f"{key}.context")
            ends = self.ends(b, key, areas)
            if ends["goal"] in goals:
                self.fail(f"{key}.goal", f"area {ends['goal']!r} is already the goal of {goals[ends['goal']]!r}; "
                                         "each goal picks one context")
            goals[ends["goal"]] = name
            if context in contexts:
                self.fail(f"{key}.context", f"context {context!r} is already used by {contexts[context]!r}")
            contexts[context] = name
            route = self.route(b, key, areas, ends, (xmin, ymin, xmax, ymax))
            out.append(Behavior(name=name, context=context, start=ends["start"], goal=ends["goal"], route=route))
        return out

    def ends(self, b: dict, key: str, areas: dict[str, Area]) -> dict[str, str]:
        """The start and goal area names of a behaviour's or a route's table."""
        ends = {}
        for end in ("start", "goal"):
            area = self.string(b[end], f"{key}.{end}")
            if area not in areas:
                self.fail(f"{key}.{end}", f"unknown area {area!r} (known: {', '.join(areas)})")
            ends[end] = area
        if ends["start"] == ends["goal"]:
            self.fail(f"{key}.goal", f"is the same area as the start ({ends['goal']!r})")
        return ends

    def route(self, b: dict, key: str, areas: dict[str, Area], ends: dict[str, str], bounds) -> np.ndarray:
        """Start centre, the table's waypoints, goal centre: checked (check_route), read-only."""
        waypoints = self.points(b.get("route", []), f"{key}.route", 0)
        s, g = areas[ends["start"]], areas[ends["goal"]]
        route = np.vstack([[s.x, s.y], waypoints, [g.x, g.y]])
        keep = np.concatenate([[True], np.hypot(*np.diff(route, axis=0).T) > 1e-9])
        route = route[keep]
        self.check_route(route, f"{key}.route", bounds)
        route.flags.writeable = False
        return route

    def routes(self, value, areas: dict[str, Area], behaviors, taken: tuple[str, ...] = ()) -> list[Route]:
        """Novel routes (docs/recognition.md): checked as behaviours' routes are; the truth of
        each is the context of the behaviour whose goal area is the route's goal."""
        value = self.table(value, "routes")
        by_goal = {b.goal: b for b in behaviors}
        names = {b.name for b in behaviors}
        out: list[Route] = []
        for name, r in value.items():
            key = f"routes.{name}"
            r = self.table(r, key)
            self.keys(r, _ROUTE_KEYS, key, required=("start", "goal"))
            if name in names:
                self.fail(key, f"{name!r} is already the name of a behavior; a novel route needs its own name")
            if name in taken:
                self.fail(key, f"the map already names a route {name!r}")
            ends = self.ends(r, key, areas)
            if ends["goal"] not in by_goal:
                self.fail(f"{key}.goal", f"no behavior ends at area {ends['goal']!r}, so the route has no true context "
                                         f"(goals of behaviors: {', '.join(by_goal)})")
            route = self.route(r, key, areas, ends, self._bounds())
            out.append(Route(name=name, context=by_goal[ends["goal"]].context, start=ends["start"], goal=ends["goal"],
                             route=route))
        return out

    def check_goal_circles(self, areas: dict[str, Area], behaviors: list[Behavior]) -> None:
        """Goal circles must be apart, and no start may lie in another area's goal circle:
        otherwise a trial could reach two goals at once, or one at its first step."""
        goals = [areas[b.goal] for b in behaviors]
        for s in dict.fromkeys(areas[b.start] for b in behaviors):
            for g in goals:
                d = math.hypot(s.x - g.x, s.y - g.y)
                if g.name != s.name and d < g.radius:
                    self.fail(f"areas.{s.name}", f"start pose ({s.x:g}, {s.y:g}) lies inside the goal circle of "
                                                 f"{g.name!r} ({d:.2f} m from its centre, radius {g.radius:g} m)")
        for i, g in enumerate(goals):
            for h in goals[:i]:
                d = math.hypot(g.x - h.x, g.y - h.y)
                if d < g.radius + h.radius:
                    self.fail(f"areas.{g.name}", f"goal circle (radius {g.radius:g} m) overlaps the goal circle of "
                                                 f"{h.name!r} (radius {h.radius:g} m); their centres are {d:.2f} m apart")

    def check_route(self, route: np.ndarray, key: str, bounds) -> None:
        xmin, ymin, xmax, ymax = bounds
        for x, y in route:
            if not (xmin <= x <= xmax and ymin <= y <= ymax):
                self.fail(key, f"point ({x:g}, {y:g}) leaves the walls")
        legs = geo.polyline_segments(route)
        cross = geo.segments_intersect(legs, self._segments)
        for i, leg in enumerate(legs):
            leg_txt = f"leg ({leg[0]:g}, {leg[1]:g}) -> ({leg[2]:g}, {leg[3]:g})"
            if cross[i].any():
                j = int(np.argmax(cross[i]))
                self.fail(key, f"{leg_txt} crosses a {self._owners[j].split()[0]} ({self._owners[j]})")
            pts, _ = geo.resample_path(leg.reshape(2, 2), 0.05)
            pts = np.vstack([pts, leg[2:]])
            d = geo.point_segment_distance(pts, self._segments)
            k, j = np.unravel_index(int(np.argmin(d)), d.shape)
            if d[k, j] < ROUTE_CLEARANCE:
                self.fail(key, f"{leg_txt} passes {d[k, j]:.2f} m from {self._owners[j]} at "
                               f"({pts[k, 0]:.2f}, {pts[k, 1]:.2f}); routes need {ROUTE_CLEARANCE:.2f} m "
                               f"(robot radius {ROBOT_RADIUS:.2f} m + margin)")
