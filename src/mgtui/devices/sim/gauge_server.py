"""A fake serial dial gauge on a TCP port, read with pyserial's `socket://host:port` URL.

It speaks the Mitutoyo ID-H request format: `GN01\r\n` is answered `GN01,+0002.3450\r\n`
with the simulated comparator's reading (a reading past the stop is sent as it is, and the
client's range check refuses it, as with a real gauge at its end).
"""

from __future__ import annotations

import socket
import threading

from mgtui.devices.sim.gauge import SimComparator
from mgtui.errors import DeviceError

OFF_SCALE_MM = 99.9999


class FakeGaugeServer:
    def __init__(self, gauge: SimComparator, lock: threading.RLock, host: str = "127.0.0.1", port: int = 0) -> None:
        self.gauge, self.lock = gauge, lock
        self._listener = socket.create_server((host, port))
        self._listener.settimeout(0.2)
        self.port = self._listener.getsockname()[1]
        self.url = f"socket://{host}:{self.port}"
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []

    def start(self) -> "FakeGaugeServer":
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
        buf = b""
        conn.settimeout(0.2)
        with conn:
            while not self._stop.is_set():
                try:
                    data = conn.recv(256)
                except (TimeoutError, socket.timeout):
                    continue
                except OSError:
                    return
                if not data:
                    return
                buf += data
                while b"\r\n" in buf:
                    line, _, buf = buf.partition(b"\r\n")
                    if line.strip().startswith(b"GN"):
                        try:
                            conn.sendall(self._reply(line.strip()[2:4].decode()).encode())
                        except OSError:
                            return

    def _reply(self, gauge_id: str) -> str:
        with self.lock:
            try:
                value = self.gauge.read_mm()
            except DeviceError:
                value = OFF_SCALE_MM
        return f"GN{gauge_id},{value:+010.4f}\r\n"
