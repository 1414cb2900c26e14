"""Sweep grid files: parse, validate, expand into points with stable ids (docs/sweeps.md).

A grid file is TOML::

    profile = "paper"          # or "quick"
    max_steps = 1000           # optional, the trial step limit of every point (docs/settings.md)
    point_reports = true       # optional: each point also draws its figures and report
    [grid]
    seed = [0, 1, 2]
    lam_other = [0, 0.1, 1]

Every combination of the ``[grid]`` lists is one point. Any error is a one-line UsageError
naming the key or value, raised before anything runs.
"""

from __future__ import annotations

import itertools
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from psl_repro.errors import UsageError
from psl_repro.settings import Setting

#: Point ids (and point folders) list their keys in this order, fixed so that existing sweeps
#: resume; a grid key defined later follows these, in the order of psl_repro.config.SETTINGS.
POINT_ID_ORDER = ("learner", "confidence", "selection", "overt_history", "fallback", "overt_first_event", "lam_other",
                  "laser_width", "alpha_hat", "train_skip", "train_order", "epochs", "repetitions", "seed")


def _grid_settings() -> dict[str, Setting]:
    """The settings a ``[grid]`` may vary (``grid="list"`` in their definition), by name."""
    from psl_repro.config import SETTINGS

    return {s.name: s for group in SETTINGS.values() for s in group if s.grid == "list"}


def _grid_keys() -> tuple[str, ...]:
    known = _grid_settings()
    return tuple(k for k in POINT_ID_ORDER if k in known) + tuple(k for k in known if k not in POINT_ID_ORDER)


#: Grid keys in canonical order (point ids list them in this order).
GRID_KEYS = _grid_keys()
#: Settings a grid file may give at its top level (one value for every point), and the sweep's own keys.
TOP_SETTINGS = ("profile", "max_steps")
TOP_KEYS = ("profile", "max_steps", "point_reports", "description", "grid")
#: the most points a grid may have: the largest shipped grid has 18; 1,000 paper-profile
#: points are about a week on two cores (docs/sweeps.md)
MAX_POINTS = 1000


def check_grid_value(key: str, v):
    """A ``[grid]`` value checked against its setting's definition (UsageError naming key and value)."""
    s = _grid_settings()[key]
    try:
        s.check(v, f"grid {key}")
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    return float(v) if s.kind is float else v


@dataclass(frozen=True)
class Point:
    point_id: str
    values: tuple  # ((key, value), ...) in GRID_KEYS order

    def as_dict(self) -> dict:
        return dict(self.values)


@dataclass(frozen=True)
class Grid:
    profile: str
    keys: tuple[str, ...]  # in GRID_KEYS order
    values: dict  # key -> list of values, in file order
    max_steps: int = field(default_factory=lambda: _max_steps().default)
    point_reports: bool = True
    description: str = ""

    def points(self) -> list[Point]:
        out, seen = [], {}
        for combo in itertools.product(*(self.values[k] for k in self.keys)):
            vals = tuple(zip(self.keys, combo))
            p = Point(point_id(vals), vals)
            # ids name folders: two that differ only in case would share one on some file systems
            twin = seen.setdefault(p.point_id.casefold(), p)
            if twin is not p:
                raise UsageError(f"grid: points {dict(twin.values)} and {dict(vals)} would share the point id "
                                 f"{p.point_id!r}; make the values distinct")
            out.append(p)
        return out

    def to_dict(self) -> dict:
        return {"profile": self.profile, "max_steps": self.max_steps, "point_reports": self.point_reports,
                "grid": {k: list(self.values[k]) for k in self.keys}}


def _max_steps() -> Setting:
    from psl_repro.config import find

    return find("max_steps")


def format_value(v) -> str:
    """Short (``0.1``, ``1e-05``) where that reads back as the same number, else full precision:
    distinct values never share a point id or a folder (docs/sweeps.md)."""
    if isinstance(v, float):
        short = f"{v:g}"
        return short if float(short) == v else repr(v)
    return str(v)


