"""One behaviour for every implementation of an interface (as Harlequin holds its adapters to one
suite): the simulated robot and the MG400 client against the fake controller; the direct probe,
the camera with mgtui's detector and both DobotVisionStudio flows; the simulated, the serial and
the typed-in dial gauge."""

import numpy as np
import pytest

from mgtui.core.camera import CameraModel, Mount
from mgtui.core.kinematics import Pose, Tool
from mgtui.core.plate import PlateSpec
from mgtui.devices.camera import SimCamera
from mgtui.devices.camera_probe import CameraProbe, dvs_probe
from mgtui.devices.dial import ManualDial, SerialDial
from mgtui.devices.dvs import MM_FIELDS, PIXEL_FIELDS, DvsLink
from mgtui.devices.mg400.client import MG400, Ports
from mgtui.devices.mg400.fake import FakeMG400
from mgtui.devices.protocols import ImageProbe
from mgtui.devices.safety import Envelope
from mgtui.devices.sim import SimCell, SimFaults
from mgtui.devices.sim.dvs_server import FakeDvs, PixelFlow
from mgtui.devices.sim.gauge import SimComparator
from mgtui.devices.sim.gauge_server import FakeGauge
from mgtui.devices.sim.memory import FakeClock, MemorySerial, MemoryWire
from mgtui.errors import DeviceError, LinkLost, MoveRefused, NoDotInView, RobotAlarm

ENVELOPE = Envelope(floor_z_mm=-90.0)
TOOL = Tool(59.45, 4.905, 0.0)


def simulated_robot(faults):
    return SimCell.create(0, faults=faults, envelope=ENVELOPE).robot


def mg400_client(faults):
    fake = FakeMG400(SimCell.create(0, faults=faults, bare=True), clock=FakeClock())
    wire = fake.wire()
    return MG400("127.0.0.1", Ports(*fake.ports), ENVELOPE, timeout_s=2.0, connect=wire.connect, clock=fake.clock)


ROBOTS = {"simulator": simulated_robot, "MG400 client on the fake controller": mg400_client}


@pytest.fixture(params=ROBOTS)
def make_robot(request):
    made = []

    def make(**faults):
        robot = ROBOTS[request.param](SimFaults(**faults))
        robot.connect()
        made.append(robot)
        return robot

    yield make
    for robot in made:
        robot.close()


def test_a_robot_connects_enables_and_says_so(make_robot):
    robot = make_robot()
    robot.enable()
    s = robot.state()
    assert s.connected and s.enabled and s.alarm is None and s.mode == "enabled"


def test_a_robot_lands_on_the_commanded_pose_as_it_reports_it(make_robot):
    robot = make_robot()
    robot.enable()
    robot.set_tool(TOOL)
    before = robot.motion_s
    robot.move_to(Pose(330.0, 10.0, -20.0, 5.0))
    assert robot.motion_s > before                                  # its clock counts the move's time
    assert robot.tool == TOOL
    assert tuple(robot.pose()) == pytest.approx((330.0, 10.0, -20.0, 5.0), abs=1e-5)
    assert len(robot.joints()) == 4


def test_an_alarm_stops_every_move_until_the_technician_clears_it(make_robot):
    robot = make_robot(alarm_after_moves=2)
    robot.enable()
    robot.move_to(Pose(330.0, 0.0, -20.0, 0.0))
    with pytest.raises(RobotAlarm, match="alarm 112") as err:
        robot.move_to(Pose(331.0, 0.0, -20.0, 0.0))
    assert err.value.alarm_id == 112 and "collision" in err.value.meaning
    assert robot.state().alarm[0] == 112 and not robot.state().enabled
    with pytest.raises(RobotAlarm):
        robot.move_to(Pose(331.0, 0.0, -20.0, 0.0))
    robot.clear_alarm()
    robot.move_to(Pose(331.0, 0.0, -20.0, 0.0))
    assert robot.pose().x_mm == pytest.approx(331.0) and robot.state().alarm is None


def test_a_dropped_link_is_link_lost_until_reconnected(make_robot):
    robot = make_robot(link_drop_after_moves=2)
    robot.enable()
    robot.move_to(Pose(330.0, 0.0, -20.0, 0.0))
    with pytest.raises(LinkLost):
        robot.move_to(Pose(331.0, 0.0, -20.0, 0.0))
    assert not robot.state().connected
    robot.reconnect()
    robot.enable()
    robot.move_to(Pose(331.0, 0.0, -20.0, 0.0))
    assert robot.state().connected and robot.pose().x_mm == pytest.approx(331.0)


