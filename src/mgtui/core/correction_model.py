"""What every correction model is (the registry of kinds is core/model_kinds.py).

A model maps desired TCP positions (base frame, mm) to corrections (commanded − desired) with
numpy alone, refuses points off its mapped area unless asked to extrapolate, and stores itself
as a profile's `[model]` table.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from mgtui.core.area import MappedArea
from mgtui.core.kinematics import FLANGE, Tool


class Lookup(NamedTuple):
    """The TCP the desired points are for, as far as a model needs to know it."""

    tool: Tool = FLANGE
    r_deg: float = 0.0
    """The tool's orientation."""
    shift_mm: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """From this tool's TCP to where the gathering tool's TCP would be for the same flange pose:
    a Cartesian map is read there, and every model checks its mapped area there."""


class CorrectionModel:
    """The base of every model kind."""

    kind: str
    """The registry's name for it (a grid map is `bilinear` on one plane, `trilinear` on several)."""
    area: MappedArea

    def evaluate(self, p_base_mm, extrapolate: bool = False, lookup: Lookup = Lookup()) -> np.ndarray:
        """Corrections at (N, 3) desired points; OutsideMappedArea for the first off the map."""
        raise NotImplementedError

    def evaluate_one(self, x: float, y: float, z: float, extrapolate: bool = False,
                     lookup: Lookup = Lookup()) -> tuple[float, float, float]:
        """`evaluate` for one point in plain floats (a grid map has a faster one)."""
        c = self.evaluate(np.array([[x, y, z]], dtype=float), extrapolate, lookup)[0]
        return (float(c[0]), float(c[1]), float(c[2]))

    def to_table(self) -> dict:
        """The profile's `[model]` table (plain numbers and lists)."""
        raise NotImplementedError

    @classmethod
    def from_table(cls, fields, key: str) -> "CorrectionModel":
        """Decode the table at `key`; `fields` is the profile reader's typed access (every
        problem a FileFormatError naming the file and the key)."""
        raise NotImplementedError
