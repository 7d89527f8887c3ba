"""The board frame (step `frame`): centre the camera on two aligned dots, build the two-point frame."""

from __future__ import annotations

import math
import threading

import numpy as np

from mgtui.core.frames import UserFrame, two_point_frame
from mgtui.core.kinematics import Pose
from mgtui.devices.protocols import DotProbe, Robot
from mgtui.errors import ProcedureError
from mgtui.procedures.centring import centre_on_dot, iteration_journal
from mgtui.procedures.job import Job, Progress, ProgressFn, no_progress, ready_probe
from mgtui.storage.manifest import CentringSettings
from mgtui.storage.records import TRAIN, Frame, frame_phase
from mgtui.storage.session import Journal

RETREAT_MM = 30.0


def run(job: Job) -> Frame:
    """Teach the gathering's board frame, unless the session has it: the technician's rough poses
    over dot (0, 0) and the last dot of row 0, then each centred from fresh approaches."""
    kept = frame_record(job.session, TRAIN)
    if kept is not None:
        return kept
    s = job.settings
    job.cell.ready()
    job.cell.robot.set_tool(s.tool)
    origin, x_point = job.technician.frame_poses(s.frame_dots, s.plane_z_mm, s.r_deg)
    probe = ready_probe(job, origin)
    return teach_frame(job.cell.robot, probe, job.session, TRAIN, origin, x_point, s.frame_dots, s.centring,
                       s.frame_approaches, job.cancel, job.progress)


def frame_record(session: Journal, phase: str) -> Frame | None:
    found = session.records(Frame, phase=phase)
    return found[-1] if found else None


def frame_of(rec: Frame) -> UserFrame:
    return two_point_frame(rec.origin_mm, rec.x_point_mm)


def teach_frame(robot: Robot, probe: DotProbe, session: Journal, phase: str,
                origin_guess: Pose, x_guess: Pose | None, dots: tuple[tuple[int, int], tuple[int, int] | None],
                settings: CentringSettings, approaches: int = 3,
                cancel: threading.Event | None = None, progress: ProgressFn = no_progress) -> Frame:
    """Centre on the origin dot and on the x-axis dot, each from `approaches` fresh approaches.

    Averaging several approaches keeps one landing's scatter out of the whole frame (the
    thesis taught each point once). The origin also fixes the reference height. With no
    x-axis dot (a board only slid) just the origin is taught.
    """
    steps = approaches * (1 if x_guess is None else 2)
    origin, height_ref = _centre_averaged(robot, probe, session, phase, dots[0], origin_guess, None,
                                          settings, approaches, cancel, progress, (0, steps))
    x_point, angle = None, None
    if x_guess is not None:
        x_point, _ = _centre_averaged(robot, probe, session, phase, dots[1], x_guess, height_ref,
                                      settings, approaches, cancel, progress, (approaches, steps))
        _check_separation(session, dots, origin, x_point)
        angle = two_point_frame(origin, x_point).angle_deg
    return session.append(Frame(phase=phase, dots=(tuple(dots[0]), None if dots[1] is None else tuple(dots[1])),
                                origin_mm=origin, x_point_mm=x_point, angle_deg=angle, r_deg=origin_guess.r_deg,
                                height_ref_mm=height_ref))


def _centre_averaged(robot, probe, session, phase, dot, guess: Pose, height_ref, settings,
                     approaches, cancel, progress, steps):
    start = np.array([guess.x_mm, guess.y_mm, guess.z_mm])
    estimates, heights = [], []
    for k in range(approaches):
        if k:
            up = estimates[-1] + np.array([0.0, 0.0, RETREAT_MM])
            robot.move_to(Pose(float(up[0]), float(up[1]), float(up[2]), guess.r_deg))
        c = centre_on_dot(robot, probe, estimates[-1] if estimates else start, guess.r_deg, settings,
                          height_ref, cancel, iteration_journal(session, frame_phase(phase), dot, approach=k),
                          max_first_offset_mm=float("inf") if k == 0 else settings.max_step_mm)
        estimates.append(np.array(c.commanded_mm))
        heights.append(c.height_mm)
        progress(Progress(steps[0] + k + 1, steps[1], f"frame dot {tuple(dot)}: approach {k + 1} "
                          f"of {approaches}, residual {np.linalg.norm(c.residual_mm):.3f} mm"))
    mean = np.mean(estimates, axis=0)
    return tuple(float(v) for v in mean), float(np.mean(heights))


def _check_separation(session: Journal, dots, origin, x_point) -> None:
    """The two dots centred must be as far apart as the board says: a frame taught on the
    wrong dot would tilt or stretch everything after it."""
    pitch = session.manifest.needs_gather().pitch_mm
    expected = math.hypot(dots[1][0] - dots[0][0], dots[1][1] - dots[0][1]) * pitch
    found = math.dist(origin[:2], x_point[:2])
    if abs(found - expected) > pitch / 2:
        raise ProcedureError(f"the frame dots {tuple(dots[0])} and {tuple(dots[1])} were found {found:.1f} mm apart, "
                             f"the board puts them {expected:.1f} mm apart",
                             "jog the camera over the right dots (x axis: the last dot of row 0) and teach again")
