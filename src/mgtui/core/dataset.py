"""Gathered correction data: for each desired TCP position, the command that reached it."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class GatheredPoints(NamedTuple):
    """Arrays of N points, all in the robot base frame (mm, degrees)."""

    desired_mm: np.ndarray
    """(N, 3) where the TCP had to arrive."""
    commanded_mm: np.ndarray
    """(N, 3) what had to be sent for it to arrive there."""
    joints_deg: np.ndarray | None = None
    """(N, 4) the controller's joints at the commanded pose, if known."""
    plane: np.ndarray | None = None
    """(N,) integer plane label, if the data spans several planes."""
    source_lines: np.ndarray | None = None
    """(N,) line numbers in the file the points came from, for error messages."""

    @property
    def count(self) -> int:
        return len(self.desired_mm)

    @property
    def corrections_mm(self) -> np.ndarray:
        """commanded − desired: what the correction adds to a desired point."""
        return self.commanded_mm - self.desired_mm
