"""The simulated technician: does by hand what a person at a real cell does.

Jogs the camera over a dot with the pendant (by eye, within about a millimetre), slides the
board before a test on a moved board, and re-mounts the dial gauge (the simulated gauge turns
by itself). It never types a reading: the simulated gauge reads itself.
"""

from __future__ import annotations

import threading
from contextlib import nullcontext

from mgtui.core.kinematics import Pose
from mgtui.devices.sim import SimCell
from mgtui.errors import MgtuiError

ORIENTATION_CELL = (5, 3)
"""The board cell the camera is jogged over for the orientation check (its middle, or its
first dot for the check from two heights)."""


class SimTechnician:
    def __init__(self, sim: SimCell, board_shift_mm: tuple[float, float] = (0.0, 0.0),
                 lock: threading.RLock | None = None) -> None:
        """`board_shift_mm`: how far the board is slid along its axes for a test;
        `lock`: held while jogging an arm that a fake controller also drives."""
        self.sim, self.board_shift_mm = sim, board_shift_mm
        self._lock = lock or nullcontext()

    def frame_poses(self, dots, z_mm: float, r_deg: float) -> tuple[Pose, Pose | None]:
        with self._lock:
            return tuple(None if d is None else self.sim.jog_over(*d, z_mm, r_deg) for d in dots)

    def orientation_pose(self, method: str, z_mm: float) -> Pose:
        c, r = ORIENTATION_CELL
        middle = 0.0 if method == "two heights" else 0.5
        with self._lock:
            return self.sim.jog_over(c + middle, r + middle, z_mm)

    def move_board(self, first_time: bool) -> None:
        self.sim.place_board(self.board_shift_mm)

    def board_as_gathered(self) -> None:
        self.sim.place_board()

    def mount_gauge(self, kind: str) -> None:
        pass

    def read_dial(self, prompt: str) -> str:
        raise MgtuiError("the simulated dial gauge reads itself", "drop --manual on the simulator")
