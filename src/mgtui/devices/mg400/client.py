"""A Dobot MG400 over TCP/IP behind the `Robot` protocol.

Dashboard (29999) for state, tools and alarms; motion (30003) for queued moves and `Sync()`;
feedback (30004), which the controller pushes every 8 ms, read when it is needed: what has
arrived is drained and the next whole packet taken, so a pose read from it is at most one
period old. Policy lives here, wire details in `wire.py`: every motion passes the safety
envelope before any byte is written, every call has a timeout, an alarm becomes a `RobotAlarm`
naming its id and meaning, and recovery (`clear_alarm`, `reconnect`) is offered, never done
silently. The connections and the clock are injected (devices/transport.py), so the tests run
against the fake controller in memory. Built against the documented protocol
(mg400-interfaces.md) and tested against `fake.py`; not yet run against a real arm.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from mgtui.core.kinematics import Pose, Tool
from mgtui.devices.mg400 import codes
from mgtui.devices.mg400.feedback import PACKET_BYTES, Feedback, decode, resync_offset
from mgtui.devices.mg400.wire import Reply, ReplyFramer, command, error_meaning, parse_reply
from mgtui.devices.protocols import RobotState
from mgtui.devices.safety import Envelope
from mgtui.devices.transport import SYSTEM_CLOCK, Clock, Connect, Connection, tcp_connect
from mgtui.errors import DeviceError, LinkLost, RobotAlarm

RECONNECT_TODO = "check the cable and the controller's power, then reconnect (resuming the session reconnects)"
FEEDBACK_STALE_S = 1.0
"""No feedback for this long means the feedback link is gone (the controller pushes every 8 ms)."""
DRAIN_READS = 64
"""Reads that take in what has arrived before a fresh packet is awaited (a few MB at most)."""
ARRIVAL_TOL_MM = 0.1
ARRIVAL_WAIT_S = 2.0
"""After Sync(), the feedback pose must come within ARRIVAL_TOL_MM of the target within this."""


@dataclass(frozen=True)
class Ports:
    dashboard: int = 29999
    motion: int = 30003
    feedback: int = 30004


class _Port:
    """One port of the controller; where this device's OSErrors become LinkLost."""

    def __init__(self, device: str, label: str, host: str, port: int, timeout_s: float, connect: Connect,
                 clock: Clock) -> None:
        self.device, self.label, self.host, self.port, self.timeout_s = device, label, host, port, timeout_s
        self._connect, self.clock = connect, clock
        self._conn: Connection | None = None

    def open(self) -> None:
        try:
            self._conn = self._connect(self.host, self.port, self.timeout_s)
        except OSError as exc:
            raise LinkLost(f"{self.device}: cannot connect to the {self.label} port {self.host}:{self.port} ({exc})",
                           "check the address, that the controller is on and in TCP/IP mode "
                           "(DobotStudio Pro → Remote Control), and the ports") from None

    @property
    def is_open(self) -> bool:
        return self._conn is not None

    def close(self) -> None:
        if self._conn is not None:
            try:
                self._conn.close()
            finally:
                self._conn = None

    def send(self, data: bytes) -> None:
        try:
            self._live().send(data)
        except OSError as exc:
            raise self._lost(str(exc)) from None

    def recv(self, timeout_s: float) -> bytes:
        """What arrived within `timeout_s`; TimeoutError if nothing; LinkLost if the link is gone."""
        try:
            data = self._live().recv(timeout_s)
        except TimeoutError:
            raise
        except OSError as exc:
            raise self._lost(str(exc)) from None
        if not data:
            raise self._lost("closed by the controller")
        return data

    def _live(self) -> Connection:
        if self._conn is None:
            raise LinkLost(f"{self.device}: the {self.label} link is down", RECONNECT_TODO)
        return self._conn

    def _lost(self, why: str) -> LinkLost:
        self.close()
        return LinkLost(f"{self.device}: the {self.label} link on port {self.port} dropped ({why})", RECONNECT_TODO)


