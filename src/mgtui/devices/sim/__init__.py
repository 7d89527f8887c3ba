"""The built-in simulated cell: an MG400 with a hidden error model, a board and a probe.

`SimCell.create(seed)` gives a reproducible robot and board placement. `truth` methods
exist for benches and tests; procedures only see the `Robot` and `DotProbe` protocols.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from mgtui.core.kinematics import Pose
from mgtui.devices.safety import Envelope
from mgtui.devices.sim.board import BoardSpec, SimBoard, SimProbe
from mgtui.devices.sim.robot import SimFaults, SimRobot
from mgtui.devices.sim.robot_model import RobotErrorModel

__all__ = ["BoardSpec", "SimBoard", "SimCell", "SimFaults", "SimProbe", "SimRobot", "RobotErrorModel"]


CAMERA_MOUNT_MM = (60.2, 4.3, 0.0)
"""The simulated camera's true offset from the flange: 0.75 mm from the nominal camera TCP
(59.45, 4.905) a technician starts from, as a real mount is."""

FLOOR_CLEARANCE_MM = 30.0
"""How close the TCP (the camera, with its tool) may come to the board surface."""

BOARD_SURFACE_Z_MM = -120.0
"""Where the simulated board lies (base-frame z of its surface), as on the thesis's table."""


class SimCell:
    """Robot, board and probe wired together, all drawn from one seed."""

    def __init__(self, robot: SimRobot, board: SimBoard, probe: SimProbe, rng: np.random.Generator,
                 seed: int = 0, run: int = 0) -> None:
        self.seed, self.run = seed, run
        """The robot drawn, and which run of it (each run draws fresh noise)."""
        self.robot = robot
        self.board = board
        self.probe = probe
        self._placed = board
        self._rng = rng

    @classmethod
    def create(cls, seed: int = 0, spec: BoardSpec | None = None, faults: SimFaults | None = None,
               run: int = 0, seconds_per_move: float = 0.0, bare: bool = False, envelope: Envelope | None = None,
               surface_z_mm: float = BOARD_SURFACE_Z_MM,
               joint_zero_shift_deg: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)) -> "SimCell":
        """Same `seed`: same robot and board placement; `run` varies only the random noise.

        The robot moves behind `envelope` (by default its floor `FLOOR_CLEARANCE_MM` above the
        board); `bare` leaves the gate out (the controller behind the fake MG400, whose client
        holds the gate). `joint_zero_shift_deg` moves the arm's joint zeros from the seed's (a
        knock since its profile was made)."""
        board = SimBoard.placed(spec or BoardSpec(), np.random.default_rng([seed, 3]),
                                first_dot_mm=(420.0, -187.5, surface_z_mm))
        if bare:
            envelope = None
        elif envelope is None:
            envelope = Envelope(floor_z_mm=float(board.dot_mm(0, 0)[2]) + FLOOR_CLEARANCE_MM)
        model = RobotErrorModel.from_seed(seed)
        if any(joint_zero_shift_deg):
            model = replace(model, joint_offsets_deg=tuple(a + b for a, b in zip(model.joint_offsets_deg,
                                                                                 joint_zero_shift_deg)))
        robot = SimRobot(model, np.random.default_rng([seed, 2, run]), faults,
                         name=f"simulated MG400 (seed {seed})", seconds_per_move=seconds_per_move, envelope=envelope)
        probe = SimProbe(robot, board, np.random.default_rng([seed, 4, run]))
        return cls(robot, board, probe, np.random.default_rng([seed, 5, run]), seed, run)

    def place_board(self, shift_mm=(0.0, 0.0), rotate_deg: float = 0.0) -> None:
        """The technician puts the board down slid by `shift_mm` (along its own axes) and turned
        about its first dot from where it first lay (a test on a moved board)."""
        self.board = self._placed.moved(shift_mm, rotate_deg)
        self.probe.board = self.board

    def jog_over(self, col: float, row: float, z_mm: float, r_deg: float = 0.0) -> Pose:
        """What a technician does with the pendant: bring the camera roughly over a point of the
        board (a dot, or between dots), by eye within about a millimetre.

        Returns the pose they would teach; the arm is left there."""
        s = self.board.spec
        p = self.board.point_mm(col * s.pitch_mm, row * s.pitch_mm)
        x, y = p[:2] + self._rng.uniform(-1.0, 1.0, 2)
        pose = Pose(float(x), float(y), z_mm, r_deg)
        self.robot.move_to(pose)
        return pose

