"""Fit a correction to a session or a points CSV and export it as a profile."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mgtui.core.frames import two_point_frame
from mgtui.core.stats import error_table
from mgtui.correction.bilinear import DEFAULT_HEIGHT_BAND_MM, fit_bilinear
from mgtui.errors import MgtuiError
from mgtui.runtime import Profile, load_profile
from mgtui.storage.points_csv import read_points_csv
from mgtui.storage.profile_writer import bilinear_model_table, write_profile
from mgtui.storage.session import Session, gathered_points

METHODS = {"bilinear": "bilinear interpolation over the gathered grid (thesis §4.5.1)"}


def export_profile(source: str | Path, out: str | Path, method: str = "bilinear", name: str | None = None,
                   plane: int | None = None, height_band_mm: float = DEFAULT_HEIGHT_BAND_MM) -> Profile:
    source = Path(source)
    if not source.exists():
        raise MgtuiError(f"{source}: no session directory or points CSV here", "check the path")
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")
    gathered: dict = {"source": str(source)}
    frames: dict = {}
    statistics: dict = {}
    if source.is_dir():
        with Session.open(source) as session:
            points = gathered_points(session)
            m = session.manifest
            g = m["gather"]
            gathered |= {"robot": m["robot"]["name"], "date": m["created"], "points": points.count,
                         "grid": {"cols": g["cols"], "rows": g["rows"], "pitch_mm": g["pitch_mm"]},
                         "tool": {"x_mm": g["tool_x_mm"], "y_mm": g["tool_y_mm"], "z_mm": g["tool_z_mm"]},
                         "threshold_mm": g["threshold_mm"]}
            frame = session.records("frame", phase="train")[-1]
            frames["train"] = {"origin_mm": frame["origin_mm"], "x_point_mm": frame["x_point_mm"],
                               "angle_deg": frame["angle_deg"]}
            repeats = session.records("repeat", phase="train")
            if repeats:
                statistics["repeatability"] = error_table([r["displacement_mm"] for r in repeats]).as_dict()
    else:
        points = read_points_csv(source)
        if plane is not None:
            if points.plane is None:
                raise ValueError(f"{source} has no 'plane' column to choose plane {plane} from")
            keep = points.plane == plane
            points = type(points)(*(a[keep] if a is not None else None for a in points))
        gathered |= {"robot": "unknown (points CSV)", "points": points.count}
        first, second = points.desired_mm[0], points.desired_mm[1]
        frames["train"] = {"origin_mm": first.tolist(), "x_point_mm": second.tolist(),
                           "angle_deg": two_point_frame(first, second, min_separation_mm=0.0).angle_deg}
    grid = fit_bilinear(points, height_band_mm, frames["train"]["angle_deg"])
    statistics["position_error"] = error_table(points.corrections_mm).as_dict()
    statistics["largest_correction_mm"] = float(np.max(np.linalg.norm(points.corrections_mm, axis=1)))
    rows, cols = grid.shape
    gathered["grid_found"] = {"rows": rows, "cols": cols, "pitch_mm": list(grid.pitch_mm)}
    gathered["plane_z_mm"] = float(grid.frame.origin_mm[2])
    frames["grid"] = {"origin_mm": list(grid.frame.origin_mm), "angle_deg": grid.frame.angle_deg}
    write_profile(out, name or Path(out).stem, method, bilinear_model_table(grid), gathered, frames, statistics)
    return load_profile(out)
