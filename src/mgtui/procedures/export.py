"""Fit a correction to a session or a points CSV and export it as a profile; compare methods."""

from __future__ import annotations

from pathlib import Path
from typing import Callable, NamedTuple

import numpy as np

from mgtui.core.dataset import GatheredPoints
from mgtui.core.frames import two_point_frame
from mgtui.core.kinematics import Tool
from mgtui.core.model_kinds import KINDS
from mgtui.core.stats import error_table
from mgtui.correction.compare import UNCORRECTED, best, cross_validate, format_scores
from mgtui.correction.grid_fit import PlanarLayout
from mgtui.correction.methods import FitContext, fit
from mgtui.correction.outliers import refuse_outliers
from mgtui.errors import MgtuiError
from mgtui.runtime import Profile, correction_bound_mm
from mgtui.storage.outputs import check_output
from mgtui.storage.points_csv import read_points_csv
from mgtui.storage.profile_writer import write_profile
from mgtui.storage.records import TRAIN, Frame, Repeat
from mgtui.storage.session import Session, gathered_points

AUTO = "auto"
AUTO_STRIDE = 2
STRUCTURE = "hybrid"
"""What auto takes when the held-out split leaves too few points to identify the arm's structure: on 10
simulated robots from 9 dots it lands 0.045 mm from new points where bilinear, the only grid the split
could score, lands 0.073 (bench/few_points.py)."""


class Source(NamedTuple):
    """Gathered points with everything a profile records about where they came from."""

    points: GatheredPoints
    ctx: FitContext
    gathered: dict
    frames: dict
    statistics: dict
    layout: PlanarLayout


def load_source(source: str | Path, plane: int | None = None, tool: Tool | None = None,
                r_deg: float | None = None, band_mm: float | None = None) -> Source:
    """A session directory, or a points CSV (whose tool and orientation must be given if not the flange's)."""
    source = Path(source)
    if not source.exists():
        raise MgtuiError(f"{source}: no session directory or points CSV here", "check the path")
    gathered: dict = {"source": str(source)}
    frames: dict = {}
    statistics: dict = {}
    if source.is_dir():
        with Session.read(source) as session:
            points = gathered_points(session)
            m = session.manifest
            g = m.needs_gather()
            tool, r_deg = g.tool, g.r_deg
            gathered |= {"robot": m.robot.name, "date": m.created,
                         "grid": {"cols": g.cols, "rows": g.rows, "pitch_mm": g.pitch_mm,
                                  "planes_dz_mm": list(g.planes_dz_mm)},
                         "threshold_mm": g.threshold_mm}
            frame = session.records(Frame, phase=TRAIN)[-1]
            frames["train"] = {"origin_mm": list(frame.origin_mm), "x_point_mm": list(frame.x_point_mm),
                               "angle_deg": frame.angle_deg}
            repeats = session.records(Repeat, phase=TRAIN)
            if repeats:
                statistics["repeatability"] = error_table([r.displacement_mm for r in repeats]).as_dict()
    else:
        points = read_points_csv(source)
        if points.count < 4:
            raise MgtuiError(f"{source}: {points.count} point(s), a grid needs at least 2 × 2",
                             "give every point of the grid gathered")
        tool = tool or Tool()
        r_deg = 0.0 if r_deg is None else r_deg
        gathered |= {"robot": "unknown (points CSV)"}
        first, second = points.desired_mm[0], points.desired_mm[1]
        frames["train"] = {"origin_mm": first.tolist(), "x_point_mm": second.tolist(),
                           "angle_deg": two_point_frame(first, second, min_separation_mm=0.0).angle_deg}
    if plane is not None:
        if points.plane is None or plane not in points.plane:
            raise MgtuiError(f"{source} has no plane {plane}", "choose one of the planes it has")
        keep = points.plane == plane
        points = GatheredPoints(*(a[keep] if a is not None else None for a in points))
    ctx = FitContext(tool, float(r_deg), frames["train"]["angle_deg"], band_mm)
    layout = PlanarLayout(points, ctx.axis_hint_deg)
    refuse_outliers(points, layout, source if source.is_dir() else None)
    gathered |= {"points": points.count, "tool_mm": [tool.x_mm, tool.y_mm, tool.z_mm], "r_deg": float(r_deg)}
    statistics["position_error"] = error_table(points.corrections_mm).as_dict()
    statistics["largest_correction_mm"] = float(np.max(np.linalg.norm(points.corrections_mm, axis=1)))
    return Source(points, ctx, gathered, frames, statistics, layout)


