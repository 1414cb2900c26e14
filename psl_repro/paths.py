"""Output paths checked before any work starts (one-line :class:`UsageError` otherwise).

A command that writes a folder or a file calls these first, so that a bad ``--out`` is
reported at once and not after minutes of work, and nothing is created on the way.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from psl_repro.errors import UsageError


def arg(text: str) -> Path:
    """The argparse type of every path option: an empty string names nothing (``Path('')``
    would be the current folder), and no name in the path may exceed the system's limit."""
    if not text.strip():
        raise argparse.ArgumentTypeError(f"{text!r} is an empty path; name a file or folder")
    try:
        check_names(Path(text))
    except UsageError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return Path(text)


arg.__name__ = "path"


def folder_arg(command: str, old_suffixes: set[str], hint: str):
    """The argparse type of ``--out DIR``, a folder in every command: a name ending in one of the
    ``old_suffixes`` (the file ``--out`` named before) is refused with ``hint``, where the file goes
    now or the option that names it."""

    def parse(text: str) -> Path:
        path = arg(text)
        if path.suffix.lower() in old_suffixes and not path.is_dir():
            raise UsageError(f"{command} --out {text}: --out names a folder in every command; {hint}")
        return path

    parse.__name__ = "folder"
    return parse


def name_max(path: Path) -> int:
    """The longest file name the file system under ``path`` allows (bytes; 255 on Linux, macOS)."""
    try:
        return os.pathconf(_existing_ancestor(path), "PC_NAME_MAX")
    except (OSError, ValueError, AttributeError):
        return 255


def check_names(path: Path, option: str | None = None) -> None:
    """UsageError when a name in ``path`` is longer than its file system allows (what the
    system would report as ``File name too long``)."""
    limit = name_max(path)
    for part in Path(path).parts:
        n = len(os.fsencode(part))
        if n > limit:
            shown = part if len(part) <= 40 else part[:20] + "..." + part[-12:]
            where = f"{option} " if option else ""
            raise UsageError(f"{where}{shown}: a name of {n} bytes in this path; the file system allows {limit}")


def _existing_ancestor(path: Path) -> Path:
    p = Path(path).absolute()
    while p != p.parent:
        try:
            if p.exists():
                break
        except OSError:  # a name too long for the system: look further up
            pass
        p = p.parent
    return p


def _dangling(path: Path, option: str) -> None:
    if path.is_symlink() and not path.exists():
        raise UsageError(f"{option} {path}: a symbolic link to {os.readlink(path)}, which does not exist; "
                         "remove the link or give another path")


def _check_creatable(path: Path, option: str) -> None:
    anc = _existing_ancestor(path)
    if not anc.is_dir():
        raise UsageError(f"{option} {path}: {anc} is a file, not a folder")
    if not os.access(anc, os.W_OK | os.X_OK):
        raise UsageError(f"{option} {path}: folder {anc} is not writable")


def out_dir(path: str | Path, option: str = "--out") -> Path:
    """A folder to write into: an existing writable folder, or one that can be created."""
    path = Path(path)
    check_names(path, option)
    _dangling(path, option)
    if path.exists():
        if not path.is_dir():
            raise UsageError(f"{option} {path}: exists and is not a folder")
        if not os.access(path, os.W_OK | os.X_OK):
            raise UsageError(f"{option} {path}: folder is not writable")
        return path
    _check_creatable(path, option)
    return path


def new_file(path: str | Path, option: str = "--out", replace: bool = False) -> Path:
    """A file to create: must not exist yet (``replace``: may be an existing regular file);
    its folder must exist or be creatable, and be writable."""
    path = Path(path)
    check_names(path, option)
    if path.is_dir():
        raise UsageError(f"{option} {path}: is a folder; give a file name")
    if (path.exists() or path.is_symlink()) and not (replace and path.is_file()):
        raise UsageError(f"{option} {path}: exists; choose a new file")
    _check_creatable(path.parent, option)
    return path
