"""The comparator plate (thesis Fig. 2.4): square bosses milled on a flat plate.

Each boss (a spot) is touched on its four sides — from −x and +x, −y and +y of the plate —
and on its top, so that errors of either sign press the gauge's plunger. Coordinates: the
plate frame has its origin at spot (0, 0)'s centre on the plate's surface, x along the spot
columns, z up; `T_base_plate` places it in the robot's base frame.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from mgtui.core.frames import apply, rz_transform
from mgtui.errors import MgtuiError

AXES = ("x", "y", "z")
MAX_SPOTS_SIDE = 100
"""The most spots along a side of a comparator plate (a real one has a handful)."""
SIDES = {"x": ("-", "+"), "y": ("-", "+"), "z": ("top",)}


@dataclass(frozen=True)
class PlateSpec:
    cols: int = 4
    rows: int = 2
    pitch_mm: float = 40.0
    side_mm: float = 20.0
    """Edge of each square boss."""
    boss_height_mm: float = 20.0
    origin_mm: tuple[float, float, float] = (300.0, -60.0, -120.0)
    """Spot (0, 0)'s centre on the plate surface, in the base frame."""
    angle_deg: float = 90.0
    """Direction of the plate's x axis (its spot columns) in the base frame."""

    def __post_init__(self) -> None:
        if not (1 <= self.cols <= MAX_SPOTS_SIDE and 1 <= self.rows <= MAX_SPOTS_SIDE):
            raise MgtuiError(f"plate: {self.cols} × {self.rows} spots; each side must be 1 to {MAX_SPOTS_SIDE}",
                             "give the milled plate's real spot counts")

    @property
    def T_base_plate(self) -> np.ndarray:
        return rz_transform(self.angle_deg, self.origin_mm)

    def spots(self) -> list[tuple[int, int]]:
        return [(c, r) for r in range(self.rows) for c in range(self.cols)]


class Contact(NamedTuple):
    """Where the plunger meets a face, and which way it moves to press it (base frame)."""

    face_mm: np.ndarray
    """A point on the face: the middle of a side face, or the centre of the top."""
    direction: np.ndarray
    """Unit vector the tip moves along to press the face (into the boss)."""


def contact_in_plate(plate: PlateSpec, spot: tuple[int, int], axis: str, side: str) -> Contact:
    """The face of `spot` measured along `axis` ("x", "y" of the plate, or "z") from `side`
    ("-", "+" or "top"), in plate coordinates."""
    c, r = spot
    centre = np.array([c * plate.pitch_mm, r * plate.pitch_mm, 0.0])
    half, h = plate.side_mm / 2, plate.boss_height_mm
    if axis == "z":
        return Contact(centre + (0.0, 0.0, h), np.array([0.0, 0.0, -1.0]))
    i = AXES.index(axis)
    sign = -1.0 if side == "-" else 1.0
    face = centre.copy()
    face[i] += sign * half
    face[2] = h / 2
    d = np.zeros(3)
    d[i] = -sign
    return Contact(face, d)


def contact(plate: PlateSpec, spot: tuple[int, int], axis: str, side: str) -> Contact:
    """`contact_in_plate`, placed in the base frame by the plate's drawing position."""
    face, d = contact_in_plate(plate, spot, axis, side)
    return Contact(apply(plate.T_base_plate, face), plate.T_base_plate[:3, :3] @ d)
