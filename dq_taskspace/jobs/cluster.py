"""A Dask distributed cluster for ``compare --scheduler``, that fails honestly and in time.

Before a :class:`distributed.Client` is made (:func:`connect`):

* the address is parsed: ``[scheme://]host:port`` with a scheme of :data:`SCHEMES`, a host and
  a port in 1..65535; anything else is :class:`~dq_taskspace.errors.InvalidInput` at once
  (a malformed address used to reach the Client, which left a 10-line ``Exception ignored in
  Client.__del__`` after the one-line error, ~23 s);
* a ``tcp`` address is probed with a plain socket: a Dask scheduler writes its handshake (one
  message: an 8-byte little-endian length, then msgpack frames naming ``pickle-protocol``)
  the moment a connection is accepted. A refused connection, a listener that says nothing
  within :data:`PROBE_S` seconds (the Client waited past its own 10 s there), or a service
  that answers something else (an HTTP reply, an SSH banner: Dask read ``SSH-2.0-`` as a
  frame length and tried to allocate 3 EiB) is InvalidInput naming the address, before any
  run.

During the study (:class:`Cluster`): ``watch()``, called about once a second while the
study waits for results, raises :class:`~dq_taskspace.errors.ClusterLost` (exit status 1)
when the client has lost the scheduler for :data:`LOST_S` seconds or the scheduler has had
no worker for :data:`LOST_S` seconds (a Dask scheduler keeps the tasks of dead workers
waiting for new ones, so the study used to wait forever); a future cancelled because the
scheduler went away is the same error. Losing some workers is not an error: their tasks are
rerun on the others. Dask's own log lines are silenced while the cluster is in use, so the
error is the one line on stderr; :meth:`Cluster.close` gives up after a few seconds.
"""

from __future__ import annotations

import contextlib
import logging
import re
import socket
import struct
import time
from concurrent.futures import Executor
from typing import Any

from dq_taskspace.errors import ClusterLost, InvalidInput

__all__ = ["LOST_S", "PROBE_S", "SCHEMES", "Cluster", "check_address", "connect"]

#: address schemes a Dask scheduler listens on
SCHEMES = ("tcp", "tls", "ws", "wss", "ucx")
#: seconds a ``tcp`` scheduler has to send its handshake to the probe
PROBE_S = 5.0
#: seconds without a scheduler, or without any worker, before the study gives up
LOST_S = 10.0
_ADDRESS = re.compile(r"^(?:(?P<scheme>[a-z]+)://)?(?P<host>\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9._-]+)"
                      r":(?P<port>[0-9]{1,5})$")  # fmt: skip
_HANDSHAKE_MAX = 1 << 20  # bytes: a scheduler's handshake is a few hundred


def check_address(address: Any, flag: str = "--scheduler") -> tuple[str, str, int]:
    """(scheme, host, port) of ``[scheme://]host:port``; InvalidInput naming ``flag``
    otherwise."""
    m = _ADDRESS.match(address) if isinstance(address, str) else None
    scheme = (m.group("scheme") or "tcp") if m else ""
    if m is None or scheme not in SCHEMES or not 1 <= int(m.group("port")) <= 65535:
        raise InvalidInput(f"{flag}: expected an address such as tcp://127.0.0.1:8786 (scheme "
                           f"{', '.join(SCHEMES)}; port 1-65535), got {address!r}",
                           name=flag, value=address)  # fmt: skip
    return scheme, m.group("host").strip("[]"), int(m.group("port"))


def _recv_exactly(sock: socket.socket, n: int, deadline: float) -> bytes:
    data = b""
    while len(data) < n:
        sock.settimeout(max(deadline - time.monotonic(), 0.001))
        chunk = sock.recv(n - len(data))
        if not chunk:
            break
        data += chunk
    return data


def _probe(address: str, host: str, port: int, flag: str, timeout: float) -> None:
    """The scheduler at ``host:port`` sends a Dask handshake within ``timeout`` s (module
    doc); InvalidInput naming ``flag`` and ``address`` otherwise."""

    def refuse(why: str) -> InvalidInput:
        return InvalidInput(f"{flag}: {address!r} is not a Dask scheduler ({why}); no run "
                            "started", name=flag, value=address)  # fmt: skip

    deadline = time.monotonic() + timeout
    try:
        with socket.create_connection((host, port), timeout=timeout) as sock:
            head = _recv_exactly(sock, 8, deadline)
            if len(head) < 8:
                raise refuse("it closed the connection without a Dask handshake")
            (length,) = struct.unpack("<Q", head)
            if not 0 < length <= _HANDSHAKE_MAX:
                raise refuse(f"it answered {head!r}, not a Dask message")
            body = _recv_exactly(sock, length, deadline)
    except TimeoutError:
        raise refuse(f"no answer within {timeout:g} s") from None
    except OSError as exc:
        raise InvalidInput(f"{flag}: cannot connect to {address!r} ({exc.strerror or exc}); no "
                           "run started", name=flag, value=address) from None  # fmt: skip
    if b"pickle-protocol" not in body:
        raise refuse(f"it answered {(head + body)[:24]!r}, not a Dask handshake")


