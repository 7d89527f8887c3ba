"""Ground truth for benches and tests: what a perfect instrument would see at each landing."""

from __future__ import annotations

import numpy as np


def true_error_mm(cell, height_ref_mm: float) -> np.ndarray:
    """Dot minus TCP in x and y, reference height minus true height in z, at the current landing."""
    p = cell.robot.true_tcp_mm()
    dot = cell.board.dot_mm(*cell.board.nearest_dot(p))
    return np.array([dot[0] - p[0], dot[1] - p[1], height_ref_mm - (p[2] - dot[2])])