class _CommandPort(_Port):
    """A command out, its framed reply back, within a timeout; one command in flight at a time."""

    def open(self) -> None:
        super().open()
        self._framer = ReplyFramer()

    def call(self, text: str, timeout_s: float | None = None) -> Reply:
        wait = timeout_s or self.timeout_s
        self.send(text.encode("ascii"))
        deadline = self.clock.monotonic() + wait
        while True:
            left = deadline - self.clock.monotonic()
            try:
                if left <= 0:
                    raise TimeoutError
                replies = self._framer.feed(self.recv(left))
            except TimeoutError:
                self.close()          # a late reply would be taken for the next one's
                raise LinkLost(f"{self.device}: no reply to {text} on the {self.label} port within {wait:g} s",
                               RECONNECT_TODO) from None
            except ValueError as exc:
                self.close()
                raise DeviceError(f"{self.device}: the {self.label} port sent {exc}: not an MG400's reply",
                                  "check the address and port are the MG400's (29999 dashboard, 30003 motion)") \
                    from None
            if replies:
                break
        try:
            return parse_reply(replies[0])
        except ValueError as exc:
            raise DeviceError(f"{self.device}: unreadable reply on the {self.label} port: {exc}",
                              "check the controller's firmware (≥ 1.5.6 answers with values)") from None


class _FeedbackPort(_Port):
    """The real-time packets, read on demand: what has arrived is taken in whole (the latest packet
    kept, the stream kept on its 1440-byte boundaries), and `fresh` waits for the next one."""

    def open(self) -> None:
        super().open()
        self._buf = b""
        self._count = 0
        self._heard = self.clock.monotonic()
        self.latest: Feedback | None = None

    def check(self) -> Feedback:
        """The latest packet, after taking in what has arrived; LinkLost if the port has been
        silent for FEEDBACK_STALE_S."""
        self._drain()
        if self.latest is None or self.clock.monotonic() - self._heard > FEEDBACK_STALE_S:
            raise self._lost(f"silent for more than {FEEDBACK_STALE_S:g} s")
        return self.latest

    def fresh(self) -> Feedback:
        """The first packet to finish arriving after this call: at most one period old."""
        self._drain()
        seen = self._count
        deadline = self.clock.monotonic() + FEEDBACK_STALE_S
        while self._count == seen:
            left = deadline - self.clock.monotonic()
            try:
                if left <= 0:
                    raise TimeoutError
                self._take(self.recv(left))
            except TimeoutError:
                raise self._lost(f"silent for more than {FEEDBACK_STALE_S:g} s") from None
        return self.latest

    def _drain(self) -> None:
        for _ in range(DRAIN_READS):
            try:
                self._take(self.recv(0.0))
            except TimeoutError:
                return

    def _take(self, data: bytes) -> None:
        self._buf += data
        self._heard = self.clock.monotonic()
        while len(self._buf) >= PACKET_BYTES:
            try:
                self.latest = decode(self._buf[:PACKET_BYTES])
            except ValueError:
                self._buf = self._buf[resync_offset(self._buf):]     # lost sync: on to the next packet
                continue
            self._buf = self._buf[PACKET_BYTES:]
            self._count += 1


