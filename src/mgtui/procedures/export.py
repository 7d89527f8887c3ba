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
from mgtui.correction.compare import UNCORRECTED, Score, cross_validate, format_scores, nth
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
STRUCTURE = "kinematic"
"""What auto takes when the held-out split leaves too few points to identify the arm's structure: on 10
simulated robots from 9 dots it lands 0.044 mm from new points where bilinear, the only grid the split
could score, lands 0.076 (bench/few_points.py)."""
NO_LEAD_MM = 0.001
"""A lead over the next best under this, a micrometre, is a tie: on 10 simulated robots the kinematic
model and the hybrid land within it of each other from new points at every density (bench/few_points.py)."""
SPLITS = tuple((c, r) for r in range(AUTO_STRIDE) for c in range(AUTO_STRIDE))
"""The held-out splits auto repeats: training on every AUTO_STRIDE-th row and column from each of these
(column, row) starts, so every point is held out in most of them."""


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
    """What auto picks for these points, and the profile's `selection` saying why and how sure: the
    lowest held-out error over the SPLITS the lattice allows, or the arm's structure (STRUCTURE) when
    they leave too few points to identify it."""
    runs: list[list[Score]] = []
    why = None
    for k, offset in enumerate(SPLITS):
        step = None if progress is None else (
            lambda d, n, what, k=k: progress(k * n + d, len(SPLITS) * n, f"split {k + 1} of {len(SPLITS)}: {what}"))
        try:
            runs.append(cross_validate(points, ctx, stride=AUTO_STRIDE, layout=layout, progress=step, offset=offset))
        except MgtuiError as exc:                 # a lattice too small to hold points out from this start
            if not runs:
                why = exc.what
                break
    refused = [sc for scores in runs for sc in scores if sc.method == STRUCTURE and sc.table is None]
    if why is None and refused:
        why = (f"training on every {nth(AUTO_STRIDE)} row and column leaves {refused[0].train_points} points, too "
               f"few to score it ({refused[0].problem})")
    if why is not None:
        return STRUCTURE, {"chosen": STRUCTURE, "held_out_mean_mm": {},
                           "by": (f"the arm's structure: {why}; from so few dots it beats a grid "
                                  "(bench/few_points.py), so it is not judged on held-out points"),
                           "report": format_scores(runs[0], AUTO_STRIDE) if runs else why}
    held = repeated(runs)
    method = min(held, key=lambda m: float(np.mean(held[m])))
    return method, {"chosen": method, "certainty": certainty(method, held),
                    "by": (f"lowest mean held-out error, training on every {nth(AUTO_STRIDE)} row and column and "
                           f"testing on the rows in between, from {len(runs)} start{'s' if len(runs) > 1 else ''}"),
                    "held_out_mean_mm": {m: float(np.mean(v)) for m, v in held.items()},
                    "report": format_scores(runs[0], AUTO_STRIDE)}


def repeated(runs: list[list[Score]]) -> dict[str, list[float]]:
    """Each method's held-out mean on every split, for the methods every split could score."""
    ok = [{sc.method: sc.table.total.mean for sc in scores if sc.table is not None and sc.method != UNCORRECTED}
          for scores in runs]
    return {m: [r[m] for r in ok] for m in ok[0] if all(m in r for r in ok)}


def certainty(method: str, held: dict[str, list[float]]) -> str:
    """How sure the choice is: on how many splits `method` was the best, and by how much it leads the
    next best over them."""
    n = len(held[method])
    wins = sum(min(held, key=lambda m: held[m][k]) == method for k in range(n))
    others = sorted((m for m in held if m != method), key=lambda m: float(np.mean(held[m])))
    if not others:
        return f"the only method scored, on {n} split{'s' if n > 1 else ''}"
    lead = np.array(held[others[0]]) - np.array(held[method])
    spread = f" ({lead.min():+.4f} to {lead.max():+.4f} over the splits)" if n > 1 else ""
    if n == 1:
        sure = "one split only: how sure cannot be told"
    elif lead.mean() < NO_LEAD_MM:
        sure = "a tie, either will do"
    elif lead.min() <= 0:
        sure = "not sure, the next best did as well on some split"
    else:
        sure = "sure" if wins == n else "fairly sure"
    return (f"best on {wins} of {n} split{'s' if n > 1 else ''}, {lead.mean():.4f} mm ahead of {others[0]} on "
            f"average{spread}: {sure}")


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
