"""A whole fake cell: the fake MG400, the fake DobotVisionStudio and the fake dial gauge, with one
simulated arm behind them — served on loopback (`mgtui fake-robot`) or kept in memory (the
`FakeCell` target: everything that talks to a real cell, run in one thread)."""

from __future__ import annotations

import numpy as np
import tomli_w

from mgtui.core.camera import CameraModel, Mount
from mgtui.core.kinematics import Pose, Tool
from mgtui.devices.mg400.fake import FakeFaults, FakeMG400
from mgtui.devices.sim import CAMERA_MOUNT_MM, BoardSpec, SimCell, SimFaults
from mgtui.devices.sim.dvs_server import FakeDvs, PixelFlow
from mgtui.devices.sim.gauge import plate_gauge
from mgtui.devices.sim.gauge_server import FakeGauge
from mgtui.devices.sim.loopback import LoopbackServer
from mgtui.devices.sim.memory import MemoryWire
from mgtui.devices.sim.technician import SimTechnician
from mgtui.devices.transport import SYSTEM_CLOCK, Clock
from mgtui.station import Station

DVS_PORT, GAUGE_PORT = 7930, 7931


def board_spec(station: Station) -> BoardSpec:
    b = station.board
    return BoardSpec(b.cols, b.rows, b.pitch_mm, b.dot_diameter_mm)


class FakeServers:
    """The fake cell's devices; `serve()` them on TCP, or `wire()` a client to them in memory."""

    def __init__(self, seed: int = 0, station: Station = Station(), faults: SimFaults | None = None,
                 fake_faults: FakeFaults | None = None, dvs_pixels: bool = False, clock: Clock = SYSTEM_CLOCK,
                 run: int = 0) -> None:
        self.station = station
        self.sim = SimCell.create(seed, spec=board_spec(station), faults=faults, bare=True, run=run,
                                  surface_z_mm=station.board.surface_z_mm)
        self.mg400 = FakeMG400(self.sim, fake_faults, clock)
        self.lock = self.mg400.lock
        pixels = PixelFlow(self.sim, CameraModel(), Mount(CAMERA_MOUNT_MM), np.random.default_rng([seed, 7])) \
            if dvs_pixels else None
        self.dvs = FakeDvs(self.sim.probe, self.lock, pixels=pixels)
        c = station.comparator_settings()
        self.gauge = FakeGauge(plate_gauge(self.sim, station.plate_spec(), c.side_tool, c.top_tool), self.lock)
        self._servers: list[LoopbackServer] = []
        self.host = "127.0.0.1"
        self.dvs_port = self.gauge_port = 0

    def frame_poses(self, dots) -> tuple[Pose, Pose | None]:
        """What a technician would read off the pendant over the frame dots (the arm is left
        with the flange as its tool, as a controller starts)."""
        g = self.station.gather_settings()
        self.sim.robot.set_tool(g.tool)
        poses = SimTechnician(self.sim).frame_poses(dots, g.plane_z_mm, g.r_deg)
        self.sim.robot.set_tool(Tool())
        return poses

    def serve(self, host: str = "127.0.0.1", ports: tuple[int, int, int] = (0, 0, 0), dvs_port: int = 0,
              gauge_port: int = 0) -> "FakeServers":
        self.mg400.serve(host, ports)
        self._servers = [LoopbackServer(self.dvs.conversation, host, dvs_port).start(),
                         LoopbackServer(self.gauge.conversation, host, gauge_port).start()]
        self.host, self.dvs_port, self.gauge_port = host, self._servers[0].port, self._servers[1].port
        return self

    def wire(self) -> MemoryWire:
        """Connections to every port in memory (the MG400's three at their usual numbers)."""
        wire = self.mg400.wire()
        wire.ports[DVS_PORT] = self.dvs.conversation
        self.dvs_port = DVS_PORT
        return wire

    def stop(self) -> None:
        self.mg400.stop()
        for s in self._servers:
            s.stop()

    def station_toml(self) -> str:
        """A station file for this fake cell as served: its ports, its DVS flow, its gauge, its board."""
        return tomli_w.dumps({
            "robot": {"host": self.host, "dashboard_port": self.mg400.ports[0], "motion_port": self.mg400.ports[1],
                      "feedback_port": self.mg400.ports[2]},
            "camera": {"backend": "dvs", "host": self.host, "port": self.dvs_port, "fields": self.dvs.fields},
            "dial": {"port": f"socket://{self.host}:{self.gauge_port}", "format": "id-h"},
            "board": {"surface_z_mm": float(self.sim.board.dot_mm(0, 0)[2])},
        })
