"""Two threads on one Loop or one NativeController: the package's Busy error, never a crash
(issue 23 item 1: the native ``simulate`` releases the GIL, and two calls sharing one
controller's buffers ended in ``malloc_consolidate(): unaligned fastbin chunk``, exit 134/139).

The races run in a subprocess (a crash must fail the test, not end the test session), 20 rounds
each (8 shorter ones on the Python loop); every call either completes or raises
:class:`~dq_taskspace.errors.Busy`.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

from dq_taskspace.native import native_available

pytestmark = pytest.mark.skipif(not native_available(), reason="the native module is not built")

RACE = textwrap.dedent(
    """
    import sys, threading
    import numpy as np
    from dq_taskspace.errors import Busy
    from dq_taskspace.jobs.loop import LoopSpec, build_loop

    backend = sys.argv[1]
    outcomes = {"ok": 0, "busy": 0}
    lock = threading.Lock()

    def race(*calls):
        barrier = threading.Barrier(len(calls))

        def go(call):
            barrier.wait()
            try:
                call()
                key = "ok"
            except Busy as e:
                assert "busy" in str(e), e
                key = "busy"
            with lock:
                outcomes[key] += 1

        threads = [threading.Thread(target=go, args=(c,)) for c in calls]
        for t in threads:
            t.start()
        for t in threads:
            t.join()

    # the Python loop is ~100x slower: fewer, shorter rounds still overlap its two calls
    rounds, seconds = (20, 0.5) if backend == "native" else (8, 0.2)
    for _ in range(rounds):
        loop = build_loop(LoopSpec(robot="panda", backend=backend))
        race(lambda: loop.run(seconds), lambda: loop.run(seconds))
        if backend == "native":
            ctrl = loop.controller
            q, v = loop.q0, np.zeros(loop.plant.nv)

            def steps():
                for i in range(300):
                    ctrl.step(i * 1e-3, q, v)

            race(lambda: loop.run(0.5), steps, ctrl.reset)
    print(outcomes["ok"], outcomes["busy"])
    """
)


@pytest.mark.parametrize("backend", ["native", "python"])
def test_two_threads_on_one_loop_get_busy_never_a_crash(backend: str) -> None:
    proc = subprocess.run([sys.executable, "-c", RACE, backend], capture_output=True, text=True,
                          timeout=600)  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    ok, busy = map(int, proc.stdout.split())
    rounds = 8 * 2 if backend == "python" else 20 * 5
    assert ok + busy == rounds and ok >= rounds // (2 if backend == "python" else 5)
    # each round: at least the first call ran


def test_busy_names_the_loop_and_the_controller() -> None:
    import threading

    from dq_taskspace.errors import Busy, DQTaskspaceError
    from dq_taskspace.jobs.loop import LoopSpec, build_loop

    loop = build_loop(LoopSpec(robot="panda"))
    ctrl = loop.controller
    with ctrl.using():  # another holder: this thread's calls are refused at once
        done: list[BaseException] = []

        def call() -> None:
            try:
                loop.run(0.01)
            except BaseException as e:
                done.append(e)

        t = threading.Thread(target=call)
        t.start()
        t.join()
        assert len(done) == 1 and isinstance(done[0], Busy)
        assert isinstance(done[0], DQTaskspaceError)
        assert str(done[0]).startswith("NativeController at 0x") and "is busy" in str(done[0])
    loop.run(0.01)  # released: runs
    assert loop._running.acquire(blocking=False)
    try:
        with pytest.raises(Busy, match=r"^Loop at 0x\w+ \(panda, law dq\) is busy"):
            loop.run(0.01)
    finally:
        loop._running.release()
