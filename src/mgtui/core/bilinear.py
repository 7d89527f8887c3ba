"""Bilinear interpolation of corrections over a regular grid (thesis §3.2, §4.5.1).

The grid lives in its own frame (origin at node (0, 0), x along the columns), so the
cell holding a point is found by division — O(1), no scan over cells.
"""

from __future__ import annotations

import math

import numpy as np

from mgtui.core.frames import UserFrame
from mgtui.errors import OutsideMappedArea

EDGE_TOL_MM = 1e-6


class BilinearGrid:
    """Corrections (commanded − desired, base axes, mm) at the nodes of a rows × cols grid."""

    def __init__(self, frame: UserFrame, pitch_mm: tuple[float, float], values_mm: np.ndarray,
                 height_band_mm: float) -> None:
        self.frame = frame
        """Grid frame: origin at node (0, 0) at the gathered plane's height."""
        self.pitch_mm = (float(pitch_mm[0]), float(pitch_mm[1]))
        self.values_mm = np.asarray(values_mm, dtype=float)
        """(rows, cols, 3) corrections."""
        self.height_band_mm = float(height_band_mm)
        """Points further than this above or below the gathered plane are outside the map."""
        rows, cols, _ = self.values_mm.shape
        if rows < 2 or cols < 2:
            raise ValueError("a bilinear grid needs at least 2 × 2 nodes")
        self.shape = (rows, cols)
        self._T_grid_base = frame.T_frame_base
        self._nodes = [[tuple(float(v) for v in self.values_mm[j, i]) for i in range(cols)] for j in range(rows)]
        T = self._T_grid_base
        self._affine = (float(T[0, 0]), float(T[0, 1]), float(T[0, 3]),
                        float(T[1, 0]), float(T[1, 1]), float(T[1, 3]), float(T[2, 3]))

    @property
    def extent_mm(self) -> tuple[float, float]:
        """Mapped width along the grid's x and y."""
        return ((self.shape[1] - 1) * self.pitch_mm[0], (self.shape[0] - 1) * self.pitch_mm[1])

    def evaluate(self, p_base_mm, extrapolate: bool = False) -> np.ndarray:
        """Corrections at (N, 3) base-frame points; edge cells extend linearly if allowed."""
        p = np.asarray(p_base_mm, dtype=float).reshape(-1, 3)
        T = self._T_grid_base
        g = p @ T[:3, :3].T + T[:3, 3]
        u = g[:, 0] / self.pitch_mm[0]
        v = g[:, 1] / self.pitch_mm[1]
        rows, cols = self.shape
        if not extrapolate:
            bad = self._outside(g)
            if bad.any():
                raise self._outside_error(p[int(np.argmax(bad))], g[int(np.argmax(bad))])
        i = np.clip(np.floor(u).astype(np.intp), 0, cols - 2)
        j = np.clip(np.floor(v).astype(np.intp), 0, rows - 2)
        fu = (u - i)[:, None]
        fv = (v - j)[:, None]
        V = self.values_mm
        return ((1 - fu) * (1 - fv) * V[j, i] + fu * (1 - fv) * V[j, i + 1]
                + (1 - fu) * fv * V[j + 1, i] + fu * fv * V[j + 1, i + 1])

    def evaluate_one(self, x: float, y: float, z: float, extrapolate: bool = False) -> tuple[float, float, float]:
        """`evaluate` for one point in plain floats: the pallet program's hot path."""
        a, b, tx, c, d, ty, tz = self._affine
        gx = a * x + b * y + tx
        gy = c * x + d * y + ty
        gz = z + tz
        rows, cols = self.shape
        u = gx / self.pitch_mm[0]
        v = gy / self.pitch_mm[1]
        if not extrapolate:
            wx, wy = self.extent_mm
            if not (-EDGE_TOL_MM <= gx <= wx + EDGE_TOL_MM and -EDGE_TOL_MM <= gy <= wy + EDGE_TOL_MM
                    and abs(gz) <= self.height_band_mm):
                raise self._outside_error(np.array([x, y, z]), np.array([gx, gy, gz]))
        i = min(max(math.floor(u), 0), cols - 2)
        j = min(max(math.floor(v), 0), rows - 2)
        fu, fv = u - i, v - j
        n00, n01 = self._nodes[j][i], self._nodes[j][i + 1]
        n10, n11 = self._nodes[j + 1][i], self._nodes[j + 1][i + 1]
        w00, w01, w10, w11 = (1 - fu) * (1 - fv), fu * (1 - fv), (1 - fu) * fv, fu * fv
        return (w00 * n00[0] + w01 * n01[0] + w10 * n10[0] + w11 * n11[0],
                w00 * n00[1] + w01 * n01[1] + w10 * n10[1] + w11 * n11[1],
                w00 * n00[2] + w01 * n01[2] + w10 * n10[2] + w11 * n11[2])

    def _outside(self, g: np.ndarray) -> np.ndarray:
        wx, wy = self.extent_mm
        return ((g[:, 0] < -EDGE_TOL_MM) | (g[:, 0] > wx + EDGE_TOL_MM) | (g[:, 1] < -EDGE_TOL_MM)
                | (g[:, 1] > wy + EDGE_TOL_MM) | (np.abs(g[:, 2]) > self.height_band_mm))

    def _outside_error(self, p_base: np.ndarray, g: np.ndarray) -> OutsideMappedArea:
        wx, wy = self.extent_mm
        over = max(-g[0], g[0] - wx, -g[1], g[1] - wy, 0.0)
        where = f"{over:.2f} mm beyond the edge of" if over > EDGE_TOL_MM else \
            f"{abs(g[2]) - self.height_band_mm:.2f} mm above or below the height band of"
        return OutsideMappedArea(
            f"point ({p_base[0]:.3f}, {p_base[1]:.3f}, {p_base[2]:.3f}) mm is {where} the mapped area "
            f"({wx:g} × {wy:g} mm, ±{self.height_band_mm:g} mm in height)",
            "keep points on the gathered board area, or ask for extrapolate=True explicitly",
        )
