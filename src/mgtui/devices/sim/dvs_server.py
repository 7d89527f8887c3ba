"""A fake DobotVisionStudio on loopback: answers the trigger with the simulated probe's reading.

It replies `dx_mm;dy_mm;height_mm` (every digit, so nothing is lost on the way) — the layout of a DVS flow with its own
calibration — or `NG` when no dot is in view, so a gathering can run entirely over TCP
against `FakeMG400` (`mgtui fake-robot`).
"""

from __future__ import annotations

import socket
import threading

from mgtui.devices.protocols import DotProbe
from mgtui.errors import NoDotInView


class FakeDvs:
    def __init__(self, probe: DotProbe, lock: threading.RLock, host: str = "127.0.0.1", port: int = 0,
                 trigger: str = "TRIGGER", terminator: str = "\r\n") -> None:
        self.probe, self.lock, self.trigger, self.terminator = probe, lock, trigger, terminator
        self._listener = socket.create_server((host, port))
        self._listener.settimeout(0.2)
        self.port = self._listener.getsockname()[1]
        self.triggers = 0
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []

    def start(self) -> "FakeDvs":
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
                    if line.decode(errors="replace").strip() != self.trigger:
                        continue                  # DVS ignores strings that are not its trigger
                    self.triggers += 1
                    try:
                        conn.sendall(self._reply().encode() + end)
                    except OSError:
                        return

    def _reply(self) -> str:
        with self.lock:
            try:
                m = self.probe.measure()
            except NoDotInView:
                return "NG"
        return f"{m.dx_mm!r};{m.dy_mm!r};{m.height_mm!r}"
