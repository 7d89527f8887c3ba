"""A fake serial dial gauge, read over TCP with pyserial's `socket://host:port` URL (or in memory).

It speaks the Mitutoyo ID-H request format: `GN01\r\n` is answered `GN01,+0002.3450\r\n`
with the simulated comparator's reading (a reading past the stop is sent as it is, and the
client's range check refuses it, as with a real gauge at its end).
"""

from __future__ import annotations

import threading

from mgtui.devices.sim.gauge import SimComparator
from mgtui.devices.sim.loopback import LineConversation
from mgtui.errors import DeviceError

OFF_SCALE_MM = 99.9999


class FakeGauge:
    def __init__(self, gauge: SimComparator, lock: threading.RLock) -> None:
        self.gauge, self.lock = gauge, lock

    def conversation(self) -> LineConversation:
        return LineConversation(self.answer)

    def answer(self, line: str) -> str | None:
        if not line.startswith("GN"):
            return None
        with self.lock:
            try:
                value = self.gauge.read_mm()
            except DeviceError:
                value = OFF_SCALE_MM
        return f"GN{line[2:4]},{value:+010.4f}"
