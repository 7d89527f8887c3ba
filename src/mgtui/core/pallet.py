"""Pallet slots from four corners, as DobotStudio Pro's PalletCreate lays them out.

Corners in PalletCreate's order {P1, P2, P3, P4}: slots (0, 0), (0, cols − 1),
(rows − 1, cols − 1), (rows − 1, 0). The slots are blended bilinearly between them (lines
P1 → P4 and P2 → P3, then across), layers stacked `layer_step_mm` apart along base z.
"""

from __future__ import annotations

import numpy as np

from mgtui.errors import MgtuiError


def check_pallet(corners_mm, rows: int, cols: int, layers: int = 1, layer_step_mm: float | None = None) -> np.ndarray:
    """The corners as a (4, 3) array, after checking every argument (MgtuiError naming the bad one)."""
    for name, n in (("rows", rows), ("cols", cols), ("layers", layers)):
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise MgtuiError(f"pallet: {name} = {n!r}, must be a whole number ≥ 1", "give the pallet's slot counts")
    c = np.asarray(corners_mm, dtype=float)
    if c.shape != (4, 3):
        raise MgtuiError(f"pallet: corners have shape {c.shape}, need four x, y, z points",
                         "give the taught commands of slots (0, 0), (0, cols−1), (rows−1, cols−1), (rows−1, 0)")
    if not np.isfinite(c).all():
        raise MgtuiError("pallet: a corner is not a finite number", "give the corners in mm")
    if layers > 1 and (layer_step_mm is None or not np.isfinite(layer_step_mm)):
        raise MgtuiError(f"pallet: {layers} layers need layer_step_mm, the height from one layer to the next",
                         "give layer_step_mm (mm along base z; negative stacks downwards)")
    return c


def blend_slots(corners_mm: np.ndarray, rows: int, cols: int, layers: int = 1,
                layer_step_mm: float | None = None) -> np.ndarray:
    """(layers, rows, cols, 3) slot positions blended from the (4, 3) corners."""
    p1, p2, p3, p4 = corners_mm
    v = (np.arange(rows) / (rows - 1) if rows > 1 else np.zeros(1))[:, None, None]
    u = (np.arange(cols) / (cols - 1) if cols > 1 else np.zeros(1))[None, :, None]
    left = p1 + v * (p4 - p1)                          # along P1 → P4 (rows)
    right = p2 + v * (p3 - p2)
    plane = left + u * (right - left)                  # (rows, cols, 3)
    step = np.array([0.0, 0.0, layer_step_mm or 0.0])
    return np.stack([plane + k * step for k in range(layers)])
