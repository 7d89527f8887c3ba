"""Camera orientation check (step `orient`, thesis §4.1): is the optical axis square to the board?

Two ways, both reporting the mount's tilt about the flange's x and y axes:
- from the dot pattern: over the middle of a grid cell four dots are in view and their
  perspective gives the tilt directly (vision/tilt.py) — the default;
- from two heights (thesis eq. 4.1): a tilted axis meets the board further off as the
  camera rises; the arm's own error changes with height too, which this method cannot tell
  from a tilt (about 0.1 mm over 10 mm on an uncalibrated MG400, i.e. tenths of a degree).
The technician turns the mount's screws as it says (core/mount_screws.py: which screw, which way, how far)
and checks again until the tilt is under the threshold.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from mgtui.core.frames import rot2
from mgtui.core.kinematics import Pose
from mgtui.core.mount_screws import MountScrews, ScrewTurn, screw_turns
from mgtui.devices.protocols import ImageProbe, Robot
from mgtui.errors import ProcedureError
from mgtui.procedures.job import Eta, Job, ProgressFn, image_probe, no_progress, ready_probe
from mgtui.storage.records import Orientation as OrientationRecord
from mgtui.vision.tilt import board_normal_in_camera, mount_tilt_deg

DEFAULT_THRESHOLD_DEG = 0.05
MIN_FRAMES, MAX_FRAMES = 3, 120
"""The check averages this many frames at least and at most (a coarse camera needs about 120 to
resolve 0.05°: the simulator's 4 × 4 binning scatters about 0.18° a frame)."""
DOT_PATTERN, TWO_HEIGHTS = "dot pattern", "two heights"


class Orientation(NamedTuple):
    tilt_x_deg: float
    """About the flange's x axis."""
    tilt_y_deg: float
    ok: bool
    advice: str
    method: str
    """`dot pattern` or `two heights`."""
    scatter_deg: float | None = None
    """The averaged tilt's own scatter, σ/√n over the frames (None: one measurement, two heights)."""
    turns: tuple[ScrewTurn, ...] = ()
    """What to turn when it is not square (empty when it is)."""


def run(job: Job, threshold_deg: float = DEFAULT_THRESHOLD_DEG, screws: MountScrews = MountScrews(),
        adjusted: bool = False) -> Orientation:
    """One check, journaled: from the dot pattern when the probe sees whole images, from two
    heights over a dot when it reports one circle (DVS); the technician turns the screws as it says
    and runs it again until it is square. `adjusted`: the technician turns the screws the session's
    last check named before this one (a person has, by hand; the simulator's does it now)."""
    probe = image_probe(job)
    job.cell.ready()
    last = job.session.records(OrientationRecord)
    if adjusted and last and not last[-1].ok:
        job.technician.adjust_mount(screw_turns(last[-1].tilt_x_deg, last[-1].tilt_y_deg, screws,
                                                last[-1].threshold_deg))
    robot = job.cell.robot
    robot.set_tool(job.settings.tool)
    method = DOT_PATTERN if probe.sees_images else TWO_HEIGHTS
    pose = job.technician.orientation_pose(method, job.settings.plane_z_mm) or robot.pose()
    if method == TWO_HEIGHTS:
        ready_probe(job, pose)
        o = check_orientation_two_heights(robot, probe, pose, threshold_deg=threshold_deg, screws=screws)
    else:
        o = check_orientation(robot, probe, pose, threshold_deg, screws=screws, progress=job.progress)
    job.session.append(OrientationRecord(camera=probe.name, method=method, tilt_x_deg=o.tilt_x_deg,
                                         tilt_y_deg=o.tilt_y_deg, threshold_deg=threshold_deg, ok=o.ok,
                                         scatter_deg=o.scatter_deg, advice=None if o.ok else o.advice))
    return o


def resolves(threshold_deg: float, scatter_deg: float | None) -> bool:
    """Whether the check tells a tilt at the threshold from none: its scatter at most half the threshold."""
    return scatter_deg is None or 2 * scatter_deg <= threshold_deg


def verdict(tx: float, ty: float, threshold_deg: float, method: str, scatter_deg: float | None = None,
            screws: MountScrews = MountScrews()) -> Orientation:
    """Square when the tilt is under the threshold, or within twice the check's own scatter of it:
    an adjustment cannot do better than the check can tell (no chasing noise); otherwise the screw
    turns that take out each tilt over the threshold."""
    worst = max(abs(tx), abs(ty))
    coarse = "" if resolves(threshold_deg, scatter_deg) else \
        f", but the check's own scatter (±{scatter_deg:.3f}°) is over half of it, so it cannot confirm it"
    if worst <= threshold_deg:
        return Orientation(tx, ty, True, f"under {threshold_deg:g}°{coarse}" if coarse else
                           f"square to the board within {threshold_deg:g}°", method, scatter_deg)
    if scatter_deg is not None and worst - 2 * scatter_deg <= threshold_deg:
        return Orientation(tx, ty, True, f"at the {threshold_deg:g}° threshold within the check's own scatter "
                           f"(±{scatter_deg:.3f}°): no adjustment can do better{coarse}", method, scatter_deg)
    turns = tuple(screw_turns(tx, ty, screws, threshold_deg))
    parts = [f"{t.text()} to take {abs(t.tilt_change_deg):.3f}° out about {t.axis}" for t in turns]
    return Orientation(tx, ty, False, "; ".join(parts) + ", then check again", method, scatter_deg, turns)


def check_orientation_two_heights(robot: Robot, probe: ImageProbe, over_dot: Pose, rise_mm: float = 10.0,
                                  threshold_deg: float = DEFAULT_THRESHOLD_DEG,
                                  screws: MountScrews = MountScrews()) -> Orientation:
    """Thesis §4.1: the view's shift between two heights over one dot."""
    robot.move_to(over_dot)
    low = probe.measure()
    robot.move_to(over_dot._replace(z_mm=over_dot.z_mm + rise_mm))
    high = probe.measure()
    robot.move_to(over_dot)
    lean = -np.array([high.dx_mm - low.dx_mm, high.dy_mm - low.dy_mm]) / rise_mm   # optical axis, per mm down
    fx, fy = rot2(-over_dot.r_deg) @ lean                                           # in flange axes
    return verdict(float(np.degrees(np.arcsin(np.clip(fy, -1, 1)))),
                    float(np.degrees(-np.arcsin(np.clip(fx, -1, 1)))), threshold_deg, TWO_HEIGHTS,
                    screws=screws)


def check_orientation(robot: Robot, probe: ImageProbe, over_cell_centre: Pose,
                      threshold_deg: float = DEFAULT_THRESHOLD_DEG, min_frames: int = MIN_FRAMES,
                      max_frames: int = MAX_FRAMES, screws: MountScrews = MountScrews(),
                      progress: ProgressFn = no_progress) -> Orientation:
    """From the perspective of the four dots around the image centre, averaged over frames until
    the average's own scatter (σ/√n between them) is a third of the threshold, or `max_frames`."""
    robot.move_to(over_cell_centre)
    normals, tilts = [], []
    eta = Eta(max_frames)
    while len(normals) < max_frames:
        dots = probe.dots_in_view()
        if len(dots) < 4:
            raise ProcedureError(f"{probe.name}: {len(dots)} whole dots in view, the tilt needs four",
                                 "put the camera over the middle of a cell of the board, at the working height")
        normals.append(board_normal_in_camera(dots, probe.pitch_mm, probe.model, probe.dot_radius_mm))
        tilts.append(mount_tilt_deg(normals[-1] / np.linalg.norm(normals[-1])))
        scatter = _scatter_of_mean(tilts)
        said = f", scatter ±{scatter:.3f}° (stops at {threshold_deg / 3:.3f}°)" if scatter is not None else ""
        progress(eta.report(len(tilts), f"frame {len(tilts)} of at most {max_frames}{said}"))
        if len(tilts) >= min_frames and scatter is not None and 3 * scatter <= threshold_deg:
            break
    n = np.mean(normals, axis=0)
    return verdict(*mount_tilt_deg(n / np.linalg.norm(n)), threshold_deg, DOT_PATTERN, _scatter_of_mean(tilts),
                   screws)


def _scatter_of_mean(tilts_deg: list) -> float | None:
    """σ/√n of the tilts about either axis, the larger (None under two frames)."""
    if len(tilts_deg) < 2:
        return None
    t = np.asarray(tilts_deg)
    return float(t.std(axis=0, ddof=1).max() / np.sqrt(len(t)))
