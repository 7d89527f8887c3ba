"""A pinhole camera with radial distortion, mounted on the flange (thesis §2.2, §4.3.3).

Camera frame: origin at the projection centre, z along the optical axis (down toward the
board when the mount is perfect), x along the image's columns, y along its rows.
Defaults: Hikrobot MV-CE050-30UC, 2592 × 1944 px of 2.2 µm, 12 mm lens focused at 100 mm.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from mgtui.core.frames import rot2
from mgtui.core.kinematics import Tool

NOMINAL_CAMERA_TOOL = Tool(59.45, 4.905, 0.0)
"""The vision kit's camera TCP in the flange frame as drawn (thesis Fig. 4.34): where a
technician starts before `mgtui camera tcp` measures the real one."""


class CameraModel(NamedTuple):
    width_px: int = 2592
    height_px: int = 1944
    pixel_um: float = 2.2
    focal_mm: float = 12.0
    focus_distance_mm: float = 100.0
    """Object distance the lens is focused at; sets the image distance and so the scale."""
    k1: float = 0.0
    """Radial distortion on normalised coordinates: x_d = x (1 + k1 r² + k2 r⁴)."""
    k2: float = 0.0

    @property
    def image_distance_mm(self) -> float:
        """Thin lens: 1/f = 1/d_object + 1/d_image (thesis eq. 4.19)."""
        return 1.0 / (1.0 / self.focal_mm - 1.0 / self.focus_distance_mm)

    @property
    def f_px(self) -> float:
        return self.image_distance_mm * 1000.0 / self.pixel_um

    @property
    def centre_px(self) -> tuple[float, float]:
        return ((self.width_px - 1) / 2.0, (self.height_px - 1) / 2.0)

    def binned(self, factor: int) -> "CameraModel":
        """The same sensor read out with factor × factor binning (for quick tests)."""
        return self._replace(width_px=self.width_px // factor, height_px=self.height_px // factor,
                             pixel_um=self.pixel_um * factor)

    def project(self, p_cam_mm: np.ndarray) -> np.ndarray:
        """Camera-frame points (N, 3) → pixel coordinates (N, 2)."""
        p = np.asarray(p_cam_mm, dtype=float).reshape(-1, 3)
        x, y = p[:, 0] / p[:, 2], p[:, 1] / p[:, 2]
        r2 = x * x + y * y
        d = 1.0 + self.k1 * r2 + self.k2 * r2 * r2
        cx, cy = self.centre_px
        return np.column_stack([cx + self.f_px * x * d, cy + self.f_px * y * d])

    def rays(self, uv_px: np.ndarray) -> np.ndarray:
        """Pixel coordinates (N, 2) → normalised ray directions (x, y, 1) in the camera frame."""
        uv = np.asarray(uv_px, dtype=float).reshape(-1, 2)
        cx, cy = self.centre_px
        xd, yd = (uv[:, 0] - cx) / self.f_px, (uv[:, 1] - cy) / self.f_px
        x, y = xd.copy(), yd.copy()
        if self.k1 or self.k2:
            for _ in range(8):  # invert the distortion by fixed-point iteration
                r2 = x * x + y * y
                d = 1.0 + self.k1 * r2 + self.k2 * r2 * r2
                x, y = xd / d, yd / d
        return np.column_stack([x, y, np.ones(len(x))])


class Mount(NamedTuple):
    """Where the camera sits on the flange: the projection centre's offset and a small tilt."""

    offset_mm: tuple[float, float, float] = (NOMINAL_CAMERA_TOOL.x_mm, NOMINAL_CAMERA_TOOL.y_mm,
                                             NOMINAL_CAMERA_TOOL.z_mm)
    """Projection centre in the flange frame (default: the nominal camera TCP)."""
    tilt_x_deg: float = 0.0
    """Rotation of the optical axis about the flange's x axis."""
    tilt_y_deg: float = 0.0
    yaw_deg: float = 0.0
    """Rotation of the image axes about the optical axis."""

    def R_flange_cam(self) -> np.ndarray:
        """Camera axes in the flange frame: a perfect mount looks straight down (z_cam = −z_flange)."""
        down = np.diag([1.0, -1.0, -1.0])  # x along flange x, y along −flange y, z down
        return _rot_x(self.tilt_x_deg) @ _rot_y(self.tilt_y_deg) @ down @ _rot_z(self.yaw_deg)


def _rot_x(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _rot_y(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rot_z(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def camera_pose(flange_xyz_mm, r_deg: float, mount: Mount) -> tuple[np.ndarray, np.ndarray]:
    """(R_base_cam, t_base_cam): the camera's axes and projection centre in the base frame."""
    R_base_flange = _rot_z(r_deg)
    R = R_base_flange @ mount.R_flange_cam()
    t = np.asarray(flange_xyz_mm, dtype=float) + R_base_flange @ np.asarray(mount.offset_mm)
    return R, t


class AxisMapping(NamedTuple):
    """The image axes in the base frame: an orthogonal 2 × 2 matrix (a reflection included)."""

    image_from_base: tuple[tuple[float, float], tuple[float, float]]
    """Direction in the image a dot moves when the camera moves along base x (column 0) and y."""
    r_deg: float = 0.0
    """The tool orientation it was measured at."""

    def at(self, r_deg: float) -> "AxisMapping":
        """The mapping after the flange turned to `r_deg` (the camera turns with it)."""
        Q = np.array(self.image_from_base) @ rot2(self.r_deg - r_deg)
        return AxisMapping(tuple(tuple(float(v) for v in row) for row in Q), r_deg)

    def to_dict(self) -> dict:
        return {"image_from_base": [list(r) for r in self.image_from_base], "r_deg": self.r_deg}

    @classmethod
    def from_dict(cls, d: dict) -> "AxisMapping":
        return cls(tuple(tuple(float(v) for v in r) for r in d["image_from_base"]), float(d["r_deg"]))
