"""A test on a moved board (step `test`, thesis §5.5–5.8): the board is moved, its frame taught,
and every dot visited uncorrected and corrected.

Each landing is measured once, without re-centring: the measured displacement is the
position error the correction left.
"""

from __future__ import annotations

import math
import threading

import numpy as np

from mgtui.core.kinematics import Pose
from mgtui.devices.protocols import DotProbe, Robot
from mgtui.errors import OutsideMappedArea, ProcedureError
from mgtui.procedures.centring import land
from mgtui.procedures.frame import frame_record, teach_frame
from mgtui.procedures.gather import serpentine
from mgtui.procedures.job import Eta, Job, ProgressFn, check_cancel, no_progress, ready_probe
from mgtui.runtime import Profile
from mgtui.storage.records import BoardLanding, moved_board_phase
from mgtui.storage.session import Journal

METHODS = ("uncorrected", "corrected")


def run(job: Job, name: str, profile: Profile, x_dot: tuple[int, int] | None = None) -> int:
    """The test `name` (resumed if the session holds part of it): with `x_dot` the frame's x axis
    is taught on that dot and the frame counter-corrected iteratively (§4.6.2); without it only
    the origin is taught and the fixed offset is used (§4.6.1). How many landings are measured."""
    s = job.settings
    phase = moved_board_phase(name)
    dots = ((0, 0), x_dot)
    first_time = frame_record(job.session, phase) is None
    job.technician.move_board(first_time)
    job.cell.ready()
    robot = job.cell.robot
    robot.set_tool(s.tool)
    poses = job.technician.frame_poses(dots, s.plane_z_mm, s.r_deg) if first_time else None
    probe = ready_probe(job, poses[0] if poses else robot.pose())
    return landings(robot, probe, job.session, phase, profile, poses, dots, job.cancel, job.progress)


def _same(frame_dots) -> tuple:
    return tuple(None if d is None else tuple(d) for d in frame_dots)


def _dots(frame_dots) -> str:
    origin, x_dot = frame_dots
    return f"origin {tuple(origin)}" + (f", x axis {tuple(x_dot)}" if x_dot is not None else " (origin only)")


def dot_in_frame_mm(dot, frame_dots, pitch_mm: float) -> np.ndarray:
    """Coordinates of a board dot in the frame taught on `frame_dots` (origin dot, x-axis dot
    or None for the gathering frame's axes)."""
    (c0, r0), x_dot = frame_dots
    phi = 0.0 if x_dot is None else math.atan2(x_dot[1] - r0, x_dot[0] - c0)
    bx, by = (dot[0] - c0) * pitch_mm, (dot[1] - r0) * pitch_mm
    c, s = math.cos(phi), math.sin(phi)
    return np.array([c * bx + s * by, -s * bx + c * by, 0.0])


def landings(robot: Robot, probe: DotProbe, session: Journal, phase: str, profile: Profile,
             frame_guess: tuple[Pose, Pose | None] | None, frame_dots,
             cancel: threading.Event | None = None, progress: ProgressFn = no_progress) -> int:
    """Teach the test frame from `frame_guess` (unless the session has it), then land on every dot
    of the board uncorrected and corrected; the number of landings measured."""
    s = session.manifest.needs_gather()
    robot.set_tool(s.tool)
    rec = frame_record(session, phase)
    if rec is not None and _same(rec.dots) != _same(frame_dots):
        name = phase.removeprefix("test:")
        raise ProcedureError(f"test {name!r} was taught on dots {_dots(rec.dots)}; this run asks for "
                             f"{_dots(frame_dots)}", "give the same dots to resume it, or a new test name")
    if rec is None:
        if frame_guess is None:
            raise ProcedureError("the test frame has not been taught", "give the two rough frame poses")
        rec = teach_frame(robot, probe, session, phase, frame_guess[0], frame_guess[1], frame_dots,
                          s.centring, s.frame_approaches, cancel, progress)
    try:
        if rec.x_point_mm is None:
            corrected = profile.translated_frame(rec.origin_mm)
        else:
            corrected = profile.frame(rec.origin_mm, rec.x_point_mm)
    except OutsideMappedArea as exc:
        raise ProcedureError(f"the test frame as taught: {exc.what}",
                             "move the board so its frame dots lie on the area the profile was gathered on, then "
                             "run the test under a new name") from None
    done = {(r.dot, r.method) for r in session.records(BoardLanding, phase=phase)}
    plan = [(dot, m) for dot in serpentine(s.cols, s.rows) for m in METHODS]
    eta = Eta(len(plan), len(done))
    for dot, method in plan:
        if (dot, method) in done:
            continue
        check_cancel(cancel)
        p_frame = dot_in_frame_mm(dot, rec.dots, s.pitch_mm)
        desired = corrected.taught.to_base(p_frame)
        base = dict(phase=phase, dot=dot, method=method, desired_mm=tuple(float(v) for v in desired))
        try:
            cmd = desired if method == "uncorrected" else np.array(corrected.correct(*p_frame))
        except OutsideMappedArea as exc:
            session.append(BoardLanding(**base, skipped=exc.what))
            done.add((dot, method))
            continue
        land(robot, float(cmd[0]), float(cmd[1]), float(cmd[2]), rec.r_deg, s.approach_mm,
             Pose(*desired, rec.r_deg))
        m = probe.measure()
        d = (m.dx_mm, m.dy_mm, rec.height_ref_mm - m.height_mm)
        session.append(BoardLanding(**base, commanded_mm=tuple(float(v) for v in cmd), displacement_mm=d))
        done.add((dot, method))
        progress(eta.report(len(done), f"{method} dot {dot}: {math.hypot(*d):.3f} mm"))
    return len(done)