class Cluster:
    """A connected Dask client, its ``concurrent.futures`` executor and the study's watchdog
    (module doc). Use as a context manager, or call :meth:`close`."""

    def __init__(self, client: Any, address: str) -> None:
        self.client = client
        self.address = address
        self.executor: Executor = client.get_executor(pure=False)
        self.threads = max(1, int(sum(client.nthreads().values())))
        self._lost_since: float | None = None
        self._idle_since: float | None = None

    def watch(self) -> None:
        """Raise ClusterLost when the scheduler or every worker has been gone for
        :data:`LOST_S` s (module doc); call it about once a second."""
        now = time.monotonic()
        if self.client.status != "running":
            self._lost_since = self._lost_since or now
            if now - self._lost_since >= LOST_S:
                raise ClusterLost(f"lost the Dask scheduler at {self.address!r} "
                                  "mid-study")  # fmt: skip
            return
        self._lost_since = None
        try:
            workers = len(self.client.nthreads())
        except Exception:
            workers = None
        if workers == 0:
            self._idle_since = self._idle_since or now
            if now - self._idle_since >= LOST_S:
                raise ClusterLost(f"every worker of the Dask cluster at "
                                  f"{self.address!r} is gone (none for {LOST_S:g} s)")  # fmt: skip
        else:
            self._idle_since = None

    def lost(self) -> ClusterLost:
        """The error for a future the scheduler cancelled as it went away."""
        return ClusterLost(f"lost the Dask scheduler at {self.address!r} mid-study")

    def close(self, finished: bool = True) -> None:
        """Shut the executor and the client down, giving up after a few seconds; Dask's log
        stays silent (module doc)."""
        with contextlib.suppress(Exception):
            self.executor.shutdown(wait=finished and self.client.status == "running")
        with contextlib.suppress(Exception):
            self.client.close(timeout=3)
        _quiet(False)

    def __enter__(self) -> Cluster:
        return self

    def __exit__(self, exc_type: Any, *exc: Any) -> None:
        self.close(finished=exc_type is None)


_LOGGERS = ("distributed", "tornado", "asyncio")
_saved_levels: dict[str, int] = {}


def _quiet(on: bool) -> None:
    """Silence (``on``) or restore the log of Dask and its event loop (each of their loggers:
    Dask's configuration gives ``distributed.client`` and others their own level)."""
    names = [n for n in logging.root.manager.loggerDict
             if n.split(".")[0] in _LOGGERS] if on else list(_saved_levels)  # fmt: skip
    for name in {*names, *_LOGGERS}:
        log = logging.getLogger(name)
        if on:
            _saved_levels.setdefault(name, log.level)
            log.setLevel(logging.CRITICAL + 1)
        elif name in _saved_levels:
            log.setLevel(_saved_levels.pop(name))


def connect(address: Any, *, flag: str = "--scheduler", probe_s: float = PROBE_S) -> Cluster:
    """The :class:`Cluster` at ``address`` (module doc): InvalidInput naming ``flag`` when the
    address is malformed, Dask is not installed, nothing usable answers there, or the
    scheduler has no worker within 10 s."""
    scheme, host, port = check_address(address, flag)
    try:
        import dask
        from distributed import Client
    except ImportError:
        raise InvalidInput(f"{flag}: Dask distributed is not installed (pip install "
                           "'dq-taskspace[cluster]')", name=flag) from None  # fmt: skip
    if scheme == "tcp":
        _probe(address, host, port, flag, probe_s)
    _quiet(True)
    client = None
    try:
        with dask.config.set({"distributed.comm.timeouts.connect": "5s"}):
            client = Client(address, timeout=10, set_as_default=False)
        client.wait_for_workers(1, timeout=10)
        return Cluster(client, address)
    except Exception as exc:
        if client is not None:
            with contextlib.suppress(Exception):
                client.close(timeout=3)
        _quiet(False)
        what = "has no workers" if client is not None else "cannot connect to"
        text = f"{address!r} {what}" if client is not None else f"{what} {address!r}"
        raise InvalidInput(f"{flag}: {text} ({type(exc).__name__}: {exc}); no run started",
                           name=flag, value=address) from None  # fmt: skip
