"""Is the profile still good? (`mgtui verify`): a few minutes instead of a full gathering.

With the board where it was gathered, the camera re-centres on a handful of dots spread over
the map, starting where the profile says each dot is; the command each needed now minus what
the profile predicts is what the profile gets wrong today. Each dot is then returned to once,
so the arm's repeatability today is measured beside it. The profile holds while the residual
stays within twice the noise floor (the larger of the repeatability recorded in the profile,
today's, and the profile's own held-out error), in the mean and, at twice that, at every dot.

The camera measures heights relative to the origin dot's, measured again today with its own
noise, so the height offset common to every dot is not the profile's to answer for: it is left
out of the residual and reported beside it (a change that raises or lowers the whole arm evenly
is not seen).
"""

from __future__ import annotations

from dataclasses import replace
from typing import NamedTuple

import numpy as np

from mgtui.core import kinematics as kin
from mgtui.core.kinematics import Pose, Tool
from mgtui.errors import MgtuiError
from mgtui.procedures.centring import centre_on_dot, iteration_journal, land
from mgtui.procedures.frame import frame_record, teach_frame
from mgtui.procedures.job import Eta, Job, check_cancel, ready_probe
from mgtui.runtime import Profile
from mgtui.storage.manifest import GatherSettings
from mgtui.storage.records import TRAIN, Point, Repeat
from mgtui.storage.session import Journal, current_points

VERIFY = "verify"
DOTS = 9
"""How many dots a verification lands on, by default."""
"""The journal phase of a verification."""
MEAN_FACTOR, POINT_FACTOR = 2.0, 4.0


class DotCheck(NamedTuple):
    dot: tuple[int, int]
    residual_mm: tuple[float, float, float]
    """Command needed now − the profile's command."""
    miss_mm: float
    """Returning to the command found: how far the arm landed from it (today's repeatability)."""


class Verdict(NamedTuple):
    dots: list[DotCheck]
    mean_mm: float
    max_mm: float
    floor_mm: float
    """The noise floor the residual is judged against."""
    floor_from: str
    common_dz_mm: float
    """The height offset shared by every dot, left out of the residuals."""
    holds: bool
    text: str


def settings_for(profile: Profile, base: GatherSettings) -> GatherSettings:
    """The gathering the profile was made from (grid, tool, orientation, height), the rest `base`'s."""
    g = profile.meta["gathered"]
    grid = g.get("grid")
    if grid is None:
        raise MgtuiError(f"{profile.path}: made from a points CSV, not a gathering on a board",
                         "verify a profile fitted to a session")
    return replace(base, cols=grid["cols"], rows=grid["rows"], pitch_mm=grid["pitch_mm"], tool=Tool(*g["tool_mm"]),
                   r_deg=float(g["r_deg"]), plane_z_mm=float(profile.gathering_frame.origin_mm[2]),
                   planes_dz_mm=(0.0,))


def spread_dots(cols: int, rows: int, n: int = 9) -> list[tuple[int, int]]:
    """About `n` dots covering the grid: k × k (k = round √n) evenly spaced, corners included."""
    if n < 1:
        raise MgtuiError(f"{n} dots: verify needs 1 or more", "give --dots 9 or so")
    k = max(1, round(n ** 0.5))
    cs = sorted({round(v) for v in np.linspace(0, cols - 1, min(k, cols))})
    rs = sorted({round(v) for v in np.linspace(0, rows - 1, min(k, rows))})
    return [(c, r) for r in rs for c in cs]


def run(job: Job, profile: Profile, n_dots: int = DOTS) -> Verdict:
    """Verify `profile` on the job's cell (its session a gathering made by `settings_for`); resumes."""
    s = job.settings
    frame = profile.gathering_frame
    job.cell.ready()
    robot = job.cell.robot
    robot.set_tool(s.tool)
    rec = frame_record(job.session, VERIFY)
    if rec is None:
        job.technician.board_as_gathered()
        origin = Pose(*profile.correct(*frame.origin_mm), s.r_deg)
        probe = ready_probe(job, origin)
        rec = teach_frame(robot, probe, job.session, VERIFY, origin, None, ((0, 0), None), s.centring,
                          s.frame_approaches, job.cancel, job.progress)
    else:
        probe = ready_probe(job, Pose(*rec.origin_mm, s.r_deg))
    dots = spread_dots(s.cols, s.rows, n_dots)
    points = {p.dot: p for p in current_points(job.session, VERIFY)}
    repeats = {r.dot: r for r in job.session.records(Repeat, phase=VERIFY)}
    eta = Eta(len(dots), len(repeats))
    for dot in dots:
        if dot in repeats:
            continue
        check_cancel(job.cancel)
        desired = frame.to_base(np.array([dot[0] * s.pitch_mm, dot[1] * s.pitch_mm, 0.0]))
        predicted = np.array(profile.correct(*desired))
        if dot not in points:
            c = centre_on_dot(robot, probe, predicted, s.r_deg, s.centring, rec.height_ref_mm, job.cancel,
                              on_iteration=iteration_journal(job.session, VERIFY, dot),
                              max_first_offset_mm=s.pitch_mm / 3.0)
            points[dot] = job.session.append(Point(
                phase=VERIFY, plane=0, dot=dot, desired_mm=tuple(float(v) for v in desired),
                commanded_mm=c.commanded_mm, last_sent_mm=c.last_sent_mm, residual_mm=c.residual_mm,
                joints_deg=tuple(float(v) for v in kin.inverse(np.array([*c.commanded_mm, s.r_deg]), tool=s.tool,
                                                               limits=None)), moves=len(c.iterations),
                converged=c.converged, height_method=c.height_method))
        found = points[dot].commanded_mm
        robot.move_to(Pose(found[0], found[1], found[2] + 30.0, s.r_deg))            # away, then back
        land(robot, *found, s.r_deg, s.approach_mm)
        m = probe.measure()
        d = (m.dx_mm, m.dy_mm, rec.height_ref_mm - m.height_mm)
        repeats[dot] = job.session.append(Repeat(phase=VERIFY, pass_no=1, plane=0, dot=dot, commanded_mm=found,
                                                 displacement_mm=d))
        residual = np.subtract(found, predicted)
        job.progress(eta.report(len(repeats), f"dot {dot}: {np.hypot(*residual[:2]):.3f} mm from the profile in x, y "
                                f"and {residual[2]:+.3f} mm in z (the height every dot shares is taken out at the "
                                f"end), return miss {np.linalg.norm(d):.3f} mm"))
    return verdict(profile, [points[d] for d in dots], [repeats[d] for d in dots])


