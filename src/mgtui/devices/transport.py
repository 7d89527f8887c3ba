"""The wire under every networked device: a connection factory and a clock, both injected.

Real devices use `tcp_connect` and `SYSTEM_CLOCK`; the in-process fake cell and the tests pass a
`MemoryWire`'s `connect` and a `FakeClock` (devices/sim/memory.py), so nothing waits on a socket
or on the wall clock. Each device turns the `OSError`s of its connections into `LinkLost` in one
place of its own (the MG400 client's `_Port`, the `DvsLink`).
"""

from __future__ import annotations

import socket
import time
from typing import Callable, Protocol


class Connection(Protocol):
    def send(self, data: bytes) -> None:
        """Send all of `data`; OSError when the link is gone."""

    def recv(self, timeout_s: float) -> bytes:
        """What has arrived (waiting up to `timeout_s`, 0: not at all); b"" once the peer has
        closed; TimeoutError when nothing came; another OSError when the link failed."""

    def close(self) -> None: ...


Connect = Callable[[str, int, float], Connection]
"""(host, port, timeout_s) → an open connection; OSError when nothing answers."""


class Clock(Protocol):
    def monotonic(self) -> float: ...

    def sleep(self, seconds: float) -> None: ...


class SystemClock:
    """The wall clock."""

    monotonic = staticmethod(time.monotonic)
    sleep = staticmethod(time.sleep)


SYSTEM_CLOCK = SystemClock()


class _TcpConnection:
    def __init__(self, sock: socket.socket) -> None:
        self._sock = sock

    def send(self, data: bytes) -> None:
        self._sock.sendall(data)

    def recv(self, timeout_s: float) -> bytes:
        self._sock.settimeout(max(timeout_s, 0.0))
        try:
            return self._sock.recv(65536)
        except (BlockingIOError, socket.timeout):
            raise TimeoutError from None

    def close(self) -> None:
        self._sock.close()


def tcp_connect(host: str, port: int, timeout_s: float) -> Connection:
    sock = socket.create_connection((host, port), timeout=timeout_s)
    sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    return _TcpConnection(sock)
