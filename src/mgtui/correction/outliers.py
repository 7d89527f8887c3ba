"""Refuse gathered points whose correction is far from what their neighbours say it should be.

An arm's error field is smooth: over a few grid pitches it is a plane to within the arm's
repeatability. Each point's correction is predicted from a plane fitted to its neighbours within
`WINDOW` nodes on its own plane (itself left out); a point whose correction misses that
prediction by more than `OUTLIER_FLOOR_MM`, or `OUTLIER_FACTOR` times the median miss, is an
outlier (a mis-read dot, a typo in a CSV, a command in other units). The worst is taken out and
the rest judged again, so one wild point does not condemn its neighbours.
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import numpy as np

from mgtui.core.dataset import GatheredPoints
from mgtui.correction.grid_fit import PlanarLayout
from mgtui.errors import MgtuiError

PLAUSIBLE_CORRECTION_MM = 50.0
"""No small arm's absolute error comes near this: a larger correction is a wrong row or wrong units."""
WINDOW = 2
"""Neighbours up to this many nodes away along rows and columns (a 5 × 5 patch)."""
MIN_NEIGHBOURS = 5
"""Fewer neighbours than this (tiny grids) cannot judge a point."""
OUTLIER_FLOOR_MM = 0.5
OUTLIER_FACTOR = 8.0
MAX_NAMED = 20
"""Outliers looked for at most: more than this and the data are wrong as a whole."""


class Outlier(NamedTuple):
    index: int
    """Into the gathered points."""
    miss_mm: float
    """How far its correction is from what its neighbours give."""
    predicted_mm: np.ndarray
    """What its neighbours give."""


def find_outliers(points: GatheredPoints, layout: PlanarLayout) -> tuple[list[Outlier], float]:
    """The outliers, worst first, and the limit they were judged by; MgtuiError for a correction
    no arm could have (a wrong row or wrong units, not a point to gather again)."""
    corrections = points.corrections_mm
    along = np.abs(corrections)                       # per axis: a norm of 1e308 would overflow
    wild = np.flatnonzero(along.max(axis=1) > PLAUSIBLE_CORRECTION_MM)
    if len(wild):
        k = int(wild[np.argmax(along[wild].max(axis=1))])
        axis = int(np.argmax(along[k]))
        name = "xyz"[axis]
        raise MgtuiError(f"{where(points, layout, k)}: commanded {name} is {corrections[k, axis]:+.6g} mm from "
                         f"desired {name}; no arm misses by over {PLAUSIBLE_CORRECTION_MM:g} mm "
                         f"({len(wild)} such point(s))",
                         "check that row: desired and commanded in the same frame and in mm")
    field = layout.grid_of(corrections)
    valid = np.zeros(field.shape[:3], dtype=bool)
    valid[layout.index[:, 0], layout.index[:, 1], layout.index[:, 2]] = True
    node_of = {tuple(int(v) for v in node): k for k, node in enumerate(layout.index)}
    predicted, miss, judged = _misses(field, valid)
    threshold = max(OUTLIER_FLOOR_MM, OUTLIER_FACTOR * float(np.median(miss[judged]))) if judged.any() else np.inf
    found: list[Outlier] = []
    while judged.any() and len(found) < MAX_NAMED:
        worst = np.unravel_index(np.argmax(np.where(judged, miss, -1.0)), miss.shape)
        if miss[worst] <= threshold:
            break
        found.append(Outlier(node_of[tuple(int(v) for v in worst)], float(miss[worst]), predicted[worst].copy()))
        valid[worst] = False
        predicted, miss, judged = _misses(field, valid)
    return found, threshold


def refuse_outliers(points: GatheredPoints, layout: PlanarLayout, session: Path | None = None) -> None:
    """MgtuiError naming the outliers (their CSV lines or dots), their corrections and what their
    neighbours give, and how to gather them again if they came from `session`; nothing when the
    field is smooth."""
    found, threshold = find_outliers(points, layout)
    if found:
        if session is None:
            todo = "correct or remove those rows"
        else:
            dots = dict.fromkeys(f"{int(layout.index[o.index, 2])},{int(layout.index[o.index, 1])}" for o in found)
            todo = (f"gather them again: mgtui gather --session {session} {' '.join(f'--redo {d}' for d in dots)} "
                    "(in the app: o on the gather step)")
        corrections = points.corrections_mm
        text = "; ".join(f"{where(points, layout, o.index)}: correction ({_xyz(corrections[o.index])}) mm, "
                         f"{o.miss_mm:.3f} mm from what its neighbours give ({_xyz(o.predicted_mm)})"
                         for o in found[:5])
        more = f" (and {len(found) - 5} more)" if len(found) > 5 else ""
        raise MgtuiError(f"{len(found)}{'+' if len(found) == MAX_NAMED else ''} point(s) do not fit the smooth "
                         f"error around them (limit {threshold:.3f} mm): {text}{more}", todo)


def _misses(field: np.ndarray, valid: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each node's prediction from its neighbours, how far its value is from it, and which
    nodes had enough neighbours to be judged."""
    predicted, count = _planes(field, valid)
    judged = valid & (count >= MIN_NEIGHBOURS)
    miss = np.where(judged, np.linalg.norm(field - predicted, axis=-1), 0.0)
    return predicted, miss, judged


def _planes(field: np.ndarray, valid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For every node, the value at it of the least-squares plane a + b·Δcol + c·Δrow through the
    valid nodes within WINDOW (the node itself left out), and how many there were."""
    planes, rows, cols, _ = field.shape
    normal = np.zeros((planes, rows, cols, 3, 3))
    rhs = np.zeros((planes, rows, cols, 3, 3))
    count = np.zeros((planes, rows, cols))
    values = np.where(valid[..., None], field, 0.0)
    for dr in range(-WINDOW, WINDOW + 1):
        for dc in range(-WINDOW, WINDOW + 1):
            if dr == 0 and dc == 0:
                continue
            w = np.zeros((planes, rows, cols))
            f = np.zeros_like(field)
            dst_r, src_r = _overlap(rows, dr)
            dst_c, src_c = _overlap(cols, dc)
            w[:, dst_r, dst_c] = valid[:, src_r, src_c]
            f[:, dst_r, dst_c] = values[:, src_r, src_c]
            basis = np.array([1.0, dc, dr])
            normal += w[..., None, None] * np.outer(basis, basis)
            rhs += basis[:, None] * f[..., None, :]
            count += w
    normal += np.diag([0.0, 1e-9, 1e-9])        # a line of neighbours: the plane's slope across it is nil
    degenerate = count < MIN_NEIGHBOURS
    normal[degenerate] = np.eye(3)
    coef = np.linalg.solve(normal, rhs)
    return coef[..., 0, :], count


def _overlap(n: int, d: int) -> tuple[slice, slice]:
    """Slices so that dst[i] takes src[i + d] where both are inside 0..n−1."""
    if d >= 0:
        return slice(0, max(n - d, 0)), slice(d, n)
    return slice(-d, n), slice(0, max(n + d, 0))


def _xyz(v) -> str:
    return ", ".join(f"{float(c):+.3f}" for c in v)


def where(points: GatheredPoints, layout: PlanarLayout, k: int) -> str:
    """Point `k` as a person finds it: its CSV line, or its dot (and plane)."""
    plane, row, col = (int(v) for v in layout.index[k])
    if points.source_lines is not None:
        return f"line {int(points.source_lines[k])}"
    where = f"dot ({col}, {row})"
    return where + (f" on plane {int(layout.labels[plane])}" if len(layout.labels) > 1 else "")