def point_id(values) -> str:
    """Readable and stable: ``key=value`` pairs in canonical key order, joined by commas."""
    return ",".join(f"{k}={format_value(v)}" for k, v in values) or "default"


def parse_grid(data: dict, source: str = "grid") -> Grid:
    from psl_repro.trials.conditions import get_profile

    if not isinstance(data, dict):
        raise UsageError(f"{source}: not a TOML table")
    for k in data:
        if k not in TOP_KEYS:
            raise UsageError(f"{source}: unknown key {k!r} (known: {', '.join(TOP_KEYS)})")
    if "profile" not in data:
        raise UsageError(f"{source}: missing key 'profile' (\"quick\" or \"paper\")")
    if not isinstance(data["profile"], str):
        raise UsageError(f"{source}: profile must be a string, got {data['profile']!r}")
    get_profile(data["profile"])
    max_steps = data.get("max_steps", _max_steps().default)
    try:
        _max_steps().check(max_steps, f"{source}: max_steps")
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    reports = data.get("point_reports", True)
    if not isinstance(reports, bool):
        raise UsageError(f"{source}: point_reports must be true or false, got {reports!r}")
    desc = data.get("description", "")
    if not isinstance(desc, str):
        raise UsageError(f"{source}: description must be a string, got {desc!r}")
    grid = data.get("grid")
    if not isinstance(grid, dict) or not grid:
        raise UsageError(f"{source}: needs a non-empty [grid] table of lists")
    values = {}
    for k, v in grid.items():
        if k not in GRID_KEYS:
            raise UsageError(f"grid: unknown key {k!r} (known: {', '.join(GRID_KEYS)})")
        if not isinstance(v, list) or not v:
            raise UsageError(f"grid {k}: must be a non-empty list, got {v!r}")
        vals = [check_grid_value(k, x) for x in v]
        if len(set(vals)) != len(vals):
            raise UsageError(f"grid {k}: repeated value in {v!r}")
        values[k] = vals
    keys = tuple(k for k in GRID_KEYS if k in values)
    n = math.prod(len(values[k]) for k in keys)  # counted, not expanded: a 10^10-point grid is refused at once
    if n > MAX_POINTS:
        sizes = " x ".join(f"{len(values[k])} {k}" for k in keys)
        raise UsageError(f"{source}: {sizes} = {n:,} points; a sweep runs at most {MAX_POINTS:,} "
                         "(split the grid into several sweeps)")
    return Grid(data["profile"], keys, values, max_steps, reports, desc)


def load_grid(path: str | Path) -> Grid:
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise UsageError(f"--grid {path}: cannot read ({exc.strerror or exc})") from None
    except UnicodeDecodeError as exc:
        raise UsageError(f"--grid {path}: not UTF-8 text (byte 0x{exc.object[exc.start]:02x} at offset {exc.start}); "
                         "a grid is a TOML file") from None
    from psl_repro.tomlfile import parse

    return parse_grid(parse(text, f"--grid {path}", UsageError, first_line=True), f"--grid {path}")


def point_config(grid: Grid, point: Point, map_path: str | None = None):
    """The RunConfig of one point: the profile, with the point's values applied."""
    from psl_repro.config import PSL_OVERRIDES, SETTINGS, PSLOverrides, RunConfig
    from psl_repro.trials.runner import TrialSettings

    v = point.as_dict()
    run = {s.name: v[s.name] for s in SETTINGS["run"] if s.name in v}
    settings = {s.name: v[s.name] for s in SETTINGS["trial"] if s.name in v}
    overrides = PSLOverrides(**{k: v[k] for k in PSL_OVERRIDES if k in v})
    return RunConfig(profile=grid.profile, map_path=map_path, settings=TrialSettings(max_steps=grid.max_steps, **settings),
                     psl_overrides=overrides, **run)
