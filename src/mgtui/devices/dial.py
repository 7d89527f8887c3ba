"""Dial gauges: serial read-outs (pyserial), typed-in readings, and the simulator's gauge.

Formats (mg400-interfaces.md §6): Mitutoyo SPC-serial `01A+0000.123` (sent when DATA is
pressed or on request), Mitutoyo ID-H `GN01,+0016.2345` (answers `GN01`), Sylvac-style
`+12.345` (answers `?`). Every reading is checked against the gauge's range; a garbled or
partial line is an error naming what arrived, and the next reading starts clean.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Callable

from mgtui.devices.protocols import ReEnterLast
from mgtui.errors import DeviceError


@dataclass(frozen=True)
class DialFormat:
    pattern: re.Pattern
    request: bytes
    """Sent before each reading (empty: the gauge sends when its DATA button is pressed)."""
    baud: int
    bytesize: int
    parity: str
    stopbits: int


FORMATS = {
    "mitutoyo": DialFormat(re.compile(r"^0?\d\dA([+-]\d+\.?\d*)$"), b"", 9600, 8, "N", 1),
    "id-h": DialFormat(re.compile(r"^GN\d\d,([+-]\d+\.?\d*)$"), b"GN01\r\n", 9600, 8, "N", 1),
    "sylvac": DialFormat(re.compile(r"^([+-]?\d+\.?\d*)\s*(?:mm)?$"), b"?\r", 4800, 7, "E", 2),
}


def parse_line(fmt_name: str, line: str) -> float:
    """The value in mm from one reply line; DeviceError naming the line if it is not one."""
    m = FORMATS[fmt_name].pattern.match(line.strip())
    if not m:
        raise DeviceError(f"dial ({fmt_name}): unreadable reply {line!r}",
                          f"check the gauge's output format is {fmt_name} and its cable")
    return float(m.group(1))


def check_reading(name: str, value_mm: float, range_mm: tuple[float, float]) -> float:
    if not math.isfinite(value_mm) or not range_mm[0] <= value_mm <= range_mm[1]:
        raise DeviceError(f"{name}: reading {value_mm} mm outside the gauge's range {range_mm[0]:g}…{range_mm[1]:g} mm",
                          "the plunger is at its stop or not touching: check the preload and the approach")
    return value_mm


class SerialDial:
    """A gauge on a serial port. `port`: a device or pyserial URL (`loop://` in tests), or an
    open serial-like object with `write`, `read_until` and `reset_input_buffer`."""

    def __init__(self, port, fmt: str = "mitutoyo", range_mm: tuple[float, float] = (0.0, 12.7),
                 resolution_mm: float = 0.001, timeout_s: float = 2.0, request: bytes | None = None,
                 baud: int | None = None, name: str | None = None) -> None:
        if fmt not in FORMATS:
            raise DeviceError(f"dial: unknown format {fmt!r}", f"use one of {', '.join(FORMATS)}")
        self.fmt = fmt
        f = FORMATS[fmt]
        self.request = f.request if request is None else request
        self.range_mm = range_mm
        self.resolution_mm = resolution_mm
        self.timeout_s = timeout_s
        if isinstance(port, str):
            import serial

            self.name = name or f"dial gauge on {port}"
            try:
                self._port = serial.serial_for_url(port, baudrate=baud or f.baud, bytesize=f.bytesize,
                                                   parity=f.parity, stopbits=f.stopbits, timeout=timeout_s)
            except (serial.SerialException, ValueError) as exc:
                raise DeviceError(f"{self.name}: cannot open ({exc})",
                                  "check the port name (`mgtui probe dial --list`), the cable and permissions") from None
        else:
            self.name = name or "dial gauge"
            self._port = port

    def read_mm(self, what: str = "") -> float:
        """The next reading sent after this call: anything already waiting is stale (a bounced
        DATA press, a line the last reading did not take) and is dropped."""
        self._port.reset_input_buffer()
        if self.request:
            self._port.write(self.request)
        raw = self._port.read_until(b"\r")
        text = raw.decode("ascii", errors="replace").strip()
        if not raw.endswith(b"\r"):
            if raw:
                self._port.reset_input_buffer()           # the line's tail must not start the next reading
                raise DeviceError(f"{self.name}: partial reply {text!r} (no end of line within {self.timeout_s:g} s)",
                                  "read again; if it repeats check the baud rate and the cable")
            how = "request it again" if self.request else "press the gauge's DATA button (or its foot switch)"
            raise DeviceError(f"{self.name}: no reading within {self.timeout_s:g} s", how)
        return check_reading(self.name, parse_line(self.fmt, text), self.range_mm)

    def close(self) -> None:
        self._port.close()


class ManualDial:
    """Readings typed in by the technician, checked against the gauge's range and resolution.

    Besides a number: empty or `s` skips this reading (`s REASON` says why), `b` goes back to type
    the reading before it again (`ReEnterLast`)."""

    def __init__(self, ask: Callable[[str], str], range_mm: tuple[float, float] = (0.0, 12.7),
                 resolution_mm: float = 0.01, name: str = "dial gauge (typed in)") -> None:
        self.ask = ask
        self.range_mm = range_mm
        self.resolution_mm = resolution_mm
        self.name = name

    def parse(self, text: str) -> float:
        try:
            value = float(text.strip().replace(",", "."))
        except ValueError:
            raise DeviceError(f"{self.name}: {text!r} is not a number", "type the reading in mm, e.g. 2.35") from None
        check_reading(self.name, value, self.range_mm)
        steps = value / self.resolution_mm
        if abs(steps - round(steps)) > 1e-6:
            raise DeviceError(f"{self.name}: {text!r} is finer than the gauge's {self.resolution_mm:g} mm resolution",
                              "type the value exactly as the gauge shows it")
        return value

    def read_mm(self, what: str = "") -> float:
        """Ask until a valid reading is typed; `what`: which reading (spot, face, the zero)."""
        prompt = (f"{what}: " if what else "") + (f"reading in mm ({self.range_mm[0]:g}…{self.range_mm[1]:g}; "
                                                  "empty or s REASON skips, b re-enters the last)")
        problem = ""
        while True:
            text = self.ask(f"{problem} — {prompt}" if problem else prompt).strip()
            if not text or text == "s" or text.startswith("s "):
                why = text[2:].strip() or "no reason given"
                raise DeviceError(f"{self.name}: skipped ({why})" if text else f"{self.name}: no reading entered",
                                  "the reading is recorded as skipped and asked again when the test resumes")
            if text == "b":
                raise ReEnterLast()
            try:
                return self.parse(text)
            except DeviceError as exc:
                problem = exc.what

    def close(self) -> None:
        pass