def is_verification(session: Journal) -> bool:
    """Whether `session` is a verification (its dots under phase `verify`, nothing gathered)."""
    return session.manifest.gather is not None and not current_points(session, TRAIN) \
        and bool(current_points(session, VERIFY))


def table(v: Verdict) -> str:
    """Each dot: how far it is now from the profile (the shared height left out) and its return miss."""
    lines = [f"{'dot':<10}{'dx':>8}{'dy':>8}{'dz':>8}{'off by':>9}{'repeat':>9}   (mm; off by: now − the profile)"]
    for d in v.dots:
        lines.append(f"{str(d.dot):<10}" + "".join(f"{x:>+8.3f}" for x in d.residual_mm)
                     + f"{float(np.linalg.norm(d.residual_mm)):>9.3f}{d.miss_mm:>9.3f}")
    return "\n".join(lines)


def recorded(session: Journal, profile: Profile, n_dots: int = DOTS) -> Verdict | None:
    """The verdict a verification `session` reached (None while it is not finished)."""
    g = session.manifest.needs_gather()
    dots = spread_dots(g.cols, g.rows, n_dots)
    points = {p.dot: p for p in current_points(session, VERIFY)}
    repeats = {r.dot: r for r in session.records(Repeat, phase=VERIFY)}
    if not all(d in points and d in repeats for d in dots):
        return None
    return verdict(profile, [points[d] for d in dots], [repeats[d] for d in dots])


def verdict(profile: Profile, points: list[Point], repeats: list[Repeat]) -> Verdict:
    off = np.array([np.subtract(p.commanded_mm, profile.correct(*p.desired_mm)) for p in points])
    common_dz = float(off[:, 2].mean())
    off[:, 2] -= common_dz
    checks = [DotCheck(p.dot, tuple(float(v) for v in o), float(np.linalg.norm(r.displacement_mm)))
              for p, o, r in zip(points, off, repeats, strict=True)]
    res = np.linalg.norm(off, axis=1)
    floors = {"today's repeatability": float(np.mean([c.miss_mm for c in checks]))}
    stats = profile.meta.get("statistics", {})
    if "repeatability" in stats:
        floors["the repeatability recorded in the profile"] = float(stats["repeatability"]["total"]["mean"])
    held_out = profile.meta.get("selection", {}).get("held_out_mean_mm", {}).get(profile.method)
    if held_out is not None:
        floors["the profile's held-out error"] = float(held_out)
    source, floor = max(floors.items(), key=lambda kv: kv[1])
    mean, worst = float(res.mean()), float(res.max())
    holds = mean <= MEAN_FACTOR * floor and worst <= POINT_FACTOR * floor
    common = f"; heights all {common_dz:+.3f} mm, left out (measured from the origin dot)"
    if holds:
        text = (f"the profile still holds: {mean:.3f} mm mean from what it predicts (max {worst:.3f} mm) over "
                f"{len(checks)} dots, within {MEAN_FACTOR:g}× the noise floor {floor:.3f} mm ({source}){common}")
    else:
        text = (f"the profile no longer holds: {mean:.3f} mm mean from what it predicts (max {worst:.3f} mm) over "
                f"{len(checks)} dots, beyond {MEAN_FACTOR:g}× the noise floor {floor:.3f} mm ({source}, a dot "
                f"at most {POINT_FACTOR:g}×){common}. Has the arm been hit, re-mastered or serviced, or the "
                "board moved? Gather it again and fit a new profile")
    return Verdict(checks, mean, worst, floor, source, common_dz, holds, text)
