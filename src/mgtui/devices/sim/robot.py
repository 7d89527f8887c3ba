"""A simulated MG400 behind the `Robot` protocol: nominal controller, hidden true arm, faults."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from mgtui.core import kinematics as kin
from mgtui.core.kinematics import Pose, Tool
from mgtui.devices.mg400 import codes
from mgtui.devices.protocols import RobotState
from mgtui.devices.safety import Envelope
from mgtui.devices.sim.robot_model import RobotErrorModel
from mgtui.errors import LinkLost, RobotAlarm


@dataclass
class SimFaults:
    """Hardware failures the simulator reproduces on purpose."""

    alarm_after_moves: int | None = None
    """Raise a collision alarm (id 112) on this move number (1-based)."""
    link_drop_after_moves: int | None = None
    """Drop the link on this move number; every later call raises LinkLost."""


MOVE_SETTLE_S = 1.0
LINEAR_MM_S = 100.0
"""The simulated arm's time for one move: MOVE_SETTLE_S (accelerating, settling, Sync() and the
feedback packet on target) plus its length at LINEAR_MM_S (an MG400's linear moves at the 10 %
speed a gathering uses). A model, not a measurement: a real cell's sessions carry its own clock."""


class SimRobot:
    """The controller computes joints with the nominal model; the arm lands where its truth says.

    Always enabled; the link is up from the start, drops on a `SimFaults` link fault or `close()`,
    and comes back with `reconnect()`. An alarm stays until `clear_alarm()`.
    """

    def __init__(self, model: RobotErrorModel, rng: np.random.Generator,
                 faults: SimFaults | None = None, name: str = "simulated MG400",
                 seconds_per_move: float = 0.0, envelope: Envelope | None = Envelope()) -> None:
        self.name = name
        self._envelope = envelope
        self.seconds_per_move = seconds_per_move
        """Wall-clock time each motion takes (0: instant; the terminal app paces it like a real arm)."""
        self.model = model
        self.faults = faults or SimFaults()
        self._rng = rng
        self._tool = Tool()
        self._q_cmd = np.array([0.0, 30.0, 30.0, 0.0])
        self._backlash_side = np.zeros(3)
        self._scatter_unit = rng.standard_normal(3)
        self._moves = 0
        self._motion_s = 0.0
        self._alarm: RobotAlarm | None = None
        self._link_up = True

    # --- Robot protocol -------------------------------------------------------------
    @property
    def envelope(self) -> Envelope | None:
        """The gate in front of the arm (None: the bare controller, as behind the fake MG400)."""
        return self._envelope

    def connect(self) -> "SimRobot":
        return self

    def enable(self) -> None:
        self._check_link()

    def state(self) -> RobotState:
        if not self._link_up:
            return RobotState(False, False, "not connected")
        if self._alarm is not None:
            a = self._alarm
            return RobotState(True, False, "alarm", ((a.alarm_id, a.meaning),), codes.MODE_ERROR)
        return RobotState(True, True, "enabled", (), codes.MODE_ENABLED)

    def move_to(self, pose: Pose, desired: Pose | None = None) -> None:
        self._check_link()
        if self._envelope is not None:
            self._envelope.check_move(pose, self._tool, self.pose(), desired, self.name)
        if self._alarm is not None:
            raise self._alarm
        try:
            q = kin.inverse(np.array(pose, dtype=float), tool=self._tool)
        except kin.Unreachable as exc:
            raise self._raise_alarm(17, "inverse kinematics error, no solution", exc.what) from None
        self._moves += 1
        if self.faults.link_drop_after_moves == self._moves:
            self._link_up = False
            self._check_link()
        if self.faults.alarm_after_moves == self._moves:
            raise self._raise_alarm(112, "collision detected", "the arm stopped mid-move")
        dq = q[:3] - self._q_cmd[:3]
        moving = np.abs(dq) > 1e-9
        self._backlash_side[moving] = np.sign(dq[moving])
        move_mm = float(np.linalg.norm(kin.forward(q)[:3] - kin.forward(self._q_cmd)[:3]))
        keep = self.model.scatter_keep(move_mm)
        self._scatter_unit = keep * self._scatter_unit + math.sqrt(1.0 - keep * keep) * self._rng.standard_normal(3)
        self._q_cmd = q
        self._motion_s += MOVE_SETTLE_S + move_mm / LINEAR_MM_S
        if self.seconds_per_move:
            time.sleep(self.seconds_per_move)

    @property
    def motion_s(self) -> float:
        """The motion model's time (see MOVE_SETTLE_S), whatever `seconds_per_move` sleeps."""
        return self._motion_s

    def pose(self) -> Pose:
        self._check_link()
        return Pose(*(float(v) for v in kin.forward(self._q_cmd, tool=self._tool)))

    def joints(self) -> tuple[float, float, float, float]:
        self._check_link()
        return tuple(float(v) for v in self._q_cmd)

    def set_tool(self, tool: Tool) -> None:
        self._check_link()
        self._tool = tool

    def close(self) -> None:
        self._link_up = False

    @property
    def tool(self) -> Tool:
        """The active tool, as the controller holds it."""
        return self._tool

    def clear_alarm(self) -> None:
        """What ClearError() does on the real controller."""
        self._check_link()
        self._alarm = None

    def reconnect(self) -> None:
        self._link_up = True
        self.faults.link_drop_after_moves = None

    # --- hidden truth (simulator only; procedures never call these) -----------------
    def true_flange(self) -> tuple[np.ndarray, float]:
        """Where the flange really is (base frame, mm) and its true orientation r (degrees)."""
        m = self.model
        q = m.true_joints_deg(self._q_cmd)
        q[:3] += 0.5 * np.array(m.backlash_deg) * self._backlash_side
        x, y, z, r = kin.forward(q, geometry=m.geometry)
        reach = float(np.hypot(x, y))
        p = np.array([x, y, z]) + m.sag_offset_mm(reach) + m.scatter_sigma_mm(reach) * self._scatter_unit
        return p, float(r)

    def true_tcp_mm(self) -> np.ndarray:
        """Where the TCP of the active tool really is, in the base frame."""
        p, r = self.true_flange()
        t = self._tool
        c, s = np.cos(np.radians(r)), np.sin(np.radians(r))
        return p + np.array([c * t.x_mm - s * t.y_mm, s * t.x_mm + c * t.y_mm, t.z_mm])

    # --- internals ----------------------------------------------------------------------
    def _check_link(self) -> None:
        if not self._link_up:
            raise LinkLost(f"{self.name}: link dropped",
                           "check the cable and the controller, reconnect, then resume the session")

    def _raise_alarm(self, alarm_id: int, meaning: str, detail: str) -> RobotAlarm:
        self._alarm = RobotAlarm(self.name, alarm_id, f"{meaning} ({detail})")
        return self._alarm
