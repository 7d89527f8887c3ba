"""Recover the regular grid a set of desired points lies on (from a session or a CSV).

A first rotation and pair of pitches come from the points around a seed; then the grid is fitted by least
squares over a box around the seed that grows fourfold each time, until it holds every point. Each fit
places the next box's points from a rotation and pitches measured over a quarter of its span, so an error in
them cannot grow into a wrong node however long the grid is.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from mgtui.core.frames import UserFrame, rot2
from mgtui.errors import MgtuiError

OFF_GRID_TOLERANCE = 0.02
"""Largest distance of a point from its grid node, as a fraction of the pitch."""
NEIGHBOURHOOD = 128
"""Points nearest the seed whose neighbours give the first rotation and pitches."""
FIRST_REACH = 4
"""Half-width, in pitches, of the first box fitted around the seed."""
GROWTH = 4
"""Each box is this many times wider than the last."""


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
    """Find the grid's rotation, pitches and every point's node; refuse anything irregular.

    The grid's x axis is the one of its four directions nearest `axis_hint_deg` (the
    gathering frame's x axis), so columns and rows keep their meaning.
    """
    p = np.asarray(desired_mm, dtype=float)
    if len(p) < 4:
        raise MgtuiError(f"{len(p)} points cannot make a grid", "a bilinear map needs at least 2 × 2 points")
    xy = p[:, :2]
    _refuse_duplicates(xy, lines)
    seed = int(np.argmin(np.abs(xy - np.median(xy, axis=0)).max(axis=1)))
    angle_deg, pitch = _first_guess(xy, seed, axis_hint_deg)
    origin = xy[seed]
    reach = FIRST_REACH
    while True:
        u = _grid_coords(xy, origin, angle_deg, pitch)
        inside = (np.abs(u) <= reach).all(axis=1)
        angle_deg, pitch, origin = _fit(xy[inside], np.rint(u[inside]), angle_deg, pitch)
        if inside.all():
            break
        if reach > len(xy):
            far = int(np.argmax(np.abs(u).max(axis=1)))
            raise MgtuiError(f"{_line(lines, far)}: desired point is {math.dist(xy[far], xy[seed]):.6g} mm from "
                             f"the grid's middle, beyond any grid of {len(xy)} points at {pitch[0]:.3f} × "
                             f"{pitch[1]:.3f} mm", "give the points of one regular grid")
        reach *= GROWTH
    idx, angle_deg, pitch, origin = _check_on_grid(xy, angle_deg, pitch, origin, lines)
    lo = idx.min(axis=0)
    idx -= lo
    origin = origin + rot2(angle_deg) @ (lo * pitch)
    cols, rows = (int(v) for v in idx.max(axis=0) + 1)
    _refuse_shared_or_missing_nodes(idx, cols, rows, lines)
    if cols < 2 or rows < 2:
        raise MgtuiError(f"the points form a {cols} × {rows} line, not a grid", "a bilinear map needs 2 × 2 or more")
    frame = UserFrame((float(origin[0]), float(origin[1]), float(p[:, 2].mean())), angle_deg)
    return GridLayout(frame, (float(pitch[0]), float(pitch[1])), idx, (rows, cols))


def _refuse_duplicates(xy: np.ndarray, lines) -> None:
    """Two points with the same desired x, y (to a micrometre) name both lines; O(n log n)."""
    key = np.round(xy, 3)
    order = np.lexsort((key[:, 1], key[:, 0]))
    same = np.flatnonzero((np.diff(key[order], axis=0) == 0).all(axis=1))
    if len(same):
        a, b = sorted((int(order[same[0]]), int(order[same[0] + 1])))
        raise MgtuiError(f"{_line(lines, a)} and {_line(lines, b)} have the same desired point", "remove the duplicate")


def _first_guess(xy: np.ndarray, seed: int, axis_hint_deg: float | None) -> tuple[float, np.ndarray]:
    """Rotation (deg) and pitches from the points nearest the seed: the fourfold mean direction of each one's
    nearest neighbour; along each axis, the median step to each one's nearest point within 45° of that axis."""
    near = np.argpartition(np.abs(xy - xy[seed]).max(axis=1), min(NEIGHBOURHOOD, len(xy)) - 1)[:NEIGHBOURHOOD]
    v = xy[near][None, :, :] - xy[near][:, None, :]
    dist = np.hypot(v[..., 0], v[..., 1])
    np.fill_diagonal(dist, np.inf)
    rows = np.arange(len(near))
    nn = v[rows, dist.argmin(axis=1)]
    angle4 = np.arctan2(nn[:, 1], nn[:, 0]) * 4.0
    angle_deg = math.degrees(math.atan2(np.sin(angle4).mean(), np.cos(angle4).mean()) / 4.0)
    if axis_hint_deg is not None:
        angle_deg += 90.0 * round((axis_hint_deg - angle_deg) / 90.0)
    g = np.abs(v @ rot2(angle_deg))
    pitch = np.zeros(2)
    for axis, cone in enumerate((g[..., 0] >= g[..., 1], g[..., 1] > g[..., 0])):
        in_cone = np.where(cone, dist, np.inf)
        k = in_cone.argmin(axis=1)
        found = np.isfinite(in_cone[rows, k])
        if found.any():
            pitch[axis] = np.median(g[rows, k, axis][found])
        else:                       # one row around the seed (very unequal pitches, or a line): look farther
            w = np.abs((xy - xy[seed]) @ rot2(angle_deg))
            steps = w[w[:, axis] > w[:, 1 - axis], axis]
            pitch[axis] = steps.min() if len(steps) else 0.0
    pitch[pitch == 0] = pitch.max()             # a line: any pitch across it
    return angle_deg, pitch


