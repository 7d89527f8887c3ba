"""Fit the neural-network corrections (thesis §4.5.2, §4.5.3)."""

from __future__ import annotations

import numpy as np

from mgtui.core import kinematics as kin
from mgtui.core.dataset import GatheredPoints
from mgtui.core.learned import NNCartesian, NNJoint
from mgtui.correction.grid_fit import PlanarLayout
from mgtui.correction.nn_train import train_mlp


def fit_nn_cartesian(points: GatheredPoints, layout: PlanarLayout, ctx, band_mm: float) -> tuple[NNCartesian, dict]:
    """Grid-frame x, y (z too with several planes) → commanded − desired."""
    area = layout.area(band_mm)
    g = area.to_grid(points.desired_mm)
    use_z = len(layout.plane_z_mm) > 1
    t = train_mlp(g if use_z else g[:, :2], points.corrections_mm, seed=ctx.seed)
    return NNCartesian(area, t.net, use_z), {"epochs": t.epochs, "train_rms_mm": t.train_rms,
                                             "validation_rms_mm": t.val_rms}


def fit_nn_joint(points: GatheredPoints, layout: PlanarLayout, ctx, band_mm: float) -> tuple[NNJoint, dict]:
    """J1–J3 of the desired pose → the joint correction that reached it (J4 left out)."""
    rs = np.full(points.count, ctx.r_deg)
    q_desired = kin.inverse(np.column_stack([points.desired_mm, rs]), tool=ctx.tool, limits=None)
    q_commanded = kin.inverse(np.column_stack([points.commanded_mm, rs]), tool=ctx.tool, limits=None)
    t = train_mlp(q_desired[:, :3], q_commanded[:, :3] - q_desired[:, :3], seed=ctx.seed)
    return NNJoint(layout.area(band_mm), t.net), {"epochs": t.epochs, "train_rms_deg": t.train_rms,
                                                  "validation_rms_deg": t.val_rms}
