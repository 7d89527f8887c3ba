"""The MG400 client against the fake controller — in memory, with a clock that only moves when
waited on — and the wire protocol on its own."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mgtui.core.kinematics import Pose, Tool
from mgtui.devices.mg400 import feedback as fb
from mgtui.devices.mg400.client import MG400, Ports
from mgtui.devices.mg400.fake import FakeFaults, FakeMG400
from mgtui.devices.mg400.wire import ReplyFramer, command, parse_reply
from mgtui.devices.safety import Envelope
from mgtui.devices.sim import SimCell, SimFaults
from mgtui.devices.sim.memory import FakeClock, MemoryWire
from mgtui.errors import DeviceError, LinkLost, MoveRefused, RobotAlarm


@pytest.fixture
def fake(request):
    faults = getattr(request, "param", None) or {}
    cell = SimCell.create(0, faults=SimFaults(**faults.get("sim", {})), bare=True)
    f = FakeMG400(cell, FakeFaults(**faults.get("fake", {})), FakeClock())
    f.wire_for_tests = f.wire()
    yield f
    f.stop()


def client(fake, **kw) -> MG400:
    return MG400("127.0.0.1", Ports(*fake.ports), timeout_s=2.0, connect=fake.wire_for_tests.connect,
                 clock=fake.clock, **kw).connect()


def test_replies_split_and_merged_anywhere_are_framed_on_the_outer_semicolon():
    text = ("0,{[\n\t[\n\t\t69,\n\t\t72\n\t],\n\t[1],\n\t[]\n]},GetErrorID();"
            "0,{},SetTool(1,{1.0,2.0,3.0,0.0});-10000,{},Mov(1;2);")
    for cut in range(1, len(text)):
        framer = ReplyFramer()
        got = framer.feed(text[:cut].encode()) + framer.feed(text[cut:].encode())
        assert len(got) == 3, cut
    first, second, third = (parse_reply(t) for t in got)
    assert first.error_id == 0 and [int(v) for v in first.numbers()] == [69, 72, 1]
    assert second.echo == "SetTool(1,{1.0,2.0,3.0,0.0})" and second.values == ""
    assert third.error_id == -10000


def test_four_and_six_value_poses_parse_alike():
    assert parse_reply("0,{300.5,-2,10,45},GetPose();").numbers()[:4] == [300.5, -2, 10, 45]
    assert parse_reply("0,{300.5,-2,10,45,0,0},GetPose();").numbers()[:4] == [300.5, -2, 10, 45]
    with pytest.raises(ValueError, match="error id"):
        parse_reply("OK,{},GetPose();")
    assert command("MovL", 1.0, 2, (3.5, -0.1), SpeedL=10) == "MovL(1,2,{3.5,-0.1},SpeedL=10)"
    assert float(command("MovL", 330.1234567890123)[5:-1]) == 330.1234567890123            # round-trips


def test_feedback_packets_round_trip_and_resync_after_garbage():
    packet = fb.encode(fb.Feedback(5, 123, (1.0, 2.0, 3.0, 4.0), (300.0, 0.0, -20.0, 0.0), False, True))
    assert len(packet) == 1440 and fb.decode(packet).pose == (300.0, 0.0, -20.0, 0.0)
    stream = b"\x01\x02junk" + packet
    assert stream[fb.resync_offset(stream):] == packet
    with pytest.raises(ValueError, match="sync"):
        fb.decode(b"\x00" * 1440)


@pytest.mark.parametrize("fake", [{"fake": {"split_replies": True}}, {"fake": {"six_value_poses": True}}],
                         indirect=True, ids=["replies in pieces", "old firmware's six values"])
def test_connect_enable_tool_and_move(fake):
    with client(fake) as r:
        assert r.state().mode == "disabled" and r.state().alarms == ()
        r.enable()
        r.set_tool(Tool(59.45, 4.9, 0.0))
        r.move_to(Pose(330.0, 0.0, -20.0, 0.0))
        assert r.pose()[:3] == pytest.approx((330.0, 0.0, -20.0), abs=1e-5)
        assert r.tool == Tool(59.45, 4.9, 0.0) and fake.robot.tool == Tool(59.45, 4.9, 0.0)
        assert r.feedback().pose[:3] == pytest.approx((330.0, 0.0, -20.0), abs=1e-5)
    assert "SpeedFactor(10)" in fake.commands                   # the envelope's slow default


@pytest.mark.parametrize("fake", [{"sim": {"alarm_after_moves": 2}}], indirect=True)
def test_an_alarm_mid_move_names_its_id_and_waits_for_the_technician(fake):
    with client(fake) as r:
        r.enable()
        r.move_to(Pose(330.0, 0.0, -20.0, 0.0))
        with pytest.raises(RobotAlarm, match="alarm 112: collision detected") as err:
            r.move_to(Pose(331.0, 0.0, -20.0, 0.0))
        assert err.value.alarm_id == 112 and "ClearError" in err.value.todo
        assert r.state().alarm == (112, "collision detected") and not r.state().enabled
        assert "ClearError()" not in fake.commands                 # never cleared silently
        with pytest.raises(RobotAlarm):
            r.move_to(Pose(331.0, 0.0, -20.0, 0.0))
        r.clear_alarm()
        r.move_to(Pose(331.0, 0.0, -20.0, 0.0))
        assert r.pose()[0] == pytest.approx(331.0)


def test_an_emergency_stop_cannot_be_cleared_away(fake):
    with client(fake) as r:
        r.enable()
        fake.raise_alarm(85)
        with pytest.raises(RobotAlarm, match="emergency stop") as err:
            r.move_to(Pose(330.0, 0.0, -20.0, 0.0))
        assert "release the emergency stop" in err.value.todo
        with pytest.raises(DeviceError, match="ClearError"):
            r.clear_alarm()


@pytest.mark.parametrize("fake", [{"fake": {"drop_feedback_after_s": 0.3}}], indirect=True)
def test_a_dropped_feedback_link_is_noticed_and_reconnect_is_offered(fake):
    with client(fake) as r:
        r.enable()
        r.move_to(Pose(330.0, 0.0, -20.0, 0.0))
        fake.clock.sleep(1.5)
        with pytest.raises(LinkLost, match="feedback link on port 30004 dropped") as err:
            r.move_to(Pose(331.0, 0.0, -20.0, 0.0))
        assert "reconnect" in err.value.todo and not r.state().connected
        assert not any(c.startswith("MovL(331") for c in fake.commands)
        fake.faults.drop_feedback_after_s = None
        r.reconnect()
        r.move_to(Pose(331.0, 0.0, -20.0, 0.0))


@pytest.mark.parametrize("fake", [{"fake": {"drop_dashboard_after": 12}}], indirect=True)
def test_a_dropped_dashboard_link_is_a_link_lost_naming_the_port(fake):
    with client(fake) as r:
        r.enable()
        with pytest.raises(LinkLost, match="dashboard"):
            for i in range(20):
                r.move_to(Pose(330.0 + i, 0.0, -20.0, 0.0))
        with pytest.raises(LinkLost, match="dashboard link is down"):
            r.pose()
        fake.faults.drop_dashboard_after = None
        r.reconnect()
        assert r.state().mode_id == 5


@pytest.mark.parametrize("fake", [{"sim": {"link_drop_after_moves": 3}}], indirect=True)
def test_a_pulled_cable_drops_every_link_and_the_move_runs_after_reconnecting(fake):
    with client(fake) as r:
        r.enable()
        r.move_to(Pose(330.0, 0.0, -20.0, 0.0))
        r.move_to(Pose(331.0, 0.0, -20.0, 0.0))
        with pytest.raises(LinkLost, match="motion link on port 30003 dropped"):
            r.move_to(Pose(332.0, 0.0, -20.0, 0.0))
        assert not r.state().connected
        r.reconnect()
        r.enable()
        r.move_to(Pose(332.0, 0.0, -20.0, 0.0))
        assert fake.robot.pose().x_mm == pytest.approx(332.0)


@pytest.mark.parametrize("fake", [{"fake": {"stall_mm": 0.5}}], indirect=True)
def test_a_move_that_ends_short_of_its_target_is_an_error_and_the_robot_is_stopped(fake):
    with client(fake) as r:
        r.enable()
        with pytest.raises(DeviceError, match="ended 0.500 mm from its target"):
            r.move_to(Pose(330.0, 0.0, -20.0, 0.0))
        assert "ResetRobot()" in fake.commands


@pytest.mark.parametrize("fake", [{"fake": {"echo_only": True}}], indirect=True)
def test_an_echo_only_firmware_is_named_not_a_crash(fake):
    with pytest.raises(DeviceError, match=r"RobotMode\(\) answered '', expected 1 value\(s\).*firmware 1.5.6"):
        client(fake).state()


def test_nothing_answers_is_a_clear_connect_error():
    with pytest.raises(LinkLost, match="cannot connect to the dashboard port 127.0.0.1:9"):
        MG400("127.0.0.1", Ports(9, 9, 9), timeout_s=0.5).connect()


def test_a_refused_command_names_the_controllers_error(fake):
    with client(fake) as r:
        with pytest.raises(DeviceError, match=r"User\(3\) failed \(-1.*calibrate it"):
            r.set_user(3)
        with pytest.raises(DeviceError, match=r"MovL refused \(-1"):
            r.move_to(Pose(330.0, 0.0, -20.0, 0.0))                 # not enabled yet
        assert parse_reply(fake.answer("Mov(1,2)")).error_id == -10000


class Controller:
    """Stands in for a controller on all three ports: answers every command, keeps every motion
    command sent, and reports the arm at the last target it was sent."""

    def __init__(self):
        self.sent: list[str] = []
        self.pose = (330.0, 0.0, -20.0, 0.0)

    def port(self, feedback=False):
        return _Feedback(self) if feedback else _Commands(self)


class _Commands:
    closed = False

    def __init__(self, c):
        self.c = c

    def feed(self, data):
        text = data.decode()
        if text.startswith(("MovL", "MovJ", "JointMovJ")):
            self.c.sent.append(text)
            self.c.pose = tuple(float(v) for v in text[text.index("(") + 1:-1].split(","))
        if text.startswith("GetPose"):
            return [f"0,{{{','.join(map(str, self.c.pose))}}},GetPose();".encode()]
        if text.startswith("RobotMode"):
            return [b"0,{5},RobotMode();"]
        return [f"0,{{}},{text};".encode()]

    def push(self, now):
        return []

    def next_push_s(self, now):
        return None


class _Feedback(_Commands):
    due = 0.0

    def feed(self, data):
        return []

    def push(self, now):
        if now < self.due:
            return []
        self.due = now + 0.008
        return [fb.encode(fb.Feedback(5, 0, (0.0,) * 4, self.c.pose, False, True))]

    def next_push_s(self, now):
        return max(self.due - now, 0.0)


ENVELOPE = Envelope(floor_z_mm=-90.0, max_step_mm=120.0, max_correction_mm=5.0)


def _gated():
    c = Controller()
    wire = MemoryWire({29999: c.port, 30003: c.port, 30004: lambda: c.port(feedback=True)}, FakeClock())
    return c, MG400("192.0.2.1", envelope=ENVELOPE, connect=wire.connect, clock=wire.clock).connect(), wire.clock


GATED = _gated()


@settings(max_examples=1000, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.floats(-600, 600), st.floats(-600, 600), st.floats(-250, 250), st.floats(-400, 400),
       st.one_of(st.none(), st.tuples(st.floats(-8, 8), st.floats(-8, 8), st.floats(-8, 8))),
       st.sampled_from([Tool(), Tool(59.45, 4.9, 0.0), Tool(40.0, -15.0, -30.0)]))
def test_no_motion_outside_the_envelope_reaches_a_socket(x, y, z, r, correction, tool):
    c, robot, clock = GATED
    c.sent.clear()
    c.pose = (330.0, 0.0, -20.0, 0.0)
    clock.sleep(0.01)                        # the feedback port has reported the arm back there
    robot.set_tool(tool)
    target = Pose(x, y, z, r)
    desired = None if correction is None else Pose(x - correction[0], y - correction[1], z - correction[2], r)
    try:
        robot.move_to(target, desired)
        refused = False
    except MoveRefused:
        refused = True
    assert len(c.sent) == (0 if refused else 1)
    for cmd in c.sent:
        values = [float(v) for v in cmd[cmd.index("(") + 1:-1].split(",")]
        ENVELOPE.check_move(Pose(*values), tool, Pose(330, 0, -20, 0), desired)   # raises if outside
        assert ENVELOPE.z_mm[0] <= values[2] and values[2] >= ENVELOPE.floor_z_mm


def test_over_tcp_a_move_returns_only_once_the_arm_has_arrived():
    cell = SimCell.create(0, bare=True, seconds_per_move=0.05)          # an arm that takes its time
    with FakeMG400(cell) as fake, MG400("127.0.0.1", Ports(*fake.ports), timeout_s=2.0).connect() as r:
        r.enable()
        for x in (330.0, 331.0, 332.0):
            r.move_to(Pose(x, 0.0, -20.0, 0.0))
            assert fake.robot.pose().x_mm == pytest.approx(x)           # Sync() waited for the queue
    assert math.isfinite(fake.robot.pose().x_mm) and np.isfinite(fake.robot.joints()).all()


@pytest.mark.parametrize("fake, said", [({"fake": {"garbled": (("RobotMode", "5.9"),)}}, "RobotMode\\(\\) answered 5.9"),
                                        ({"fake": {"garbled": (("RobotMode", "1e400"),)}}, "not 1 plausible"),
                                        ({"fake": {"garbled": (("GetPose", "1e400,0,0,0"),)}}, "GetPose")],
                         indirect=["fake"])
def test_a_garbled_reply_is_a_device_error_naming_it(fake, said):
    with pytest.raises(DeviceError, match=said):
        r = client(fake)
        r.state()
        r.pose()
