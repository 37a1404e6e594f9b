"""``view --host ::1`` binds the IPv6 loopback (issue 23, item 9; it failed with "address not on
this machine": ZeroMQ refused the unbracketed IPv6 address and IPv6 sockets).

Both of the server's sockets (HTTP/websocket and ZeroMQ) listen on ``::1`` only (the kernel's
socket table), the page loads over IPv6, the scene is sent (the client's ZeroMQ socket talks
IPv6 too), and nothing listens on 127.0.0.1 at those ports.
"""

from __future__ import annotations

import socket
import urllib.request
from pathlib import Path

import pytest

viz = pytest.importorskip("dq_taskspace.viz.meshcat")


def _ipv6_loopback() -> bool:
    try:
        with socket.socket(socket.AF_INET6) as s:
            s.bind(("::1", 0))
        return True
    except OSError:
        return False


def _listening6(port: int) -> set[str]:
    found = set()
    for line in Path("/proc/net/tcp6").read_text().splitlines()[1:]:
        f = line.split()
        addr, p = f[1].split(":")
        if f[3] == "0A" and int(p, 16) == port:  # 0A = LISTEN
            b = bytes.fromhex(addr)
            b = b"".join(b[i : i + 4][::-1] for i in range(0, 16, 4))
            found.add(socket.inet_ntop(socket.AF_INET6, b))
    return found


@pytest.mark.skipif(not _ipv6_loopback() or not Path("/proc/net/tcp6").exists(),
                    reason="needs the IPv6 loopback and /proc/net/tcp6")  # fmt: skip
def test_the_server_binds_the_ipv6_loopback() -> None:
    with viz.MeshcatServer("::1") as server:
        zmq_port = int(server.zmq_url.rsplit(":", 1)[1])
        assert server.web_url == f"http://[::1]:{server.port}/static/"
        assert server.zmq_url == f"tcp://[::1]:{zmq_port}"
        for port in (server.port, zmq_port):
            assert _listening6(port) == {"::1"}, port
            with socket.socket() as s:
                s.settimeout(2)
                assert s.connect_ex(("127.0.0.1", port)) != 0, port
        assert "MeshCat" in urllib.request.urlopen(server.web_url, timeout=10).read().decode()
        vis = server.visualizer()  # a ZeroMQ round trip over IPv6
        vis["probe"].delete()


@pytest.mark.skipif(not _ipv6_loopback(), reason="needs the IPv6 loopback")
def test_view_host_ipv6_serves_the_run(tmp_path, cli) -> None:
    out = tmp_path / "run"
    code, _, err = cli(["track", "--duration", "0.1", "--quiet", "--no-plots", "--no-scene",
                        "--out", str(out)])  # fmt: skip
    assert code == 0, err
    code, stdout, err = cli(["view", "--run", str(out), "--host", "::1", "--duration", "0.5"])
    assert code == 0, err
    assert stdout.startswith("Meshcat scene: http://[::1]:"), stdout
