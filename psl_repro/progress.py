"""Progress lines for long work when stderr is not a terminal (a log file, CI): a line every
``every_s`` seconds, so that an 18-minute phase is not silent (docs/failure.md). On a terminal
the tqdm bars show progress instead; ``PSL_REPRO_NO_PROGRESS`` switches both off."""

from __future__ import annotations

import os
import sys
import time

EVERY_S = 10.0


def lines_enabled() -> bool:
    return not sys.stderr.isatty() and os.environ.get("PSL_REPRO_NO_PROGRESS") is None


class Lines:
    """``tick()`` per unit of work; prints ``what: done/total (p %), s elapsed`` now and then."""

    def __init__(self, what: str, total: int | None = None, every_s: float | None = None, enabled: bool | None = None,
                 clock=time.monotonic, stream=None):
        self.what, self.total = what, total
        self.every_s = EVERY_S if every_s is None else every_s
        self.enabled = lines_enabled() if enabled is None else enabled
        self.clock, self.stream = clock, stream
        self.done = 0
        self.t0 = self.last = clock()

    def say(self, text: str) -> None:
        if self.enabled:
            print(f"{self.what}: {text}", file=self.stream or sys.stderr, flush=True)

    def tick(self, n: int = 1) -> None:
        self.done += n
        now = self.clock()
        if self.enabled and now - self.last >= self.every_s:
            self.last = now
            of = f"/{self.total} ({100 * self.done / self.total:.0f} %)" if self.total else ""
            self.say(f"{self.done}{of}, {now - self.t0:.0f} s")


class heartbeat:
    """``with heartbeat("analyze"):`` prints ``analyze: working, N s`` every ``every_s`` seconds
    from a daemon thread, for work that has no units to count (off a terminal only)."""

    def __init__(self, what: str, every_s: float | None = None, enabled: bool | None = None, stream=None):
        import threading

        self.lines = Lines(what, every_s=every_s, enabled=enabled, stream=stream)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"heartbeat-{what}", daemon=True)

    def _run(self) -> None:
        while not self._stop.wait(self.lines.every_s):
            self.lines.say(f"working, {time.monotonic() - self.lines.t0:.0f} s")

    def __enter__(self):
        if self.lines.enabled:
            self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join()
        return False
