"""Which code wrote a log: the package version and, when it runs from a git work tree, the commit.

``runs.code_version`` and the sweep's ``code_version`` record :func:`code_version`, so two logs
written by different commits say so even when the package was installed once in editable mode
(whose version string was fixed at install time).
"""

from __future__ import annotations

import functools
import subprocess
from pathlib import Path

from psl_repro import __version__


def _git(root: Path, *args: str) -> str | None:
    try:
        out = subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


@functools.cache
def code_version() -> str:
    """``"<version>"``, or ``"<version> commit <sha>"`` (``" dirty"`` appended when tracked files
    differ from that commit) when the package's folder lies in a git work tree."""
    return describe(Path(__file__).resolve().parents[1])


def describe(root: Path) -> str:
    """:func:`code_version` for the code in folder ``root`` (a git work tree's top, or not)."""
    if not (root / ".git").exists():
        return __version__
    sha = _git(root, "rev-parse", "HEAD")
    if not sha:
        return __version__
    dirty = _git(root, "status", "--porcelain", "--untracked-files=no")
    return f"{__version__} commit {sha}" + (" dirty" if dirty else "")
