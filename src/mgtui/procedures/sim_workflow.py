"""The simulated technician's part of a gathering: jog over the frame dots, then gather."""

from __future__ import annotations

import threading

from mgtui.devices.sim import SimCell
from mgtui.procedures.common import ProgressFn, no_progress
from mgtui.procedures.frame import frame_record, teach_frame
from mgtui.procedures.gather import PHASE, GatherSummary, gather_grid
from mgtui.procedures.settings import GatherSettings
from mgtui.storage.session import Session


def sim_manifest(seed: int, settings: GatherSettings) -> dict:
    return {"robot": {"kind": "sim", "seed": seed, "name": f"simulated MG400 (seed {seed})"},
            **settings.to_manifest()}


def frame_guesses(cell: SimCell, settings: GatherSettings, dots):
    """The two rough poses a technician would teach with the pendant."""
    cell.robot.set_tool(settings.tool)
    return tuple(None if d is None else cell.jog_over_dot(*d, settings.plane_z_mm, settings.r_deg) for d in dots)


def train_dots(settings: GatherSettings):
    return ((0, 0), (settings.cols - 1, 0))


def sim_gather(cell: SimCell, session: Session, cancel: threading.Event | None = None,
               progress: ProgressFn = no_progress) -> GatherSummary:
    """Teach the board frame if the session has none yet, then gather (or resume) the grid."""
    s = GatherSettings.from_manifest(session.manifest)
    if frame_record(session, PHASE) is None:
        origin, x_point = frame_guesses(cell, s, train_dots(s))
        teach_frame(cell.robot, cell.probe, session, PHASE, origin, x_point, train_dots(s),
                    s.centring, s.frame_approaches,
                    cancel, progress)
    return gather_grid(cell.robot, cell.probe, session, cancel, progress)
