"""How the simulator's stand-ins talk: a conversation per connection, served on a loopback port.

A `Conversation` is one connection's side of a device: what it answers to the bytes that arrive
(`feed`) and what it sends unasked (`push`, e.g. the MG400's feedback packet every 8 ms). The same
conversations serve over TCP (`LoopbackServer`, one server loop for the fake MG400's three
ports, the fake DVS and the fake dial gauge) and in memory (devices/sim/memory.py), so tests
need no sockets.
"""

from __future__ import annotations

import logging
import socket
import threading
from typing import Callable, Protocol

from mgtui.devices.transport import SYSTEM_CLOCK, Clock

log = logging.getLogger(__name__)

IDLE_S = 0.2
"""How often a quiet connection looks at the stop flag."""
PIECE_GAP_S = 0.0005
"""Between the pieces of a reply sent in pieces, so TCP really delivers them apart."""


class Conversation(Protocol):
    closed: bool
    """The device has hung up (the server closes the connection)."""

    def feed(self, data: bytes) -> list[bytes]:
        """The bytes that arrived → what to send back, in pieces (usually one)."""

    def push(self, now: float) -> list[bytes]:
        """What to send unasked at clock time `now` (empty: nothing due)."""

    def next_push_s(self, now: float) -> float | None:
        """Seconds until something is due to be pushed (None: never)."""


class LineConversation:
    """A line-based device: each line ending with `terminator` goes to `answer`; its reply is
    sent back with the same terminator, None sends nothing (the device ignores the line)."""

    closed = False

    def __init__(self, answer: Callable[[str], str | None], terminator: str = "\r\n") -> None:
        self.answer, self.end = answer, terminator.encode()
        self._buf = b""

    def feed(self, data: bytes) -> list[bytes]:
        self._buf += data
        out = []
        while self.end in self._buf:
            line, _, self._buf = self._buf.partition(self.end)
            reply = self.answer(line.decode(errors="replace").strip())
            if reply is not None:
                out.append(reply.encode() + self.end)
        return [b"".join(out)] if out else []

    def push(self, now: float) -> list[bytes]:
        return []

    def next_push_s(self, now: float) -> float | None:
        return None


class LoopbackServer:
    """Serves `new_conversation()` on every connection to host:port (0: any free port)."""

    def __init__(self, new_conversation: Callable[[], Conversation], host: str = "127.0.0.1", port: int = 0,
                 clock: Clock = SYSTEM_CLOCK) -> None:
        self.new_conversation, self.clock = new_conversation, clock
        self._listener = socket.create_server((host, port))
        self._listener.settimeout(IDLE_S)
        self.host, self.port = host, self._listener.getsockname()[1]
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []

    def start(self) -> "LoopbackServer":
        self._spawn(self._accept)
        return self

    def stop(self) -> None:
        self._stop.set()
        self._listener.close()
        for t in self._threads:
            t.join(timeout=2.0)

    def _spawn(self, fn, *args) -> None:
        t = threading.Thread(target=fn, args=args, daemon=True)
        t.start()
        self._threads.append(t)

    def _accept(self) -> None:
        while not self._stop.is_set():
            try:
                conn, _ = self._listener.accept()
            except TimeoutError:
                continue
            except OSError:
                return
            conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            self._spawn(self._serve, conn, self.new_conversation())

    def _serve(self, conn: socket.socket, talk: Conversation) -> None:
        with conn:
            while not self._stop.is_set() and not talk.closed:
                now = self.clock.monotonic()
                try:
                    self._send(conn, talk.push(now))
                    if talk.closed:
                        return
                    wait = talk.next_push_s(now)
                    conn.settimeout(IDLE_S if wait is None else min(max(wait, 0.0005), IDLE_S))
                    try:
                        data = conn.recv(4096)
                    except TimeoutError:
                        continue
                    if not data:
                        return
                    self._send(conn, talk.feed(data))
                except OSError:
                    return
                except Exception:                       # noqa: BLE001 — one bad conversation never kills the server
                    log.exception("loopback server: a conversation failed; its connection is closed")
                    return

    def _send(self, conn: socket.socket, pieces: list[bytes]) -> None:
        for k, piece in enumerate(pieces):
            if k:
                self.clock.sleep(PIECE_GAP_S)
            conn.sendall(piece)
