"""A cell: the robot, what measures the dot, the dial gauge, the technician and the safety
envelope, opened, closed and reconnected as one. Every step runs on a cell (procedures/);
the faces only say which cell to open (cell/targets.py) and show what the steps report."""

from __future__ import annotations

import zlib
from dataclasses import replace
from pathlib import Path

from mgtui.cell.build import Parts, SimBinding, build
from mgtui.cell.targets import Simulator, Target
from mgtui.cell.technician import Person, Technician
from mgtui.core.kinematics import Tool
from mgtui.devices.protocols import Dial, DotProbe, Robot, RobotState
from mgtui.devices.safety import Envelope
from mgtui.devices.sim import SimCell
from mgtui.errors import MgtuiError
from mgtui.station import BOARD, Station, keep_camera_tcp, load_station
from mgtui.storage.manifest import ComparatorSettings, GatherSettings, Manifest, RobotIdentity
from mgtui.storage.records import Start
from mgtui.storage.session import MANIFEST, Session


class Cell:
    """Open with `open_cell`; `with` closes it. The probe and the dial are opened when first used."""

    def __init__(self, target: Target, station: Station, fixture: str = BOARD, person: Person | None = None,
                 new_gather: GatherSettings | None = None) -> None:
        self.target, self.station, self.fixture = target, station, fixture
        """`fixture`: what lies on the table (`BOARD` or `PLATE`); it sets the envelope's floor.
        `new_gather`: the gathering a new session on it will have, so that before any session is
        open a simulator already measures as that session will (its camera binning)."""
        self._person = person or Person()
        binding = None
        if isinstance(target, Simulator) and target.camera_binning is None and new_gather is not None:
            binding = SimBinding(target.seed or 0, 0, new_gather.camera_binning)
        self._parts: Parts = build(target, station, fixture, self._person, binding)
        self._probe: DotProbe | None = None
        self._dial: Dial | None = None

    # --- what it is made of -----------------------------------------------------------------
    @property
    def robot(self) -> Robot:
        return self._parts.robot

    @property
    def envelope(self) -> Envelope:
        return self._parts.robot.envelope

    @property
    def label(self) -> str:
        """E.g. "simulated MG400 (seed 0), direct probe" or "MG400 at 192.168.1.6, dvs camera"."""
        return self._parts.label

    @property
    def identity(self) -> RobotIdentity:
        return self._parts.identity

    @property
    def technician(self) -> Technician:
        return self._parts.technician

    @property
    def sim(self) -> SimCell | None:
        """The simulated arm and board (simulator and fake cell): their truth, for benches and tests."""
        return self._parts.sim

    @property
    def probe(self) -> DotProbe:
        if self._probe is None:
            self._probe = self._parts.open_probe()
        return self._probe

    @property
    def dial(self) -> Dial:
        if self._dial is None:
            self._dial = self._parts.open_dial()
        return self._dial

    # --- lifecycle ----------------------------------------------------------------------------
    def open(self) -> "Cell":
        """Connect the robot (not enabled yet: `ready` does that before the first move)."""
        try:
            self.robot.connect()
        except BaseException:
            self.close()
            raise
        return self

    def close(self) -> None:
        """Leave the robot stopped and release every link (the probe's, the gauge's, a fake's ports)."""
        self._release_probe_and_dial()
        try:
            self.robot.close()
        finally:
            self._parts.stop()

    def _release_probe_and_dial(self) -> None:
        for part in (self._probe, self._dial):
            if part is not None:
                part.close()
        self._probe = self._dial = None

    def __enter__(self) -> "Cell":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def state(self) -> RobotState:
        return self.robot.state()

    def ready(self) -> None:
        """Before a step moves: reconnect a dropped link (going on after it dropped is the
        technician's request to reconnect) and enable the arm. An alarm is never cleared here."""
        if not self.robot.state().connected:
            self.robot.reconnect()
        if not self.robot.state().enabled:
            self.robot.enable()

    def reconnect(self) -> None:
        self.robot.reconnect()

    def clear_alarm(self) -> None:
        """On the technician's request, after the cause is fixed."""
        self.robot.clear_alarm()

    # --- sessions and what is kept ----------------------------------------------------------------
    def session(self, path: str | Path, command: str, *, gather: GatherSettings | None = None,
                comparator: ComparatorSettings | None = None) -> Session:
        """Resume the session at `path` (made on this cell's robot), or make it: a gathering with
        `gather`, or a comparator test with `comparator` on the station's plate. Each opening is
        journaled as a start; on the simulator each session and each opening draws its own noise."""
        path = Path(path)
        if (path / MANIFEST).exists():
            session = Session.open(path)
            try:
                self._check_identity(path, session.manifest.robot)
            except MgtuiError:
                session.close()
                raise
        elif gather is None and comparator is None:
            raise MgtuiError(f"{path}: no session here", "gather one first (or check the path)")
        else:
            if gather is not None and not isinstance(self.target, Simulator):
                gather = replace(gather, camera_binning=0)        # rendered images are the simulator's
            plate = self.station.plate_spec() if comparator is not None else None
            session = Session.create(path, Manifest(self.identity, gather, comparator, plate))
        run = noise_draw(path, len(session.records(Start)))
        session.append(Start(command=command))
        if isinstance(self.target, Simulator):
            self._bind(session.manifest, run)
        return session

    def _check_identity(self, path: Path, kept: RobotIdentity) -> None:
        mine = self.identity
        if kept.kind != mine.kind or (kept.kind == "mg400" and kept.host != mine.host):
            raise MgtuiError(f"{path} was gathered on {kept.name}, not on {mine.name}",
                             "open it with the robot it was gathered on, or choose a new session directory")
        if kept.kind == "sim" and self.target.seed is not None and self.target.seed != kept.seed:
            raise MgtuiError(f"{path} was gathered on simulated robot {kept.seed}, not {self.target.seed}",
                             "drop --seed to resume, or choose a new session directory")

    def _bind(self, manifest: Manifest, run: int) -> None:
        """The simulated cell this session was made on, with this run's noise."""
        g = manifest.gather
        binning = self.target.camera_binning
        if binning is None:
            binning = g.camera_binning if g else 0
        binding = SimBinding(manifest.robot.seed, run, binning)
        self._release_probe_and_dial()
        self._parts = build(self.target, self.station, self.fixture, self._person, binding)

    def keep_camera_tool(self, tool: Tool) -> Path | None:
        """Keep a measured camera TCP in the station file (a real cell's, when it has one), so
        new sessions gather with it; the file written, or None."""
        if isinstance(self.target, Simulator) or not self.station.path:
            return None
        keep_camera_tcp(self.station.path, tool)
        self.station = load_station(self.station.path)
        return Path(self.station.path)


def open_cell(target: Target, station: Station | None = None, *, fixture: str = BOARD,
              person: Person | None = None, new_gather: GatherSettings | None = None) -> Cell:
    """Build the cell `target` names from the station file and connect it (`new_gather`: see Cell)."""
    return Cell(target, station or Station(), fixture, person, new_gather).open()


def noise_draw(path: Path, starts: int) -> int:
    """The simulator's noise for a session opened `starts` times before: its own for every session
    (by its directory's name) and every opening, the same each time the same is done. Two sessions on
    one simulated arm drew the same scatter, so a test on a second board replayed the first
    board's noise and a map that had learnt that noise looked better than any model of the arm."""
    return zlib.crc32(f"{path.name}\n{starts}".encode())
