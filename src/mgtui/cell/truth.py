"""The simulator's truth journal: a `Journal` that also records what a perfect instrument saw."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mgtui.devices.sim.truth import true_error_mm
from mgtui.storage.manifest import Manifest
from mgtui.storage.records import BoardLanding, Frame, Record, Repeat


class TruthJournal:
    """A `Journal` around a session: each measured repeat or test landing also gets its
    ground-truth error, in `truth`."""

    def __init__(self, session, cell) -> None:
        self._session = session
        self._cell = cell
        self.truth: list[tuple[Record, np.ndarray]] = []

    @property
    def path(self) -> Path:
        return self._session.path

    @property
    def name(self) -> str:
        return self._session.name

    @property
    def manifest(self) -> Manifest:
        return self._session.manifest

    def append(self, record):
        rec = self._session.append(record)
        if isinstance(rec, (Repeat, BoardLanding)) and rec.displacement_mm is not None:
            frame = self._session.records(Frame, phase=rec.phase)[-1]
            self.truth.append((rec, true_error_mm(self._cell, frame.height_ref_mm)))
        return rec

    def records(self, kind=None, **match):
        return self._session.records(kind, **match)

    def update_manifest(self, manifest: Manifest) -> None:
        self._session.update_manifest(manifest)