def test_the_envelope_refuses_before_anything_moves(make_robot):
    robot = make_robot()
    robot.enable()
    robot.set_tool(TOOL)
    robot.move_to(Pose(330.0, 0.0, -20.0, 0.0))
    assert robot.envelope == ENVELOPE
    for target, why in ((Pose(900.0, 0.0, 0.0, 0.0), "out of the arm's reach"),
                        (Pose(330.0, 0.0, -100.0, 0.0), "below the floor")):
        with pytest.raises(MoveRefused, match=why):
            robot.move_to(target)
    with pytest.raises(MoveRefused, match="correction of 12.00 mm"):
        robot.move_to(Pose(342.0, 0.0, -20.0, 0.0), desired=Pose(330.0, 0.0, -20.0, 0.0))
    assert tuple(robot.pose())[:3] == pytest.approx((330.0, 0.0, -20.0), abs=1e-5)


def test_closing_leaves_the_robot_disconnected(make_robot):
    robot = make_robot()
    robot.close()
    assert not robot.state().connected


# --- dot probes --------------------------------------------------------------------------------

def direct(cell):
    return cell.probe


def camera(cell):
    return CameraProbe(SimCamera(cell, CameraModel().binned(4), Mount((TOOL.x_mm, TOOL.y_mm, TOOL.z_mm))), 15.0, 3.0)


def dvs(cell, pixels=False):
    flow = PixelFlow(cell, CameraModel(), Mount((TOOL.x_mm, TOOL.y_mm, TOOL.z_mm)), np.random.default_rng(0)) \
        if pixels else None
    fake = FakeDvs(cell.probe, cell_lock(), pixels=flow)
    wire = MemoryWire({7930: fake.conversation}, FakeClock())
    fields = PIXEL_FIELDS if pixels else MM_FIELDS
    return dvs_probe(DvsLink("127.0.0.1", 7930, connect=wire.connect), fields, CameraModel(), 15.0, 3.0)


def cell_lock():
    import threading

    return threading.RLock()


PROBES = {"direct": direct, "camera and detector": camera, "DVS in millimetres": dvs,
          "DVS in pixels": lambda cell: dvs(cell, pixels=True)}


@pytest.fixture(params=PROBES)
def probe_on_cell(request):
    cell = SimCell.create(0)
    cell.robot.set_tool(TOOL)
    probe = PROBES[request.param](cell)
    if isinstance(probe, ImageProbe):
        d = cell.board.dot_mm(5, 5)
        probe.calibrate_axes(cell.robot, Pose(d[0], d[1], -20.0, 0.0))
    yield probe, cell
    probe.close()


def test_a_probe_measures_the_dot_under_the_camera(probe_on_cell):
    probe, cell = probe_on_cell
    d = cell.board.dot_mm(5, 5)
    cell.robot.move_to(Pose(d[0] + 0.8, d[1] - 0.4, -20.0, 0.0))
    m = probe.measure()
    truth = d - cell.robot.true_tcp_mm()
    assert m.dx_mm == pytest.approx(truth[0], abs=0.02) and m.dy_mm == pytest.approx(truth[1], abs=0.02)
    assert m.height_mm == pytest.approx(-truth[2], abs=0.5) and isinstance(m.method, str)
    assert probe.name in probe.check()


def test_a_probe_with_no_dot_in_view_says_so(probe_on_cell):
    probe, cell = probe_on_cell
    cell.robot.move_to(Pose(250.0, 250.0, -20.0, 0.0))
    with pytest.raises(NoDotInView):
        probe.measure()


# --- dial gauges ------------------------------------------------------------------------------

def sim_gauge(zero_mm):
    cell = SimCell.create(0)
    return SimComparator(cell.robot, PlateSpec(), {Tool(): (0.0, 0.0, -1.0)}, np.random.default_rng(0), zero_mm=zero_mm)


def serial_gauge(zero_mm):
    gauge = FakeGauge(sim_gauge(zero_mm), cell_lock())
    return SerialDial(MemorySerial(gauge.conversation()), "id-h")


def typed_gauge(zero_mm):
    answers = iter([f"{zero_mm:.2f}", ""])
    return ManualDial(lambda prompt: next(answers), resolution_mm=0.01)


DIALS = {"simulated": sim_gauge, "serial (ID-H) on the fake gauge": serial_gauge, "typed in": typed_gauge}


@pytest.mark.parametrize("make", DIALS.values(), ids=DIALS.keys())
def test_a_dial_reads_within_its_range_and_refuses_a_reading_past_its_stop(make):
    dial = make(1.25)
    assert dial.read_mm() == pytest.approx(1.25, abs=dial.resolution_mm)
    assert dial.range_mm[0] <= 1.25 <= dial.range_mm[1] and isinstance(dial.name, str)
    dial.close()
    past = make(13.0)
    with pytest.raises(DeviceError, match="outside the gauge's range|no reading entered"):
        past.read_mm()
