"""Child processes that never outlive the run (private helpers for the jobs and the viewer).

Three pieces, each for one way a run can end:

* :class:`Terminated` and :func:`terminate_on_signals` — SIGTERM and SIGHUP raise
  :class:`Terminated` (a :class:`KeyboardInterrupt`) in the main thread, so a run stopped by
  ``kill``, ``timeout`` or a closed terminal unwinds like Ctrl-C: every ``with`` block and
  ``finally`` runs (the Meshcat server is stopped, the worker pool is shut down).
* :func:`die_with_parent` — Linux ``prctl(PR_SET_PDEATHSIG)``: the kernel signals this process
  when its parent dies, even by SIGKILL (used in the pool's worker processes).
* :func:`watch_parent` — a daemon thread that ends this process when its parent pid changes
  (used by the Meshcat server subprocess; portable, and not tied to the parent's thread).

:func:`worker_init` and :func:`shutdown_pool` apply them to a ``ProcessPoolExecutor``.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import sys
import threading
import time
from collections.abc import Iterator
from concurrent.futures import Executor
from typing import Any

__all__ = [
    "Terminated",
    "die_with_parent",
    "shutdown_pool",
    "terminate_on_signals",
    "watch_parent",
    "worker_init",
]

_PR_SET_PDEATHSIG = 1
#: the signals that end a run like Ctrl-C (besides SIGINT itself)
STOP_SIGNALS = tuple(getattr(signal, n) for n in ("SIGTERM", "SIGHUP") if hasattr(signal, n))


class Terminated(KeyboardInterrupt):
    """The run was asked to stop by a signal (SIGTERM, SIGHUP).

    A :class:`KeyboardInterrupt` so that the clean-up written for Ctrl-C runs unchanged.

    Attributes:
        signum: the signal number.
    """

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


@contextlib.contextmanager
def terminate_on_signals() -> Iterator[None]:
    """Within the block, SIGTERM and SIGHUP raise :class:`Terminated` in the main thread
    (no-op in another thread); the previous handlers are restored on leaving it.

    Only the first signal raises: a second one during the clean-up it started is ignored, so
    the clean-up (bounded: the Meshcat server gets 5 s, then SIGKILL) is not cut short."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    fired: list[int] = []

    def handler(signum: int, frame: Any) -> None:
        if fired:
            return
        fired.append(signum)
        raise Terminated(signum)

    previous = {sig: signal.signal(sig, handler) for sig in STOP_SIGNALS}
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


def die_with_parent(sig: int = signal.SIGKILL, parent: int | None = None) -> bool:
    """Ask the kernel to send ``sig`` to this process when its parent dies (Linux only).

    ``parent``: the pid the parent had; if it has already changed (the parent died before the
    call), this process exits at once. Returns whether the kernel took the request.

    Caveat (prctl(2)): the signal fires when the *thread* that created this process ends, so
    call it only in children created from a thread that lives as long as they are needed.
    """
    ok = False
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            libc = ctypes.CDLL(None, use_errno=True)
            ok = libc.prctl(_PR_SET_PDEATHSIG, int(sig), 0, 0, 0) == 0
    if parent is not None and os.getppid() != parent:
        os._exit(1)
    return ok


def watch_parent(parent: int, period: float = 0.5) -> threading.Thread:
    """Start a daemon thread that ends this process (``os._exit(0)``) within ``period`` s once
    its parent pid is no longer ``parent`` (the parent died, however)."""

    def loop() -> None:
        while os.getppid() == parent:
            time.sleep(period)
        os._exit(0)

    th = threading.Thread(target=loop, name="watch-parent", daemon=True)
    th.start()
    return th


def worker_init(parent: int) -> None:
    """``ProcessPoolExecutor`` initializer: the worker dies with its parent (SIGKILL, Linux),
    ignores Ctrl-C (the parent stops the pool; no traceback per worker) and takes SIGTERM with
    the default action (the parent's :class:`Terminated` handler is not inherited)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    for sig in STOP_SIGNALS:
        signal.signal(sig, signal.SIG_DFL)
    die_with_parent(signal.SIGKILL, parent)


def shutdown_pool(pool: Executor, *, abort: bool) -> None:
    """Shut ``pool`` down. ``abort`` (an exception or a signal is unwinding): cancel the queued
    work and terminate the worker processes instead of waiting for their running tasks, then
    reap them (SIGKILL after 5 s) and wait (at most 30 s more) for the pool's manager thread
    to close its wake-up pipe, which concurrent.futures' exit hook would otherwise race."""
    if not abort:
        pool.shutdown(wait=True, cancel_futures=True)
        return
    procs = list((getattr(pool, "_processes", None) or {}).values())
    # Taken before shutdown(), which drops the executor's reference to it.
    manager = getattr(pool, "_executor_manager_thread", None)
    pool.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        with contextlib.suppress(Exception):
            p.terminate()
    deadline = time.monotonic() + 5.0
    for p in procs:
        with contextlib.suppress(Exception):
            p.join(max(0.0, deadline - time.monotonic()))
            if p.is_alive():
                p.kill()
                p.join(1.0)
    # Wait for the executor's manager thread to see the dead workers and close its wake-up
    # pipe: otherwise concurrent.futures' atexit hook can race that close and print an
    # "OSError: [Errno 9] Bad file descriptor" traceback on the way out (seen under load).
    # The workers are dead by now, so the thread ends promptly; 30 s bounds a stuck one.
    if manager is not None and manager.is_alive():
        manager.join(30.0)
