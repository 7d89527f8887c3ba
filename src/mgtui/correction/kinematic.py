"""Identify the arm's kinematic parameters from gathered points (least squares, Levenberg–Marquardt).

Unknowns: J2 and J3 zero offsets, the three link lengths that move the TCP (L1x, L2, L3),
a gravity sag term, and the map frame's placement (rotation about z, which also absorbs
the J1 zero, and translation, which absorbs L1z). J1/J4 zeros are not separable from the
map frame when the tool orientation is constant, so they are not identified.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from mgtui.core import kinematics as kin
from mgtui.core.dataset import GatheredPoints
from mgtui.core.hybrid import Hybrid, Kinematic, KinematicParams
from mgtui.correction.grid_fit import PlanarLayout, fit_grid
from mgtui.correction.residual import smooth
from mgtui.errors import MgtuiError

NAMES = ("j2_offset_deg", "j3_offset_deg", "l1x_mm", "l2_mm", "l3_mm", "sag_mm",
         "map_rotation_deg", "tx_mm", "ty_mm", "tz_mm")
STEPS = np.array([1e-4, 1e-4, 1e-3, 1e-3, 1e-3, 1e-3, 1e-5, 1e-3, 1e-3, 1e-3])


MAX_INFLATION = 3000.0
"""A physical parameter whose variance inflation factor 1 / (1 − R²) (R its multiple correlation with
the others) is over this is not told apart from them by the points gathered. On the simulated
robots one plane of the full board gives 3 000–80 000 for the arm's parameters and three planes
300–2 400, and one plane's estimates land 2.5–4 stated σ off the truth, three planes' within 1 σ
(a 7 × 5 grid is too small even on three planes)."""
PHYSICAL = NAMES[:6]
"""The arm's own parameters (the rest place the map frame)."""


class Identified(NamedTuple):
    params: KinematicParams
    rms_mm: float
    """Root-mean-square of what the kinematic model leaves, over the gathered points."""
    iterations: int
    std_errors: dict[str, float]
    """1σ uncertainty of each parameter from the fit, allowing for the scatter that one point
    passes on to the next (`persistence`)."""
    inflation: dict[str, float] = {}
    """Each physical parameter's variance inflation factor (over MAX_INFLATION: inseparable)."""
    inseparable: tuple[str, ...] = ()
    """Physical parameters the points cannot tell apart from the others: their values are a
    compensating set that corrects as well as the true one, not the arm's (one plane cannot separate
    the J2 and J3 zeros, the link lengths and the sag; several planes can). Their uncertainty is
    refused, and they are not reported as identified."""


def persistence(residual_mm: np.ndarray) -> float:
    """How much more a parameter varies than independent points' errors would make it: (1 + ρ) / (1 − ρ)
    for errors correlated ρ from each point to the next in the order they were gathered (the arm's scatter
    persists over short moves). With ρ 0.3 the uncertainty is 1.4× what independent errors would give."""
    a, b = residual_mm[:-1], residual_mm[1:]
    rho = float(np.sum(a * b) / max(np.sum(a * a), 1e-30)) if len(residual_mm) > 2 else 0.0
    rho = min(max(rho, 0.0), 0.9)
    return (1.0 + rho) / (1.0 - rho)


def params_from(theta: np.ndarray) -> KinematicParams:
    n = kin.NOMINAL
    return KinematicParams(
        float(theta[0]), float(theta[1]),
        kin.Geometry(n.l1x_mm + theta[2], n.l1z_mm, n.l2_mm + theta[3], n.l3_mm + theta[4]),
        float(theta[5]), float(theta[6]), (float(theta[7]), float(theta[8]), float(theta[9])),
    )


