"""Fitting a correction by method name: the kinds of core/model_kinds.py and what a fit needs."""

from __future__ import annotations

import importlib
import time
from typing import NamedTuple

from mgtui.core import kinematics as kin
from mgtui.core.correction_model import CorrectionModel, Lookup
from mgtui.core.dataset import GatheredPoints
from mgtui.core.model_kinds import KINDS, model_kind
from mgtui.correction.grid_fit import PlanarLayout


class FitContext(NamedTuple):
    """What a fit needs besides the points."""

    tool: kin.Tool
    """The TCP the points were gathered with."""
    r_deg: float
    """The tool orientation kept while gathering."""
    axis_hint_deg: float | None = None
    """The gathering frame's x axis, so the grid's columns keep their meaning."""
    band_mm: float | None = None
    """How far beyond the gathered planes the model still applies (default per layout)."""
    seed: int = 0

    @property
    def lookup(self) -> Lookup:
        """The gathering tool itself: no shift."""
        return Lookup(self.tool, self.r_deg)


class Fitted(NamedTuple):
    model: CorrectionModel
    seconds: float
    notes: dict
    """Method-specific figures worth recording (epochs, identified parameters, ...)."""


def applicable(layout: PlanarLayout) -> list[str]:
    """The methods that can fit data on this many planes."""
    return for_planes(len(layout.plane_z_mm))


def for_planes(n_planes: int) -> list[str]:
    """The methods that can fit a gathering of `n_planes` planes."""
    several = n_planes > 1
    return [k.name for k in KINDS.values() if k.planes == "any" or (k.planes == "several") == several]


def fit(method: str, points: GatheredPoints, ctx: FitContext, layout: PlanarLayout | None = None) -> Fitted:
    kind = model_kind(method)
    module, _, name = kind.fit.partition(":")
    fit_kind = getattr(importlib.import_module(module), name)
    layout = layout or PlanarLayout(points, ctx.axis_hint_deg)
    band = layout.default_band_mm() if ctx.band_mm is None else ctx.band_mm
    start = time.perf_counter()
    model, notes = fit_kind(points, layout, ctx, band)
    return Fitted(model, time.perf_counter() - start, notes)
