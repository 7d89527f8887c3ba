"""The simulator's devices in memory: connections that are conversations, and a clock that
only moves when someone waits on it — a whole cell in one thread, with no sockets and no sleeps."""

from __future__ import annotations

from collections import deque
from typing import Callable

from mgtui.devices.sim.loopback import Conversation


class FakeClock:
    """Starts at 0; `sleep` moves it on at once."""

    def __init__(self) -> None:
        self.now = 0.0

    def monotonic(self) -> float:
        return self.now

    def sleep(self, seconds: float) -> None:
        self.now += max(float(seconds), 0.0)


class MemoryConnection:
    """A `Connection` whose other end is a conversation; waiting moves `clock` on."""

    def __init__(self, talk: Conversation, clock) -> None:
        self.talk, self.clock = talk, clock
        self._inbox: deque[bytes] = deque()
        self._open = True

    def send(self, data: bytes) -> None:
        if not self._open or self.talk.closed:
            raise BrokenPipeError("closed by the peer")
        self._inbox.extend(self.talk.feed(data))

    def recv(self, timeout_s: float) -> bytes:
        if not self._open:
            raise OSError("the connection is closed")
        waited = False
        while True:
            if self._inbox:
                return self._inbox.popleft()
            pushed = self.talk.push(self.clock.monotonic())
            if pushed:
                self._inbox.extend(pushed)
                continue
            if self.talk.closed:
                return b""
            wait = self.talk.next_push_s(self.clock.monotonic())
            if waited or wait is None or wait > timeout_s:
                self.clock.sleep(timeout_s)
                raise TimeoutError
            self.clock.sleep(wait)
            waited = True

    def close(self) -> None:
        self._open = False


class MemoryWire:
    """A connection factory (`Connect`) onto conversations by port, for a client in this process."""

    def __init__(self, ports: dict[int, Callable[[], Conversation]], clock) -> None:
        self.ports, self.clock = ports, clock

    def connect(self, host: str, port: int, timeout_s: float) -> MemoryConnection:
        if port not in self.ports:
            raise ConnectionRefusedError(f"nothing listens on port {port}")
        return MemoryConnection(self.ports[port](), self.clock)


class MemorySerial:
    """What `SerialDial` needs of a serial port, over a conversation (a gauge in memory)."""

    def __init__(self, talk: Conversation) -> None:
        self.talk = talk
        self._buf = b""

    def write(self, data: bytes) -> None:
        self._buf += b"".join(self.talk.feed(data))

    def read_until(self, terminator: bytes) -> bytes:
        line, sep, rest = self._buf.partition(terminator)
        self._buf = rest
        return line + sep

    def reset_input_buffer(self) -> None:
        self._buf = b""

    def close(self) -> None:
        pass
