"""How a setting is defined: once, with its type, default, bounds, choices, help and paper reference.

A setting is a dataclass field made with :func:`setting`; its :class:`Setting` sits in the
field's metadata. Everything else is generated from these definitions: the command-line
options (:func:`add_option`), the sweep grid's checks (``psl_repro/sweep/grid.py``), the
checks of ``TrialSettings`` and ``RunConfig`` (:func:`check_fields`), what ``--resume``
compares (:func:`result_differences`) and the table in ``docs/settings.md``
(:func:`markdown_table`). The definitions themselves are in ``psl_repro/trials/runner.py``
(``TrialSettings``) and ``psl_repro/config.py`` (``RunConfig``, the PSL overrides and the
execution options); ``psl_repro.config.SETTINGS`` lists them all.

Adding a setting is one ``setting(...)`` field; with ``cli=`` it gets an option of the
commands that take its group, with ``grid="list"`` a sweep may vary it.
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass
from typing import Any, Callable, Iterable

from psl_repro.errors import UsageError

_NO_LEGACY = object()

#: seeds are stored as DuckDB BIGINT (runs.seed, trials.seed)
SEED_MAX = 2**63 - 1
#: upper bound of the counting settings (repetitions, epochs, k): far beyond any sensible run,
#: small enough that a typo (an extra zero or three) is refused at once instead of running for days
MAX_COUNT = 10_000


@dataclass(frozen=True)
class Setting:
    """One setting. ``kind`` is int, float, str, bool or os.PathLike (a path); ``optional``: None is allowed (its
    meaning is in ``help``). ``grid``: "list" (a ``[grid]`` key), "top" (a top-level grid
    key) or None. ``results``: it can change what a run logs (``--resume`` compares it).
    ``legacy``: the value a log written before the setting existed used."""

    name: str
    kind: type
    default: Any
    help: str
    paper: str = ""
    choices: tuple = ()
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    optional: bool = False
    cli: str | None = None
    grid: str | None = None
    results: bool = True
    legacy: Any = _NO_LEGACY

    @property
    def has_legacy(self) -> bool:
        return self.legacy is not _NO_LEGACY

    def bounds_text(self) -> str:
        if self.choices:
            return " | ".join(map(str, self.choices))
        if self.lo is None and self.hi is None:
            return ""
        lo = "" if self.lo is None else f"{'(' if self.lo_open else '['}{_num(self.lo)}"
        hi = "" if self.hi is None else f"{_num(self.hi)}]"
        if self.kind is int and self.lo is not None and self.hi is not None:
            return f"{_num(self.lo)}..{_num(self.hi)}"
        if self.hi is None:
            return f"{'>' if self.lo_open else '>='} {_num(self.lo)}"
        if self.lo is None:
            return f"<= {_num(self.hi)}"
        return f"{lo}, {hi}"

    def check(self, value, label: str | None = None):
        """``value`` if it is valid, else a ValueError naming ``label`` (default: the name) and the value."""
        label = label or self.name
        if value is None and self.optional:
            return value
        if self.choices:
            if value not in self.choices:
                raise ValueError(f"{label}: unknown value {value!r} (known: {', '.join(map(str, self.choices))})")
            return value
        if self.kind in _PLAIN:
            types, what = _PLAIN[self.kind]
            if not isinstance(value, types):
                raise ValueError(f"{label}: must be {what}, got {value!r}")
            return value
        if self.kind is int:
            ok = not isinstance(value, bool) and isinstance(value, int)
        else:
            ok = not isinstance(value, bool) and isinstance(value, (int, float)) and math.isfinite(value)
        below = ok and self.lo is not None and (value <= self.lo if self.lo_open else value < self.lo)
        above = ok and self.hi is not None and value > self.hi
        if not ok or below or above:
            what = "an integer" if self.kind is int else "a number"
            rng = self.bounds_text()
            raise ValueError(f"{label}: must be {what}{' in ' + rng if rng else ''}, got {value!r}")
        return value


#: kinds checked by type alone: the types accepted, and how a message names them
_PLAIN = {bool: ((bool,), "true or false"), str: ((str,), "a string"), os.PathLike: ((str, os.PathLike), "a path")}


def _num(x) -> str:
    return f"{x:g}" if isinstance(x, float) else str(x)


def setting(default, help: str, paper: str = "", *, kind: type | None = None, **kw) -> dataclasses.Field:
    """A dataclass field holding its :class:`Setting` (the name is filled in by :func:`of`)."""
    kind = kind or type(default)
    return dataclasses.field(default=default, metadata={"setting": Setting("", kind, default, help, paper, **kw)})


def of(cls) -> tuple[Setting, ...]:
    """The settings of a dataclass, in field order, with their names."""
    out = []
    for f in dataclasses.fields(cls):
        s = f.metadata.get("setting")
        if s is not None:
            out.append(dataclasses.replace(s, name=f.name))
    return tuple(out)


def check_fields(obj, label: Callable[[Setting], str] | None = None) -> None:
    """Check every setting field of a dataclass instance (ValueError naming the first bad one)."""
    for s in of(type(obj)):
        s.check(getattr(obj, s.name), label(s) if label else None)


# ------------------------------------------------------------------ command line
def _parse_number(s: Setting, flag: str):
    """An argparse type: a number (an integer for int settings) in the setting's bounds, else a
    one-line UsageError naming the option."""
    integer = s.kind is int

    def parse(text: str):
        try:
            v = int(text) if integer else float(text)
        except ValueError:
            raise UsageError(f"{flag}: not {'an integer' if integer else 'a number'}: {text!r}") from None
        if not integer:
            try:
                return s.check(v, flag)
            except ValueError as exc:
                raise UsageError(str(exc)) from None
        lo = None if s.lo is None else int(s.lo) + (1 if s.lo_open else 0)
        if lo is not None and v < lo:
            raise UsageError(f"{flag}: must be {'a positive integer' if lo == 1 else f'>= {lo}'}, got {v}")
        if s.hi is not None and v > s.hi:
            raise UsageError(f"{flag}: must be <= {int(s.hi)}, got {v}")
        return v

    return parse


def add_option(p, s: Setting, default=None, help: str | None = None, flag: str | None = None, **kw):
    """The option of ``s`` on parser (or group) ``p``; its ``dest`` is the setting's name.

    ``default`` is what argparse stores when the option is absent (None: "not given").
    """
    flag = flag or s.cli
    text = help or s.help
    if s.kind is bool:
        return p.add_argument(flag, dest=s.name, action="store_true", help=text, **kw)
    if s.choices:
        return p.add_argument(flag, dest=s.name, choices=s.choices, default=default, help=text, **kw)
    parse = _parse_number(s, flag) if s.kind in (int, float) else str
    return p.add_argument(flag, dest=s.name, type=parse, default=default, help=text, **kw)


def parse_int(s: Setting, flag: str | None = None):
    """The option parser of an integer setting, for options that are not generated (positional use)."""
    return _parse_number(s, flag or s.cli or s.name)


# ------------------------------------------------------------------ --resume and docs
def result_differences(old: dict, new: dict, settings: Iterable[Setting], nested: dict[str, Iterable[Setting]]) -> list[str]:
    """Names of the settings that change results and differ between two ``config_json`` dicts.

    ``nested`` maps a key holding a dict (``settings``) to the settings inside it, so the
    difference names ``max_steps``, not ``settings``. Keys without a definition (``map_id``)
    are compared as they are; settings with ``results=False`` (``map_path``) are not. A setting
    missing from ``old`` (a log from before it existed) counts as its ``legacy`` value, so such
    a log resumes under the new code when the run asks for what it ran.
    """
    settings = list(settings)
    skip = {s.name for s in settings if not s.results}

    def value(d: dict, key: str, defs: dict[str, Setting]):
        # a log from before the setting existed ran its legacy value
        if key not in d and key in defs and defs[key].has_legacy:
            return defs[key].legacy
        return d.get(key)

    top = {s.name: s for s in settings}
    diff = []
    for k in sorted(set(old) | set(new)):
        if k in skip:
            continue
        a, b = value(old, k, top), value(new, k, top)
        if k in nested and isinstance(a, dict) and isinstance(b, dict):
            inner = {s.name: s for s in nested[k]}
            inner_skip = {n for n, s in inner.items() if not s.results}
            diff += [j for j in sorted(set(a) | set(b))
                     if j not in inner_skip and value(a, j, inner) != value(b, j, inner)]
        elif a != b:
            diff.append(k)
    return diff


def markdown_table(groups: Iterable[tuple[str, Iterable[Setting]]]) -> str:
    """The settings table of docs/settings.md."""
    lines = ["| setting | group | default | allowed | option | grid | help |", "|---|---|---|---|---|---|---|"]
    for group, settings in groups:
        for s in settings:
            default = "–" if s.default is None else f"`{_num(s.default) if s.kind is float else s.default}`"
            grid = {"list": "`[grid]` list", "top": "top-level key"}.get(s.grid or "", "")
            ref = f" ({s.paper})" if s.paper else ""
            lines.append(f"| `{s.name}` | {group} | {default} | {s.bounds_text().replace('|', '&#124;')} | "
                         f"{'`' + s.cli + '`' if s.cli else ''} | {grid} | {s.help}{ref} |")
    return "\n".join(lines)
