"""The simulated technician: does by hand what a person at a real cell does.

Jogs the camera over a dot with the pendant (by eye, within about a millimetre), turns the
camera mount's screws as told (by hand: about a tenth off, and a few degrees of the screwdriver),
slides the board before a test on a moved board, and re-mounts the dial gauge (the simulated
gauge turns by itself). It never types a reading: the simulated gauge reads itself.
"""

from __future__ import annotations

import threading
from contextlib import nullcontext
from typing import Callable

import numpy as np

from mgtui.core.kinematics import Pose
from mgtui.core.mount_screws import ScrewTurn
from mgtui.devices.sim import SimCell
from mgtui.errors import MgtuiError

ORIENTATION_CELL = (5, 3)
"""The board cell the camera is jogged over for the orientation check (its middle, or its
first dot for the check from two heights)."""


HAND_SCALE, HAND_TURN = 0.1, 5.0 / 360
"""How far off a turn by hand is: this share of it, and this much of a turn (σ each)."""


class SimTechnician:
    def __init__(self, sim: SimCell, board_shift_mm: tuple[float, float] = (0.0, 0.0),
                 lock: threading.RLock | None = None,
                 tilt_mount: Callable[[float, float], None] | None = None, seed: int = 0) -> None:
        """`board_shift_mm`: how far the board is slid along its axes for a test;
        `lock`: held while jogging an arm that a fake controller also drives;
        `tilt_mount(dx_deg, dy_deg)`: changes the simulated camera mount's tilt (None: no camera)."""
        self.sim, self.board_shift_mm = sim, board_shift_mm
        self._lock = lock or nullcontext()
        self._tilt_mount = tilt_mount
        self._hand = np.random.default_rng([seed, 11])

    def adjust_mount(self, turns: list[ScrewTurn]) -> None:
        if self._tilt_mount is None:
            return
        change = {"x": 0.0, "y": 0.0}
        for t in turns:
            done = max(0.0, t.turns * (1 + HAND_SCALE * self._hand.normal()) + HAND_TURN * self._hand.normal())
            change[t.axis] += t.tilt_change_deg * done / t.turns
        self._tilt_mount(change["x"], change["y"])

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
