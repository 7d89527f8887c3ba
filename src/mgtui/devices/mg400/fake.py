"""A fake MG400 that speaks the controller's protocol, with a simulated arm behind it.

Dashboard (29999) and motion (30003) answer `ErrorID,{values},Echo;`; motion commands queue
and run one after another on the simulated arm (RobotMode 7 while they run, 9 after an alarm,
the queue halted until `ClearError()` and `Continue()`); `Sync()` answers once the queue is idle
or halted; feedback (30004) pushes the 1440-byte packet every 8 ms. Faults a real cell shows can
be switched on: replies split into small pieces, alarms mid-move and a pulled cable (the
simulator's `SimFaults`), a dropped dashboard or feedback link, a stalled joint.

Two ways to reach it: `serve()` on loopback TCP ports (a queue thread runs the moves, as the
controller does while the client waits in `Sync()`), or `wire()` for a client in this process
(no sockets, no threads: `Sync()` runs the queue before it answers).

Differences from the real controller, on purpose: `Tool(i)` and `User(i)` take effect at
once instead of queuing, only user frame 0 exists, and `MovJ`/`MovL` land the same way. The
wire is bytes and any bytes are survived: what does not frame as a command (a newline inside
brackets, brackets that do not match, bytes that are not printable ASCII) is answered
COMMAND_ERROR with its bytes escaped in the echo, and a command over MAX_COMMAND_BYTES is
answered so and the connection closed.
"""

from __future__ import annotations

import logging
import re
import threading
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from mgtui.core import kinematics as kin
from mgtui.core.kinematics import Pose, Tool
from mgtui.devices.mg400 import codes
from mgtui.devices.mg400.feedback import Feedback, encode
from mgtui.devices.mg400.wire import MAX_COMMAND_BYTES, CommandFramer, echo_text
from mgtui.devices.sim import SimCell
from mgtui.devices.sim.loopback import LoopbackServer
from mgtui.devices.sim.memory import MemoryWire
from mgtui.devices.transport import SYSTEM_CLOCK, Clock
from mgtui.errors import LinkLost, RobotAlarm

FEEDBACK_PERIOD_S = 0.008
PIECE_BYTES = 3
_CALL = re.compile(r"^\s*(\w+)\s*\((.*)\)\s*$", re.S)
DASHBOARD, MOTION, FEEDBACK = "dashboard", "motion", "feedback"
COMMAND_ERROR = -10000
"""The controller's answer to a command it does not know (G4 §5); the fake's to any bytes that are not one."""
_log = logging.getLogger(__name__)


@dataclass
class FakeFaults:
    split_replies: bool = False
    """Send every reply in pieces of a few bytes (TCP may do this to any reply)."""
    drop_dashboard_after: int | None = None
    """Close the dashboard connection instead of answering this command number (1-based)."""
    stall_mm: float = 0.0
    """The feedback port reports the arm this far short in z of where it was sent (a joint
    held back without an alarm)."""
    six_value_poses: bool = False
    """Answer GetPose/GetAngle with six values, as firmware before 1.6 does."""
    drop_feedback_after_s: float | None = None
    """Stop pushing feedback and close the port this long after a client connects."""
    echo_only: bool = False
    """Answer queries with an empty value block, as firmware before 1.5.6 does (it only echoes)."""
    garbled: tuple[tuple[str, str], ...] = ()
    """(command name, value block) pairs answered with that block instead: a reply damaged on the
    line or by a firmware bug, e.g. ("RobotMode", "5.9") or ("GetPose", "1e400,0,0,0")."""


@dataclass
class _State:
    mode: int = codes.MODE_DISABLED
    speed_percent: int = 100
    tools: dict = field(default_factory=lambda: {0: Tool()})
    alarm_ids: list = field(default_factory=list)
    queue: deque = field(default_factory=deque)
    halted: bool = False
    busy: bool = False


