"""Fit grid maps: one node per gathered point, no training (thesis §4.5.1), one or several planes."""

from __future__ import annotations

import numpy as np

from mgtui.core.area import MappedArea
from mgtui.core.dataset import GatheredPoints
from mgtui.core.frames import UserFrame
from mgtui.core.grid_map import GridMap
from mgtui.correction.grid import GridLayout, infer_grid
from mgtui.errors import MgtuiError

BAND_ONE_PLANE_MM = 25.0
"""One plane: the map is applied this far above or below it (the thesis applied it at other heights)."""
BAND_SEVERAL_PLANES_MM = 2.0
"""Several planes: this far beyond the outermost ones; between them the map interpolates."""
PLANE_FLATNESS_MM = 1.0


class PlanarLayout:
    """The grid shared by every plane, each point's node, and the planes' heights."""

    def __init__(self, points: GatheredPoints, axis_hint_deg: float | None = None) -> None:
        labels = points.plane if points.plane is not None else np.zeros(points.count, dtype=int)
        self.labels = np.unique(labels)
        self.plane_index = np.searchsorted(self.labels, labels)
        first = self.plane_index == 0
        lines = points.source_lines
        base: GridLayout = infer_grid(points.desired_mm[first], lines[first] if lines is not None else None,
                                      axis_hint_deg)
        self.frame: UserFrame = base.frame
        self.pitch_mm = base.pitch_mm
        self.shape = base.shape
        g = MappedArea(base.frame, (0.0, 0.0), (0.0, 0.0)).to_grid(points.desired_mm)
        idx = np.rint(g[:, :2] / np.array(self.pitch_mm)).astype(int)
        off = np.linalg.norm(g[:, :2] - idx * np.array(self.pitch_mm), axis=1)
        rows, cols = self.shape
        heights = []
        for k in range(len(self.labels)):
            sel = self.plane_index == k
            where = np.flatnonzero(sel)
            nodes = {(int(i), int(j)) for i, j in idx[sel]}
            bad = where[(off[sel] > 0.02 * min(self.pitch_mm)) | (idx[sel, 0] < 0) | (idx[sel, 1] < 0)
                        | (idx[sel, 0] >= cols) | (idx[sel, 1] >= rows)]
            if len(bad) or len(nodes) != rows * cols or sel.sum() != rows * cols:
                at = _where(points, int(bad[0])) if len(bad) else f"plane {self.labels[k]}"
                raise MgtuiError(f"{at}: every plane must cover the same {cols} × {rows} grid",
                                 "gather or export complete planes over the same dots")
            z = g[sel, 2]
            if np.ptp(z) > PLANE_FLATNESS_MM:
                k_bad = int(where[np.argmax(np.abs(z - np.median(z)))])
                raise MgtuiError(f"desired z varies by {np.ptp(z):.2f} mm within plane {self.labels[k]} "
                                 f"(e.g. {_where(points, k_bad)})",
                                 "label the planes in a 'plane' column")
            heights.append(float(z.mean()))
        order = np.argsort(heights)
        if not np.array_equal(order, np.arange(len(heights))):
            raise MgtuiError("plane labels must increase with height", "number the planes from the lowest up")
        self.plane_z_mm = tuple(heights)
        self.index = np.column_stack([self.plane_index, idx[:, 1], idx[:, 0]])
        """(N, 3): plane, row, column of each point."""

    def grid_of(self, values: np.ndarray) -> np.ndarray:
        """Scatter per-point (N, 3) values onto (planes, rows, cols, 3)."""
        out = np.zeros((len(self.labels), *self.shape, 3))
        out[self.index[:, 0], self.index[:, 1], self.index[:, 2]] = values
        return out

    def default_band_mm(self) -> float:
        return BAND_ONE_PLANE_MM if len(self.labels) == 1 else BAND_SEVERAL_PLANES_MM

    def area(self, band_mm: float) -> MappedArea:
        rows, cols = self.shape
        return MappedArea(self.frame, ((cols - 1) * self.pitch_mm[0], (rows - 1) * self.pitch_mm[1]),
                          (self.plane_z_mm[0] - band_mm, self.plane_z_mm[-1] + band_mm))


def _where(points: GatheredPoints, k: int) -> str:
    return f"line {int(points.source_lines[k])}" if points.source_lines is not None else f"point {k + 1}"


def fit_grid(points: GatheredPoints, layout: PlanarLayout, band_mm: float, values_mm: np.ndarray | None = None) -> GridMap:
    """Bilinear on one plane, trilinear across several: the corrections (or `values_mm`) at the nodes."""
    values = points.corrections_mm if values_mm is None else values_mm
    return GridMap(layout.frame, layout.pitch_mm, layout.plane_z_mm, layout.grid_of(values), band_mm)


def fit_bilinear(points: GatheredPoints, layout: PlanarLayout, ctx, band_mm: float) -> tuple[GridMap, dict]:
    if len(layout.plane_z_mm) > 1:
        raise MgtuiError(f"the points span {len(layout.plane_z_mm)} planes; bilinear maps one plane",
                         "choose one plane (--plane N), or use trilinear")
    return fit_grid(points, layout, band_mm), {}


def fit_trilinear(points: GatheredPoints, layout: PlanarLayout, ctx, band_mm: float) -> tuple[GridMap, dict]:
    if len(layout.plane_z_mm) < 2:
        raise MgtuiError("trilinear needs points on two or more planes", "gather several planes, or use bilinear")
    return fit_grid(points, layout, band_mm), {}