def _grid_coords(xy: np.ndarray, origin: np.ndarray, angle_deg: float, pitch: np.ndarray) -> np.ndarray:
    """(N, 2) column and row of each point as real numbers (node (0, 0) at `origin`)."""
    return (xy - origin) @ rot2(angle_deg) / pitch


def _fit(xy: np.ndarray, idx: np.ndarray, angle_deg: float,
         pitch: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """Least squares of xy = origin + R(angle)·(idx·pitch) given each point's node: the angle (a Procrustes
    step, exact once the pitches are), then each pitch along its axis, twice; then the origin. An axis with
    one node keeps its pitch."""
    q = idx - idx.mean(axis=0)
    ss = (q * q).sum(axis=0)
    h = (xy - xy.mean(axis=0)) @ rot2(angle_deg)
    for _ in range(2):
        m = h.T @ (q * pitch)
        turn_deg = math.degrees(math.atan2(m[1, 0] - m[0, 1], m[0, 0] + m[1, 1]))
        h = h @ rot2(turn_deg)
        pitch = np.divide((h * q).sum(axis=0), ss, out=pitch.copy(), where=ss > 0)
        angle_deg += turn_deg
    return angle_deg, pitch, xy.mean(axis=0) - rot2(angle_deg) @ (idx.mean(axis=0) * pitch)


def _check_on_grid(xy: np.ndarray, angle_deg: float, pitch: np.ndarray, origin: np.ndarray,
                   lines) -> tuple[np.ndarray, float, np.ndarray, np.ndarray]:
    """Each point's node; refuses the farthest one beyond the tolerance. The grid is refitted first without the
    points off it (all of them if they are few, else the farthest), so a point off it is measured from where the
    others put its node."""
    idx, off = _nodes(xy, origin, angle_deg, pitch)
    on = off <= OFF_GRID_TOLERANCE * pitch.min()
    if not on.all():
        if 2 * on.sum() <= len(xy):
            on = np.arange(len(xy)) != np.argmax(off)
        angle_deg, pitch, origin = _fit(xy[on], idx[on], angle_deg, pitch)
        idx, off = _nodes(xy, origin, angle_deg, pitch)
    worst = int(np.argmax(off))
    if off[worst] > OFF_GRID_TOLERANCE * pitch.min():
        raise MgtuiError(f"{_line(lines, worst)}: desired point is {off[worst]:.3f} mm off the regular grid "
                         f"(pitch {pitch[0]:.3f} × {pitch[1]:.3f} mm)",
                         "bilinear needs points on a regular grid; check that row")
    return idx.astype(int), angle_deg, pitch, origin


def _nodes(xy: np.ndarray, origin: np.ndarray, angle_deg: float, pitch: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The nearest node of each point (as reals) and its distance from it (mm)."""
    u = _grid_coords(xy, origin, angle_deg, pitch)
    idx = np.rint(u)
    return idx, np.linalg.norm((u - idx) * pitch, axis=1)


def _refuse_shared_or_missing_nodes(idx: np.ndarray, cols: int, rows: int, lines) -> None:
    """Every node of the cols × rows grid holds exactly one point; O(n log n)."""
    order = np.lexsort((idx[:, 0], idx[:, 1]))                  # row by row, stable
    s = idx[order]
    same = np.flatnonzero((s[1:] == s[:-1]).all(axis=1)) + 1
    if len(same):
        k = same[np.argmin(order[same])]                        # the first point whose node is taken
        raise MgtuiError(f"{_line(lines, int(order[k]))} and {_line(lines, int(order[k - 1]))} fall on the same "
                         "grid node", "remove the duplicate")
    if len(idx) != rows * cols:
        at = np.arange(len(idx))
        gaps = np.flatnonzero((s[:, 0] != at % cols) | (s[:, 1] != at // cols))
        first = int(gaps[0]) if len(gaps) else len(idx)
        raise MgtuiError(f"the grid is incomplete: {rows * cols - len(idx)} of {rows * cols} nodes missing "
                         f"(first: column {first % cols}, row {first // cols})",
                         "gather the missing points, or fit the complete part only")
