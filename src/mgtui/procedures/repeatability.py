"""Repeatability pass (thesis §4.4.2): return to every memorised command and measure the miss."""

from __future__ import annotations

import threading

from mgtui.devices.protocols import DotProbe, Robot
from mgtui.errors import ProcedureError
from mgtui.procedures.common import Eta, ProgressFn, check_cancel, land, no_progress
from mgtui.procedures.frame import frame_record
from mgtui.procedures.gather import PHASE
from mgtui.procedures.settings import GatherSettings
from mgtui.storage.session import Session


def repeatability_pass(robot: Robot, probe: DotProbe, session: Session, pass_no: int = 1,
                       cancel: threading.Event | None = None, progress: ProgressFn = no_progress) -> int:
    """Visit the gathered points in gathering order; returns how many were measured in all."""
    rec = frame_record(session, PHASE)
    points = session.records("point", phase=PHASE)
    if rec is None or not points:
        raise ProcedureError("nothing gathered yet to return to", "gather the grid first")
    settings = GatherSettings.from_manifest(session.manifest)
    robot.set_tool(settings.tool)
    done = {(r["plane"], *r["dot"]) for r in session.records("repeat", phase=PHASE, **{"pass": pass_no})}
    eta = Eta(len(points), len(done))
    for p in points:
        key = (p["plane"], *p["dot"])
        if key in done:
            continue
        check_cancel(cancel)
        land(robot, *p["commanded_mm"], rec["r_deg"], settings.approach_mm)
        m = probe.measure()
        d = [m.dx_mm, m.dy_mm, rec["height_ref_mm"] + settings.planes_dz_mm[p["plane"]] - m.height_mm]
        session.append({"type": "repeat", "phase": PHASE, "pass": pass_no, "plane": p["plane"], "dot": p["dot"],
                        "commanded_mm": p["commanded_mm"], "displacement_mm": d})
        done.add(key)
        progress(eta.report(len(done), f"return to dot {tuple(p['dot'])}: {sum(v * v for v in d) ** 0.5:.3f} mm"))
    return len(done)
