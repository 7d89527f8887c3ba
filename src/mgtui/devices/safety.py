"""The one gate every motion command passes before it reaches a robot.

Checks, in order: the target is a number; the speed is no more than allowed; the TCP stays
inside the workspace box and above the floor (the board or plate surface plus clearance);
the flange's reach is inside the ring the arm covers; the joints are inside their limits,
J3 − J2 included; the step from where the robot is is no longer than allowed; and a
corrected target is no further than allowed from the point it corrects. A refused move
raises `MoveRefused` listing every reason.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mgtui.core import kinematics as kin
from mgtui.core.kinematics import LIMITS, JointLimits, Pose, Tool
from mgtui.errors import MoveRefused


@dataclass(frozen=True)
class Envelope:
    """Where and how a robot may move. Defaults suit an MG400 over a board on its table."""

    x_mm: tuple[float, float] = (-440.0, 440.0)
    y_mm: tuple[float, float] = (-440.0, 440.0)
    z_mm: tuple[float, float] = (-150.0, 150.0)
    """TCP box in the base frame."""
    floor_z_mm: float | None = None
    """The TCP never goes below this (base z of the board or plate surface plus clearance)."""
    reach_mm: tuple[float, float] = (150.0, 440.0)
    """Flange distance from the J1 axis."""
    limits: JointLimits = LIMITS
    max_step_mm: float = 450.0
    """Longest single move of the TCP."""
    max_correction_mm: float = 10.0
    """Largest distance a corrected command may lie from the point it corrects."""
    max_speed_percent: int = 30
    default_speed_percent: int = 10
    """SpeedFactor set on connecting: slow enough to stop by hand."""

    def check_move(self, target: Pose, tool: Tool, current: Pose | None = None,
                   desired: Pose | None = None, device: str = "robot") -> np.ndarray:
        """Return the nominal joints for `target`; raise `MoveRefused` with every reason."""
        values = [float(v) for v in target]
        if not all(math.isfinite(v) for v in values):
            raise MoveRefused(f"{device}: move to {values} refused: not a finite pose",
                              "this is a bug in the caller; nothing was sent")
        x, y, z, _ = values
        why = []
        for axis, v, (lo, hi) in (("x", x, self.x_mm), ("y", y, self.y_mm), ("z", z, self.z_mm)):
            if not lo <= v <= hi:
                why.append(f"TCP {axis} = {v:.2f} mm outside the workspace {lo:g}…{hi:g} mm")
        if self.floor_z_mm is not None and z < self.floor_z_mm:
            why.append(f"TCP z = {z:.2f} mm below the floor {self.floor_z_mm:g} mm")
        flange_xy = np.array(values[:2]) + kin.tool_shift_mm(kin.FLANGE, tool, values[3])[:2]
        reach = float(np.hypot(*flange_xy))
        if not self.reach_mm[0] <= reach <= self.reach_mm[1]:
            why.append(f"flange reach {reach:.1f} mm outside {self.reach_mm[0]:g}…{self.reach_mm[1]:g} mm")
        joints = None
        try:
            joints = kin.inverse(np.array(values), tool=tool, limits=self.limits)
        except kin.Unreachable as exc:
            why.append(exc.what)
        if current is not None:
            step = math.dist(values[:3], [float(v) for v in current[:3]])
            if step > self.max_step_mm:
                why.append(f"a step of {step:.1f} mm, longer than the {self.max_step_mm:g} mm allowed")
        if desired is not None:
            c = math.dist(values[:3], [float(v) for v in desired[:3]])
            if c > self.max_correction_mm:
                why.append(f"a correction of {c:.2f} mm, more than the {self.max_correction_mm:g} mm allowed")
        if why:
            raise MoveRefused(f"{device}: move to ({x:.2f}, {y:.2f}, {z:.2f}, {values[3]:.2f}) refused: "
                              + "; ".join(why),
                              "nothing was sent; check the target, the tool and the safety limits in mgtui.toml")
        return joints

    def check_speed(self, percent: int, device: str = "robot") -> int:
        if not 1 <= percent <= self.max_speed_percent:
            raise MoveRefused(f"{device}: speed {percent} % refused: allowed 1…{self.max_speed_percent} %",
                              "raise safety.max_speed_percent in mgtui.toml if the cell allows it")
        return percent
