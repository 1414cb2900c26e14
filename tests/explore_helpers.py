"""Shared by the explorer's tests: the log they browse and ``explore`` in a subprocess."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from tests.conftest import ROOT, default_signals


@pytest.fixture(scope="session")
def explore_log(request) -> Path:
    given = os.environ.get("PSL_REPRO_EXPLORE_LOG")
    return Path(given) if given else request.getfixturevalue("quick_log")


def start_explore(db: Path, *extra: str, timeout: float = 120.0):
    """``explore --db DB --port 0`` in a subprocess; returns (process, base URL) once it listens."""
    proc = subprocess.Popen([sys.executable, "-m", "psl_repro", "explore", "--db", str(db), "--port", "0", *extra],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "PSL_REPRO_NO_PROGRESS": "1"}, preexec_fn=default_signals)
    got: list[str] = []
    reader = threading.Thread(target=lambda: got.append(proc.stdout.readline()), daemon=True)
    reader.start()
    reader.join(timeout)  # the first line: "explore: LOG (N trials) at http://127.0.0.1:PORT/  (Ctrl-C stops)"
    line = got[0] if got else ""
    if " at http://" not in line:
        proc.kill()
        raise AssertionError(f"explore did not start within {timeout:g} s: {line!r} {proc.communicate()[1]!r}")
    return proc, line.split(" at ", 1)[1].split()[0].rstrip("/")


def stop(proc) -> tuple[int, str]:
    proc.send_signal(signal.SIGINT)  # Ctrl-C
    try:
        _, err = proc.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        proc.kill()
        raise
    return proc.returncode, err
