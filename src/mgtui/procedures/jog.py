"""Jogging (step `jog`): one step along x, y, z (mm) or r (degrees) of the base frame, through
the safety envelope like every other move — how a technician places the camera from mgtui."""

from __future__ import annotations

from mgtui.cell import Cell
from mgtui.core.kinematics import Pose
from mgtui.errors import MgtuiError

AXES = "xyzr"
STEPS_MM = (0.01, 0.1, 1.0, 10.0)
"""The step sizes offered (mm, or degrees for r)."""


def jog(cell: Cell, axis: str, step: float) -> Pose:
    """Move by `step` along `axis` from where the robot is; the pose it reports after."""
    if axis not in AXES:
        raise MgtuiError(f"cannot jog along {axis!r}", "jog along x, y, z or r")
    cell.ready()
    p = list(cell.robot.pose())
    p[AXES.index(axis)] += step
    cell.robot.move_to(Pose(*p))
    return cell.robot.pose()
