"""A gathering on whatever cell is connected: the same steps for the simulator and a real MG400.

The technician's part is the two rough poses over the frame dots (jogged with the pendant);
then the board frame is taught, and the grid gathered (or resumed).
"""

from __future__ import annotations

import threading
from pathlib import Path
from typing import Callable, Protocol

from mgtui.core.kinematics import Pose
from mgtui.devices.protocols import DotProbe, Robot
from mgtui.errors import MgtuiError
from mgtui.procedures.camera_probe import AxisMapping, CameraProbe
from mgtui.procedures.common import ProgressFn, no_progress
from mgtui.procedures.frame import frame_record, teach_frame
from mgtui.procedures.gather import PHASE, GatherSummary, gather_grid
from mgtui.procedures.settings import GatherSettings
from mgtui.storage.session import MANIFEST, Session


def train_dots(settings: GatherSettings):
    return ((0, 0), (settings.cols - 1, 0))


def open_cell_session(path: Path, robot_record: dict, sections: dict | None, command: str) -> Session:
    """Resume the session at `path` if it was made on this robot, or create it with the
    manifest `sections` (a gathering's settings, or a comparator test's)."""
    if (path / MANIFEST).exists():
        session = Session.open(path)
        kept = session.manifest["robot"]
        if kept.get("kind") != robot_record["kind"] or kept.get("host") != robot_record.get("host"):
            session.close()
            raise MgtuiError(f"{path} was gathered on {kept.get('name')}, not on {robot_record['name']}",
                             "open it with the robot it was gathered on, or choose a new session directory")
    elif sections is None:
        raise MgtuiError(f"{path}: no session here", "gather one first")
    else:
        session = Session.create(path, {"robot": robot_record, **sections})
    session.append({"type": "start", "command": command})
    return session


def mapped_probe(probe: DotProbe, robot: Robot, session: Session, pose: Pose) -> DotProbe:
    """A camera's image axes are measured once over the first dot and kept in the session."""
    if not isinstance(probe, CameraProbe):
        return probe
    kept = session.records("axes")
    if kept:
        probe.mapping = AxisMapping.from_dict(kept[-1]["mapping"])
    else:
        mapping = probe.calibrate_axes(robot, pose)
        session.append({"type": "axes", "camera": probe.name, "mapping": mapping.to_dict()})
    return probe


def gather_session(robot: Robot, probe_at: Callable[[Pose], DotProbe], session: Session,
                   guesses: tuple[Pose, Pose] | None, cancel: threading.Event | None = None,
                   progress: ProgressFn = no_progress) -> GatherSummary:
    """Teach the board frame from `guesses` if the session has none yet, then gather (or
    resume) the grid. `probe_at(pose)`: the probe, ready to measure over the dot at `pose`."""
    s = GatherSettings.from_manifest(session.manifest)
    rec = frame_record(session, PHASE)
    if rec is None:
        if guesses is None:
            raise MgtuiError("the session has no board frame yet",
                             f"give the rough poses over dots {train_dots(s)[0]} and {train_dots(s)[1]}")
        robot.set_tool(s.tool)
        probe = probe_at(guesses[0])
        teach_frame(robot, probe, session, PHASE, guesses[0], guesses[1], train_dots(s),
                    s.centring, s.frame_approaches, cancel, progress)
    else:
        probe = probe_at(Pose(*rec["origin_mm"], rec["r_deg"]))
    return gather_grid(robot, probe, session, cancel, progress)


class CellRun(Protocol):
    """A session on a connected cell, as the terminal app drives it (the simulator's or an MG400's)."""

    label: str
    """What the app shows as the cell, e.g. "simulated MG400 (seed 0), direct probe"."""
    session: Session | None

    def open(self) -> Session:
        """Open (or create) the session and the links; journaled as a start."""

    def gather(self, cancel: threading.Event, progress: ProgressFn) -> GatherSummary: ...

    def repeatability(self, cancel: threading.Event, progress: ProgressFn) -> int:
        """Return to every gathered point; how many were measured."""

    def close(self) -> None:
        """Leave the robot stopped, release the links, close the session."""
