"""The one place that builds a cell's devices: the robot behind its safety envelope, what
measures the dot, the dial gauge and the technician, for each kind of target."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Callable, NamedTuple

from mgtui.cell.fake import FakeServers, board_spec
from mgtui.cell.targets import FakeCell, Mg400, Simulator
from mgtui.cell.technician import Person, Technician
from mgtui.core.camera import CameraModel, Mount
from mgtui.devices.camera_probe import CameraProbe, dvs_probe
from mgtui.devices.dial import ManualDial, SerialDial
from mgtui.devices.dvs import DvsLink
from mgtui.devices.mg400.client import MG400, Ports
from mgtui.devices.protocols import Dial, DotProbe, Robot
from mgtui.devices.sim import SimCell
from mgtui.devices.sim.gauge import plate_gauge
from mgtui.devices.sim.memory import FakeClock, MemorySerial
from mgtui.devices.sim.technician import SimTechnician
from mgtui.devices.transport import SYSTEM_CLOCK, Connect, tcp_connect
from mgtui.errors import DeviceError
from mgtui.station import Station
from mgtui.storage.manifest import RobotIdentity


class SimBinding(NamedTuple):
    """What a simulator session fixes: the robot, this run's noise, the probe."""

    seed: int
    run: int
    camera_binning: int


@dataclass
class Parts:
    robot: Robot
    identity: RobotIdentity
    label: str
    """How the app and the CLI name the cell."""
    open_probe: Callable[[], DotProbe]
    open_dial: Callable[[], Dial]
    technician: Technician
    sim: SimCell | None = None
    """The simulated arm and board behind the devices (benches and tests read its truth)."""
    stop: Callable[[], None] = lambda: None


def build(target, station: Station, fixture: str, person: Person, binding: SimBinding | None = None) -> Parts:
    if isinstance(target, Simulator):
        return _simulator(target, station, fixture, person, binding)
    if isinstance(target, Mg400):
        return _mg400(target, station, fixture, person)
    if isinstance(target, FakeCell):
        return _fake(target, station, fixture, person)
    raise TypeError(f"not a cell target: {target!r}")


def _simulator(t: Simulator, station: Station, fixture: str, person: Person, binding: SimBinding | None) -> Parts:
    b = binding or SimBinding(0 if t.seed is None else t.seed, 0, t.camera_binning or 0)
    sim = SimCell.create(b.seed, spec=board_spec(station), faults=replace(t.faults) if t.faults else None, run=b.run,
                         seconds_per_move=t.seconds_per_move, envelope=station.envelope(fixture),
                         surface_z_mm=station.board.surface_z_mm, joint_zero_shift_deg=t.joint_zero_shift_deg)

    tool = station.camera.tool                    # where the camera was fitted, whatever a session has measured since
    mount = [Mount(t.camera_mount_mm or (tool.x_mm, tool.y_mm, tool.z_mm), *t.camera_tilt_deg)]
    cameras = []

    def open_probe() -> DotProbe:
        if not b.camera_binning:
            return sim.probe
        from mgtui.devices.camera import SimCamera

        cameras.append(SimCamera(sim, CameraModel().binned(b.camera_binning), mount[0]))
        return _camera_probe(cameras[-1], station)

    def tilt_mount(dx_deg: float, dy_deg: float) -> None:
        """The technician turned the mount's screws: the camera's tilt changes, for every probe opened since too."""
        mount[0] = mount[0]._replace(tilt_x_deg=mount[0].tilt_x_deg + dx_deg, tilt_y_deg=mount[0].tilt_y_deg + dy_deg)
        for camera in cameras:
            camera.mount = mount[0]

    def open_dial() -> Dial:
        c = station.comparator_settings()
        gauge = plate_gauge(sim, station.plate_spec(), c.side_tool, c.top_tool)
        return _typed_practice(gauge, person, station) if t.manual_dial else gauge

    probe = f"camera {b.camera_binning}×{b.camera_binning} binning" if b.camera_binning else "direct probe"
    return Parts(sim.robot, RobotIdentity("sim", sim.robot.name, seed=b.seed), f"{sim.robot.name}, {probe}",
                 open_probe, open_dial,
                 SimTechnician(sim, t.board_shift_mm, tilt_mount=tilt_mount if b.camera_binning else None, seed=b.seed),
                 sim)