class MG400:
    """Connect, enable, move. Call `close()` (or use `with`) to leave the robot stopped."""

    def __init__(self, host: str, ports: Ports = Ports(), envelope: Envelope = Envelope(),
                 timeout_s: float = 5.0, move_timeout_s: float = 60.0, tool_index: int = 1,
                 name: str | None = None, connect: Connect = tcp_connect, clock: Clock = SYSTEM_CLOCK) -> None:
        self.host = host
        self.ports = ports
        self._envelope = envelope
        self.move_timeout_s = move_timeout_s
        self.tool_index = tool_index
        self.name = name or f"MG400 at {host}"
        self.clock = clock
        self.dashboard = _CommandPort(self.name, "dashboard", host, ports.dashboard, timeout_s, connect, clock)
        self.motion = _CommandPort(self.name, "motion", host, ports.motion, timeout_s, connect, clock)
        self.feedback_port = _FeedbackPort(self.name, "feedback", host, ports.feedback, timeout_s, connect, clock)
        self._tool = Tool()
        self._motion_s = 0.0

    @property
    def envelope(self) -> Envelope:
        return self._envelope

    @property
    def tool(self) -> Tool:
        return self._tool

    # --- connection ---------------------------------------------------------------------
    def connect(self) -> "MG400":
        """Open the three links, set user frame 0 and the envelope's default speed (not enabled)."""
        self.dashboard.open()
        self.motion.open()
        self.feedback_port.open()
        self.feedback_port.fresh()
        self.set_speed(self._envelope.default_speed_percent)
        self.set_user(0)
        return self

    def reconnect(self) -> None:
        """Drop whatever is left of the links and open them again (offered after a LinkLost)."""
        self._close_links()
        self.connect()
        if self._tool != Tool():
            self.set_tool(self._tool)

    def close(self) -> None:
        """Stop the robot if it is moving, then release every link."""
        try:
            if self.dashboard.is_open and self.mode() in (codes.MODE_RUNNING, codes.MODE_JOG):
                self.dashboard.call(command("ResetRobot"))
        except (LinkLost, DeviceError):
            pass
        self._close_links()

    def __enter__(self) -> "MG400":
        return self.connect()

    def __exit__(self, *exc) -> None:
        self.close()

    # --- state ----------------------------------------------------------------------------
    def state(self) -> RobotState:
        if not (self.dashboard.is_open and self.motion.is_open and self.feedback_port.is_open):
            return RobotState(False, False, "not connected")
        try:
            self.feedback_port.check()
            mode = self.mode()
            alarms = tuple(self.alarms()) if mode == codes.MODE_ERROR else ()
        except LinkLost:
            return RobotState(False, False, "not connected")
        enabled = mode not in (codes.MODE_DISABLED, codes.MODE_ERROR, codes.MODE_POWERED_OFF)
        return RobotState(True, enabled, codes.ROBOT_MODES.get(mode, "unknown"), alarms, mode)

    def mode(self) -> int:
        value = self._values("RobotMode", 1)[0]
        if value != int(value):
            raise DeviceError(f"{self.name}: RobotMode() answered {value:g}, which is no robot mode",
                              "check the cable and the controller's firmware, then connect again")
        return int(value)

    def alarms(self) -> list[tuple[int, str]]:
        """Every active alarm id with its meaning (empty: none)."""
        r = self.dashboard.call(command("GetErrorID"))
        self._ok(r, "GetErrorID()")
        try:
            ids = codes.parse_error_ids(r.values)
        except ValueError as exc:
            raise DeviceError(f"{self.name}: GetErrorID() answered {exc}",
                              "check the cable and the controller's firmware, then connect again") from None
        return [(a, codes.alarm_meaning(a)) for a in ids]

    def pose(self) -> Pose:
        return Pose(*self._values("GetPose", 4))

    def joints(self) -> tuple[float, float, float, float]:
        return tuple(self._values("GetAngle", 4))

    def feedback(self) -> Feedback:
        """A fresh real-time packet; LinkLost if the feedback link has gone quiet."""
        return self.feedback_port.fresh()

    # --- commands -------------------------------------------------------------------------
    def enable(self) -> None:
        r = self.dashboard.call(command("EnableRobot"))
        if r.error_id != 0:
            self._raise_if_alarm()
            raise DeviceError(f"{self.name}: EnableRobot() refused ({r.error_id}: {error_meaning(r.error_id)})",
                              "switch the controller to TCP/IP mode in DobotStudio Pro and clear any alarm")

    def set_speed(self, percent: int) -> None:
        self._envelope.check_speed(percent, self.name)
        self._ok(self.dashboard.call(command("SpeedFactor", int(percent))), "SpeedFactor")

    def set_user(self, index: int) -> None:
        """Select a user frame calibrated in DobotStudio Pro (0: the base frame, mgtui's default;
        every pose mgtui sends and reads is then in that frame)."""
        self._ok(self.dashboard.call(command("User", int(index))), f"User({index})",
                 "the user frame does not exist on the controller: calibrate it in DobotStudio Pro")

    def set_tool(self, tool: Tool) -> None:
        """Store `tool` as the controller's tool `tool_index` and select it."""
        xyzr = (float(tool.x_mm), float(tool.y_mm), float(tool.z_mm), 0.0)
        self._ok(self.dashboard.call(command("SetTool", self.tool_index, xyzr)), "SetTool")
        self._ok(self.dashboard.call(command("Tool", self.tool_index)), "Tool")
        self._tool = tool

    def clear_alarm(self) -> None:
        """ClearError() then Continue(): what the technician chooses after fixing the cause."""
        self._ok(self.dashboard.call(command("ClearError")), "ClearError()",
                 "the alarm's cause is still there (an emergency stop pressed?): fix it first")
        self._ok(self.dashboard.call(command("Continue")), "Continue()")

    def move_to(self, pose: Pose, desired: Pose | None = None) -> None:
        """Gate (from where the feedback port has the arm), queue a MovL, wait for `Sync()`, then
        for a feedback packet on the target: an alarm, before or after, raises."""
        target = Pose(*(float(v) for v in pose))
        here = self.feedback_port.check().pose          # the arm stands still between moves
        self._envelope.check_move(target, self._tool, Pose(*here), desired, self.name)
        self._raise_if_alarm()
        started = self.clock.monotonic()
        r = self.motion.call(command("MovL", *target))
        if r.error_id != 0:
            raise DeviceError(f"{self.name}: MovL refused ({r.error_id}: {error_meaning(r.error_id)})",
                              "enable the robot (and check it is in TCP/IP mode), then resume")
        try:
            done = self.motion.call(command("Sync"), self.move_timeout_s)
        except LinkLost:
            self._stop_quietly()
            raise
        after = self.feedback_port.fresh()
        self._raise_if_alarm(after.robot_mode)
        if done.error_id != 0:
            self._stop_quietly()
            raise DeviceError(f"{self.name}: Sync() failed ({done.error_id}: {error_meaning(done.error_id)}), "
                              "the move may not have finished", "check the robot, then resume the session")
        self._await_arrival(target, after)
        self._motion_s += self.clock.monotonic() - started

    @property
    def motion_s(self) -> float:
        """Time from each MovL to its arrival on the feedback port, by this computer's clock."""
        return self._motion_s

    def _await_arrival(self, target: Pose, fb: Feedback) -> None:
        """The feedback port's pose, in a packet sent after Sync() answered (`fb` the first), must
        come onto the target."""
        deadline = self.clock.monotonic() + ARRIVAL_WAIT_S
        while True:
            off = math.dist(fb.pose[:3], target[:3])
            if off <= ARRIVAL_TOL_MM:
                return
            if self.clock.monotonic() >= deadline:
                break
            fb = self.feedback_port.fresh()
        self._stop_quietly()
        raise DeviceError(f"{self.name}: the move ended {off:.3f} mm from its target (feedback pose "
                          f"{tuple(round(v, 3) for v in fb.pose[:3])})",
                          "check for an obstacle or a stalled joint, then resume the session")

    # --- internals ------------------------------------------------------------------------
    def _values(self, name: str, n: int) -> list[float]:
        """The first `n` numbers of a dashboard query's reply (older firmware sends more)."""
        r = self.dashboard.call(command(name))
        self._ok(r, f"{name}()")
        values = r.numbers()
        if len(values) < n:
            raise DeviceError(f"{self.name}: {name}() answered {r.values!r}, expected {n} value(s)",
                              "update the controller to firmware 1.5.6 or later (earlier ones only echo)")
        if not all(math.isfinite(v) and abs(v) < 1e6 for v in values[:n]):
            raise DeviceError(f"{self.name}: {name}() answered {r.values!r}, not {n} plausible number(s)",
                              "check the cable and the controller's firmware, then connect again")
        return values[:n]

    def _ok(self, r: Reply, what: str, todo: str = "") -> None:
        if r.error_id != 0:
            raise DeviceError(f"{self.name}: {what} failed ({r.error_id}: {error_meaning(r.error_id)})",
                              todo or "check the controller's state in DobotStudio Pro")

    def _raise_if_alarm(self, mode: int | None = None) -> None:
        """RobotAlarm naming every active alarm if the controller is in alarm (`mode`: as a feedback
        packet sent after the last command reported it; None: ask the dashboard)."""
        if (self.mode() if mode is None else mode) != codes.MODE_ERROR:
            return
        found = self.alarms()
        alarm_id, meaning = found[0] if found else (0, "alarm state without an id")
        more = f" (and {', '.join(str(a) for a, _ in found[1:])})" if len(found) > 1 else ""
        todo = ("release the emergency stop, then clear the alarm" if alarm_id in codes.NEEDS_CAUSE_FIXED
                else "fix the cause, clear the alarm (ClearError, Continue) and resume the session")
        raise RobotAlarm(self.name, alarm_id, meaning + more, todo)

    def _stop_quietly(self) -> None:
        try:
            if self.dashboard.is_open:
                self.dashboard.call(command("ResetRobot"))
        except (LinkLost, DeviceError):
            pass

    def _close_links(self) -> None:
        self.feedback_port.close()
        self.dashboard.close()
        self.motion.close()
