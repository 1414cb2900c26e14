"""The executor seam of ``sweep``: ``submit(fn, *args) -> future``, ``future.result()``,
``as_completed(futures)``, used as a context manager.

``processes`` is a local spawn-context process pool; ``dask`` is the Dask distributed
scheduler, either an existing cluster (``--scheduler tcp://host:8786``) or a LocalCluster of
``workers`` single-threaded worker processes. Both run the same function on the same
arguments, so a point's log does not depend on the executor.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing as mp

from psl_repro.errors import UsageError

EXECUTORS = ("processes", "dask")
#: how long ``--scheduler`` may take to answer before the sweep is refused (nothing written yet)
CONNECT_TIMEOUT_S = 20
DASK_MISSING = ("--executor dask: needs the optional packages dask and distributed; "
                "install them with: pip install -e \".[dask]\"  (or: pip install dask distributed)")


class ProcessExecutor:
    def __init__(self, workers: int):
        self.workers = workers
        self._pool = None

    def __enter__(self):
        from psl_repro.workers import exit_with_parent

        self._pool = cf.ProcessPoolExecutor(max_workers=self.workers, mp_context=mp.get_context("spawn"),
                                            initializer=exit_with_parent)
        return self

    def __exit__(self, exc_type, *exc):
        if exc_type is None:
            self._pool.shutdown(wait=True, cancel_futures=True)
        else:  # Ctrl-C, SIGTERM or an error: no point runs on after the sweep (psl_repro/workers.py)
            from psl_repro.workers import stop_pool

            stop_pool(self._pool)
        return False

    def submit(self, fn, *args):
        return self._pool.submit(fn, *args)

    @staticmethod
    def as_completed(futures):
        return cf.as_completed(futures)

    def describe(self) -> str:
        return f"process pool, {self.workers} worker(s)"


class DaskExecutor:
    def __init__(self, workers: int, scheduler: str | None = None):
        try:
            import distributed  # noqa: F401
        except ImportError:
            raise UsageError(DASK_MISSING) from None
        self.workers, self.scheduler = workers, scheduler
        self._cluster = self._client = None

    def __enter__(self):
        from distributed import Client, LocalCluster

        if self.scheduler:
            try:
                self._client = Client(self.scheduler, timeout=f"{CONNECT_TIMEOUT_S}s")
            except (OSError, TimeoutError, ValueError, TypeError) as exc:
                first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
                raise UsageError(f"--scheduler {self.scheduler}: cannot connect ({first})") from None
        else:
            self._cluster = LocalCluster(n_workers=self.workers, threads_per_worker=1, processes=True,
                                         dashboard_address=None, silence_logs=40)
            self._client = Client(self._cluster)
        return self

    def __exit__(self, *exc):
        self._client.close()
        if self._cluster is not None:
            self._cluster.close()
        return False

    def submit(self, fn, *args):
        # pure=False: a point is never deduplicated or cached by the scheduler
        return self._client.submit(fn, *args, pure=False)

    @staticmethod
    def as_completed(futures):
        from distributed import as_completed

        return as_completed(futures)

    def describe(self) -> str:
        return f"Dask scheduler {self.scheduler}" if self.scheduler else f"Dask LocalCluster, {self.workers} worker(s)"


def make_executor(kind: str, workers: int, scheduler: str | None = None):
    if kind not in EXECUTORS:
        raise UsageError(f"--executor: unknown value {kind!r} (known: {', '.join(EXECUTORS)})")
    if scheduler and kind != "dask":
        raise UsageError("--scheduler: only with --executor dask")
    if kind == "dask":
        if scheduler:
            check_address(scheduler)
        return DaskExecutor(workers, scheduler)
    return ProcessExecutor(workers)


def check_address(address: str) -> None:
    """A scheduler address Dask can parse (``tcp://host:port``), else one line naming it."""
    try:
        from distributed.comm import parse_address, parse_host_port

        scheme, loc = parse_address(address)
        if scheme in ("tcp", "tls"):
            parse_host_port(loc)
    except ImportError:
        raise UsageError(DASK_MISSING) from None
    except (ValueError, TypeError) as exc:
        raise UsageError(f"--scheduler {address}: not a scheduler address such as tcp://host:8786 "
                         f"({str(exc).splitlines()[0]})") from None
