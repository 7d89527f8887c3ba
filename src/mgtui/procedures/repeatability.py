"""Repeatability (step `repeatability`, thesis §4.4.2): return to every memorised command and
measure the miss."""

from __future__ import annotations

import threading

from mgtui.devices.protocols import DotProbe, Robot
from mgtui.errors import ProcedureError
from mgtui.procedures.centring import land
from mgtui.procedures.frame import frame_record
from mgtui.procedures.job import Eta, Job, ProgressFn, check_cancel, no_progress, ready_probe
from mgtui.storage.records import TRAIN, Repeat
from mgtui.storage.session import Journal, current_points


def passes(session: Journal) -> dict[int, list[Repeat]]:
    """The gathering's repeatability passes: their records by pass number."""
    out: dict[int, list[Repeat]] = {}
    for r in session.records(Repeat, phase=TRAIN):
        out.setdefault(r.pass_no, []).append(r)
    return dict(sorted(out.items()))


def pass_to_run(session: Journal) -> int:
    """The pass `r` works on: the last one while it is unfinished, a new one once it is done."""
    found = passes(session)
    if not found:
        return 1
    last = max(found)
    return last if len(found[last]) < len(current_points(session, TRAIN)) else last + 1


def judged(session: Journal) -> list[Repeat]:
    """The records of the latest finished pass (none: no pass is finished yet)."""
    points = len(current_points(session, TRAIN))
    done = [reps for reps in passes(session).values() if points and len(reps) >= points]
    return done[-1] if done else []


def run(job: Job, pass_no: int = 1) -> int:
    """Return to every gathered point (those not yet measured in this pass); how many are measured."""
    job.cell.ready()
    probe = ready_probe(job, job.cell.robot.pose())
    return repeatability_pass(job.cell.robot, probe, job.session, pass_no, job.cancel, job.progress)


def repeatability_pass(robot: Robot, probe: DotProbe, session: Journal, pass_no: int = 1,
                       cancel: threading.Event | None = None, progress: ProgressFn = no_progress) -> int:
    """Visit the gathered points in gathering order; returns how many were measured in all."""
    rec = frame_record(session, TRAIN)
    points = current_points(session, TRAIN)
    if rec is None or not points:
        raise ProcedureError("nothing gathered yet to return to", "gather the grid first")
    settings = session.manifest.needs_gather()
    robot.set_tool(settings.tool)
    done = {(r.plane, *r.dot) for r in session.records(Repeat, phase=TRAIN, pass_no=pass_no)}
    eta = Eta(len(points), len(done))
    for p in points:
        if p.key in done:
            continue
        check_cancel(cancel)
        land(robot, *p.commanded_mm, rec.r_deg, settings.approach_mm)
        m = probe.measure()
        d = (m.dx_mm, m.dy_mm, rec.height_ref_mm + settings.planes_dz_mm[p.plane] - m.height_mm)
        session.append(Repeat(phase=TRAIN, pass_no=pass_no, plane=p.plane, dot=p.dot, commanded_mm=p.commanded_mm,
                              displacement_mm=d))
        done.add(p.key)
        progress(eta.report(len(done), f"return to dot {p.dot}: {sum(v * v for v in d) ** 0.5:.3f} mm"))
    return len(done)
