"""Files written whole or not at all: write to a temporary name beside the target, then rename
(``os.replace`` is atomic on one file system). A full disk or a crash while writing leaves the
old file (or none), never a truncated one (docs/failure.md)."""

from __future__ import annotations

import os
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def replacing(path: str | Path):
    """Yields a temporary path beside ``path`` (same suffix, so writers that go by the suffix
    still work); on success it becomes ``path``, on any error it is removed."""
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.partial-{os.getpid()}{path.suffix}")
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_text(path: str | Path, text: str, encoding: str = "utf-8") -> Path:
    with replacing(path) as tmp:
        tmp.write_text(text, encoding=encoding)
    return Path(path)


def save_figure(fig, path: str | Path, **kwargs) -> Path:
    """``fig.savefig(path, **kwargs)``, whole or not at all."""
    with replacing(path) as tmp:
        fig.savefig(tmp, **kwargs)
    return Path(path)
