"""The one registry of correction model kinds: a kind is its model class (in core), its fit
function (in `mgtui.correction`, imported only to fit: it may need torch) and one line here."""

from __future__ import annotations

from typing import NamedTuple

from mgtui.core.correction_model import CorrectionModel
from mgtui.core.grid_map import GridMap
from mgtui.core.hybrid import Hybrid, Kinematic
from mgtui.core.learned import NNCartesian, NNJoint
from mgtui.errors import MgtuiError


class ModelKind(NamedTuple):
    name: str
    description: str
    model: type[CorrectionModel]
    """Decodes the profile's `[model]` table."""
    fit: str
    """`module:function` of its fit: (points, layout, context, band_mm) → (model, notes)."""
    planes: str
    """What data it fits: "one" plane, "several" planes, or "any"."""


KINDS: dict[str, ModelKind] = {k.name: k for k in (
    ModelKind("bilinear", "bilinear interpolation over one gathered plane (thesis §4.5.1)", GridMap,
              "mgtui.correction.grid_fit:fit_bilinear", "one"),
    ModelKind("trilinear", "height-aware grid: bilinear on each plane, linear between planes", GridMap,
              "mgtui.correction.grid_fit:fit_trilinear", "several"),
    ModelKind("nn-cartesian", "neural network, grid x/y(/z) in, Cartesian correction out (thesis §4.5.2)",
              NNCartesian, "mgtui.correction.learned:fit_nn_cartesian", "any"),
    ModelKind("nn-joint", "neural network, J1–J3 in, joint correction out, tool-independent (thesis §4.5.3)",
              NNJoint, "mgtui.correction.learned:fit_nn_joint", "any"),
    ModelKind("kinematic", "identified MG400 kinematics alone: ten numbers, so few dots serve", Kinematic,
              "mgtui.correction.kinematic:fit_kinematic", "any"),
    ModelKind("hybrid", "identified MG400 kinematics, then a smooth residual where held-out rows bear it out", Hybrid,
              "mgtui.correction.kinematic:fit_hybrid", "any"),
)}
"""Every model kind by name, in the order the CLI lists them."""


def model_kind(name: str) -> ModelKind:
    if name not in KINDS:
        raise MgtuiError(f"unknown method {name!r}", f"choose one of {', '.join(KINDS)}")
    return KINDS[name]
