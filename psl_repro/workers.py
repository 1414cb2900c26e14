"""Trial worker processes that never outlive their run.

- :func:`exit_with_parent`, called in each worker's initializer, starts a daemon thread that
  ends the worker when its parent is gone (``os.getppid()`` changes when the parent dies,
  even by SIGKILL, which no handler in the parent can catch).
- :func:`stop_pool` ends a pool's workers at once when the parent stops early (Ctrl-C,
  SIGTERM, an error): a worker in the middle of a trial is not waited for.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import threading
import time
from contextlib import contextmanager

POLL_SECONDS = 0.5


def _watch(parent: int) -> None:
    while True:
        time.sleep(POLL_SECONDS)
        if os.getppid() != parent:
            os._exit(1)  # the parent is gone: nobody will read this worker's results


def exit_with_parent() -> None:
    # Ctrl-C reaches the whole process group: the parent alone handles it and stops the
    # workers; a worker started while its parent deferred signals gets them back here
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, DEFERRED)
    # the pid the pool started us from, not os.getppid() now: the parent may already be gone
    # while this worker was still importing
    parent = multiprocessing.parent_process()
    pid = parent.pid if parent is not None else os.getppid()
    threading.Thread(target=_watch, args=(pid,), name="exit-with-parent", daemon=True).start()
    # tqdm's bars share a multiprocessing lock, a named semaphore made by the first bar; a
    # worker that stop_pool terminates cannot unlink it, and the resource tracker then warns
    # of a "leaked semaphore" after the one line. A worker's bars need a thread lock only.
    from tqdm import tqdm

    tqdm.set_lock(threading.RLock())


DEFERRED = {signal.SIGINT, signal.SIGTERM}


@contextmanager
def signals_deferred():
    """SIGINT and SIGTERM wait until the block ends (then they act as usual), so that they
    never land while a worker process is being started and sent its arguments: a worker that
    reads half of them dies with a traceback, and a pool interrupted mid-start is not
    stopped cleanly (docs/failure.md)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, DEFERRED)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def stop_pool(pool) -> None:
    """Cancel what has not started and terminate the workers (ProcessPoolExecutor)."""
    procs = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        if p.is_alive():
            p.terminate()
    for p in procs:
        p.join(timeout=5)
    # The pool's manager thread notices the dead workers and closes its wake-up pipe; if the
    # interpreter exits first, concurrent.futures' exit hook writes to that closed pipe and
    # prints an OSError traceback after our one line. Wait for the thread, then forget it.
    manager = getattr(pool, "_executor_manager_thread", None)
    if manager is not None:
        manager.join(timeout=5)
        if not manager.is_alive():
            import concurrent.futures.process as cfp

            getattr(cfp, "_threads_wakeups", {}).pop(manager, None)
