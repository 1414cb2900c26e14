"""TOML text (maps, grids) parsed with one-line errors, also for hostile input: a file beyond
MAX_CHARS or nested beyond what the parser's recursion can hold is refused, not a
3,000-line RecursionError (docs/failure.md)."""

from __future__ import annotations

import tomllib

#: far beyond any floor plan or grid (the packaged apartment is about 5 kB)
MAX_CHARS = 10_000_000


def parse(text: str, label: str, error: type[Exception], first_line: bool = False) -> dict:
    """``tomllib.loads(text)``; any failure is ``error(f"{label}: ...")``."""
    if len(text) > MAX_CHARS:
        raise error(f"{label}: too large for a TOML file here ({len(text)} characters; at most {MAX_CHARS})")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        msg = str(exc).splitlines()[0] if first_line else str(exc)
        raise error(f"{label}: not valid TOML ({msg})") from None
    except RecursionError:
        raise error(f"{label}: not valid TOML here (nested too deeply)") from None