def choose(points: GatheredPoints, ctx: FitContext, layout: PlanarLayout,
           progress: Callable[[int, int, str], None] | None = None) -> tuple[str, dict]:
    """What auto picks for these points, and the profile's `selection` saying why: the lowest mean
    held-out error training on every AUTO_STRIDE-th row and column, or the arm's structure (STRUCTURE)
    when that split leaves too few points to identify it."""
    nth = {2: "second", 3: "third"}.get(AUTO_STRIDE, f"{AUTO_STRIDE}th")
    try:
        scores = cross_validate(points, ctx, stride=AUTO_STRIDE, layout=layout, progress=progress)
        structure = next((sc for sc in scores if sc.method == STRUCTURE and sc.table is None), None)
        why = None if structure is None else (f"training on every {nth} row and column leaves "
                                              f"{structure.train_points} points, too few to score it "
                                              f"({structure.problem})")
    except MgtuiError as exc:                     # a lattice too small to hold any point out
        scores, why = [], exc.what
    if why is not None:
        method = STRUCTURE
        by = (f"the arm's structure: {why}; from so few dots it beats a grid (bench/few_points.py), so it is "
              "not judged on held-out points")
    else:
        method = best(scores).method
        by = (f"lowest mean held-out error, training on every {nth} row and column and testing on the points "
              "in between")
    return method, {"chosen": method, "by": by,
                    "held_out_mean_mm": {s.method: s.table.total.mean for s in scores
                                         if s.table is not None and s.method != UNCORRECTED},
                    "report": format_scores(scores, AUTO_STRIDE)}


def export_profile(source: str | Path, out: str | Path, method: str = "bilinear", name: str | None = None,
                   plane: int | None = None, height_band_mm: float | None = None, tool: Tool | None = None,
                   r_deg: float | None = None, replace: bool = False,
                   progress: Callable[[int, int, str], None] | None = None) -> Profile:
    """Fit `method` to `source` and write the profile to `out` (an existing one only with `replace`);
    `progress` as cross_validate's, while auto compares the methods."""
    check_output(out, [source], replace)
    src = load_source(source, plane, tool, r_deg, height_band_mm)
    if method != AUTO and method not in KINDS:
        raise MgtuiError(f"unknown method {method!r}", f"choose one of {', '.join([*KINDS, AUTO])}")
    selection = None
    if method == AUTO:
        method, selection = choose(src.points, src.ctx, src.layout, progress)
    fitted = fit(method, src.points, src.ctx, src.layout)
    area = fitted.model.area
    gathered = {**src.gathered, "mapped_area": {"origin_mm": list(area.frame.origin_mm), "angle_deg": area.frame.angle_deg,
                                                 "extent_mm": list(area.extent_mm), "z_range_mm": list(area.z_range_mm)}}
    statistics = {**src.statistics, "fit": {"seconds": fitted.seconds, **fitted.notes}}
    bound = correction_bound_mm(src.statistics["largest_correction_mm"])
    meta, model = write_profile(out, name or Path(out).stem, method, fitted.model, gathered, src.frames, statistics,
                                bound, selection, replace)
    return Profile(meta, model, Path(out))


def compare(source: str | Path, plane: int | None = None, tool: Tool | None = None, r_deg: float | None = None,
            stride: int = 2, progress: Callable[[int, int, str], None] | None = None) -> str:
    src = load_source(source, plane, tool, r_deg)
    return format_scores(cross_validate(src.points, src.ctx, stride=stride, layout=src.layout, progress=progress),
                         stride)
