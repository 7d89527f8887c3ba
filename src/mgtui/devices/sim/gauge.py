"""The simulated comparator: a milled plate and a dial gauge on the flange, read from the truth.

The plate's faces sit up to ±0.02 mm off their drawing (milling); the gauge reads the
plunger's compression — how far the true tip is past the face it presses — plus its zero,
with 1 µm noise, rounded to its resolution, and fails like a real one past its stop.
"""

from __future__ import annotations

import numpy as np

from mgtui.core.kinematics import Tool
from mgtui.core.plate import AXES, SIDES, PlateSpec, contact
from mgtui.devices.dial import check_reading
from mgtui.devices.sim.robot import SimRobot

MILLING_MM = 0.02


class SimComparator:
    """`plungers`: for each comparator tool, the plunger's direction in the flange frame. The
    gauge stays mounted as it was last used while the controller holds another tool (a probe
    reading with the flange's tool finds it as first mounted)."""

    def __init__(self, robot: SimRobot, plate: PlateSpec, plungers: dict[Tool, tuple[float, float, float]],
                 rng: np.random.Generator, range_mm: tuple[float, float] = (0.0, 12.7),
                 resolution_mm: float = 0.001, zero_mm: float = 0.0) -> None:
        self.name = "simulated dial gauge"
        self.robot = robot
        self.plate = plate
        self.plungers = plungers
        self.range_mm = range_mm
        self.resolution_mm = resolution_mm
        self.zero_mm = zero_mm
        self._rng = rng
        self._mounted = next(iter(plungers.values()))
        self._faces = []
        for spot in plate.spots():
            for axis in AXES:
                for side in SIDES[axis]:
                    face, d = contact(plate, spot, axis, side)
                    self._faces.append((face + d * rng.uniform(-MILLING_MM, MILLING_MM), d))

    def read_mm(self, what: str = "") -> float:
        tip = self.robot.true_tcp_mm()
        _, r = self.robot.true_flange()
        self._mounted = self.plungers.get(self.robot.tool, self._mounted)
        px, py, pz = self._mounted
        c, s = np.cos(np.radians(r)), np.sin(np.radians(r))
        plunger = np.array([c * px - s * py, s * px + c * py, pz])
        pressed = 0.0
        for face, d in self._faces:
            if d @ plunger < 0.99:
                continue
            depth = float((tip - face) @ d)
            lateral = (tip - face) - depth * d
            if 0 < depth < self.plate.side_mm and np.linalg.norm(lateral) < self.plate.side_mm / 2:
                pressed = max(pressed, depth)
        noise = 0.001 * float(self._rng.standard_normal()) if pressed > 0 else 0.0   # free: it reads its zero
        value = self.zero_mm + pressed + noise
        value = round(value / self.resolution_mm) * self.resolution_mm
        return check_reading(self.name, value, self.range_mm)

    def close(self) -> None:
        pass


def plate_gauge(cell, plate: PlateSpec, side_tool: Tool, top_tool: Tool) -> SimComparator:
    """The simulated dial gauge on the comparator's two tools (plunger along the flange's +x with
    the gauge horizontal, pointing down when raised), over `plate` on the simulated cell's table."""
    return SimComparator(cell.robot, plate, {side_tool: (1.0, 0.0, 0.0), top_tool: (0.0, 0.0, -1.0)},
                         np.random.default_rng([cell.seed, 6, cell.run]))
