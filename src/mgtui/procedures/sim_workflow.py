"""The simulated technician's part of a gathering: jog over the frame dots, then gather."""

from __future__ import annotations

import threading
from dataclasses import replace
from pathlib import Path

import numpy as np

from mgtui.core.camera import CameraModel, Mount
from mgtui.core.kinematics import Pose
from mgtui.core.plate import PlateSpec
from mgtui.devices.camera import SimCamera
from mgtui.devices.sim import SimCell, SimFaults
from mgtui.devices.sim.gauge import SimComparator
from mgtui.errors import MgtuiError
from mgtui.procedures.camera_probe import CameraProbe
from mgtui.procedures.cell_workflow import gather_session, mapped_probe, train_dots
from mgtui.procedures.common import ProgressFn, no_progress
from mgtui.procedures.comparator import ComparatorSettings
from mgtui.procedures.frame import frame_record
from mgtui.procedures.gather import PHASE, GatherSummary
from mgtui.procedures.repeatability import repeatability_pass
from mgtui.procedures.settings import GatherSettings
from mgtui.storage.session import MANIFEST, Session


def open_sim_session(path: Path, seed: int | None, settings: GatherSettings | None, command: str,
                     faults: SimFaults | None = None, seconds_per_move: float = 0.0) -> tuple[Session, SimCell]:
    """Resume the session at `path` (its simulated robot) or create it with `settings`.

    Every opening is journaled, and each run of the same robot draws fresh noise.
    """
    if (path / MANIFEST).exists():
        session = Session.open(path)
        kept = session.manifest["robot"]
        if kept.get("kind") != "sim":
            session.close()
            raise MgtuiError(f"{path} was gathered on {kept.get('name')}, not on the simulator",
                             "open it with the robot it was gathered on")
        if seed is not None and seed != kept["seed"]:
            session.close()
            raise MgtuiError(f"{path} was gathered on simulated robot {kept['seed']}, not {seed}",
                             "drop --seed to resume, or choose a new session directory")
        seed = kept["seed"]
    elif settings is None:
        raise MgtuiError(f"{path}: no session here", "gather one first with `mgtui gather --sim`")
    else:
        seed = 0 if seed is None else seed
        session = Session.create(path, sim_manifest(seed, settings))
    run = len(session.records("start"))
    session.append({"type": "start", "command": command})
    return session, SimCell.create(seed, faults=faults, run=run, seconds_per_move=seconds_per_move)


def sim_manifest(seed: int, settings: GatherSettings) -> dict:
    return {"robot": {"kind": "sim", "seed": seed, "name": f"simulated MG400 (seed {seed})"},
            **settings.to_manifest()}


def frame_guesses(cell: SimCell, settings: GatherSettings, dots):
    """The two rough poses a technician would teach with the pendant."""
    cell.robot.set_tool(settings.tool)
    return tuple(None if d is None else cell.jog_over_dot(*d, settings.plane_z_mm, settings.r_deg) for d in dots)


def sim_probe(cell: SimCell, session: Session, settings: GatherSettings, pose: Pose):
    """The direct probe, or a simulated camera with the detector; the camera's axis mapping
    is measured once over the first dot and kept in the session."""
    if not settings.camera_binning:
        return cell.probe
    model = CameraModel().binned(settings.camera_binning)
    mount = Mount((settings.tool_x_mm, settings.tool_y_mm, settings.tool_z_mm))
    probe = CameraProbe(SimCamera(cell, model, mount), settings.pitch_mm, cell.board.spec.dot_diameter_mm / 2)
    return mapped_probe(probe, cell.robot, session, pose)


def sim_gather(cell: SimCell, session: Session, cancel: threading.Event | None = None,
               progress: ProgressFn = no_progress) -> GatherSummary:
    """Teach the board frame if the session has none yet, then gather (or resume) the grid."""
    s = GatherSettings.from_manifest(session.manifest)
    guesses = frame_guesses(cell, s, train_dots(s)) if frame_record(session, PHASE) is None else None
    return gather_session(cell.robot, lambda pose: sim_probe(cell, session, s, pose), session, guesses,
                          cancel, progress)


class SimRun:
    """The simulator as a `CellRun` for the terminal app."""

    def __init__(self, session_dir: Path, seed: int | None = None, settings: GatherSettings | None = None,
                 faults: SimFaults | None = None, seconds_per_move: float = 0.0, command: str = "tui") -> None:
        """`seed` and `settings` make a new session (default robot 0, default settings); an
        existing one keeps its own."""
        self.session_dir, self.seed, self.settings = Path(session_dir), seed, settings or GatherSettings()
        self.faults, self.seconds_per_move, self.command = faults, seconds_per_move, command
        binning = self.settings.camera_binning
        probe = f"camera {binning}×{binning} binning" if binning else "direct probe"
        self.label = f"simulated MG400 (seed {0 if seed is None else seed}), {probe}"
        self.session: Session | None = None
        self.cell: SimCell | None = None

    def open(self) -> Session:
        self.session, self.cell = open_sim_session(self.session_dir, self.seed, self.settings, self.command,
                                                   self.faults, self.seconds_per_move)
        return self.session

    def gather(self, cancel: threading.Event, progress: ProgressFn) -> GatherSummary:
        return sim_gather(self.cell, self.session, cancel, progress)

    def repeatability(self, cancel: threading.Event, progress: ProgressFn) -> int:
        settings = GatherSettings.from_manifest(self.session.manifest)
        probe = sim_probe(self.cell, self.session, settings, self.cell.robot.pose())
        return repeatability_pass(self.cell.robot, probe, self.session, cancel=cancel, progress=progress)

    def close(self) -> None:
        if self.session is not None:
            self.session.close()


def open_sim_comparator(path: Path, seed: int | None, plate: PlateSpec, settings: ComparatorSettings,
                        command: str) -> tuple[Session, SimCell, SimComparator]:
    """A comparator session on simulated robot `seed` (resumed if it exists): the plate lies
    where the board was, the floor drops to the plate, and the gauge reads the truth."""
    if not (path / MANIFEST).exists():
        Session.create(path, {"robot": sim_manifest(0 if seed is None else seed, GatherSettings())["robot"],
                              "comparator": settings.to_manifest(), "plate": plate.to_manifest()}).close()
    session, cell = open_sim_session(path, seed, None, command)
    cell.robot.envelope = replace(cell.robot.envelope, floor_z_mm=plate.origin_mm[2] + 1.0)
    return session, cell, sim_comparator_gauge(cell, plate, settings)


def sim_comparator_gauge(cell: SimCell, plate: PlateSpec, settings: ComparatorSettings) -> SimComparator:
    """The simulated dial gauge on the comparator tools, over the plate lying where the board was."""
    tools = settings.tools
    return SimComparator(cell.robot, plate, {tools["side"]: (1.0, 0.0, 0.0), tools["top"]: (0.0, 0.0, -1.0)},
                         np.random.default_rng([cell.seed, 6, cell.run]))
