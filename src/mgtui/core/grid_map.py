"""Interpolated corrections over a regular grid: bilinear on one plane (thesis §3.2, §4.5.1),
trilinear across several planes (the thesis's proposed future work, §5.12).

The grid lives in its own frame (origin at node (0, 0), x along the columns), so the
cell holding a point is found by division — O(1), no scan over cells; the plane interval
by bisection over the few planes.
"""

from __future__ import annotations

import bisect
import math

import numpy as np

from mgtui.core.area import EDGE_TOL_MM, MappedArea
from mgtui.core.correction_model import CorrectionModel, Lookup
from mgtui.core.frames import UserFrame
from mgtui.errors import FileFormatError


class GridMap(CorrectionModel):
    """Corrections (commanded − desired, base axes, mm) at the nodes of planes × rows × cols."""

    def __init__(self, frame: UserFrame, pitch_mm: tuple[float, float], plane_z_mm, values_mm: np.ndarray,
                 height_band_mm: float) -> None:
        self.frame = frame
        """Grid frame: origin at node (0, 0), at the reference height the plane heights count from."""
        self.pitch_mm = (float(pitch_mm[0]), float(pitch_mm[1]))
        self.plane_z_mm = tuple(float(v) for v in plane_z_mm)
        """Height of each plane above the frame origin, increasing."""
        self.values_mm = np.asarray(values_mm, dtype=float)
        """(planes, rows, cols, 3) corrections."""
        self.height_band_mm = float(height_band_mm)
        """How far above the highest or below the lowest plane a point may still be."""
        planes, rows, cols, _ = self.values_mm.shape
        if rows < 2 or cols < 2:
            raise ValueError("a grid map needs at least 2 × 2 nodes")
        if planes != len(self.plane_z_mm) or list(self.plane_z_mm) != sorted(set(self.plane_z_mm)):
            raise ValueError("plane heights must be distinct, increasing, one per plane of values")
        self.shape = (rows, cols)
        wx, wy = (cols - 1) * self.pitch_mm[0], (rows - 1) * self.pitch_mm[1]
        self.area = MappedArea(frame, (wx, wy), (self.plane_z_mm[0] - self.height_band_mm,
                                                 self.plane_z_mm[-1] + self.height_band_mm))
        self._nodes = [[[tuple(float(v) for v in self.values_mm[k, j, i]) for i in range(cols)]
                        for j in range(rows)] for k in range(planes)]
        T = frame.T_frame_base
        self._affine = (float(T[0, 0]), float(T[0, 1]), float(T[0, 3]),
                        float(T[1, 0]), float(T[1, 1]), float(T[1, 3]), float(T[2, 3]))

    @property
    def kind(self) -> str:
        return "bilinear" if len(self.plane_z_mm) == 1 else "trilinear"

    @property
    def extent_mm(self) -> tuple[float, float]:
        return self.area.extent_mm

    def evaluate(self, p_base_mm, extrapolate: bool = False, lookup: Lookup = Lookup()) -> np.ndarray:
        """Corrections at (N, 3) base-frame points, read `lookup.shift_mm` further on (where the
        gathering tool's TCP would be); edge cells extend linearly if allowed."""
        p = np.asarray(p_base_mm, dtype=float).reshape(-1, 3) + np.asarray(lookup.shift_mm)
        g = self.area.to_grid(p)
        if not extrapolate:
            self.area.check(p, g, lookup.shift_mm)
        rows, cols = self.shape
        u = g[:, 0] / self.pitch_mm[0]
        v = g[:, 1] / self.pitch_mm[1]
        i = np.clip(np.floor(u).astype(np.intp), 0, cols - 2)
        j = np.clip(np.floor(v).astype(np.intp), 0, rows - 2)
        fu = (u - i)[:, None]
        fv = (v - j)[:, None]
        planes = self.values_mm
        if len(self.plane_z_mm) == 1:
            return _bilerp(planes, np.zeros_like(i), i, j, fu, fv)
        z = np.asarray(self.plane_z_mm)
        k = np.clip(np.searchsorted(z, g[:, 2]) - 1, 0, len(z) - 2)
        fz = ((g[:, 2] - z[k]) / (z[k + 1] - z[k]))[:, None]
        lower = _bilerp(planes, k, i, j, fu, fv)
        upper = _bilerp(planes, k + 1, i, j, fu, fv)
        return (1 - fz) * lower + fz * upper

    def evaluate_one(self, x: float, y: float, z: float, extrapolate: bool = False,
                     lookup: Lookup = Lookup()) -> tuple[float, float, float]:
        """`evaluate` for one point in plain floats: the pallet program's hot path."""
        s = lookup.shift_mm
        x, y, z = float(x) + s[0], float(y) + s[1], float(z) + s[2]
        a, b, tx, c, d, ty, tz = self._affine
        gx, gy, gz = a * x + b * y + tx, c * x + d * y + ty, z + tz
        if not extrapolate:
            (wx, wy), (lo, hi) = self.area.extent_mm, self.area.z_range_mm
            t = EDGE_TOL_MM
            if not (-t <= gx <= wx + t and -t <= gy <= wy + t and lo - t <= gz <= hi + t):
                raise self.area.error(np.array([x, y, z]), np.array([gx, gy, gz]), s)
        rows, cols = self.shape
        u, v = gx / self.pitch_mm[0], gy / self.pitch_mm[1]
        i = min(max(math.floor(u), 0), cols - 2)
        j = min(max(math.floor(v), 0), rows - 2)
        fu, fv = u - i, v - j
        zs = self.plane_z_mm
        if len(zs) == 1:
            return self._bilerp_one(0, i, j, fu, fv)
        k = min(max(bisect.bisect_left(zs, gz) - 1, 0), len(zs) - 2)
        fz = (gz - zs[k]) / (zs[k + 1] - zs[k])
        lo_e, hi_e = self._bilerp_one(k, i, j, fu, fv), self._bilerp_one(k + 1, i, j, fu, fv)
        return tuple((1 - fz) * lo_e[n] + fz * hi_e[n] for n in range(3))  # type: ignore[return-value]

    def _bilerp_one(self, k: int, i: int, j: int, fu: float, fv: float) -> tuple[float, float, float]:
        nodes = self._nodes[k]
        n00, n01, n10, n11 = nodes[j][i], nodes[j][i + 1], nodes[j + 1][i], nodes[j + 1][i + 1]
        w00, w01, w10, w11 = (1 - fu) * (1 - fv), fu * (1 - fv), (1 - fu) * fv, fu * fv
        return (w00 * n00[0] + w01 * n01[0] + w10 * n10[0] + w11 * n11[0],
                w00 * n00[1] + w01 * n01[1] + w10 * n10[1] + w11 * n11[1],
                w00 * n00[2] + w01 * n01[2] + w10 * n10[2] + w11 * n11[2])


    def to_table(self) -> dict:
        return {"kind": self.kind, "grid_origin_mm": list(self.frame.origin_mm), "grid_angle_deg": self.frame.angle_deg,
                "pitch_mm": list(self.pitch_mm), "shape": [len(self.plane_z_mm), *self.shape],
                "plane_z_mm": list(self.plane_z_mm), "height_band_mm": self.height_band_mm,
                "corrections_mm": self.values_mm.reshape(-1, 3).tolist()}

    @classmethod
    def from_table(cls, f, key: str) -> "GridMap":
        kind = f.get(f"{key}.kind", str)
        frame = UserFrame(tuple(f.floats(f"{key}.grid_origin_mm", 3)), f.number(f"{key}.grid_angle_deg"))
        pitch = f.floats(f"{key}.pitch_mm", 2)
        if min(pitch) <= 0:
            raise FileFormatError(f.path, f"{key}.pitch_mm", f"must be positive, found {pitch}")
        shape = f.get(f"{key}.shape", list)
        if len(shape) != 3 or not all(isinstance(v, int) and not isinstance(v, bool) for v in shape) \
                or shape[0] < 1 or min(shape[1:]) < 2:
            raise FileFormatError(f.path, f"{key}.shape",
                                  f"expected [planes, rows, cols] with rows, cols ≥ 2, found {shape!r}")
        planes, rows, cols = shape
        if kind not in ("bilinear", "trilinear") or (kind == "bilinear") != (planes == 1):
            raise FileFormatError(f.path, f"{key}.shape", f"a {kind} map cannot have {planes} plane(s)")
        heights = f.floats(f"{key}.plane_z_mm", planes)
        if any(b <= a for a, b in zip(heights, heights[1:], strict=False)):
            raise FileFormatError(f.path, f"{key}.plane_z_mm", f"must increase, found {heights}")
        band = f.number(f"{key}.height_band_mm")
        if band < 0:
            raise FileFormatError(f.path, f"{key}.height_band_mm", f"must not be negative, found {band}")
        values = f.matrix(f"{key}.corrections_mm", planes * rows * cols, 3).reshape(planes, rows, cols, 3)
        return cls(frame, tuple(pitch), heights, values, band)


def _bilerp(P: np.ndarray, k, i, j, fu, fv) -> np.ndarray:
    return ((1 - fu) * (1 - fv) * P[k, j, i] + fu * (1 - fv) * P[k, j, i + 1]
            + (1 - fu) * fv * P[k, j + 1, i] + fu * fv * P[k, j + 1, i + 1])
