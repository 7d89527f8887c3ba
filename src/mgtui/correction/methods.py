"""Every correction method by name, with a one-line description and its fit function."""

from __future__ import annotations

import time
from typing import Callable, NamedTuple

from mgtui.core import kinematics as kin
from mgtui.core.dataset import GatheredPoints
from mgtui.correction.grid_fit import PlanarLayout, fit_grid
from mgtui.errors import MgtuiError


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


class Fitted(NamedTuple):
    model: object
    seconds: float
    notes: dict
    """Method-specific figures worth recording (epochs, identified parameters, ...)."""


def _bilinear(points, layout, ctx, band):
    if len(layout.plane_z_mm) > 1:
        raise MgtuiError(f"the points span {len(layout.plane_z_mm)} planes; bilinear maps one plane",
                         "choose one plane (--plane N), or use trilinear")
    return fit_grid(points, layout, band), {}


def _trilinear(points, layout, ctx, band):
    if len(layout.plane_z_mm) < 2:
        raise MgtuiError("trilinear needs points on two or more planes", "gather several planes, or use bilinear")
    return fit_grid(points, layout, band), {}


def _nn_cartesian(points, layout, ctx, band):
    from mgtui.correction.learned import fit_nn_cartesian

    model, t = fit_nn_cartesian(points, layout, band, ctx.seed)
    return model, {"epochs": t.epochs, "train_rms_mm": t.train_rms, "validation_rms_mm": t.val_rms}


def _nn_joint(points, layout, ctx, band):
    from mgtui.correction.learned import fit_nn_joint

    model, t = fit_nn_joint(points, layout, band, ctx.tool, ctx.r_deg, ctx.seed)
    return model, {"epochs": t.epochs, "train_rms_deg": t.train_rms, "validation_rms_deg": t.val_rms}


def _hybrid(points, layout, ctx, band):
    from mgtui.correction.kinematic import fit_hybrid

    model, ident = fit_hybrid(points, layout, ctx.tool, ctx.r_deg, band)
    p = model.params
    return model, {"j2_offset_deg": p.j2_offset_deg, "j3_offset_deg": p.j3_offset_deg,
                   "l1x_mm": p.geometry.l1x_mm, "l2_mm": p.geometry.l2_mm, "l3_mm": p.geometry.l3_mm,
                   "sag_mm": p.sag_mm, "kinematic_rms_mm": ident.rms_mm, "iterations": ident.iterations,
                   "std_errors": ident.std_errors}


class Method(NamedTuple):
    description: str
    fit: Callable


METHODS: dict[str, Method] = {
    "bilinear": Method("bilinear interpolation over one gathered plane (thesis §4.5.1)", _bilinear),
    "trilinear": Method("height-aware grid: bilinear on each plane, linear between planes", _trilinear),
    "nn-cartesian": Method("neural network, grid x/y(/z) in, Cartesian correction out (thesis §4.5.2)",
                           _nn_cartesian),
    "nn-joint": Method("neural network, J1–J3 in, joint correction out, tool-independent (thesis §4.5.3)",
                       _nn_joint),
    "hybrid": Method("identified MG400 kinematics, then a grid over the residual", _hybrid),
}


def applicable(layout: PlanarLayout) -> list[str]:
    """The methods that can fit data on this many planes."""
    several = len(layout.plane_z_mm) > 1
    return [m for m in METHODS if not (m == "bilinear" and several) and not (m == "trilinear" and not several)]


def fit(method: str, points: GatheredPoints, ctx: FitContext, layout: PlanarLayout | None = None) -> Fitted:
    if method not in METHODS:
        raise MgtuiError(f"unknown method {method!r}", f"choose one of {', '.join(METHODS)}")
    layout = layout or PlanarLayout(points, ctx.axis_hint_deg)
    band = layout.default_band_mm() if ctx.band_mm is None else ctx.band_mm
    start = time.perf_counter()
    model, notes = METHODS[method].fit(points, layout, ctx, band)
    return Fitted(model, time.perf_counter() - start, notes)
