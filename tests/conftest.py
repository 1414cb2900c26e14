"""Shared fixtures, made once per session: the default floor plan and its 12 demonstrations,
pre-trial run folders (demonstrations and model logged, no trial yet) that run-all takes
over, and one quick-profile run. Tests copy a folder rather than recording or training again.

``cli`` runs the command line in this process (no interpreter start-up); ``run_cli`` in a
subprocess, for what needs one (signals, exit codes of a killed process).
"""

from __future__ import annotations

import io
import os
import shutil
import signal
import subprocess
import sys
import warnings
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
os.environ.setdefault("PSL_REPRO_NO_PROGRESS", "1")


@pytest.hookimpl(tryfirst=True)
def pytest_cmdline_main(config):
    """Two processes, each test module on one of them, when pytest-xdist is installed and no
    ``-n`` was given (README); without xdist the suite runs in one process instead of failing
    on an unknown option. Runs before xdist's own hook, which turns ``-n`` into workers. Never in
    a worker: xdist runs this hook there too, with ``-n`` unset, and workers would start workers."""
    worker = hasattr(config, "workerinput") or "PYTEST_XDIST_WORKER" in os.environ
    if not worker and config.pluginmanager.hasplugin("xdist") and getattr(config.option, "numprocesses", 0) is None:
        config.option.numprocesses = 2
        if config.option.dist == "no":
            config.option.dist = "loadfile"


def run_cli(*args: str, check: bool = True, timeout: float = 900, env: dict | None = None) -> subprocess.CompletedProcess:
    """``python -m psl_repro ARGS`` in a subprocess, from the repository root."""
    e = {**os.environ, "PSL_REPRO_NO_PROGRESS": "1", **(env or {})}
    proc = subprocess.run([sys.executable, "-m", "psl_repro", *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=timeout, env=e)
    if check and proc.returncode != 0:
        raise AssertionError(f"psl_repro {' '.join(args)} exited {proc.returncode}\n{proc.stdout}\n{proc.stderr}")
    return proc


def cli(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    """``main(ARGS)`` in this process, with its stdout, stderr and exit status like ``run_cli``'s."""
    from psl_repro.cli import main

    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        try:
            code = main([str(a) for a in args])
        except SystemExit as exc:  # --help, --version
            code = exc.code if isinstance(exc.code, int) else 0
    proc = subprocess.CompletedProcess(["psl_repro", *args], code, out.getvalue(), err.getvalue())
    if check and code != 0:
        raise AssertionError(f"psl_repro {' '.join(map(str, args))} exited {code}\n{proc.stdout}\n{proc.stderr}")
    return proc


def default_signals() -> None:
    """``preexec_fn`` of a child whose signal handling a test checks: SIGINT and SIGTERM as a
    shell gives them (default action, unblocked), whatever the test process inherited."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})


@pytest.fixture(autouse=True)
def _signals_left_as_found(request):
    """A test must leave Ctrl-C as it found it: a SIGINT left ignored or blocked would be
    inherited by every later test's child process. Put back, and named in a warning."""
    before = signal.getsignal(signal.SIGINT), signal.pthread_sigmask(signal.SIG_BLOCK, [])
    yield
    after = signal.getsignal(signal.SIGINT), signal.pthread_sigmask(signal.SIG_BLOCK, [])
    if after != before:
        signal.signal(signal.SIGINT, before[0])
        signal.pthread_sigmask(signal.SIG_SETMASK, before[1])
        warnings.warn(f"{request.node.nodeid} changed SIGINT handling ({before} -> {after}); restored")


@pytest.fixture(scope="session")
def default_plan():
    from psl_repro.world.floorplan import load_map

    return load_map()


@pytest.fixture(scope="session")
def default_demos(default_plan):
    """The 12 demonstrations of the default apartment at seed 0 (what run-all records at seed 0)."""
    from psl_repro.demos.record import record_demonstrations

    return record_demonstrations(default_plan, seed=0)


@pytest.fixture(scope="session")
def prepared(tmp_path_factory, default_plan, default_demos):
    """``prepared(**RunConfig fields)``: a folder holding what run-all logs before its first trial
    for that configuration (meta, the seed-0 demonstrations, the check, the model), made once per
    configuration; copy it (``prepared_copy``) and run-all takes it over and reuses all of it."""
    from psl_repro import experiment as X
    from psl_repro import eventlog
    from psl_repro.demos.record import write_demos
    from psl_repro.trials.runner import TrialSettings

    made: dict[str, Path] = {}

    def make(settings: dict | None = None, **fields) -> Path:
        config = X.RunConfig(settings=TrialSettings(**(settings or {})), **fields)
        assert config.seed == 0 and config.map_path is None, "the prepared demonstrations are seed 0's"
        config_json = config.to_json(default_plan.map_id)
        if config_json not in made:
            out = tmp_path_factory.mktemp("prepared") / "run"
            out.mkdir()
            profile = config.resolved_profile()
            run_id = f"{profile.name}-seed{config.seed}-{default_plan.map_id[:8]}"
            con = eventlog.open_log(out / "log.duckdb")
            try:
                with eventlog.transaction(con):
                    eventlog.append(con, "meta", {"key": ["run_id", "config_json", "started_at"],
                                                  "value": [run_id, config_json, "2024-01-01T00:00:00"]})
                write_demos(con, default_plan, default_demos)
                X.ensure_verification(con, run_id, default_plan, default_demos, profile, config, lambda line: None)
                X.ensure_model(con, run_id, default_demos, profile, config.seed, out, lambda line: None, False, config)
            finally:
                con.close()
            made[config_json] = out
        return made[config_json]

    return make


def copy_run(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


@pytest.fixture(scope="session")
def quick_run(tmp_path_factory, prepared) -> Path:
    """The out directory of ``run-all --profile quick --workers 2`` (log.duckdb, model, figures, report)."""
    out = copy_run(prepared(profile="quick"), tmp_path_factory.mktemp("quick") / "run")
    cli("run-all", "--profile", "quick", "--workers", "2", "--out", out)
    return out


@pytest.fixture(scope="session")
def quick_log(quick_run) -> Path:
    return quick_run / "log.duckdb"
