"""A small loopback TCP server for the simulator's line-based stand-ins (DVS, the dial gauge).

Each line that arrives (ending with `terminator`) goes to `answer`; what it returns is sent
back with the same terminator, and None sends nothing (the device ignores the line).
"""

from __future__ import annotations

import socket
import threading
from typing import Callable


class LineServer:
    def __init__(self, answer: Callable[[str], str | None], host: str = "127.0.0.1", port: int = 0,
                 terminator: str = "\r\n") -> None:
        self.answer, self.terminator = answer, terminator
        self._listener = socket.create_server((host, port))
        self._listener.settimeout(0.2)
        self.host, self.port = host, self._listener.getsockname()[1]
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []

    def start(self):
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
            except (TimeoutError, socket.timeout):
                continue
            except OSError:
                return
            self._spawn(self._serve, conn)

    def _serve(self, conn: socket.socket) -> None:
        end = self.terminator.encode()
        buf = b""
        conn.settimeout(0.2)
        with conn:
            while not self._stop.is_set():
                try:
                    data = conn.recv(4096)
                except (TimeoutError, socket.timeout):
                    continue
                except OSError:
                    return
                if not data:
                    return
                buf += data
                while end in buf:
                    line, _, buf = buf.partition(end)
                    reply = self.answer(line.decode(errors="replace").strip())
                    if reply is None:
                        continue
                    try:
                        conn.sendall(reply.encode() + end)
                    except OSError:
                        return
