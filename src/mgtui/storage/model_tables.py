"""Models ↔ the plain tables a profile stores (numpy-only both ways: the runtime reads these)."""

from __future__ import annotations

import numpy as np

from mgtui.core import kinematics as kin
from mgtui.core.area import MappedArea
from mgtui.core.frames import UserFrame
from mgtui.core.grid_map import GridMap
from mgtui.core.hybrid import Hybrid, KinematicParams
from mgtui.core.learned import NNCartesian, NNJoint
from mgtui.core.mlp import MLP
from mgtui.errors import FileFormatError

KINDS = ("bilinear", "trilinear", "nn-cartesian", "nn-joint", "hybrid")


def model_table(model) -> dict:
    if isinstance(model, GridMap):
        return _grid_table(model)
    if isinstance(model, (NNCartesian, NNJoint)):
        t = {"kind": model.kind, **_area_table(model.area), "net": _mlp_table(model.net)}
        if isinstance(model, NNCartesian):
            t["use_z"] = model.use_z
        return t
    if isinstance(model, Hybrid):
        p = model.params
        return {"kind": "hybrid", "kinematics": {
            "j2_offset_deg": p.j2_offset_deg, "j3_offset_deg": p.j3_offset_deg,
            "l1x_mm": p.geometry.l1x_mm, "l1z_mm": p.geometry.l1z_mm, "l2_mm": p.geometry.l2_mm,
            "l3_mm": p.geometry.l3_mm, "sag_mm": p.sag_mm, "map_rotation_deg": p.map_rotation_deg,
            "map_translation_mm": list(p.map_translation_mm)}, "residual": _grid_table(model.residual)}
    raise TypeError(f"no profile table for {type(model).__name__}")


def model_from(f, key: str = "model"):
    """Decode the model table at `key`; `f` is the reader's typed field access."""
    kind = f.get(f"{key}.kind", str)
    if kind in ("bilinear", "trilinear"):
        return _grid_from(f, key, kind)
    if kind == "nn-cartesian":
        return NNCartesian(_area_from(f, key), _mlp_from(f, f"{key}.net"), f.get(f"{key}.use_z", bool))
    if kind == "nn-joint":
        return NNJoint(_area_from(f, key), _mlp_from(f, f"{key}.net"))
    if kind == "hybrid":
        k = f"{key}.kinematics"
        params = KinematicParams(
            f.number(f"{k}.j2_offset_deg"), f.number(f"{k}.j3_offset_deg"),
            kin.Geometry(f.number(f"{k}.l1x_mm"), f.number(f"{k}.l1z_mm"), f.number(f"{k}.l2_mm"),
                         f.number(f"{k}.l3_mm")),
            f.number(f"{k}.sag_mm"), f.number(f"{k}.map_rotation_deg"), tuple(f.floats(f"{k}.map_translation_mm", 3)))
        return Hybrid(params, _grid_from(f, f"{key}.residual", f.get(f"{key}.residual.kind", str)))
    raise FileFormatError(f.path, f"{key}.kind", f"unknown model kind {kind!r} (this mgtui knows {', '.join(KINDS)})")


def _grid_table(g: GridMap) -> dict:
    return {"kind": g.kind, "grid_origin_mm": list(g.frame.origin_mm), "grid_angle_deg": g.frame.angle_deg,
            "pitch_mm": list(g.pitch_mm), "shape": [len(g.plane_z_mm), *g.shape], "plane_z_mm": list(g.plane_z_mm),
            "height_band_mm": g.height_band_mm, "corrections_mm": g.values_mm.reshape(-1, 3).tolist()}


def _grid_from(f, key: str, kind: str) -> GridMap:
    frame = UserFrame(tuple(f.floats(f"{key}.grid_origin_mm", 3)), f.number(f"{key}.grid_angle_deg"))
    pitch = f.floats(f"{key}.pitch_mm", 2)
    if min(pitch) <= 0:
        raise FileFormatError(f.path, f"{key}.pitch_mm", f"must be positive, found {pitch}")
    shape = f.get(f"{key}.shape", list)
    if len(shape) != 3 or not all(isinstance(v, int) and not isinstance(v, bool) for v in shape) \
            or shape[0] < 1 or min(shape[1:]) < 2:
        raise FileFormatError(f.path, f"{key}.shape", f"expected [planes, rows, cols] with rows, cols ≥ 2, found {shape!r}")
    planes, rows, cols = shape
    if (kind == "bilinear") != (planes == 1):
        raise FileFormatError(f.path, f"{key}.shape", f"a {kind} map cannot have {planes} plane(s)")
    heights = f.floats(f"{key}.plane_z_mm", planes)
    if any(b <= a for a, b in zip(heights, heights[1:], strict=False)):
        raise FileFormatError(f.path, f"{key}.plane_z_mm", f"must increase, found {heights}")
    band = f.number(f"{key}.height_band_mm")
    if band < 0:
        raise FileFormatError(f.path, f"{key}.height_band_mm", f"must not be negative, found {band}")
    values = f.matrix(f"{key}.corrections_mm", planes * rows * cols, 3).reshape(planes, rows, cols, 3)
    return GridMap(frame, tuple(pitch), heights, values, band)


def _area_table(a: MappedArea) -> dict:
    return {"area_origin_mm": list(a.frame.origin_mm), "area_angle_deg": a.frame.angle_deg,
            "extent_mm": list(a.extent_mm), "z_range_mm": list(a.z_range_mm)}


def _area_from(f, key: str) -> MappedArea:
    frame = UserFrame(tuple(f.floats(f"{key}.area_origin_mm", 3)), f.number(f"{key}.area_angle_deg"))
    extent = f.floats(f"{key}.extent_mm", 2)
    z = f.floats(f"{key}.z_range_mm", 2)
    if min(extent) <= 0 or z[1] < z[0]:
        raise FileFormatError(f.path, f"{key}.extent_mm", f"empty area: extent {extent}, heights {z}")
    return MappedArea(frame, tuple(extent), tuple(z))


def _mlp_table(net: MLP) -> dict:
    return {"layers": [{"weight": W.tolist(), "bias": b.tolist()} for W, b in zip(net.weights, net.biases, strict=True)],
            "x_mean": net.x_mean.tolist(), "x_std": net.x_std.tolist(),
            "y_mean": net.y_mean.tolist(), "y_std": net.y_std.tolist()}


def _mlp_from(f, key: str) -> MLP:
    n_layers = len(f.get(f"{key}.layers", list))
    if n_layers == 0:
        raise FileFormatError(f.path, f"{key}.layers", "no layers")
    x_mean = f.floats(f"{key}.x_mean", len(f.get(f"{key}.x_mean", list)))
    width = len(x_mean)
    weights, biases = [], []
    for n in range(n_layers):
        out = len(f.get(f"{key}.layers[{n}].bias", list))
        biases.append(np.array(f.floats(f"{key}.layers[{n}].bias", out)))
        weights.append(f.matrix(f"{key}.layers[{n}].weight", out, width))
        width = out
    return MLP(tuple(weights), tuple(biases), np.array(x_mean), np.array(f.floats(f"{key}.x_std", len(x_mean))),
               np.array(f.floats(f"{key}.y_mean", width)), np.array(f.floats(f"{key}.y_std", width)))
