"""The camera's TCP (step `tcp`, thesis §4.2.2): centre the camera on dots at several tool
orientations and solve for the tool — on the board's grid, so the arm's own error stays out.

The result becomes the robot's tool, the session's gathering tool (when nothing is gathered
yet) and, on a real cell, the station file's `[camera] tcp_mm`, so later gatherings use it.
"""

from __future__ import annotations

import threading
from dataclasses import replace
from pathlib import Path
from typing import NamedTuple

import numpy as np

from mgtui.core.frames import rot2
from mgtui.core.kinematics import FLANGE, Pose, Tool
from mgtui.core.tcp import TcpFit, solve_tcp, solve_tcp_on_grid, two_pose_tcp
from mgtui.devices.protocols import ImageProbe, Robot
from mgtui.errors import ProcedureError
from mgtui.procedures.centring import centre_on_dot
from mgtui.procedures.frame import frame_record, teach_frame
from mgtui.procedures.job import Job, Progress, ProgressFn, image_probe, no_progress, ready_probe
from mgtui.storage.manifest import CentringSettings, GatherSettings
from mgtui.storage.records import TCP, TRAIN, Frame, TcpMeasured
from mgtui.storage.session import Journal

TURN_RANGE_DEG = (20.0, 45.0)
"""How far the tool turns each way from r = 0 (a wider turn conditions the fit better, but
the camera must stay over the board)."""
TCP_PLACES = ((-4, -2), (0, -2), (4, -2), (0, 1), (-4, 1))
"""Dots (columns, rows from the board's middle) the camera starts over at r = 0."""


class TcpStep(NamedTuple):
    """What the step measured and where it kept the tool."""

    result: "TcpResult"
    tool: Tool
    session_tool: bool
    """True: the session gathers with it (False: this session gathered with another tool already)."""
    station_file: Path | None
    """The station file it was written into (a real cell's), or None."""


def run(job: Job) -> TcpStep:
    """Teach the board frame for the TCP (unless the session has it), then capture five places at
    three turns; the tool becomes the robot's, the session's and the station's."""
    probe = image_probe(job)
    s, robot = job.settings, job.cell.robot
    job.cell.ready()
    guess = s.tool
    robot.set_tool(guess)
    frame = frame_record(job.session, TCP)
    poses = job.technician.frame_poses(s.frame_dots, s.plane_z_mm, s.r_deg) if frame is None else None
    ready_probe(job, poses[0] if poses else Pose(*frame.origin_mm, frame.r_deg))
    result = board_tcp(robot, probe, job.session, s, poses, guess, job.cancel, job.progress)
    tool = Tool(*result.fit.tool_xy_mm, guess.z_mm)
    gathered = bool(job.session.records(Frame, phase=TRAIN))
    if not gathered:
        job.session.update_manifest(replace(job.session.manifest, gather=replace(s, tool=tool)))
    return TcpStep(result, tool, not gathered, job.cell.keep_camera_tool(tool))


def board_tcp(robot: Robot, probe: ImageProbe, session: Journal, settings: GatherSettings,
              frame_guesses: tuple[Pose, Pose] | None, tool_guess: Tool,
              cancel: threading.Event | None = None, progress: ProgressFn = no_progress) -> "TcpResult":
    """Teach the board frame (or take the one on record), then the grid TCP at five places
    around the board's middle, three turns each; the robot's tool becomes the result."""
    frame = frame_record(session, TCP)
    if frame is None:
        if frame_guesses is None:
            raise ProcedureError("the TCP's board frame has not been taught", "give the two rough frame poses")
        robot.set_tool(tool_guess)
        frame = teach_frame(robot, probe, session, TCP, *frame_guesses, settings.frame_dots,
                            settings.centring, settings.frame_approaches, cancel, progress)
    middle = np.array([(settings.cols - 1) // 2, (settings.rows - 1) // 2])
    board = rot2(frame.angle_deg)
    origin = np.asarray(frame.origin_mm[:2])
    places = [tuple(origin + board @ ((middle + d) * settings.pitch_mm) - (tool_guess.x_mm, tool_guess.y_mm))
              for d in TCP_PLACES]
    turns = tcp_turns_deg(tool_guess, frame.angle_deg, settings.pitch_mm)
    result = grid_tcp(robot, probe, frame.origin_mm, frame.angle_deg, settings.pitch_mm,
                      (settings.cols, settings.rows), places, settings.plane_z_mm, turns, tool_guess,
                      settings.centring, cancel, progress)
    session.append(TcpMeasured(camera=probe.name, tool_mm=(*result.fit.tool_xy_mm, tool_guess.z_mm),
                               two_pose_mm=result.two_pose_mm, condition=result.fit.condition,
                               residual_mm=tuple(float(v) for v in result.fit.residual_mm), poses=result.poses))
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


class TcpResult(NamedTuple):
    fit: TcpFit
    two_pose_mm: tuple[float, float]
    """DobotStudio's two-pose answer from the first two poses (of the first place, on the grid)."""
    poses: list[dict]


def multi_pose_tcp(robot: Robot, probe: ImageProbe, dots_xy_mm: list[tuple[float, float]], z_mm: float,
                   orientations_deg: tuple[float, ...], tool_guess: Tool, settings: CentringSettings,
                   cancel: threading.Event | None = None, progress: ProgressFn = no_progress) -> TcpResult:
    """`dots_xy_mm`: rough positions of the dots (a few mm is fine); `tool_guess` puts the camera near them.

    On success the robot's tool becomes the result (its z kept from the guess); on failure it
    is left at the guess.
    """
    if probe.mapping is None:
        raise ProcedureError(f"{probe.name}: the image axes are not mapped yet", "calibrate the camera's axes first")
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


def grid_tcp(robot: Robot, probe: ImageProbe, origin_mm, board_angle_deg: float, pitch_mm: float,
             grid_shape: tuple[int, int], flange_xy_mm: list[tuple[float, float]], z_mm: float,
             orientations_deg: tuple[float, ...], tool_guess: Tool, settings: CentringSettings,
             cancel: threading.Event | None = None, progress: ProgressFn = no_progress) -> TcpResult:
    """TCP with the arm's error kept out: at each flange place, turn the tool through
    `orientations_deg` and centre on whichever dot the camera then lies over; the board's
    known pitch ties the dots together (`solve_tcp_on_grid`). `origin_mm` (dot (0, 0), a few mm
    is fine) and `board_angle_deg` (the direction of its columns, as exact as possible) come
    from the board frame taught on two far dots (procedures/frame.py)."""
    if probe.mapping is None:
        raise ProcedureError(f"{probe.name}: the image axes are not mapped yet", "calibrate the camera's axes first")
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