class FakeMG400:
    """Point an `MG400` client (or `mgtui probe robot`) at `serve()`'s ports or at `wire()`."""

    def __init__(self, cell: SimCell, faults: FakeFaults | None = None, clock: Clock = SYSTEM_CLOCK) -> None:
        if cell.robot.envelope is not None:
            raise ValueError("the fake MG400 needs a bare simulated arm (SimCell.create(..., bare=True))")
        self.cell = cell
        self.robot = cell.robot
        self.faults = faults or FakeFaults()
        self.clock = clock
        self._state = _State()
        self.lock = threading.RLock()
        self._queue_ready = threading.Condition(self.lock)
        self._stop = threading.Event()
        self._runner: threading.Thread | None = None
        self._servers: list[LoopbackServer] = []
        self._cable = 0
        """Counts cable pulls: a conversation from before the last one has hung up."""
        self._dashboard_count = 0
        self.host = "127.0.0.1"
        self.ports: tuple[int, int, int] = (0, 0, 0)
        """(dashboard, motion, feedback) as served (set by `serve`)."""
        self.commands: list[str] = []
        """Every command received, in order (tests read it)."""

    # --- lifecycle -----------------------------------------------------------------------
    def serve(self, host: str = "127.0.0.1", ports: tuple[int, int, int] = (0, 0, 0)) -> "FakeMG400":
        """Listen on loopback (a 0 asks for any free port) and run the queue on a thread."""
        self._servers = [LoopbackServer(lambda kind=kind: self.conversation(kind), host, port, self.clock).start()
                         for kind, port in zip((DASHBOARD, MOTION, FEEDBACK), ports)]
        self.host, self.ports = host, tuple(s.port for s in self._servers)
        self._runner = threading.Thread(target=self._run_queue, daemon=True)
        self._runner.start()
        return self

    def wire(self, ports: tuple[int, int, int] = (29999, 30003, 30004)) -> MemoryWire:
        """A connection factory for a client in this process, on these port numbers."""
        self.ports = ports
        return MemoryWire({p: (lambda kind=kind: self.conversation(kind))
                           for kind, p in zip((DASHBOARD, MOTION, FEEDBACK), ports)}, self.clock)

    def stop(self) -> None:
        self._stop.set()
        with self._queue_ready:
            self._queue_ready.notify_all()
        for s in self._servers:
            s.stop()
        if self._runner is not None:
            self._runner.join(timeout=2.0)

    def __enter__(self) -> "FakeMG400":
        return self.serve()

    def __exit__(self, *exc) -> None:
        self.stop()

    def raise_alarm(self, alarm_id: int) -> None:
        """An alarm from outside (an e-stop pressed, a collision): the queue halts."""
        with self.lock:
            self._set_alarm(alarm_id)

    def conversation(self, kind: str):
        """One connection's side of the controller on the `kind` port."""
        with self.lock:
            if not self.robot.state().connected:          # the cable is back in: the controller answers
                self.robot.reconnect()
            return _Feedback(self) if kind == FEEDBACK else _Commands(self, kind == DASHBOARD)

    # --- controller ----------------------------------------------------------------------
    def _mode(self) -> int:
        st = self._state
        if st.alarm_ids:
            return codes.MODE_ERROR
        if st.mode == codes.MODE_ENABLED and (st.busy or (st.queue and not st.halted)):
            return codes.MODE_RUNNING
        return st.mode

    def _set_alarm(self, alarm_id: int) -> None:
        st = self._state
        if alarm_id not in st.alarm_ids:
            st.alarm_ids.append(alarm_id)
        st.halted = True
        self._queue_ready.notify_all()

    def feedback(self) -> Feedback:
        st = self._state
        x, y, z, r = self.robot.pose()
        pose = (x, y, z - self.faults.stall_mm, r)
        return Feedback(self._mode(), int(self.clock.monotonic() * 1000), self.robot.joints(), pose,
                        bool(st.alarm_ids), st.mode != codes.MODE_DISABLED)

    def answer(self, text: str) -> str:
        m = _CALL.match(text)
        if not m:
            return f"{COMMAND_ERROR},{{}},{text};"
        name, raw = m.group(1), m.group(2)
        handler = getattr(self, "_cmd_" + name.lower(), None)
        if handler is None:
            return f"{COMMAND_ERROR},{{}},{text};"
        try:
            args = _split_args(raw)
            with self.lock:
                err, values = handler(*args)
        except TypeError:
            return f"-20000,{{}},{text};"
        except ValueError:
            return f"-30001,{{}},{text};"
        if self.faults.echo_only:
            values = ""
        values = dict(self.faults.garbled).get(name, values)
        return f"{err},{{{values}}},{text};"

    def _cmd_sync(self):
        """Answers once the queue is done (or halted by an alarm or a pause)."""
        while not self._stop.is_set():
            st = self._state
            if st.halted or (not st.queue and not st.busy):
                return 0, ""
            if self._runner is None:
                self._run_next()
            else:
                self._queue_ready.wait(0.05)
        return -1, ""

    def _run_queue(self) -> None:
        while not self._stop.is_set():
            with self._queue_ready:
                if not self._runnable():
                    self._queue_ready.wait(0.05)
                    continue
            self._run_next()

    def _runnable(self) -> bool:
        st = self._state
        return bool(st.queue) and not st.halted and st.mode == codes.MODE_ENABLED and not st.alarm_ids

    def _run_next(self) -> None:
        with self._queue_ready:
            if not self._runnable():
                return
            st = self._state
            job = st.queue.popleft()
            st.busy = True
        try:
            job()
        except RobotAlarm as exc:
            with self.lock:
                self._set_alarm(exc.alarm_id)
        except LinkLost:                       # the arm's cable was pulled: every connection drops
            with self.lock:
                self._cable += 1
                st.queue.clear()
        finally:
            with self._queue_ready:
                st.busy = False
                self._queue_ready.notify_all()

    def _enqueue(self, job) -> tuple[int, str]:
        st = self._state
        if st.mode != codes.MODE_ENABLED:
            return -1, ""
        st.queue.append(job)
        self._queue_ready.notify_all()
        return 0, ""

    def _move_job(self, pose: Pose):
        return lambda: self.robot.move_to(pose)      # the bare arm alarms (17) on an unreachable target

    # dashboard
    def _cmd_enablerobot(self, *load):
        if self._state.alarm_ids:
            return -1, ""
        self._state.mode = codes.MODE_ENABLED
        return 0, ""

    def _cmd_disablerobot(self):
        self._state.mode = codes.MODE_DISABLED
        self._state.queue.clear()
        return 0, ""

    def _cmd_clearerror(self):
        st = self._state
        if any(a in codes.NEEDS_CAUSE_FIXED for a in st.alarm_ids):
            return -1, ""
        st.alarm_ids.clear()
        self.robot.clear_alarm()
        return 0, ""

    def _cmd_continue(self):
        if self._state.alarm_ids:
            return -1, ""
        self._state.halted = False
        self._queue_ready.notify_all()
        return 0, ""

    def _cmd_pause(self):
        self._state.halted = True
        return 0, ""

    def _cmd_resetrobot(self):
        self._state.queue.clear()
        return 0, ""

    def _cmd_emergencystop(self):
        self._state.queue.clear()
        self._state.mode = codes.MODE_DISABLED
        self._set_alarm(85)
        return 0, ""

    def _cmd_speedfactor(self, ratio):
        ratio = int(ratio)
        if not 1 <= ratio <= 100:
            return -40001, ""
        self._state.speed_percent = ratio
        return 0, ""

    def _cmd_user(self, index):
        return (0, "") if int(index) == 0 else (-1, "")

    def _cmd_tool(self, index):
        tool = self._state.tools.get(int(index))
        if tool is None:
            return -1, ""
        self.robot.set_tool(tool)
        return 0, ""

    def _cmd_settool(self, index, values):
        x, y, z, _r = (float(v) for v in _numbers(values))
        i = int(index)
        if not 0 <= i <= 9:
            return -40001, ""
        self._state.tools[i] = Tool(x, y, z)
        return 0, ""

    def _cmd_robotmode(self):
        return 0, str(self._mode())

    def _cmd_getpose(self, *frames):
        return 0, self._values(self.robot.pose())

    def _cmd_getangle(self):
        return 0, self._values(self.robot.joints())

    def _values(self, four) -> str:
        values = [*four, 0.0, 0.0] if self.faults.six_value_poses else list(four)
        return ",".join(f"{v:.6f}" for v in values)

    def _cmd_geterrorid(self):
        ids = ",".join(str(a) for a in self._state.alarm_ids)
        return 0, f"[[{ids}],[],[],[],[],[]]"

    def _cmd_positivesolution(self, j1, j2, j3, j4, user, tool):
        t = self._state.tools.get(int(tool), Tool())
        p = kin.forward(np.array([float(j1), float(j2), float(j3), float(j4)]), tool=t)
        return 0, ",".join(f"{v:.6f}" for v in p)

    def _cmd_inversesolution(self, x, y, z, r, user, tool, *near):
        t = self._state.tools.get(int(tool), Tool())
        try:
            q = kin.inverse(np.array([float(x), float(y), float(z), float(r)]), tool=t)
        except kin.Unreachable:
            return -1, ""
        return 0, ",".join(f"{v:.6f}" for v in q)

    # motion
    def _cmd_movl(self, x, y, z, r, *options):
        return self._enqueue(self._move_job(Pose(float(x), float(y), float(z), float(r))))

    _cmd_movj = _cmd_movl

    def _cmd_jointmovj(self, j1, j2, j3, j4, *options):
        p = kin.forward(np.array([float(j1), float(j2), float(j3), float(j4)]), tool=self.robot.tool)
        return self._enqueue(self._move_job(Pose(*(float(v) for v in p))))

    def _cmd_movejog(self, *axis):
        return 0, ""          # the fake does not jog continuously; a stop is always accepted


