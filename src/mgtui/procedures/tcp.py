"""Multi-pose TCP (thesis §4.2.2): centre the camera on N dots at M orientations, solve for the tool."""

from __future__ import annotations

import threading
from typing import NamedTuple

import numpy as np

from mgtui.core.frames import rot2
from mgtui.core.kinematics import FLANGE, Tool
from mgtui.core.tcp import TcpFit, solve_tcp, solve_tcp_on_grid, two_pose_tcp
from mgtui.devices.protocols import Robot
from mgtui.procedures.camera_probe import CameraProbe
from mgtui.procedures.common import CentringSettings, Progress, ProgressFn, centre_on_dot, no_progress


class TcpResult(NamedTuple):
    fit: TcpFit
    two_pose_mm: tuple[float, float]
    """DobotStudio's two-pose answer from the first two poses (of the first place, on the grid)."""
    poses: list[dict]


def multi_pose_tcp(robot: Robot, probe: CameraProbe, dots_xy_mm: list[tuple[float, float]], z_mm: float,
                   orientations_deg: tuple[float, ...], tool_guess: Tool, settings: CentringSettings,
                   cancel: threading.Event | None = None, progress: ProgressFn = no_progress) -> TcpResult:
    """`dots_xy_mm`: rough positions of the dots (a few mm is fine); `tool_guess` puts the camera near them.

    On success the robot's tool becomes the result (its z kept from the guess); on failure it
    is left at the guess.
    """
    if probe.mapping is None:
        raise ValueError("calibrate the camera's axes first")
    base_mapping = probe.mapping
    robot.set_tool(FLANGE)
    poses, flange, rs, idx = [], [], [], []
    total = len(dots_xy_mm) * len(orientations_deg)
    try:
        for i, (x, y) in enumerate(dots_xy_mm):
            for r in orientations_deg:
                probe.mapping = base_mapping.at(r)
                off = rot2(r) @ (tool_guess.x_mm, tool_guess.y_mm)
                start = (x - off[0], y - off[1], z_mm)
                got = centre_on_dot(robot, probe, start, r, settings, None, cancel,
                                    max_first_offset_mm=float("inf"))
                poses.append({"dot": i, "r_deg": r, "flange_mm": list(got.commanded_mm), "residual_mm": list(got.residual_mm)})
                flange.append(got.commanded_mm[:2])
                rs.append(r)
                idx.append(i)
                progress(Progress(len(poses), total, f"dot {i} at r = {r:+g}°: {len(got.iterations)} landings"))
    finally:
        probe.mapping = base_mapping
        robot.set_tool(tool_guess)
    fit = solve_tcp(flange, rs, idx)
    robot.set_tool(Tool(fit.tool_xy_mm[0], fit.tool_xy_mm[1], tool_guess.z_mm))
    return TcpResult(fit, two_pose_tcp(flange[0], rs[0], flange[1], rs[1]), poses)


def grid_tcp(robot: Robot, probe: CameraProbe, origin_mm, board_angle_deg: float, pitch_mm: float,
             grid_shape: tuple[int, int], flange_xy_mm: list[tuple[float, float]], z_mm: float,
             orientations_deg: tuple[float, ...], tool_guess: Tool, settings: CentringSettings,
             cancel: threading.Event | None = None, progress: ProgressFn = no_progress) -> TcpResult:
    """TCP with the arm's error kept out: at each flange place, turn the tool through
    `orientations_deg` and centre on whichever dot the camera then lies over; the board's
    known pitch ties the dots together (`solve_tcp_on_grid`). `origin_mm` (dot (0, 0), a few mm
    is fine) and `board_angle_deg` (the direction of its columns, as exact as possible) come
    from the board frame taught on two far dots (procedures/frame.py)."""
    if probe.mapping is None:
        raise ValueError("calibrate the camera's axes first")
    base_mapping = probe.mapping
    cols, rows = grid_shape
    Rb = rot2(board_angle_deg)
    o = np.asarray(origin_mm, dtype=float)[:2]
    robot.set_tool(FLANGE)
    poses, flange, rs, grp, grid = [], [], [], [], []
    total = len(flange_xy_mm) * len(orientations_deg)
    try:
        for j, F in enumerate(flange_xy_mm):
            for r in orientations_deg:
                probe.mapping = base_mapping.at(r)
                cam = np.asarray(F) + rot2(r) @ (tool_guess.x_mm, tool_guess.y_mm)
                ij = np.clip(np.rint(Rb.T @ (cam - o) / pitch_mm), 0, [cols - 1, rows - 1])
                dot = o + Rb @ (ij * pitch_mm)
                start = (dot[0] - (cam[0] - F[0]), dot[1] - (cam[1] - F[1]), z_mm)
                got = centre_on_dot(robot, probe, start, r, settings, None, cancel, max_first_offset_mm=float("inf"))
                poses.append({"group": j, "r_deg": r, "dot": [int(v) for v in ij], "flange_mm": list(got.commanded_mm)})
                flange.append(got.commanded_mm[:2])
                rs.append(r)
                grp.append(j)
                grid.append(ij * pitch_mm)
                progress(Progress(len(poses), total, f"place {j} at r = {r:+g}°: dot {tuple(int(v) for v in ij)}"))
    finally:
        probe.mapping = base_mapping
        robot.set_tool(tool_guess)
    fit = solve_tcp_on_grid(flange, rs, grp, grid, board_angle_deg)
    robot.set_tool(Tool(fit.tool_xy_mm[0], fit.tool_xy_mm[1], tool_guess.z_mm))
    a, b = [k for k in range(len(poses)) if poses[k]["group"] == 0][:2]
    step = Rb @ (grid[b] - grid[a])
    return TcpResult(fit, two_pose_tcp(flange[a], rs[a], flange[b], rs[b], step), poses)
