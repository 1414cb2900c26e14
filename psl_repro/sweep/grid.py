"""Sweep grid files: parse, validate, expand into points with stable ids (docs/sweeps.md).

A grid file is TOML::

    profile = "paper"          # or "quick"
    max_steps = 1000           # optional, the trial step limit of every point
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
from dataclasses import dataclass
from pathlib import Path

from psl_repro.errors import UsageError

#: Grid keys in canonical order (point ids list them in this order), with their checks.
GRID_KEYS = ("learner", "confidence", "selection", "overt_history", "fallback", "overt_first_event", "lam_other", "laser_width", "alpha_hat",
             "epochs", "repetitions", "seed")
CHOICES = {
    "learner": ("psl", "knn"),
    "confidence": ("squared", "linear"),
    "selection": ("roulette", "max"),
    "overt_history": ("events", "sensors"),
    "fallback": ("search", "straight"),
    "overt_first_event": ("no_command", "at_rest"),
}
TOP_KEYS = ("profile", "max_steps", "point_reports", "description", "grid")


def _int_at_least(lo: int):
    def check(key, v):
        if isinstance(v, bool) or not isinstance(v, int) or v < lo:
            raise UsageError(f"grid {key}: values must be integers >= {lo}, got {v!r}")
        return v
    return check


def _number(lo: float, hi: float | None = None, lo_open: bool = False):
    def check(key, v):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise UsageError(f"grid {key}: values must be numbers, got {v!r}")
        if (v <= lo if lo_open else v < lo) or (hi is not None and v > hi):
            rng = f"{'(' if lo_open else '['}{lo:g}, {hi:g}]" if hi is not None else f"{'>' if lo_open else '>='} {lo:g}"
            raise UsageError(f"grid {key}: values must lie in {rng}, got {v!r}")
        return float(v)
    return check


def _choice(key, v):
    if v not in CHOICES[key]:
        raise UsageError(f"grid {key}: unknown value {v!r} (known: {', '.join(CHOICES[key])})")
    return v


CHECKS = {
    "seed": _int_at_least(0),
    "epochs": _int_at_least(1),
    "repetitions": _int_at_least(1),
    "lam_other": _number(0.0),
    "laser_width": _number(0.0, lo_open=True),
    "alpha_hat": _number(0.0, 1.0, lo_open=True),
    **{k: _choice for k in CHOICES},
}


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
    max_steps: int = 1000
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
    max_steps = data.get("max_steps", 1000)
    if isinstance(max_steps, bool) or not isinstance(max_steps, int) or max_steps < 1:
        raise UsageError(f"{source}: max_steps must be a positive integer, got {max_steps!r}")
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
        if k not in CHECKS:
            raise UsageError(f"grid: unknown key {k!r} (known: {', '.join(GRID_KEYS)})")
        if not isinstance(v, list) or not v:
            raise UsageError(f"grid {k}: must be a non-empty list, got {v!r}")
        vals = [CHECKS[k](k, x) for x in v]
        if len(set(vals)) != len(vals):
            raise UsageError(f"grid {k}: repeated value in {v!r}")
        values[k] = vals
    keys = tuple(k for k in GRID_KEYS if k in values)
    return Grid(data["profile"], keys, values, max_steps, reports, desc)


def load_grid(path: str | Path) -> Grid:
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise UsageError(f"--grid {path}: cannot read ({exc.strerror or exc})") from None
    from psl_repro.tomlfile import parse

    return parse_grid(parse(text, f"--grid {path}", UsageError, first_line=True), f"--grid {path}")


def point_config(grid: Grid, point: Point, map_path: str | None = None):
    """The RunConfig of one point: the profile, with the point's values applied."""
    from psl_repro.experiment import PSL_OVERRIDES, RunConfig
    from psl_repro.trials.runner import TrialSettings

    v = point.as_dict()
    settings = {k: v[k] for k in ("lam_other", "overt_history", "fallback", "overt_first_event") if k in v}
    overrides = tuple(sorted((k, v[k]) for k in PSL_OVERRIDES if k in v))
    return RunConfig(profile=grid.profile, seed=v.get("seed", 0), map_path=map_path,
                     settings=TrialSettings(max_steps=grid.max_steps, **settings), epochs=v.get("epochs"),
                     repetitions=v.get("repetitions"), learner=v.get("learner", "psl"), psl_overrides=overrides)
