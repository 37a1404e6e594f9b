"""``compare --scheduler`` fails honestly (issue 23, item 3).

Every case on 127.0.0.1 only, each ``compare`` in its own process (a hang is the subprocess
timeout, a traceback or Dask's log at exit would show on stderr):

* a malformed address, an SSH banner, an HTTP reply, a listener that never answers, a refused
  connection: exit 2, one stderr line naming the address, no run started (before: a
  ``3.07 EiB`` allocation traceback for the banner, a hang past 60 s for the silent listener,
  a 10-line ``Exception ignored in Client.__del__`` after a malformed address);
* every worker killed mid-study, the scheduler killed mid-study: exit 1, one line saying what
  was lost and how many runs had finished (before: a hang with no message; a 54-line
  ``CancelledError`` traceback);
* one of two workers killed mid-study: the study completes (exit 0, every task).
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

pytest.importorskip("distributed")

COMPARE = [sys.executable, "-m", "dq_taskspace", "compare", "--seed", "7", "--duration", "1.5",
           "--no-progress"]  # fmt: skip
ENV = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
LIMIT_S = 90.0  # the subprocess timeout: the bound is 30 s, this only catches a hang


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _compare(*args: str) -> tuple[int, list[str]]:
    proc = subprocess.run([*COMPARE, *args], capture_output=True, text=True, env=ENV,
                          timeout=LIMIT_S)  # fmt: skip
    return proc.returncode, proc.stderr.splitlines()


@pytest.fixture
def fake_service() -> Iterator[callable]:
    """``fake_service(reply)``: the address of a loopback TCP server that sends ``reply`` to
    each connection it accepts (b"": accepts and never says anything)."""
    socks: list[socket.socket] = []

    def start(reply: bytes) -> str:
        srv = socket.socket()
        srv.bind(("127.0.0.1", 0))
        srv.listen(8)
        socks.append(srv)

        def serve() -> None:
            while True:
                try:
                    conn, _ = srv.accept()
                except OSError:
                    return
                socks.append(conn)
                if reply:
                    conn.sendall(reply)

        threading.Thread(target=serve, daemon=True).start()
        return f"tcp://127.0.0.1:{srv.getsockname()[1]}"

    yield start
    for s in socks:
        s.close()


@pytest.mark.parametrize(
    "reply, why",
    [
        (b"SSH-2.0-OpenSSH_9.2p1 Debian-2\r\n", "it answered b'SSH-2.0-', not a Dask message"),
        (b"HTTP/1.0 400 Bad Request\r\nContent-Length: 0\r\n\r\n",
         "it answered b'HTTP/1.0', not a Dask message"),
        (b"", "no answer within 5 s"),
    ],
    ids=["ssh", "http", "silent"],
)  # fmt: skip
def test_a_service_that_is_not_dask_is_one_line_exit_2(fake_service, reply, why) -> None:
    address = fake_service(reply)
    code, lines = _compare("--tasks", "2", "--scheduler", address)
    assert code == 2, lines
    assert lines == [f"dq-taskspace compare: error: --scheduler: '{address}' is not a Dask "
                     f"scheduler ({why}); no run started"]  # fmt: skip


@pytest.mark.parametrize(
    "address",
    [
        "tcp://127.0.0.1:notaport",
        "tcp://:8786",
        "127.0.0.1:99999",
        "http://127.0.0.1:80",
        "scheduler",
    ],
)
def test_a_malformed_address_is_one_line_exit_2(address) -> None:
    code, lines = _compare("--tasks", "2", "--scheduler", address)
    assert code == 2, lines
    assert lines == ["dq-taskspace compare: error: --scheduler: expected an address such as "
                     "tcp://127.0.0.1:8786 (scheme tcp, tls, ws, wss, ucx; port 1-65535), got "
                     f"{address!r}"]  # fmt: skip


class _Cluster:
    """A scheduler and ``n`` single-threaded worker processes (no nanny) on 127.0.0.1."""

    def __init__(self, tmp: Path, n: int) -> None:
        port = _free_port()
        self.address = f"tcp://127.0.0.1:{port}"
        self.scheduler = subprocess.Popen(
            [sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
             "--port", str(port), "--no-dashboard", "--no-show"],
            cwd=tmp, env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        )  # fmt: skip
        self.workers = [
            subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    "distributed.cli.dask_worker",
                    self.address,
                    "--host",
                    "127.0.0.1",
                    "--nthreads",
                    "1",
                    "--no-nanny",
                    "--no-dashboard",
                    "--local-directory",
                    str(tmp / f"w{i}"),
                    "--name",
                    f"w{i}",
                ],
                cwd=tmp,
                env=ENV,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
            for i in range(n)
        ]
        from distributed import Client

        with Client(self.address, timeout=60, set_as_default=False) as client:
            client.wait_for_workers(n, timeout=120)

    def busy(self, timeout: float = 120.0) -> None:
        """Return once a worker runs a task of the study."""
        from distributed import Client

        with Client(self.address, timeout=30, set_as_default=False) as client:
            t_end = time.monotonic() + timeout
            while time.monotonic() < t_end:
                if any(client.processing().values()):
                    time.sleep(1.0)  # well inside the first chunk
                    return
                time.sleep(0.1)
        raise AssertionError("the study never reached the workers")

    def stop(self) -> None:
        for p in [*self.workers, self.scheduler]:
            if p.poll() is None:
                p.kill()
            p.wait(timeout=20)


@pytest.fixture
def cluster(tmp_path) -> Iterator[callable]:
    made: list[_Cluster] = []

    def make(n: int) -> _Cluster:
        made.append(_Cluster(tmp_path, n))
        return made[-1]

    yield make
    for c in made:
        c.stop()


def _start_study(address: str, json_path: Path, tasks: int = 6) -> subprocess.Popen:
    return subprocess.Popen([*COMPARE, "--tasks", str(tasks), "--scheduler", address,
                             "--json", str(json_path)], env=ENV, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)  # fmt: skip


@pytest.mark.parametrize("kill", ["every worker", "the scheduler"])
def test_a_cluster_lost_mid_study_is_one_line_exit_1(cluster, tmp_path, kill) -> None:
    c = cluster(1)
    study = _start_study(c.address, tmp_path / "c.json")
    try:
        c.busy()
        for p in c.workers if kill == "every worker" else [c.scheduler]:
            p.send_signal(signal.SIGKILL)
        _, err = study.communicate(timeout=LIMIT_S)
    finally:
        if study.poll() is None:
            study.kill()
    lines = err.splitlines()
    assert study.returncode == 1, err
    assert len(lines) == 1, err
    lost = ("every worker of the Dask cluster at" if kill == "every worker"
            else "lost the Dask scheduler at")  # fmt: skip
    assert lines[0].startswith(f"dq-taskspace compare: error: {lost} '{c.address}'"), lines
    assert " runs (" in lines[0] and "tasks) had finished; no output written" in lines[0]
    assert not (tmp_path / "c.json").exists()


def test_one_worker_lost_mid_study_still_completes(cluster, tmp_path) -> None:
    c = cluster(2)
    study = _start_study(c.address, tmp_path / "c.json", tasks=4)
    try:
        c.busy()
        c.workers[0].send_signal(signal.SIGKILL)
        _, err = study.communicate(timeout=300)
    finally:
        if study.poll() is None:
            study.kill()
    assert study.returncode == 0, err
    js = json.loads((tmp_path / "c.json").read_text())
    assert len(js["task_list"]) == 4 and len(js["runs"]) == 4 * len(js["laws"])
