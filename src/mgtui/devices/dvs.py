"""DobotVisionStudio / VisionMaster as the measurement source (thesis §4.3.1).

DVS runs the vision flow; mgtui sends its trigger string over TCP and reads the line its
Format module sends back (mg400-interfaces.md §5.1: the format is whatever the flow says).
Two layouts are understood, named by `fields`:
- `x, y, radius` — the circle's centre and radius in pixels, as the thesis used it; the
  image axes are mapped to the robot's by the same two small moves as a camera's
  (`CameraProbe.calibrate_axes`), the scale comes from the radius;
- `dx_mm, dy_mm, height_mm` — a flow with its own calibration that reports the dot's offset
  from the TCP in base-frame mm and the height above the board.
A reply of `NG`, or one without numbers, means no circle was found.
"""

from __future__ import annotations

import math

from mgtui.devices.protocols import DotMeasurement
from mgtui.devices.transport import Connect, Connection, tcp_connect
from mgtui.errors import LinkLost, NoDotInView

PIXEL_FIELDS = ("x", "y", "radius")
MM_FIELDS = ("dx_mm", "dy_mm", "height_mm")


class DvsLink:
    """One TCP connection to DVS: trigger, then one reply line; where DVS's OSErrors become LinkLost."""

    def __init__(self, host: str, port: int, trigger: str = "TRIGGER", delimiter: str = ";",
                 terminator: str = "\r\n", timeout_s: float = 5.0, connect: Connect = tcp_connect) -> None:
        self.host, self.port = host, port
        self.trigger, self.delimiter, self.terminator, self.timeout_s = trigger, delimiter, terminator, timeout_s
        self.name = f"DobotVisionStudio at {host}:{port}"
        self._connect = connect
        self._conn: Connection | None = None
        self._buf = b""

    def connect(self) -> "DvsLink":
        try:
            self._conn = self._connect(self.host, self.port, self.timeout_s)
        except OSError as exc:
            raise LinkLost(f"{self.name}: cannot connect ({exc})",
                           "start DobotVisionStudio with the solution loaded and its TCP server on this port") from None
        return self

    def ask(self) -> list[str]:
        """Send the trigger; the reply's fields."""
        if self._conn is None:
            self.connect()
        end = self.terminator.encode()
        try:
            self._conn.send((self.trigger + self.terminator).encode())
            while end not in self._buf:
                data = self._conn.recv(self.timeout_s)
                if not data:
                    raise ConnectionResetError("closed by DVS")
                self._buf += data
        except TimeoutError:
            self.close()
            raise LinkLost(f"{self.name}: no reply within {self.timeout_s:g} s",
                           "check that the flow runs on the trigger string and that the camera is connected") from None
        except OSError as exc:
            self.close()
            raise LinkLost(f"{self.name}: link dropped ({exc})", "restart DVS's TCP server, then resume") from None
        line, _, self._buf = self._buf.partition(end)
        return [f.strip() for f in line.decode("ascii", errors="replace").split(self.delimiter)]

    def close(self) -> None:
        if self._conn is not None:
            self._conn.close()
            self._conn = None
        self._buf = b""


def reply_numbers(link: DvsLink, parts: list[str], n: int) -> list[float]:
    try:
        values = [float(p) for p in parts]
    except ValueError:
        values = []
    if len(values) != n or not all(math.isfinite(v) for v in values):
        raise NoDotInView(f"{link.name}: no circle found (reply {link.delimiter.join(parts)!r})",
                          "jog the camera over a dot; check the flow's circle search and the light")
    return values


class DvsProbe:
    """A `DotProbe` for a flow that reports millimetres (`dx_mm, dy_mm, height_mm`)."""

    def __init__(self, link: DvsLink) -> None:
        self.link = link
        self.name = link.name

    def measure(self) -> DotMeasurement:
        dx, dy, h = reply_numbers(self.link, self.link.ask(), 3)
        return DotMeasurement(dx, dy, h, "dvs")

    def check(self) -> str:
        return f"{self.name}: {self.link.delimiter.join(self.link.ask())} ({', '.join(MM_FIELDS)})"

    def close(self) -> None:
        self.link.close()
