"""A Dobot MG400 over TCP/IP behind the `Robot` protocol.

Dashboard (29999) for state, tools and alarms; motion (30003) for queued moves and `Sync()`;
feedback (30004) read on a thread, so a dead link is noticed even while nothing is asked.
Policy lives here, wire details in `wire.py`: every motion passes the safety envelope before
any byte is written, every call has a timeout, an alarm becomes a `RobotAlarm` naming its
id and meaning, and recovery (`clear_alarm`, `reconnect`) is offered, never done silently.
Built against the documented protocol (mg400-interfaces.md) and tested against the fake
controller in `fake.py`; not yet run against a real arm.
"""

from __future__ import annotations

import math
import socket
import threading
import time
from dataclasses import dataclass

from mgtui.core.kinematics import Pose, Tool
from mgtui.devices.mg400 import codes
from mgtui.devices.mg400.feedback import PACKET_BYTES, Feedback, decode, resync_offset
from mgtui.devices.mg400.wire import Reply, ReplyFramer, command, error_meaning, parse_reply
from mgtui.devices.safety import Envelope
from mgtui.errors import DeviceError, LinkLost, RobotAlarm

RECONNECT_TODO = "check the cable and the controller's power, then reconnect (resuming the session reconnects)"
FEEDBACK_STALE_S = 1.0
"""Feedback older than this means the feedback link is gone (the controller pushes every 8 ms)."""
ARRIVAL_TOL_MM = 0.1
ARRIVAL_WAIT_S = 2.0
"""After Sync(), the feedback pose must come within ARRIVAL_TOL_MM of the target within this."""


@dataclass(frozen=True)
class Ports:
    dashboard: int = 29999
    motion: int = 30003
    feedback: int = 30004


class _Channel:
    """One command port: a command out, its framed reply back, within a timeout."""

    def __init__(self, device: str, label: str, host: str, port: int, timeout_s: float) -> None:
        self.device, self.label, self.host, self.port, self.timeout_s = device, label, host, port, timeout_s
        self._sock: socket.socket | None = None
        self._framer = ReplyFramer()
        self._lock = threading.Lock()

    def connect(self) -> None:
        try:
            self._sock = socket.create_connection((self.host, self.port), timeout=self.timeout_s)
        except OSError as exc:
            raise LinkLost(f"{self.device}: cannot connect to the {self.label} port {self.host}:{self.port} ({exc})",
                           "check the address, that the controller is on and in TCP/IP mode "
                           "(DobotStudio Pro → Remote Control), and the ports") from None
        self._sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self._framer = ReplyFramer()

    @property
    def is_open(self) -> bool:
        return self._sock is not None

    def close(self) -> None:
        if self._sock is not None:
            try:
                self._sock.close()
            finally:
                self._sock = None

    def call(self, text: str, timeout_s: float | None = None) -> Reply:
        with self._lock:
            if self._sock is None:
                raise LinkLost(f"{self.device}: the {self.label} link is down", RECONNECT_TODO)
            try:
                self._sock.sendall(text.encode("ascii"))
                reply = self._read(timeout_s or self.timeout_s)
            except (TimeoutError, socket.timeout):
                self.close()          # a late reply would be taken for the next one's
                raise LinkLost(f"{self.device}: no reply to {text} on the {self.label} port within "
                               f"{timeout_s or self.timeout_s:g} s", RECONNECT_TODO) from None
            except OSError as exc:
                self.close()
                raise LinkLost(f"{self.device}: the {self.label} link dropped ({exc})", RECONNECT_TODO) from None
        try:
            return parse_reply(reply)
        except ValueError as exc:
            raise DeviceError(f"{self.device}: unreadable reply on the {self.label} port: {exc}",
                              "check the controller's firmware (≥ 1.5.6 answers with values)") from None

    def _read(self, timeout_s: float) -> str:
        deadline = time.monotonic() + timeout_s
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError
            self._sock.settimeout(left)
            data = self._sock.recv(4096)
            if not data:
                raise ConnectionResetError("closed by the controller")
            replies = self._framer.feed(data)
            if replies:
                return replies[0]       # one command in flight at a time: nothing else can follow


