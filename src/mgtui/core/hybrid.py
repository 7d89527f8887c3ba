"""Corrections from the identified MG400 kinematics: alone (`kinematic`), or with a grid over what is
left, as far as held-out rows bear it out (`hybrid`).

The kinematic part (J2/J3 zero offsets, link lengths, a gravity sag term and the rigid
placement of the map frame) explains most of the error with a handful of numbers, so it
holds between planes, with another tool and with far fewer points; the grid takes the rest.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from mgtui.core import kinematics as kin
from mgtui.core.area import MappedArea
from mgtui.core.correction_model import CorrectionModel, Lookup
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

    def to_table(self) -> dict:
        g = self.geometry
        return {"j2_offset_deg": self.j2_offset_deg, "j3_offset_deg": self.j3_offset_deg,
                "l1x_mm": g.l1x_mm, "l1z_mm": g.l1z_mm, "l2_mm": g.l2_mm, "l3_mm": g.l3_mm, "sag_mm": self.sag_mm,
                "map_rotation_deg": self.map_rotation_deg, "map_translation_mm": list(self.map_translation_mm)}

    @classmethod
    def from_table(cls, f, key: str) -> "KinematicParams":
        return cls(f.number(f"{key}.j2_offset_deg"), f.number(f"{key}.j3_offset_deg"),
                   kin.Geometry(f.positive(f"{key}.l1x_mm"), f.number(f"{key}.l1z_mm"), f.positive(f"{key}.l2_mm"),
                                f.positive(f"{key}.l3_mm")),
                   f.number(f"{key}.sag_mm"), f.number(f"{key}.map_rotation_deg"),
                   tuple(f.floats(f"{key}.map_translation_mm", 3)))


@dataclass(frozen=True)
class Kinematic(CorrectionModel):
    """The identified arm alone, over the area its points were gathered on. From few dots it lands
    closer to new points than a grid does, which interpolates each dot's landing scatter too
    (bench/few_points.py)."""

    params: KinematicParams
    area: MappedArea
    kind = "kinematic"

    def evaluate(self, p_base_mm, extrapolate: bool = False, lookup: Lookup = Lookup()) -> np.ndarray:
        p = np.asarray(p_base_mm, dtype=float).reshape(-1, 3)
        if not extrapolate:
            shift = np.asarray(lookup.shift_mm, dtype=float)
            self.area.check(p + shift, shift_mm=shift)
        return self.params.command_for(p, lookup.tool, lookup.r_deg) - p

    def to_table(self) -> dict:
        return {"kind": self.kind, **self.area.to_table(), "kinematics": self.params.to_table()}

    @classmethod
    def from_table(cls, f, key: str) -> "Kinematic":
        return cls(KinematicParams.from_table(f, f"{key}.kinematics"), MappedArea.from_table(f, key))


@dataclass(frozen=True)
class Hybrid(CorrectionModel):
    params: KinematicParams
    residual: GridMap
    """commanded − kinematic command, smoothed where held-out rows bear it out (correction/residual.py),
    at the gathered grid's nodes."""
    kind = "hybrid"

    @property
    def area(self) -> MappedArea:
        return self.residual.area

    def evaluate(self, p_base_mm, extrapolate: bool = False, lookup: Lookup = Lookup()) -> np.ndarray:
        """The mapped area is checked where the gathering tool's TCP would be. The residual is
        read over the TCP's place on the board (what is left after the kinematics is mostly tied
        to the board: read at the flange's place it gave 1.18× the repeatability with a side
        pointer, this way 0.97×, bench/models.py three_planes) at the flange's height."""
        p = np.asarray(p_base_mm, dtype=float).reshape(-1, 3)
        shift = np.asarray(lookup.shift_mm, dtype=float)
        if not extrapolate:
            self.residual.area.check(p + shift, shift_mm=shift)
        rest = self.residual.evaluate(p + shift * (0.0, 0.0, 1.0), True)
        return self.params.command_for(p, lookup.tool, lookup.r_deg) - p + rest

    def to_table(self) -> dict:
        return {"kind": self.kind, "kinematics": self.params.to_table(), "residual": self.residual.to_table()}

    @classmethod
    def from_table(cls, f, key: str) -> "Hybrid":
        return cls(KinematicParams.from_table(f, f"{key}.kinematics"), GridMap.from_table(f, f"{key}.residual"))
