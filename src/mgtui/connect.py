"""Open the devices a station file names: the MG400, the camera or DVS probe, the dial gauge."""

from __future__ import annotations

from mgtui.core.camera import CameraModel
from mgtui.errors import DeviceError
from mgtui.station import Station


def open_robot(station: Station, host: str | None = None, ports: dict | None = None):
    """An MG400 client (not yet connected) with the station's envelope; `host`/`ports` override."""
    from mgtui.devices.mg400.client import MG400, Ports

    r = station.robot
    p = {"dashboard": r.dashboard_port, "motion": r.motion_port, "feedback": r.feedback_port}
    p.update({k: v for k, v in (ports or {}).items() if v is not None})
    return MG400(host or r.host, Ports(**p), station.envelope(), r.timeout_s, r.move_timeout_s, r.tool_index)


def open_camera(station: Station):
    """The image camera of `[camera]` (opencv, folder or genicam)."""
    c = station.camera
    model = CameraModel().binned(c.binning)
    if c.backend == "opencv":
        from mgtui.devices.camera import OpenCVCamera

        return OpenCVCamera(int(c.source) if c.source.isdigit() else c.source, model)
    if c.backend == "folder":
        from mgtui.devices.camera import FolderCamera

        return FolderCamera(c.folder, model)
    if c.backend == "genicam":
        from mgtui.devices.genicam import GenICamCamera

        return GenICamCamera(c.cti, c.serial, model)
    raise DeviceError(f"{station.path or 'the station'}: [camera] backend {c.backend!r} gives no images",
                      "set backend to opencv, folder or genicam (or use dvs as a probe)")


def open_probe(station: Station, pitch_mm: float, dot_radius_mm: float):
    """What measures the dot under the camera: DVS, or a camera with mgtui's detector."""
    from mgtui.procedures.camera_probe import CameraProbe, dvs_probe

    c = station.camera
    if c.backend == "dvs":
        from mgtui.devices.dvs import DvsLink

        link = DvsLink(c.host, c.port, c.trigger, c.delimiter, c.terminator, station.robot.timeout_s).connect()
        return dvs_probe(link, c.fields, CameraModel().binned(c.binning), pitch_mm, dot_radius_mm)
    if c.backend == "sim":
        raise DeviceError("[camera] backend is sim, but the robot is real",
                          "set [camera] backend in mgtui.toml to the camera on the flange (dvs, genicam, opencv)")
    return CameraProbe(open_camera(station), pitch_mm, dot_radius_mm)


def open_dial(station: Station, port: str | None = None, fmt: str | None = None):
    from mgtui.devices.dial import SerialDial

    d = station.dial
    return SerialDial(port or d.port, fmt or d.format, d.range_mm, d.resolution_mm, d.timeout_s,
                      baud=d.baud or None)


class Mg400Run:
    """An MG400 on the network as a `CellRun` for the terminal app; `guesses`: the jogged
    poses over the two frame dots, needed for a new session."""

    def __init__(self, session_dir, station: Station, host: str | None = None, ports: dict | None = None,
                 guesses=None, settings=None, command: str = "tui") -> None:
        from pathlib import Path

        from mgtui.procedures.settings import GatherSettings

        self.session_dir = Path(session_dir)
        self.station = station
        self.robot = open_robot(station, host, ports)
        self.guesses = guesses
        b = station.board
        self.settings = settings or GatherSettings(cols=b.cols, rows=b.rows, pitch_mm=b.pitch_mm)
        self.label = f"{self.robot.name}, {station.camera.backend} camera"
        self.command = command
        self.session = None
        self._probe = None

    def open(self):
        from mgtui.procedures.cell_workflow import open_cell_session

        record = {"kind": "mg400", "host": self.robot.host, "name": self.robot.name}
        self.session = open_cell_session(self.session_dir, record, self.settings.to_manifest(), self.command)
        self.robot.connect()
        self.robot.enable()
        self._probe = open_probe(self.station, self.settings.pitch_mm, self.station.board.dot_diameter_mm / 2)
        return self.session

    def _resume_links(self) -> None:
        """Starting a job again after a dropped link is the technician's request to reconnect."""
        if not self.robot.connected:
            self.robot.reconnect()
            self.robot.enable()

    def gather(self, cancel, progress):
        from mgtui.procedures.cell_workflow import gather_session, mapped_probe

        self._resume_links()
        return gather_session(self.robot, lambda pose: mapped_probe(self._probe, self.robot, self.session, pose),
                              self.session, self.guesses, cancel, progress)

    def repeatability(self, cancel, progress) -> int:
        from mgtui.procedures.repeatability import repeatability_pass

        self._resume_links()
        return repeatability_pass(self.robot, self._probe, self.session, cancel=cancel, progress=progress)

    def close(self) -> None:
        self.robot.close()
        if self._probe is not None:
            self._probe.close()
        if self.session is not None:
            self.session.close()