class MG400:
    """Connect, enable, move. Call `close()` (or use `with`) to leave the robot stopped."""

    def __init__(self, host: str, ports: Ports = Ports(), envelope: Envelope = Envelope(),
                 timeout_s: float = 5.0, move_timeout_s: float = 60.0, tool_index: int = 1,
                 name: str | None = None) -> None:
        self.host = host
        self.ports = ports
        self.envelope = envelope
        self.move_timeout_s = move_timeout_s
        self.tool_index = tool_index
        self.name = name or f"MG400 at {host}"
        self.dashboard = _Channel(self.name, "dashboard", host, ports.dashboard, timeout_s)
        self.motion = _Channel(self.name, "motion", host, ports.motion, timeout_s)
        self._tool = Tool()
        self._feedback: Feedback | None = None
        self._feedback_at = 0.0
        self._feedback_count = 0
        self._feedback_error = ""
        self._feedback_sock: socket.socket | None = None
        self._feedback_stop = threading.Event()
        self._feedback_thread: threading.Thread | None = None
        self.timeout_s = timeout_s

    # --- connection ---------------------------------------------------------------------
    def connect(self) -> "MG400":
        """Open the three links, set user frame 0 and the envelope's default speed (not enabled)."""
        self.dashboard.connect()
        self.motion.connect()
        self._start_feedback()
        self.set_speed(self.envelope.default_speed_percent)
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
    def mode(self) -> int:
        return int(self._values("RobotMode", 1)[0])

    def alarms(self) -> list[tuple[int, str]]:
        """Every active alarm id with its meaning (empty: none)."""
        r = self.dashboard.call(command("GetErrorID"))
        self._ok(r, "GetErrorID()")
        return [(a, codes.alarm_meaning(a)) for a in codes.parse_error_ids(r.values)]

    def pose(self) -> Pose:
        return Pose(*self._values("GetPose", 4))

    def joints(self) -> tuple[float, float, float, float]:
        return tuple(self._values("GetAngle", 4))

    def feedback(self) -> Feedback:
        """The latest real-time packet; LinkLost if the feedback link has gone quiet."""
        if self._feedback is None or time.monotonic() - self._feedback_at > FEEDBACK_STALE_S:
            why = f" ({self._feedback_error})" if self._feedback_error else ""
            raise LinkLost(f"{self.name}: the feedback link on port {self.ports.feedback} is silent{why}",
                           RECONNECT_TODO)
        return self._feedback

    @property
    def tool(self) -> Tool:
        return self._tool

    @property
    def connected(self) -> bool:
        """All three links up (the feedback one still talking)."""
        fresh = self._feedback is not None and time.monotonic() - self._feedback_at <= FEEDBACK_STALE_S
        return self.dashboard.is_open and self.motion.is_open and fresh

    # --- commands -------------------------------------------------------------------------
    def enable(self) -> None:
        r = self.dashboard.call(command("EnableRobot"))
        if r.error_id != 0:
            self._raise_if_alarm()
            raise DeviceError(f"{self.name}: EnableRobot() refused ({r.error_id}: {error_meaning(r.error_id)})",
                              "switch the controller to TCP/IP mode in DobotStudio Pro and clear any alarm")

    def set_speed(self, percent: int) -> None:
        self.envelope.check_speed(percent, self.name)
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
        """Gate, queue a MovL, wait for `Sync()`, then read the mode: an alarm raises."""
        target = Pose(*(float(v) for v in pose))
        self.envelope.check_move(target, self._tool, self.pose(), desired, self.name)
        self.feedback()
        self._raise_if_alarm()
        r = self.motion.call(command("MovL", *target))
        if r.error_id != 0:
            raise DeviceError(f"{self.name}: MovL refused ({r.error_id}: {error_meaning(r.error_id)})",
                              "enable the robot (and check it is in TCP/IP mode), then resume")
        try:
            done = self.motion.call(command("Sync"), self.move_timeout_s)
        except LinkLost:
            self._stop_quietly()
            raise
        self._raise_if_alarm()
        if done.error_id != 0:
            self._stop_quietly()
            raise DeviceError(f"{self.name}: Sync() failed ({done.error_id}: {error_meaning(done.error_id)}), "
                              "the move may not have finished", "check the robot, then resume the session")
        self._await_arrival(target)

    def _await_arrival(self, target: Pose) -> None:
        """The feedback port's pose, in a packet sent after Sync() answered, must be on the target."""
        after = self._feedback_count
        deadline = time.monotonic() + ARRIVAL_WAIT_S
        while time.monotonic() < deadline:
            if self._feedback_count > after:
                off = math.dist(self._feedback.pose[:3], target[:3])
                if off <= ARRIVAL_TOL_MM:
                    return
            time.sleep(0.002)
        fb = self.feedback()
        off = math.dist(fb.pose[:3], target[:3])
        self._stop_quietly()
        raise DeviceError(f"{self.name}: the move ended {off:.3f} mm from its target (feedback pose "
                          f"{tuple(round(v, 3) for v in fb.pose[:3])})",
                          "check for an obstacle or a stalled joint, then resume the session")

    def jog(self, axis: str, step: float) -> None:
        """One gated step along x, y, z (mm) or r (deg) of the base frame."""
        i = "xyzr".index(axis)
        p = list(self.pose())
        p[i] += step
        self.move_to(Pose(*p))

    # --- internals ------------------------------------------------------------------------
    def _values(self, name: str, n: int) -> list[float]:
        """The first `n` numbers of a dashboard query's reply (older firmware sends more)."""
        r = self.dashboard.call(command(name))
        self._ok(r, f"{name}()")
        values = r.numbers()
        if len(values) < n:
            raise DeviceError(f"{self.name}: {name}() answered {r.values!r}, expected {n} value(s)",
                              "update the controller to firmware 1.5.6 or later (earlier ones only echo)")
        return values[:n]

    def _ok(self, r: Reply, what: str, todo: str = "") -> None:
        if r.error_id != 0:
            raise DeviceError(f"{self.name}: {what} failed ({r.error_id}: {error_meaning(r.error_id)})",
                              todo or "check the controller's state in DobotStudio Pro")

    def _raise_if_alarm(self) -> None:
        if self.mode() != codes.MODE_ERROR:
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

    def _start_feedback(self) -> None:
        try:
            sock = socket.create_connection((self.host, self.ports.feedback), timeout=self.timeout_s)
        except OSError as exc:
            raise LinkLost(f"{self.name}: cannot connect to the feedback port {self.host}:{self.ports.feedback} "
                           f"({exc})", RECONNECT_TODO) from None
        self._feedback_sock = sock
        self._feedback_stop.clear()
        self._feedback_error = ""
        self._feedback_thread = threading.Thread(target=self._read_feedback, args=(sock,), daemon=True)
        self._feedback_thread.start()
        deadline = time.monotonic() + self.timeout_s
        while self._feedback is None and time.monotonic() < deadline and not self._feedback_error:
            time.sleep(0.005)
        self.feedback()

    def _read_feedback(self, sock: socket.socket) -> None:
        buf = b""
        sock.settimeout(0.5)
        while not self._feedback_stop.is_set():
            try:
                data = sock.recv(4 * PACKET_BYTES)
            except (TimeoutError, socket.timeout):
                continue
            except OSError as exc:
                self._feedback_error = str(exc)
                return
            if not data:
                self._feedback_error = "closed by the controller"
                return
            buf += data
            while len(buf) >= PACKET_BYTES:
                try:
                    self._feedback = decode(buf[:PACKET_BYTES])
                    self._feedback_at = time.monotonic()
                    self._feedback_count += 1
                    buf = buf[PACKET_BYTES:]
                except ValueError:
                    buf = buf[resync_offset(buf):]      # lost sync: skip to the next packet's start

    def _close_links(self) -> None:
        self._feedback_stop.set()
        if self._feedback_sock is not None:
            self._feedback_sock.close()
            self._feedback_sock = None
        if self._feedback_thread is not None:
            self._feedback_thread.join(timeout=1.0)
        self._feedback = None
        self.dashboard.close()
        self.motion.close()
