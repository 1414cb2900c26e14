"""Shared fixtures, made once per session: the default floor plan and its 12 demonstrations,
pre-trial run folders (demonstrations and model logged, no trial yet) that run-all takes
over, and one quick-profile run. Tests copy a folder rather than recording or training again.
Under pytest-xdist the folders are made once for all workers (``shared``: the first worker to
ask makes it, the others wait for it and copy it), and the controller compiles the numba
kernels into numba's cache before the workers need them (``pytest_sessionstart``), so a fresh
clone compiles them once, not once per worker.

``cli`` runs the command line in this process (no interpreter start-up); ``run_cli`` in a
subprocess, for what needs one (signals, exit codes of a killed process).
"""

from __future__ import annotations

import fcntl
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
# The suite starts a few hundred Python processes (the xdist workers, command lines, their pools):
# with PYTHONDONTWRITEBYTECODE each compiles the same sources again (the workers' collection alone
# takes seconds longer). Bytecode goes to the git-ignored __pycache__ folders, beside numba's cache.
os.environ.pop("PYTHONDONTWRITEBYTECODE", None)
sys.dont_write_bytecode = False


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


#: held (exclusively) by the controller while it warms numba's cache; a worker waits on it
WARM_LOCK = "PSL_REPRO_TEST_WARM_LOCK"


def _is_worker(config) -> bool:
    return hasattr(config, "workerinput") or "PYTEST_XDIST_WORKER" in os.environ


def pytest_sessionstart(session):
    """In the xdist controller, before the workers start: compile every numba kernel into
    numba's on-disk cache, the kernels split over two processes (the two cores), while the
    workers start and collect; a worker waits for it before it first loads a kernel
    (``pytest_configure``). With a warm
    cache this loads it (about a second); a fresh clone would otherwise compile all kernels in
    each worker (about 15 s of CPU each)."""
    config = session.config
    if _is_worker(config) or not (getattr(config.option, "numprocesses", 0) or 0):
        return
    from psl_repro import kernels

    if kernels.requested() == "numpy" or kernels.active() != "numba":
        return
    import tempfile
    import threading

    lock = Path(tempfile.mkdtemp(prefix="psl-repro-warm-")) / "lock"
    f = open(lock, "w")
    fcntl.flock(f, fcntl.LOCK_EX)
    os.environ[WARM_LOCK] = str(lock)  # the workers inherit it
    env = {**os.environ, "PSL_REPRO_NO_PROGRESS": "1"}
    procs = [subprocess.Popen([sys.executable, "-c", f"from psl_repro.benches.start import workload; workload({part!r})"],
                              cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
             for part in ("psl", "rest")]

    def wait():
        try:
            for p in procs:
                err = p.communicate()[1]
                if p.returncode != 0:  # the tests that use the kernels fail with their own message
                    sys.stderr.write(f"conftest: warming numba's cache failed:\n{err}")
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)
            f.close()

    threading.Thread(target=wait, daemon=True).start()


def pytest_configure(config):
    """In an xdist worker while the controller warms numba's cache: the first compiling of a
    kernel in this process (``kernels.load``) waits for the warming to end, and loads the cache it
    left; the tests before it need no kernel and run at once."""
    lock = os.environ.get(WARM_LOCK)
    if not (_is_worker(config) and lock and os.path.exists(lock)):
        return
    from psl_repro import kernels

    build = kernels._build

    def build_when_warm(module):
        if not kernels._built:
            with open(lock) as f:
                fcntl.flock(f, fcntl.LOCK_SH)
                fcntl.flock(f, fcntl.LOCK_UN)
        return build(module)

    kernels._build = build_when_warm


def shared(tmp_path_factory, name: str, build) -> Path:
    """The folder ``build(folder)`` makes, made once per test session: under xdist by the first
    worker that asks (a file lock; the others wait for it), else in this process. Treat it as
    read-only: copy it before writing (``copy_run``)."""
    if "PYTEST_XDIST_WORKER" not in os.environ:
        d = tmp_path_factory.mktemp(name)
        build(d)
        return d
    root = tmp_path_factory.getbasetemp().parent / "shared"  # the session's folder, common to the workers
    root.mkdir(exist_ok=True)
    d = root / name
    with open(root / f"{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not (root / f"{name}.done").exists():
            if d.exists():  # a worker that failed making it
                shutil.rmtree(d)
            d.mkdir()
            build(d)
            (root / f"{name}.done").touch()
    return d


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
def default_demos(tmp_path_factory, default_plan):
    """The 12 demonstrations of the default apartment at seed 0 (what run-all records at seed 0),
    recorded once (``shared``, pickled for the other worker)."""
    import pickle

    from psl_repro.demos.record import record_demonstrations

    def build(d: Path) -> None:
        (d / "demos.pickle").write_bytes(pickle.dumps(record_demonstrations(default_plan, seed=0)))

    return pickle.loads((shared(tmp_path_factory, "demos", build) / "demos.pickle").read_bytes())


@pytest.fixture(scope="session")
def prepared(tmp_path_factory, default_plan, request):
    """``prepared(**RunConfig fields)``: a folder holding what run-all logs before its first trial
    for that configuration (meta, the seed-0 demonstrations, the check, the model), made once per
    configuration (``shared``); copy it (``copy_run``) and run-all takes it over and reuses all of it."""
    import hashlib

    from psl_repro import experiment as X
    from psl_repro import eventlog
    from psl_repro.demos.record import write_demos
    from psl_repro.trials.runner import TrialSettings

    made: dict[str, Path] = {}

    def make(settings: dict | None = None, **fields) -> Path:
        config = X.RunConfig(settings=TrialSettings(**(settings or {})), **fields)
        assert config.seed == 0 and config.map_path is None, "the prepared demonstrations are seed 0's"
        config_json = config.to_json(default_plan.map_id)

        def build(d: Path) -> None:
            demos = request.getfixturevalue("default_demos")
            out = d / "run"
            out.mkdir()
            profile = config.resolved_profile()
            run_id = f"{profile.name}-seed{config.seed}-{default_plan.map_id[:8]}"
            con = eventlog.open_log(out / "log.duckdb")
            try:
                with eventlog.transaction(con):
                    eventlog.append(con, "meta", {"key": ["run_id", "config_json", "started_at"],
                                                  "value": [run_id, config_json, "2024-01-01T00:00:00"]})
                write_demos(con, default_plan, demos)
                X.ensure_verification(con, run_id, default_plan, demos, profile, config, lambda line: None)
                X.ensure_model(con, run_id, demos, profile, config.seed, out, lambda line: None, False, config)
            finally:
                con.close()

        if config_json not in made:
            key = hashlib.sha256(config_json.encode()).hexdigest()[:16]
            made[config_json] = shared(tmp_path_factory, f"prepared-{key}", build) / "run"
        return made[config_json]

    return make


def copy_run(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


@pytest.fixture(scope="session")
def quick_run(tmp_path_factory, prepared) -> Path:
    """The out directory of ``run-all --profile quick --workers 2`` (log.duckdb, model, figures,
    report), made once (``shared``); each worker has its own copy, which its tests may add to."""

    def build(d: Path) -> None:
        out = copy_run(prepared(profile="quick"), d / "run")
        cli("run-all", "--profile", "quick", "--workers", "2", "--out", out)

    return copy_run(shared(tmp_path_factory, "quick", build) / "run", tmp_path_factory.mktemp("quick") / "run")


@pytest.fixture(scope="session")
def quick_log(quick_run) -> Path:
    return quick_run / "log.duckdb"
