"""Fit the neural-network corrections (thesis §4.5.2, §4.5.3)."""

from __future__ import annotations

import numpy as np

from mgtui.core import kinematics as kin
from mgtui.core.dataset import GatheredPoints
from mgtui.core.learned import NNCartesian, NNJoint
from mgtui.correction.grid_fit import PlanarLayout
from mgtui.correction.nn_train import Trained, train_mlp


def fit_nn_cartesian(points: GatheredPoints, layout: PlanarLayout, band_mm: float,
                     seed: int = 0) -> tuple[NNCartesian, Trained]:
    """Grid-frame x, y (z too with several planes) → commanded − desired."""
    area = layout.area(band_mm)
    g = area.to_grid(points.desired_mm)
    use_z = len(layout.plane_z_mm) > 1
    trained = train_mlp(g if use_z else g[:, :2], points.corrections_mm, seed=seed)
    return NNCartesian(area, trained.net, use_z), trained


def fit_nn_joint(points: GatheredPoints, layout: PlanarLayout, band_mm: float, tool: kin.Tool, r_deg: float,
                 seed: int = 0) -> tuple[NNJoint, Trained]:
    """J1–J3 of the desired pose → the joint correction that reached it (J4 left out)."""
    rs = np.full(points.count, r_deg)
    q_desired = kin.inverse(np.column_stack([points.desired_mm, rs]), tool=tool, limits=None)
    q_commanded = kin.inverse(np.column_stack([points.commanded_mm, rs]), tool=tool, limits=None)
    trained = train_mlp(q_desired[:, :3], q_commanded[:, :3] - q_desired[:, :3], seed=seed)
    return NNJoint(layout.area(band_mm), trained.net), trained
