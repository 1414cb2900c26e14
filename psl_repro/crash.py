"""Failures that are not bugs, met deep inside long work: a full disk, and a Ctrl-C or SIGTERM
that DuckDB turned into an exception of its own. The command line maps them to one line and
an exit status (docs/failure.md) instead of a traceback."""

from __future__ import annotations

import errno

#: substrings of the messages of a full disk (OSError, DuckDB's IOException/TransactionException)
_DISK_FULL = ("No space left on device", "Disk quota exceeded")
#: DuckDB's messages for a query it stopped because of a pending signal
_INTERRUPTED = ("Query interrupted", "INTERRUPT Error")


def _chain(exc: BaseException):
    seen = set()
    while exc is not None and id(exc) not in seen:
        seen.add(id(exc))
        yield exc
        exc = exc.__cause__ or exc.__context__


def disk_full(exc: BaseException) -> str | None:
    """The system's words for a full disk when ``exc`` (or its cause) is one, else None."""
    for e in _chain(exc):
        if isinstance(e, OSError) and e.errno in (errno.ENOSPC, errno.EDQUOT):
            return e.strerror or "No space left on device"
        text = str(e)
        for words in _DISK_FULL:
            if words in text:
                return words
    return None


def interrupted(exc: BaseException) -> bool:
    """True when ``exc`` is DuckDB's report of a query it stopped because a signal arrived
    (``RuntimeError: Query interrupted``; the KeyboardInterrupt itself is swallowed)."""
    return any(not isinstance(e, KeyboardInterrupt) and (type(e).__name__ == "InterruptException"
                                                        or any(w in str(e) for w in _INTERRUPTED))
               for e in _chain(exc))


def disk_full_line(command: str | None, words: str) -> str:
    again = ("run the same command again with --resume (everything written so far is kept)"
             if command in ("run-all", "sweep") else "run the same command again")
    return f"disk full ({words}): free some space, then {again}"