class _Commands:
    """A dashboard or motion connection: commands framed by `CommandFramer`; any bytes that are not one
    get a COMMAND_ERROR reply, and a command over MAX_COMMAND_BYTES one and a hang-up."""

    def __init__(self, fake: FakeMG400, dashboard: bool) -> None:
        self.fake, self.dashboard = fake, dashboard
        self._cable = fake._cable
        self._hung_up = False
        self._framer = CommandFramer()

    @property
    def closed(self) -> bool:
        return self._hung_up or self._cable != self.fake._cable

    def feed(self, data: bytes) -> list[bytes]:
        fake, replies = self.fake, []
        for frame in self._framer.feed(data):
            if frame.problem:
                _log.info("fake MG400: refused %r: %s", frame.raw[:80], frame.problem)
                replies.append(f"{COMMAND_ERROR},{{}},{echo_text(frame.raw)};".encode("ascii"))
                continue
            text = frame.raw.decode("ascii")
            if self.dashboard:
                fake._dashboard_count += 1
                if fake.faults.drop_dashboard_after == fake._dashboard_count:
                    self._hung_up = True
                    break
            fake.commands.append(text)
            reply = fake.answer(text).encode("ascii")
            if self.closed:                      # the cable was pulled while it ran
                break
            replies.append(reply)
        if self._framer.overflowed:
            _log.info("fake MG400: a command over %d bytes, hanging up", MAX_COMMAND_BYTES)
            self._hung_up = True
        if not fake.faults.split_replies:
            return [b"".join(replies)] if replies else []
        return [r[i:i + PIECE_BYTES] for r in replies for i in range(0, len(r), PIECE_BYTES)]

    def push(self, now: float) -> list[bytes]:
        return []

    def next_push_s(self, now: float) -> float | None:
        return None


