"""Recovering the grid of a large points CSV (correction/grid.py), and fitting it, as time and memory grow.

    python bench/grid_inference.py --json

A complete grid turned 20° with 0.01 mm of noise, of 286 (the board), 20,000 and 100,000
points; seconds to infer its layout, and the peak memory Python allocated doing it (a second
run, traced); then `fit_csv_s`: the whole `mgtui fit FILE.csv -o P.toml` on a CSV of those points
(an arm-like smooth error of a few mm, 0.02 mm noise): reading, the grid, the outlier check, the
bilinear map, writing the profile and reading it back.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np

from mgtui.core.dataset import GatheredPoints
from mgtui.correction.grid import infer_grid
from mgtui.procedures.export import export_profile
from mgtui.storage.points_csv import write_points_csv


def grid(cols: int, rows: int, rng) -> np.ndarray:
    c, r = np.meshgrid(np.arange(cols), np.arange(rows))
    t = np.radians(20.0)
    x, y = 15.0 * c.ravel(), 15.0 * r.ravel()
    xy = np.stack([np.cos(t) * x - np.sin(t) * y, np.sin(t) * x + np.cos(t) * y], 1) + rng.normal(0, 0.01, (x.size, 2))
    return np.column_stack([xy, np.full(x.size, -20.0)])


def fit_csv_seconds(desired: np.ndarray, rng) -> float:
    r = np.linalg.norm(desired[:, :2] - desired[:, :2].mean(0), axis=1)
    error = np.column_stack([0.4 * np.sin(desired[:, 0] / 300), 0.3 * np.cos(desired[:, 1] / 250),
                             -2.0 - (r / r.max()) ** 2])                        # smooth, mm, mostly z
    commanded = desired + error + rng.normal(0, 0.02, desired.shape)
    with tempfile.TemporaryDirectory() as tmp:
        csv = Path(tmp) / "points.csv"
        write_points_csv(csv, GatheredPoints(desired, commanded))
        t0 = time.perf_counter()
        export_profile(csv, Path(tmp) / "p.toml")
        return time.perf_counter() - t0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print one JSON line instead of indented JSON")
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    out = {}
    for cols, rows in ((26, 11), (200, 100), (400, 250)):
        p = grid(cols, rows, rng)
        t0 = time.perf_counter()
        layout = infer_grid(p, axis_hint_deg=20.0)
        seconds = time.perf_counter() - t0
        tracemalloc.start()                                  # again, for the memory (tracing slows it)
        infer_grid(p, axis_hint_deg=20.0)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        assert layout.shape == (rows, cols)
        out[str(len(p))] = {"seconds": round(seconds, 2), "peak_mib": round(peak / 2**20, 1),
                            "fit_csv_s": round(fit_csv_seconds(p, rng), 2)}
    print(json.dumps({"points": out}, indent=None if args.json else 2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