def identify(points: GatheredPoints, tool: kin.Tool, r_deg: float, max_iter: int = 40) -> Identified:
    if points.count < 6:
        raise MgtuiError(f"{points.count} points cannot identify 10 kinematic parameters",
                         "gather at least a 3 × 2 grid")

    def residual(theta: np.ndarray) -> np.ndarray:
        return (params_from(theta).landed(points.commanded_mm, tool, r_deg) - points.desired_mm).ravel()

    theta = np.zeros(len(NAMES))
    r = residual(theta)
    cost = float(r @ r)
    lam = 1e-3
    n = 0
    for n in range(1, max_iter + 1):
        J = np.empty((len(r), len(theta)))
        for k, h in enumerate(STEPS):
            e = np.zeros_like(theta)
            e[k] = h
            J[:, k] = (residual(theta + e) - residual(theta - e)) / (2 * h)
        A = J.T @ J
        g = J.T @ r
        while True:
            step = np.linalg.solve(A + lam * np.diag(np.diag(A) + 1e-12), -g)
            r_new = residual(theta + step)
            cost_new = float(r_new @ r_new)
            if cost_new < cost:
                theta, r, lam = theta + step, r_new, max(lam / 3, 1e-9)
                break
            lam *= 4
            if lam > 1e8:
                break
        if lam > 1e8 or abs(cost - cost_new) < 1e-12 * max(cost, 1e-12):
            cost = min(cost, cost_new)
            break
        cost = cost_new
    dof = max(len(r) - len(theta), 1)
    info = J.T @ J
    cov = np.linalg.pinv(info) * (cost / dof) * persistence(r.reshape(-1, 3))
    std = {name: float(np.sqrt(max(cov[k, k], 0.0))) for k, name in enumerate(NAMES)}
    inflation = np.diag(info) * np.diag(np.linalg.pinv(info))            # 1 / (1 − R²) per parameter
    inseparable = tuple(name for k, name in enumerate(NAMES) if name in PHYSICAL and inflation[k] > MAX_INFLATION)
    return Identified(params_from(theta), float(np.sqrt(cost / points.count)), n,
                      {k: v for k, v in std.items() if k not in inseparable},
                      {name: float(inflation[k]) for k, name in enumerate(NAMES) if name in PHYSICAL}, inseparable)


def fit_kinematic(points: GatheredPoints, layout: PlanarLayout, ctx, band_mm: float) -> tuple[Kinematic, dict]:
    ident = identify(points, ctx.tool, ctx.r_deg)
    return Kinematic(ident.params, layout.area(band_mm)), _notes(ident)


def fit_hybrid(points: GatheredPoints, layout: PlanarLayout, ctx, band_mm: float) -> tuple[Hybrid, dict]:
    """The kinematics, and over them the residual as far as held-out rows bear it out (correction/residual.py)."""
    ident = identify(points, ctx.tool, ctx.r_deg)
    kinematic = ident.params.command_for(points.desired_mm, ctx.tool, ctx.r_deg)
    board = layout.index[:, 1:][:, ::-1] * np.array(layout.pitch_mm)           # column, row → mm on the board
    height = np.array(layout.plane_z_mm)[layout.index[:, 0]]
    kept, chosen = smooth(np.column_stack([board, height]), layout.index[:, 1], points.commanded_mm - kinematic,
                          min(layout.pitch_mm))
    notes = {**_notes(ident), "residual_length_mm": {axis: c.length_mm for axis, c in zip("xyz", chosen)},
             "residual_strength": {axis: c.strength for axis, c in zip("xyz", chosen)}}
    return Hybrid(ident.params, fit_grid(points, layout, band_mm, kept)), notes


def _notes(ident: Identified) -> dict:
    """What a profile records of the identification."""
    p = ident.params
    return {"j2_offset_deg": p.j2_offset_deg, "j3_offset_deg": p.j3_offset_deg, "l1x_mm": p.geometry.l1x_mm,
            "l2_mm": p.geometry.l2_mm, "l3_mm": p.geometry.l3_mm, "sag_mm": p.sag_mm,
            "kinematic_rms_mm": ident.rms_mm, "iterations": ident.iterations, "std_errors": ident.std_errors,
            "variance_inflation": ident.inflation}