def _mg400(t: Mg400, station: Station, fixture: str, person: Person) -> Parts:
    r = station.robot
    ports = {"dashboard": r.dashboard_port, "motion": r.motion_port, "feedback": r.feedback_port}
    ports.update({k: v for k, v in t.ports.items() if v is not None})
    robot = MG400(t.host or r.host, Ports(**ports), station.envelope(fixture), r.timeout_s, r.move_timeout_s,
                  r.tool_index)
    d = station.dial

    def open_dial() -> Dial:
        if t.manual_dial:
            return _typed(person.read_dial, station)
        return SerialDial(d.port, d.format, d.range_mm, d.resolution_mm, d.timeout_s, baud=d.baud or None)

    return Parts(robot, RobotIdentity("mg400", robot.name, host=robot.host),
                 f"{robot.name}, {station.camera.backend} camera", lambda: _station_probe(station), open_dial, person)


def _fake(t: FakeCell, station: Station, fixture: str, person: Person) -> Parts:
    clock = SYSTEM_CLOCK if t.over_tcp else FakeClock()
    servers = FakeServers(t.seed, station, t.faults, t.fake_faults, t.dvs_pixels, clock, t.run)
    connect: Connect
    if t.over_tcp:
        servers.serve()
        connect = tcp_connect
    else:
        connect = servers.wire().connect
    r, d = station.robot, station.dial
    robot = MG400(servers.host, Ports(*servers.mg400.ports), station.envelope(fixture), r.timeout_s, r.move_timeout_s,
                  r.tool_index, connect=connect, clock=clock)

    def open_probe() -> DotProbe:
        link = DvsLink(servers.host, servers.dvs_port, timeout_s=r.timeout_s, connect=connect).connect()
        return dvs_probe(link, tuple(servers.dvs.fields), _camera_model(station), station.board.pitch_mm,
                         station.board.dot_diameter_mm / 2)

    def open_dial() -> Dial:
        if t.manual_dial:
            return _typed(person.read_dial, station)
        port = f"socket://{servers.host}:{servers.gauge_port}" if t.over_tcp else MemorySerial(servers.gauge.conversation())
        return SerialDial(port, "id-h", d.range_mm, d.resolution_mm, d.timeout_s)

    return Parts(robot, RobotIdentity("mg400", robot.name, host=robot.host), f"{robot.name} (fake cell), dvs camera",
                 open_probe, open_dial, SimTechnician(servers.sim, lock=servers.lock), servers.sim, servers.stop)


def _typed(ask, station: Station) -> ManualDial:
    return ManualDial(ask, station.dial.range_mm, station.dial.resolution_mm)


def _typed_practice(gauge, person: Person, station: Station) -> ManualDial:
    """Typed readings on the simulator: each prompt for a new reading says what the simulated gauge
    reads (one typed again is what the technician saw before)."""
    def ask(prompt: str) -> str:
        if prompt.startswith("again"):
            return person.read_dial(prompt)
        try:
            value = f"{gauge.read_mm():.3f} mm"
        except DeviceError as exc:
            value = f"nothing ({exc.what})"
        return person.read_dial(f"{prompt} — the simulated gauge shows {value}")

    return _typed(ask, station)


def _camera_model(station: Station) -> CameraModel:
    return CameraModel().binned(station.camera.binning)


def _camera_probe(camera, station: Station) -> CameraProbe:
    return CameraProbe(camera, station.board.pitch_mm, station.board.dot_diameter_mm / 2)


def _station_probe(station: Station) -> DotProbe:
    """What measures the dot under the camera on a real cell: DVS, or a camera with mgtui's detector."""
    c = station.camera
    if c.backend == "dvs":
        link = DvsLink(c.host, c.port, c.trigger, c.delimiter, c.terminator, station.robot.timeout_s).connect()
        return dvs_probe(link, c.fields, _camera_model(station), station.board.pitch_mm,
                         station.board.dot_diameter_mm / 2)
    if c.backend == "sim":
        raise DeviceError("[camera] backend is sim, but the robot is real",
                          "set [camera] backend in mgtui.toml to the camera on the flange (dvs, genicam, opencv)")
    if c.backend == "opencv":
        from mgtui.devices.camera import OpenCVCamera

        camera = OpenCVCamera(int(c.source) if c.source.isdigit() else c.source, _camera_model(station))
    elif c.backend == "folder":
        from mgtui.devices.camera import FolderCamera

        camera = FolderCamera(c.folder, _camera_model(station))
    else:
        from mgtui.devices.genicam import GenICamCamera

        camera = GenICamCamera(c.cti, c.serial, _camera_model(station))
    return _camera_probe(camera, station)
