"""Fit the bilinear correction: one node per gathered point, no training (thesis §4.5.1)."""

from __future__ import annotations

import numpy as np

from mgtui.core.bilinear import BilinearGrid
from mgtui.core.dataset import GatheredPoints
from mgtui.correction.grid import infer_grid
from mgtui.errors import MgtuiError

DEFAULT_HEIGHT_BAND_MM = 25.0


def fit_bilinear(points: GatheredPoints, height_band_mm: float = DEFAULT_HEIGHT_BAND_MM,
                 axis_hint_deg: float | None = None) -> BilinearGrid:
    """The corrections at the grid nodes, exactly as measured (grid axes as in `infer_grid`)."""
    if points.plane is not None and len(np.unique(points.plane)) > 1:
        raise MgtuiError(f"the points span {len(np.unique(points.plane))} planes; bilinear maps one plane",
                         "choose one plane (--plane N)")
    z = points.desired_mm[:, 2]
    if np.ptp(z) > 1.0:
        k = int(np.argmax(np.abs(z - np.median(z))))
        where = f"line {int(points.source_lines[k])}" if points.source_lines is not None else f"point {k + 1}"
        raise MgtuiError(f"desired z varies by {np.ptp(z):.2f} mm (e.g. {where}); bilinear maps one plane",
                         "label the planes in a 'plane' column and fit one at a time")
    layout = infer_grid(points.desired_mm, points.source_lines, axis_hint_deg)
    rows, cols = layout.shape
    values = np.zeros((rows, cols, 3))
    values[layout.index[:, 1], layout.index[:, 0]] = points.corrections_mm
    return BilinearGrid(layout.frame, layout.pitch_mm, values, height_band_mm)