class _Feedback:
    """The feedback connection: a packet every 8 ms, unasked."""

    def __init__(self, fake: FakeMG400) -> None:
        self.fake = fake
        self._cable = fake._cable
        self._started = self._due = fake.clock.monotonic()
        self._hung_up = False

    @property
    def closed(self) -> bool:
        return self._hung_up or self._cable != self.fake._cable

    def feed(self, data: bytes) -> list[bytes]:
        return []

    def push(self, now: float) -> list[bytes]:
        drop = self.fake.faults.drop_feedback_after_s
        if drop is not None and now - self._started > drop:
            self._hung_up = True
        if self.closed or now < self._due - 1e-9:
            return []
        self._due = now + FEEDBACK_PERIOD_S
        with self.fake.lock:
            return [encode(self.fake.feedback())]

    def next_push_s(self, now: float) -> float | None:
        return None if self.closed else max(self._due - now, 0.0)


def _split_args(raw: str) -> list[str]:
    """Split on commas outside braces: `1,{1,2,3,4}` → ['1', '{1,2,3,4}']; drop key=value options."""
    args, depth, cur = [], 0, ""
    for ch in raw:
        if ch == "," and depth == 0:
            args.append(cur.strip())
            cur = ""
            continue
        depth += ch == "{"
        depth -= ch == "}"
        cur += ch
    if cur.strip():
        args.append(cur.strip())
    return [a for a in args if "=" not in a]


def _numbers(block: str) -> list[float]:
    return [float(v) for v in re.findall(r"[-+]?\d*\.?\d+(?:[eE][-+]?\d+)?", block)]
