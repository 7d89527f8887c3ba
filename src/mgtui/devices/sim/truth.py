"""Ground truth for benches and tests: what a perfect instrument would see at each landing."""

from __future__ import annotations

import numpy as np


def true_error_mm(cell, height_ref_mm: float) -> np.ndarray:
    """Dot minus TCP in x and y, reference height minus true height in z, at the current landing."""
    p = cell.robot.true_tcp_mm()
    dot = cell.board.dot_mm(*cell.board.nearest_dot(p))
    return np.array([dot[0] - p[0], dot[1] - p[1], height_ref_mm - (p[2] - dot[2])])


class TruthJournal:
    """Wraps a Session: each measured repeat/test record also gets its ground-truth error."""

    def __init__(self, session, cell) -> None:
        self._session = session
        self._cell = cell
        self.truth: list[tuple[dict, np.ndarray]] = []

    def append(self, record: dict) -> dict:
        rec = self._session.append(record)
        if rec.get("type") in ("repeat", "test") and "displacement_mm" in rec:
            frame = self._session.records("frame", phase=rec["phase"])[-1]
            self.truth.append((rec, true_error_mm(self._cell, frame["height_ref_mm"])))
        return rec

    def __getattr__(self, name):
        return getattr(self._session, name)
