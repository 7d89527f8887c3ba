"""Recover the regular grid a set of desired points lies on (from a session or a CSV)."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from mgtui.core.frames import UserFrame
from mgtui.errors import MgtuiError

OFF_GRID_TOLERANCE = 0.02
"""Largest distance of a point from its grid node, as a fraction of the pitch."""


class GridLayout(NamedTuple):
    frame: UserFrame
    """Origin at node (0, 0) at the mean plane height; x along the grid's columns."""
    pitch_mm: tuple[float, float]
    index: np.ndarray
    """(N, 2) column and row of each point."""
    shape: tuple[int, int]
    """(rows, cols)."""


def _line(lines, k: int) -> str:
    return f"line {int(lines[k])}" if lines is not None else f"point {k + 1}"


def infer_grid(desired_mm: np.ndarray, lines: np.ndarray | None = None,
               axis_hint_deg: float | None = None) -> GridLayout:
    """Find the grid's rotation, pitch and every point's node; refuse anything irregular.

    The grid's x axis is the one of its four directions nearest `axis_hint_deg` (the
    gathering frame's x axis), so columns and rows keep their meaning.
    """
    p = np.asarray(desired_mm, dtype=float)
    if len(p) < 4:
        raise MgtuiError(f"{len(p)} points cannot make a grid", "a bilinear map needs at least 2 × 2 points")
    xy = p[:, :2]
    _refuse_duplicates(xy, lines)
    nn = nearest_neighbours(xy)
    vec = xy[nn] - xy
    angle4 = np.arctan2(vec[:, 1], vec[:, 0]) * 4.0
    theta = math.atan2(np.sin(angle4).mean(), np.cos(angle4).mean()) / 4.0
    if axis_hint_deg is not None:
        hint = math.radians(axis_hint_deg)
        theta += (math.pi / 2) * round((hint - theta) / (math.pi / 2))
    c, s = math.cos(theta), math.sin(theta)
    g = np.stack([c * xy[:, 0] + s * xy[:, 1], -s * xy[:, 0] + c * xy[:, 1]], axis=1)
    along = np.abs(vec @ np.array([c, s]))
    across = np.abs(vec @ np.array([-s, c]))
    pitch = []
    for lengths in (along, across):
        steps = lengths[lengths > 0.5 * np.linalg.norm(vec, axis=1)]
        if len(steps) == 0:
            steps = np.linalg.norm(vec, axis=1)
        pitch.append(float(np.median(steps)))
    lo = g.min(axis=0)
    idx = np.rint((g - lo) / np.array(pitch))
    lo = np.median(g - idx * np.array(pitch), axis=0)  # one stray point must not shift the grid
    for _ in range(2):
        # the nearest neighbour's distance is the least of four noisy ones, a little short of the
        # pitch: refit pitch and origin over the whole span (an index error far out would grow
        # with the number of columns), then index again
        idx = np.rint((g - lo) / np.array(pitch))
        for axis in range(2):
            if idx[:, axis].max() > 0:
                pitch[axis], lo[axis] = (float(v) for v in np.polyfit(idx[:, axis], g[:, axis], 1))
    idx = _check_on_grid(g, lo, pitch, lines)
    cols, rows = idx.max(axis=0) + 1
    seen: dict[tuple[int, int], int] = {}
    for k, (i, j) in enumerate(idx):
        if (i, j) in seen:
            raise MgtuiError(f"{_line(lines, k)} and {_line(lines, seen[(i, j)])} fall on the same grid node",
                             "remove the duplicate")
        seen[(int(i), int(j))] = k
    if len(seen) != rows * cols:
        missing = [(i, j) for j in range(rows) for i in range(cols) if (i, j) not in seen]
        raise MgtuiError(f"the grid is incomplete: {len(missing)} of {rows * cols} nodes missing "
                         f"(first: column {missing[0][0]}, row {missing[0][1]})",
                         "gather the missing points, or fit the complete part only")
    if cols < 2 or rows < 2:
        raise MgtuiError(f"the points form a {cols} × {rows} line, not a grid", "a bilinear map needs 2 × 2 or more")
    origin_xy = lo[0] * np.array([c, s]) + lo[1] * np.array([-s, c])
    frame = UserFrame((float(origin_xy[0]), float(origin_xy[1]), float(p[:, 2].mean())), math.degrees(theta))
    return GridLayout(frame, (pitch[0], pitch[1]), idx, (int(rows), int(cols)))


def _refuse_duplicates(xy: np.ndarray, lines) -> None:
    """Two points with the same desired x, y (to a micrometre) name both lines; O(n log n)."""
    key = np.round(xy, 3)
    order = np.lexsort((key[:, 1], key[:, 0]))
    same = np.flatnonzero((np.diff(key[order], axis=0) == 0).all(axis=1))
    if len(same):
        a, b = sorted((int(order[same[0]]), int(order[same[0] + 1])))
        raise MgtuiError(f"{_line(lines, a)} and {_line(lines, b)} have the same desired point", "remove the duplicate")


MAX_NEAR_POINTS = 20000
"""More points than this within a few spacings of each other: not a grid (and too many to compare)."""


def nearest_neighbours(xy: np.ndarray) -> np.ndarray:
    """The index of each point's nearest other point (distinct points, two or more). Points are
    hashed into cells about one grid spacing wide and compared with the cells around them only,
    ring after ring until the nearest is certain: O(n) for points spread like a grid."""
    n = len(xy)
    lo = xy.min(axis=0)
    span = xy.max(axis=0) - lo
    h = max(math.sqrt(span[0] * span[1] / n), float(span.max()) / n, 1e-9)
    buckets: dict[tuple[int, int], list[int]] = {}
    for k, cell in enumerate(np.floor((xy - lo) / h).astype(np.int64).tolist()):
        buckets.setdefault((cell[0], cell[1]), []).append(k)
    cells = {key: np.array(members) for key, members in buckets.items()}
    nn = np.empty(n, dtype=np.intp)
    for (i, j), members in cells.items():
        ring = 1
        while True:
            near = [cells[(a, b)] for a in range(i - ring, i + ring + 1) for b in range(j - ring, j + ring + 1)
                    if (a, b) in cells]
            cand = np.concatenate(near)
            if len(cand) * len(members) > MAX_NEAR_POINTS * 64:
                raise MgtuiError(f"{len(cand)} points lie within {ring * h:.3g} mm of each other: they are not "
                                 "spread like a grid", "give the points of one regular grid")
            d2 = ((xy[members][:, None, :] - xy[cand][None, :, :]) ** 2).sum(-1)
            d2[members[:, None] == cand[None, :]] = np.inf
            best = d2.min(axis=1)
            if np.isfinite(best).all() and math.sqrt(float(best.max())) <= ring * h:
                nn[members] = cand[d2.argmin(axis=1)]
                break
            ring += 1
    return nn


def _check_on_grid(g: np.ndarray, lo: np.ndarray, pitch: list[float], lines) -> np.ndarray:
    idx_f = (g - lo) / np.array(pitch)
    idx = np.rint(idx_f).astype(int)
    off = np.linalg.norm((idx_f - idx) * np.array(pitch), axis=1)
    worst = int(np.argmax(off))
    if off[worst] > OFF_GRID_TOLERANCE * min(pitch):
        raise MgtuiError(f"{_line(lines, worst)}: desired point is {off[worst]:.3f} mm off the regular grid "
                         f"(pitch {pitch[0]:.3f} × {pitch[1]:.3f} mm)",
                         "bilinear needs points on a regular grid; check that row")
    return idx
