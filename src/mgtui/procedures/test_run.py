"""Test run on a moved board: teach its frame, visit every dot uncorrected and corrected.

Each landing is measured once, without re-centring: the measured displacement is the
position error the correction left (thesis §5.5–5.8).
"""

from __future__ import annotations

import math
import threading

import numpy as np

from mgtui.core.kinematics import Pose
from mgtui.devices.protocols import DotProbe, Robot
from mgtui.errors import OutsideMappedArea
from mgtui.procedures.common import Eta, ProgressFn, check_cancel, land, no_progress
from mgtui.procedures.frame import frame_record, teach_frame
from mgtui.procedures.gather import serpentine
from mgtui.procedures.settings import GatherSettings
from mgtui.runtime import Profile
from mgtui.storage.session import Session

METHODS = ("uncorrected", "corrected")


def dot_in_frame_mm(dot, frame_dots, pitch_mm: float) -> np.ndarray:
    """Coordinates of a board dot in the frame taught on `frame_dots` (origin dot, x-axis dot
    or None for the gathering frame's axes)."""
    (c0, r0), x_dot = frame_dots
    phi = 0.0 if x_dot is None else math.atan2(x_dot[1] - r0, x_dot[0] - c0)
    bx, by = (dot[0] - c0) * pitch_mm, (dot[1] - r0) * pitch_mm
    c, s = math.cos(phi), math.sin(phi)
    return np.array([c * bx + s * by, -s * bx + c * by, 0.0])


def test_run(robot: Robot, probe: DotProbe, session: Session, phase: str, profile: Profile,
             frame_guess: tuple[Pose, Pose | None] | None, frame_dots, extrapolate: bool = False,
             cancel: threading.Event | None = None, progress: ProgressFn = no_progress) -> int:
    """Returns the number of landings measured; resumes a half-done test of the same phase.

    With an x-axis dot the frame is counter-corrected iteratively (§4.6.2); without one the
    board was only slid and the fixed offset is used (§4.6.1).
    """
    s = GatherSettings.from_manifest(session.manifest)
    robot.set_tool(s.tool)
    rec = frame_record(session, phase)
    if rec is None:
        if frame_guess is None:
            raise ValueError("the test frame has not been taught: give the two rough frame poses")
        rec = teach_frame(robot, probe, session, phase, frame_guess[0], frame_guess[1], frame_dots,
                          s.centring, s.frame_approaches,
                          cancel, progress)
    if rec["x_point_mm"] is None:
        corrected = profile.translated_frame(rec["origin_mm"], extrapolate=extrapolate)
    else:
        corrected = profile.frame(rec["origin_mm"], rec["x_point_mm"], extrapolate=extrapolate)
    done = {(tuple(r["dot"]), r["method"]) for r in session.records("test", phase=phase)}
    plan = [(dot, m) for dot in serpentine(s.cols, s.rows) for m in METHODS]
    eta = Eta(len(plan), len(done))
    for dot, method in plan:
        if (dot, method) in done:
            continue
        check_cancel(cancel)
        p_frame = dot_in_frame_mm(dot, rec["dots"], s.pitch_mm)
        desired = corrected.taught.to_base(p_frame)
        base = {"type": "test", "phase": phase, "dot": list(dot), "method": method, "desired_mm": desired.tolist()}
        try:
            cmd = desired if method == "uncorrected" else np.array(corrected.correct(*p_frame))
        except OutsideMappedArea as exc:
            session.append({**base, "skipped": exc.what})
            done.add((dot, method))
            continue
        land(robot, float(cmd[0]), float(cmd[1]), float(cmd[2]), rec["r_deg"], s.approach_mm,
             Pose(*desired, rec["r_deg"]))
        m = probe.measure()
        d = [m.dx_mm, m.dy_mm, rec["height_ref_mm"] - m.height_mm]
        session.append({**base, "commanded_mm": cmd.tolist(), "displacement_mm": d})
        done.add((dot, method))
        progress(eta.report(len(done), f"{method} dot {dot}: {math.hypot(*d):.3f} mm"))
    return len(done)
