"""Camera orientation check (thesis §4.1): is the optical axis square to the board?

From the dot pattern directly: over the middle of a grid cell four dots are in view and
their perspective gives the mount's tilt about both flange axes (vision/tilt.py). The
technician adjusts the mount and checks again until the tilt is under the threshold.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from mgtui.core.kinematics import Pose
from mgtui.devices.protocols import Robot
from mgtui.errors import ProcedureError
from mgtui.procedures.camera_probe import CameraProbe
from mgtui.vision.detect import detect_all
from mgtui.vision.tilt import board_normal_in_camera, mount_tilt_deg

DEFAULT_THRESHOLD_DEG = 0.05


class Orientation(NamedTuple):
    tilt_x_deg: float
    """About the flange's x axis."""
    tilt_y_deg: float
    ok: bool
    advice: str


def check_orientation(robot: Robot, probe: CameraProbe, over_cell_centre: Pose,
                      threshold_deg: float = DEFAULT_THRESHOLD_DEG) -> Orientation:
    robot.move_to(over_cell_centre)
    dots = [d for d in detect_all(probe.camera.grab(), probe.radius_range_px, probe.gamma) if d.ok]
    if len(dots) < 4:
        raise ProcedureError(f"{probe.name}: {len(dots)} whole dots in view, the tilt needs four",
                             "put the camera over the middle of a cell of the board, at the working height")
    n = board_normal_in_camera(np.array([[d.dot.u_px, d.dot.v_px] for d in dots]), probe.pitch_mm,
                               probe.camera.model, probe.dot_radius_mm)
    tx, ty = mount_tilt_deg(n)
    ok = max(abs(tx), abs(ty)) <= threshold_deg
    if ok:
        advice = f"square to the board within {threshold_deg:g}°"
    else:
        parts = [f"turn the mount {abs(a):.3f}° {'back' if a > 0 else 'forward'} about the flange's {axis} axis"
                 for a, axis in ((tx, "x"), (ty, "y")) if abs(a) > threshold_deg]
        advice = "; ".join(parts) + ", then check again"
    return Orientation(tx, ty, ok, advice)
