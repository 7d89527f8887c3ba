"""Camera set-up as a technician runs it: square the camera to the board, then measure its TCP.

Both steps are journaled in the session, so the figures a gathering starts from are on record.
"""

from __future__ import annotations

import threading

import numpy as np

from mgtui.core.frames import rot2
from mgtui.core.kinematics import Pose, Tool
from mgtui.devices.protocols import Robot
from mgtui.procedures.camera_probe import CameraProbe
from mgtui.procedures.common import ProgressFn, no_progress
from mgtui.procedures.frame import frame_record, teach_frame
from mgtui.procedures.orientation import (
    DEFAULT_THRESHOLD_DEG,
    Orientation,
    check_orientation,
    check_orientation_two_heights,
)
from mgtui.procedures.settings import GatherSettings
from mgtui.procedures.tcp import TcpResult, grid_tcp
from mgtui.storage.session import Session

TCP_PHASE = "tcp"
TURN_RANGE_DEG = (20.0, 45.0)
"""How far the tool turns each way from r = 0 (a wider turn conditions the fit better, but
the camera must stay over the board)."""
TCP_PLACES = ((-4, -2), (0, -2), (4, -2), (0, 1), (-4, 1))
"""Dots (columns, rows from the board's middle) the camera starts over at r = 0."""


def orientation_check(robot: Robot, probe: CameraProbe, session: Session, pose: Pose,
                      threshold_deg: float = DEFAULT_THRESHOLD_DEG, two_heights: bool = False) -> Orientation:
    """One check — from the dot pattern over the middle of a cell at `pose`, or (when the
    camera reports one circle only) from two heights over a dot at `pose` — journaled; the
    technician adjusts the mount and runs it again."""
    if two_heights:
        o = check_orientation_two_heights(robot, probe, pose, threshold_deg=threshold_deg)
    else:
        o = check_orientation(robot, probe, pose, threshold_deg)
    session.append({"type": "orientation", "camera": probe.name, "method": "two heights" if two_heights else
                    "dot pattern", "tilt_x_deg": o.tilt_x_deg, "tilt_y_deg": o.tilt_y_deg,
                    "threshold_deg": threshold_deg, "ok": o.ok})
    return o


def board_tcp(robot: Robot, probe: CameraProbe, session: Session, settings: GatherSettings,
              frame_guesses: tuple[Pose, Pose], tool_guess: Tool,
              cancel: threading.Event | None = None, progress: ProgressFn = no_progress) -> TcpResult:
    """Teach the board frame (or take the one on record), then the grid TCP at five places
    around the board's middle, three turns each; the robot's tool becomes the result."""
    frame = frame_record(session, TCP_PHASE)
    if frame is None:
        robot.set_tool(tool_guess)
        frame = teach_frame(robot, probe, session, TCP_PHASE, *frame_guesses, ((0, 0), (settings.cols - 1, 0)),
                            settings.centring, settings.frame_approaches, cancel, progress)
    middle = np.array([(settings.cols - 1) // 2, (settings.rows - 1) // 2])
    board = rot2(frame["angle_deg"])
    origin = np.asarray(frame["origin_mm"][:2])
    places = [tuple(origin + board @ ((middle + d) * settings.pitch_mm) - (tool_guess.x_mm, tool_guess.y_mm))
              for d in TCP_PLACES]
    turns = tcp_turns_deg(tool_guess, frame["angle_deg"], settings.pitch_mm)
    result = grid_tcp(robot, probe, frame["origin_mm"], frame["angle_deg"], settings.pitch_mm,
                      (settings.cols, settings.rows), places, settings.plane_z_mm, turns, tool_guess,
                      settings.centring, cancel, progress)
    session.append({"type": "tcp", "camera": probe.name, "tool_mm": [*result.fit.tool_xy_mm, tool_guess.z_mm],
                    "two_pose_mm": list(result.two_pose_mm), "condition": result.fit.condition,
                    "residual_mm": [float(v) for v in result.fit.residual_mm], "poses": result.poses})
    return result


def tcp_turns_deg(tool_guess: Tool, board_angle_deg: float, pitch_mm: float) -> tuple[float, float, float]:
    """0 and one turn each way, chosen so the turned camera lands nearly on another dot: the
    flange then barely moves while the tool turns, and the arm's error stays the same within
    a place (the grid fit's premise)."""
    t = np.array([tool_guess.x_mm, tool_guess.y_mm])
    to_board = rot2(board_angle_deg).T
    candidates = np.arange(TURN_RANGE_DEG[0], TURN_RANGE_DEG[1] + 1e-9, 0.1)

    def miss_mm(r: float) -> float:
        moved = to_board @ (rot2(r) @ t - t) / pitch_mm
        return float(np.hypot(*(moved - np.rint(moved))) * pitch_mm)

    best = [min(sign * candidates, key=miss_mm) for sign in (-1.0, 1.0)]
    return (round(float(best[0]), 1), 0.0, round(float(best[1]), 1))
