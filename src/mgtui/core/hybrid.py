"""Hybrid correction: identified MG400 kinematics first, then a grid over what is left.

The kinematic part (J2/J3 zero offsets, link lengths, a gravity sag term and the rigid
placement of the map frame) explains most of the error with a handful of numbers, so it
holds between planes, with another tool and with far fewer points; the grid takes the rest.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from mgtui.core import kinematics as kin
from mgtui.core.area import MappedArea
from mgtui.core.frames import rz_transform
from mgtui.core.grid_map import GridMap

REACH_SCALE_MM = 440.0


class KinematicParams(NamedTuple):
    """A model of the real arm; `landed` and `command_for` are inverses of each other."""

    j2_offset_deg: float
    j3_offset_deg: float
    geometry: kin.Geometry
    sag_mm: float
    """Downward deflection at 440 mm flange reach, growing with the reach squared."""
    map_rotation_deg: float
    """The map frame's rotation about z relative to the arm (absorbs the J1 zero)."""
    map_translation_mm: tuple[float, float, float]

    @property
    def T_map_arm(self) -> np.ndarray:
        return rz_transform(self.map_rotation_deg, self.map_translation_mm)

    def _sag(self, q_true_deg: np.ndarray) -> np.ndarray:
        reach = np.hypot(*kin.forward(q_true_deg, geometry=self.geometry)[:, :2].T)
        out = np.zeros((len(q_true_deg), 3))
        out[:, 2] = -self.sag_mm * (reach / REACH_SCALE_MM) ** 2
        return out

    def landed(self, commands_mm, tool: kin.Tool, r_deg: float) -> np.ndarray:
        """Where the TCP arrives, in map coordinates, for each commanded position."""
        c = np.asarray(commands_mm, dtype=float).reshape(-1, 3)
        q = kin.inverse(np.column_stack([c, np.full(len(c), r_deg)]), tool=tool, limits=None)
        q[:, 1] += self.j2_offset_deg
        q[:, 2] += self.j3_offset_deg
        p_arm = kin.forward(q, geometry=self.geometry, tool=tool)[:, :3] + self._sag(q)
        T = self.T_map_arm
        return p_arm @ T[:3, :3].T + T[:3, 3]

    def command_for(self, desired_mm, tool: kin.Tool, r_deg: float) -> np.ndarray:
        """The command that lands on each desired map position."""
        d = np.asarray(desired_mm, dtype=float).reshape(-1, 3)
        T = self.T_map_arm
        p_arm = (d - T[:3, 3]) @ T[:3, :3]
        sag = np.zeros_like(p_arm)
        rs = np.full(len(d), r_deg)
        for _ in range(3):  # the sag depends on the pose it bends
            q = kin.inverse(np.column_stack([p_arm - sag, rs]), geometry=self.geometry, tool=tool, limits=None)
            sag = self._sag(q)
        q[:, 1] -= self.j2_offset_deg
        q[:, 2] -= self.j3_offset_deg
        return kin.forward(q, tool=tool)[:, :3]


class Hybrid(NamedTuple):
    params: KinematicParams
    residual: GridMap
    """commanded − kinematic command, interpolated over the gathered grid."""
    kind: str = "hybrid"

    @property
    def area(self) -> MappedArea:
        return self.residual.area

    def evaluate(self, p_base_mm, extrapolate: bool = False, tool: kin.Tool | None = None,
                 r_deg: float | None = None, lookup_shift_mm=(0.0, 0.0, 0.0)) -> np.ndarray:
        """`lookup_shift_mm`: from `tool`'s TCP to where the gathering tool's would be for the
        same flange pose; the mapped area is checked there. The residual is read over the
        TCP's place on the board (what is left after the kinematics is mostly tied to the
        board: read at the flange's place it gave 1.18× the repeatability with a side pointer,
        this way 0.97×, bench/models.py three_planes) at the flange's height."""
        p = np.asarray(p_base_mm, dtype=float).reshape(-1, 3)
        shift = np.asarray(lookup_shift_mm, dtype=float)
        if not extrapolate:
            self.residual.area.check(p + shift)
        rest = self.residual.evaluate(p + (0.0, 0.0, shift[2]), True)
        return self.params.command_for(p, tool or kin.FLANGE, 0.0 if r_deg is None else r_deg) - p + rest
