"""Rototranslations about z (the only rotations an MG400 flange can make) and user frames.

`T_a_b` maps coordinates written in frame b to frame a (thesis eqs. 4.25–4.30).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from mgtui.errors import MgtuiError


class FrameTooShort(MgtuiError, ValueError):
    """Two frame points too close together to give the frame's direction."""


def rz_transform(theta_deg: float, t_mm: tuple[float, float, float] | np.ndarray) -> np.ndarray:
    """The 4×4 matrix of a rotation by `theta_deg` about z followed by a translation (eq. 4.25)."""
    c, s = math.cos(math.radians(theta_deg)), math.sin(math.radians(theta_deg))
    tx, ty, tz = (float(v) for v in t_mm)
    return np.array(
        [[c, -s, 0.0, tx], [s, c, 0.0, ty], [0.0, 0.0, 1.0, tz], [0.0, 0.0, 0.0, 1.0]]
    )


def rot2(theta_deg: float) -> np.ndarray:
    """The 2 × 2 rotation by `theta_deg` in the xy plane."""
    c, s = math.cos(math.radians(theta_deg)), math.sin(math.radians(theta_deg))
    return np.array([[c, -s], [s, c]])


def invert_rz(T: np.ndarray) -> np.ndarray:
    """Closed-form inverse of a z-rototranslation: R^T and −R^T·t (eqs. 4.28–4.30)."""
    R = T[:3, :3]
    t = T[:3, 3]
    inv = np.eye(4)
    inv[:3, :3] = R.T
    inv[:3, 3] = -R.T @ t
    return inv


def apply(T: np.ndarray, points_mm: np.ndarray) -> np.ndarray:
    """Transform points ((3,) or (N, 3)) by the 4×4 matrix T."""
    p = np.asarray(points_mm, dtype=float)
    return p @ T[:3, :3].T + T[:3, 3]


def rotate(T: np.ndarray, vectors_mm: np.ndarray) -> np.ndarray:
    """Rotate direction vectors ((3,) or (N, 3)) by T's rotation only."""
    return np.asarray(vectors_mm, dtype=float) @ T[:3, :3].T


class UserFrame(NamedTuple):
    """A user frame built from two taught points, as DobotStudio Pro builds it."""

    origin_mm: tuple[float, float, float]
    """First taught point: the frame origin, in the base frame."""
    angle_deg: float
    """Rotation about base z of the frame's x axis (toward the second point)."""

    @property
    def T_base_frame(self) -> np.ndarray:
        """Maps frame coordinates to base coordinates."""
        return rz_transform(self.angle_deg, self.origin_mm)

    @property
    def T_frame_base(self) -> np.ndarray:
        """Maps base coordinates to frame coordinates."""
        return invert_rz(self.T_base_frame)

    def to_base(self, p_frame: np.ndarray) -> np.ndarray:
        return apply(self.T_base_frame, p_frame)

    def from_base(self, p_base: np.ndarray) -> np.ndarray:
        return apply(self.T_frame_base, p_base)


def two_point_frame(p_origin_mm, p_x_mm, min_separation_mm: float = 10.0) -> UserFrame:
    """Origin at the first point, x toward the second (projected on base xy), z parallel to base z."""
    o = np.asarray(p_origin_mm, dtype=float)
    x = np.asarray(p_x_mm, dtype=float)
    dx, dy = x[0] - o[0], x[1] - o[1]
    if math.hypot(dx, dy) < min_separation_mm:
        raise FrameTooShort(f"the two frame points are {math.hypot(dx, dy):.2f} mm apart in xy",
                            f"teach points at least {min_separation_mm:g} mm apart")
    return UserFrame((float(o[0]), float(o[1]), float(o[2])), math.degrees(math.atan2(dy, dx)))
