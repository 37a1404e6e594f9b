"""SIGTERM ends a run as cleanly as Ctrl-C; nothing outlives a SIGKILLed run (issue 16, item 1;
``run FILE --view`` since the review of the ``run`` command).

Each test starts a real ``dq-taskspace`` subprocess (the Meshcat server and the compare
workers are real processes too), waits until the run is under way, records every process of
the run (the process tree) and every TCP port they listen on, signals the command, then checks
from the process table that none of those processes is left (not even a zombie) and from
``/proc/net/tcp`` and ``/proc/net/tcp6`` that none of their sockets is still listening (matched
by inode, so another program binding the same port number afterwards does not count).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import psutil
import pytest

TIMEOUT = 60.0  # s: start-up of a run on a loaded 2-core machine


def _start(args: list[str], cwd: Path) -> subprocess.Popen:
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    return subprocess.Popen(
        [sys.executable, "-m", "dq_taskspace", *args],
        cwd=cwd,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _wait_for(pred, what: str, proc: subprocess.Popen) -> None:
    deadline = time.monotonic() + TIMEOUT
    while not pred():
        if proc.poll() is not None:
            out, err = proc.communicate()
            pytest.fail(f"exited {proc.returncode} before {what}:\n{out}\n{err}")
        if time.monotonic() > deadline:
            proc.kill()
            pytest.fail(f"timed out waiting for {what}")
        time.sleep(0.1)


def _tree(pid: int) -> list[psutil.Process]:
    root = psutil.Process(pid)
    return [root, *root.children(recursive=True)]


def _socket_inodes(procs: list[psutil.Process]) -> set[int]:
    """Inodes of every socket the processes hold (``/proc/<pid>/fd`` -> ``socket:[inode]``)."""
    inodes = set()
    for p in procs:
        fd_dir = Path(f"/proc/{p.pid}/fd")
        try:
            links = [os.readlink(fd) for fd in fd_dir.iterdir()]
        except (FileNotFoundError, ProcessLookupError, PermissionError):
            continue
        inodes |= {int(x[8:-1]) for x in links if x.startswith("socket:[")}
    return inodes


def _listening(inodes: set[int] | None = None) -> dict[int, int]:
    """inode -> port of the sockets in state LISTEN (0A) in /proc/net/tcp and tcp6 (only those
    of ``inodes`` when given)."""
    out = {}
    for name in ("tcp", "tcp6"):
        path = Path("/proc/net") / name
        if not path.exists():
            continue
        for line in path.read_text().splitlines()[1:]:
            f = line.split()
            if f[3] == "0A" and (inodes is None or int(f[9]) in inodes):
                out[int(f[9])] = int(f[1].rsplit(":", 1)[1], 16)
    return out


def _listening_ports(procs: list[psutil.Process]) -> dict[int, int]:
    """inode -> port of every TCP socket the processes listen on."""
    return _listening(_socket_inodes(procs))


def _alive(procs: list[psutil.Process]) -> list[str]:
    left = []
    for p in procs:
        try:
            if p.is_running():
                left.append(f"{p.pid} {p.status()} {' '.join(p.cmdline())[:80]}")
        except psutil.NoSuchProcess:
            pass
    return left


def _assert_all_gone(procs: list[psutil.Process], ports: dict[int, int]) -> None:
    """No process of ``procs`` is left and none of their listening sockets (``ports``: inode
    -> port; by inode, so another program that binds the same port later does not count)."""
    psutil.wait_procs(procs, timeout=10.0)
    left = _alive(procs)
    listening = _listening(set(ports))
    for p in procs:  # a failing test does not leave them behind either
        try:
            p.kill()
        except psutil.NoSuchProcess:
            pass
    assert left == [], "processes of the run are left"
    assert listening == {}, "sockets of the run are still listening"


def _stop(proc: subprocess.Popen, sig: int) -> tuple[int, str]:
    proc.send_signal(sig)
    try:
        _, err = proc.communicate(timeout=30.0)
    except subprocess.TimeoutExpired:
        proc.kill()
        pytest.fail("did not exit within 30 s of the signal")
    return proc.returncode, err


def _has_server(pid: int) -> bool:
    try:
        return bool(_listening_ports(_tree(pid)))
    except psutil.NoSuchProcess:
        return False


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    """A small saved run (``run.npz``): the Panda at home for 0.5 s."""
    from dq_taskspace.robot.model import load_robot

    d = tmp_path_factory.mktemp("run")
    q = np.tile(load_robot("panda").q_home, (50, 1))
    np.savez(d / "run.npz", t=np.arange(50) * 0.01, q=q, law=np.array("dq"),
             robot=np.array("panda"))  # fmt: skip
    return d


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP])
def test_signal_to_view_stops_its_meshcat_server(run_dir, tmp_path, sig) -> None:
    proc = _start(["view", "--run", str(run_dir)], tmp_path)
    _wait_for(lambda: _has_server(proc.pid), "the Meshcat server", proc)
    procs = _tree(proc.pid)
    ports = _listening_ports(procs)
    assert len(procs) >= 2 and ports
    code, err = _stop(proc, sig)
    assert code == 128 + sig, err
    assert err.strip().splitlines()[-1] == (
        f"dq-taskspace view: terminated ({signal.Signals(sig).name})"
    )
    assert "Traceback" not in err
    _assert_all_gone(procs, ports)


def test_sigkill_to_view_still_stops_its_meshcat_server(run_dir, tmp_path) -> None:
    """No handler runs on SIGKILL: the server watches its parent pid and exits by itself."""
    proc = _start(["view", "--run", str(run_dir)], tmp_path)
    _wait_for(lambda: _has_server(proc.pid), "the Meshcat server", proc)
    procs = _tree(proc.pid)
    ports = _listening_ports(procs)
    proc.kill()
    proc.communicate()
    _assert_all_gone(procs, ports)


def test_sigterm_to_track_view_stops_the_live_server(tmp_path) -> None:
    proc = _start(["track", "--view", "--duration", "60", "--quiet"], tmp_path)
    _wait_for(lambda: _has_server(proc.pid), "the live Meshcat server", proc)
    time.sleep(1.0)  # inside the simulation
    procs = _tree(proc.pid)
    ports = _listening_ports(procs)
    code, err = _stop(proc, signal.SIGTERM)
    assert code == 143, err
    assert "Traceback" not in err
    assert err.strip().splitlines()[-1] == "dq-taskspace track: terminated (SIGTERM)"
    _assert_all_gone(procs, ports)


def test_sigterm_to_run_view_stops_the_live_server(tmp_path) -> None:
    """``run FILE --view`` (a scenario file) streams like ``track --view``: same clean-up."""
    scenario = tmp_path / "hold.toml"
    scenario.write_text('[[segment]]\nkind = "hold"\nduration = 60.0\n')
    proc = _start(["run", str(scenario), "--view", "--quiet", "--out", str(tmp_path / "o")],
                  tmp_path)  # fmt: skip
    _wait_for(lambda: _has_server(proc.pid), "the live Meshcat server", proc)
    time.sleep(1.0)  # inside the simulation
    procs = _tree(proc.pid)
    ports = _listening_ports(procs)
    assert len(procs) >= 2 and ports
    code, err = _stop(proc, signal.SIGTERM)
    assert code == 143, err
    assert "Traceback" not in err
    assert err.strip().splitlines()[-1] == "dq-taskspace run: terminated (SIGTERM)"
    _assert_all_gone(procs, ports)
    assert not (tmp_path / "o").exists() or list((tmp_path / "o").iterdir()) == []


def _workers(pid: int, n: int) -> bool:
    try:
        return len(psutil.Process(pid).children(recursive=True)) >= n
    except psutil.NoSuchProcess:
        return False


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL])
def test_signal_to_compare_leaves_no_worker(tmp_path, sig) -> None:
    """SIGTERM: the study unwinds and terminates its pool; SIGKILL: the workers die with their
    parent (PR_SET_PDEATHSIG)."""
    proc = _start(["compare", "--tasks", "8", "--workers", "2", "--no-progress",
                   "--out", str(tmp_path / "out")], tmp_path)  # fmt: skip
    _wait_for(lambda: _workers(proc.pid, 2), "two worker processes", proc)
    time.sleep(1.0)  # the workers are inside their tasks
    procs = _tree(proc.pid)
    assert len(procs) >= 3
    code, err = _stop(proc, sig)
    if sig == signal.SIGTERM:
        assert code == 143, err
        assert "Traceback" not in err
        assert err.strip().splitlines()[-1] == "dq-taskspace compare: terminated (SIGTERM)"
    _assert_all_gone(procs, {})
    assert not (tmp_path / "out" / "compare.json").exists()


def test_sigterm_to_soak_exits_143_without_traceback(tmp_path) -> None:
    proc = _start(["soak", "--minutes", "10", "--verbose"], tmp_path)
    _wait_for(lambda: proc.stdout.readline().startswith("target"), "the first target", proc)
    procs = _tree(proc.pid)
    code, err = _stop(proc, signal.SIGTERM)
    assert code == 143, err
    assert err.strip().splitlines() == ["dq-taskspace soak: terminated (SIGTERM)"]
    _assert_all_gone(procs, {})
