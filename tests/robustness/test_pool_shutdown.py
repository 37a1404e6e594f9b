"""``_process.shutdown_pool``: an aborted worker pool leaves nothing for the exit hooks."""

from __future__ import annotations

import os
import time
from concurrent.futures import ProcessPoolExecutor

from dq_taskspace._process import shutdown_pool, worker_init


def _sleep(seconds: float) -> float:
    time.sleep(seconds)
    return seconds


def test_abort_waits_for_the_manager_thread_to_close_the_wakeup_pipe() -> None:
    """concurrent.futures' exit hook writes to the pool's wake-up pipe unless it is closed: the
    abort must return only after the manager thread has closed it (a race that printed an
    ``OSError: Bad file descriptor`` traceback after SIGTERM to ``compare``)."""
    pool = ProcessPoolExecutor(max_workers=2, initializer=worker_init, initargs=(os.getpid(),))
    futures = [pool.submit(_sleep, 30.0) for _ in range(4)]
    deadline = time.monotonic() + 60.0
    while len(pool._processes or {}) < 2 and time.monotonic() < deadline:
        time.sleep(0.05)
    manager = pool._executor_manager_thread
    wakeup = pool._executor_manager_thread_wakeup
    procs = list(pool._processes.values())
    assert manager is not None and manager.is_alive()
    # the manager thread closes the pipe late (as under load): the abort must still wait for it
    close = manager.join_executor_internals

    def slow_close() -> None:
        time.sleep(1.0)
        close()

    manager.join_executor_internals = slow_close
    shutdown_pool(pool, abort=True)
    assert not manager.is_alive()
    assert wakeup._closed
    assert all(not p.is_alive() for p in procs)
    assert all(f.done() for f in futures)
