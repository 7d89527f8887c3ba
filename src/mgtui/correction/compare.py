"""Honest comparison: fit every method on a subsample of the grid, score it on the points left out.

Hold-out: the nodes on every `stride`-th row and column train; the nodes of the rows between them,
inside their area, test (all planes). The score is how far each method's predicted command lands
from the command that was measured to work — never a point it was trained on, nor one gathered
just before or after one: a gathering runs along the rows, and the arm's scatter persists over
short moves (devices/sim/robot_model.py), so a point between two trained ones on their own row
shares their scatter, and a map that interpolates scatter would score better there than on a new
point.
"""

from __future__ import annotations

from typing import Callable, NamedTuple

import numpy as np

from mgtui.core.dataset import GatheredPoints
from mgtui.core.stats import ErrorTable, error_table
from mgtui.correction.grid_fit import PlanarLayout
from mgtui.correction.methods import FitContext, applicable, fit
from mgtui.errors import MgtuiError

UNCORRECTED = "uncorrected"
"""The reference every comparison starts with: the held-out points' error with no correction."""


class Score(NamedTuple):
    method: str
    table: ErrorTable | None
    fit_s: float
    train_points: int
    problem: str | None = None
    """Why the method could not be scored, if it could not."""
    outside_points: int = 0
    """Points beyond the last trained row or column (off the trained map), not tested."""
    beside_points: int = 0
    """Points between trained ones on their own rows, not tested (they share their scatter)."""


def nth(stride: int) -> str:
    """"second", "third", "4th": how the held-out split names its stride."""
    return {2: "second", 3: "third"}.get(stride, f"{stride}th")


def split(layout: PlanarLayout, stride: int,
          offset: tuple[int, int] = (0, 0)) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Masks of the training points, the held-out points and the trained map's span for one stride:
    training on every `stride`-th column and row from column and row `offset`, testing on the rows
    between them."""
    rows, cols = layout.shape
    col, row = layout.index[:, 2], layout.index[:, 1]
    oc, orow = offset
    top_c = oc + (cols - 1 - oc) // stride * stride
    top_r = orow + (rows - 1 - orow) // stride * stride
    train = (col % stride == oc) & (row % stride == orow)
    span = (col >= oc) & (col <= top_c) & (row >= orow) & (row <= top_r)
    test = span & (row % stride != orow)
    if top_c - oc < stride or top_r - orow < stride:
        at = f" from column {oc + 1}, row {orow + 1}" if offset != (0, 0) else ""
        raise MgtuiError(f"a {cols} × {rows} grid is too small to train on every {nth(stride)} row and column{at} and "
                         "test on the rows between", "gather more of the board's dots to compare models (auto "
                         "takes the arm's structure meanwhile)")
    return train, test, span


def subset(points: GatheredPoints, mask: np.ndarray) -> GatheredPoints:
    return GatheredPoints(*(a[mask] if a is not None else None for a in points))


def cross_validate(points: GatheredPoints, ctx: FitContext, methods: list[str] | None = None,
                   stride: int = 2, layout: PlanarLayout | None = None,
                   progress: Callable[[int, int, str], None] | None = None,
                   offset: tuple[int, int] = (0, 0)) -> list[Score]:
    """Every method fitted on the training points (`split`) and scored on the held-out ones;
    `progress(done, total, what)` after each method (the networks take tens of seconds)."""
    layout = layout or PlanarLayout(points, ctx.axis_hint_deg)
    methods = methods or applicable(layout)
    train, test, span = split(layout, stride, offset)
    train_pts, test_pts = subset(points, train), subset(points, test)
    left = {"outside_points": int((~span).sum()), "beside_points": int((span & ~train & ~test).sum())}
    scores = [Score(UNCORRECTED, error_table(test_pts.desired_mm - test_pts.commanded_mm), 0.0, train_pts.count,
                    **left)]
    for k, m in enumerate(methods):
        if progress is not None:
            progress(k, len(methods), f"fitting {m} on {train_pts.count} points ({k + 1} of {len(methods)})")
        try:
            fitted = fit(m, train_pts, ctx)
            predicted = test_pts.desired_mm + fitted.model.evaluate(test_pts.desired_mm, False, ctx.lookup)
            scores.append(Score(m, error_table(predicted - test_pts.commanded_mm), fitted.seconds, train_pts.count,
                                **left))
        except MgtuiError as exc:
            scores.append(Score(m, None, 0.0, train_pts.count, exc.what, **left))
    return scores


def best(scores: list[Score]) -> Score:
    """The method with the lowest held-out mean (never the uncorrected reference)."""
    ok = [s for s in scores if s.table is not None and s.method != UNCORRECTED]
    if not ok:
        raise MgtuiError("no method could be scored on these points", "; ".join(f"{s.method}: {s.problem}" for s in scores))
    return min(ok, key=lambda s: s.table.total.mean)


def subsample_study(points: GatheredPoints, ctx: FitContext, methods: list[str] | None = None,
                    strides: tuple[int, ...] = (2, 3, 4, 5)) -> dict[str, list[tuple[int, float]]]:
    """For each method, (training points, mean held-out error in mm) as the grid thins out."""
    out: dict[str, list[tuple[int, float]]] = {}
    for stride in strides:
        try:
            scores = cross_validate(points, ctx, methods, stride)
        except MgtuiError:
            break
        for s in scores:
            if s.table is not None and s.method != UNCORRECTED:
                out.setdefault(s.method, []).append((s.train_points, s.table.total.mean))
    return out


def format_scores(scores: list[Score], stride: int) -> str:
    """The thesis table side by side per method: mean/std/max per axis and total, and fit time."""
    ok = [s for s in scores if s.table is not None]
    if ok:
        first = ok[0]
        left = [f"the {first.beside_points} between trained points on their rows are not tested: gathered just "
                "before and after them, they share their scatter"] if first.beside_points else []
        if first.outside_points:
            left.append(f"the {first.outside_points} beyond the last trained row or column lie off the trained map")
        lines = [f"trained on the {first.train_points} points whose row and column are multiples of {stride}, "
                 f"tested on the {first.table.n} in the rows between them" + (f" ({'; '.join(left)})" if left else "")]
        widths = [max(9, len(s.method) + 1) for s in ok]          # each column its own: the table fits 80 columns
        lines.append(f"{'Error (mm)':<13}" + "".join(f"{s.method:>{w}}" for s, w in zip(ok, widths)))
        for axis in ("total", "x", "y", "z"):
            for stat, label in (("mean", "Average"), ("std", "Std"), ("max", "Max")):
                lines.append(f"{axis.capitalize() + ' ' + label:<13}" + "".join(
                    f"{getattr(getattr(s.table, axis), stat):>{w}.3f}" for s, w in zip(ok, widths)))
        lines.append(f"{'Fit (s)':<13}" + "".join(f"{s.fit_s:>{w}.2f}" for s, w in zip(ok, widths)))
        lines.append(f"{'Test points':<13}" + "".join(f"{s.table.n:>{w}d}" for s, w in zip(ok, widths)))
    else:
        lines = ["no method could be scored"]
    for s in scores:
        if s.table is None:
            lines.append(f"{s.method}: not scored — {s.problem}")
    return "\n".join(lines)
