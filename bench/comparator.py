"""The thesis's comparator experiment (§5.9–5.12) on simulated robots.

    python bench/comparator.py --json [--seeds N ...]   (default: robots 0–4)

Per robot: gather the board with the camera TCP (one plane; planes −10, 0 mm; planes −10, 0,
+10 mm, as §5.12's datasets 1–3), fit bilinear, hybrid and the joint-space network on each,
then run the comparator test (4 × 2 milled spots, sides and tops, plate frame taught with the
gauge) with no correction and with every profile. Errors are the gauge's, against the taught
plate frame, averaged over the robots; the thesis's figures (dial gauge, one robot) beside them.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from mgtui.cell import PLATE, Simulator, open_cell
from mgtui.core.stats import error_table
from mgtui.procedures import comparator, frame, gather, repeatability
from mgtui.procedures.comparator import comparator_tables, spot_errors
from mgtui.procedures.export import export_profile
from mgtui.procedures.job import Job
from mgtui.runtime import load_profile
from mgtui.station import Station
from mgtui.storage.manifest import GatherSettings
from mgtui.storage.records import PlateFrame, Repeat

DATASETS = {"1": (0.0,), "2": (-10.0, 0.0), "3": (-10.0, 0.0, 10.0)}
PROFILES = {"bilinear": ("1", "bilinear"), "hybrid": ("1", "hybrid"), "network 1": ("1", "nn-joint"),
            "network 2": ("2", "nn-joint"), "network 3": ("3", "nn-joint"), "hybrid 3": ("3", "hybrid")}
THESIS_TOTAL_MEAN = {"as drawn": 2.443, "bilinear": 0.652, "network 1": 0.682, "network 2": 0.576,
                     "network 3": 0.275}
"""§5.12's table (the thesis's arm, errors converted to frame zero: "no correction" compares with
our "as drawn", the two teaching spots against the plate's drawing; the rest with the taught frame)."""


def one_robot(seed: int, tmp: Path) -> dict:
    repeat = None
    for name, planes in DATASETS.items():
        with open_cell(Simulator(seed=seed)) as cell, \
                cell.session(tmp / f"g{name}", "gather", gather=GatherSettings(planes_dz_mm=planes)) as session:
            job = Job(cell, session)
            frame.run(job)
            gather.run(job)
            if name == "1":
                repeatability.run(job)
                repeat = error_table([r.displacement_mm for r in session.records(Repeat)]).total.mean
    profiles, fit_s = {}, {}
    for label, (data, method) in PROFILES.items():
        t = time.perf_counter()
        export_profile(tmp / f"g{data}", tmp / f"{label}.toml", method)
        fit_s[label] = time.perf_counter() - t
        profiles[label] = load_profile(tmp / f"{label}.toml")
    with open_cell(Simulator(seed=seed), fixture=PLATE) as cell, \
            cell.session(tmp / "cmp", "comparator", comparator=Station().comparator_settings()) as session:
        comparator.run(Job(cell, session), profiles)
        tables = comparator_tables(session)
        left = {m: spot_errors(session, m)[1] for m in tables}
        refused = {r.method: r.refused for r in session.records(PlateFrame) if r.refused is not None}
    return {"repeatability_mean": repeat, "fit_s": fit_s, "left_out": left, "refused": refused,
            "tables": {m: t.as_dict() for m, t in tables.items()}}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--seeds", type=int, nargs="*", default=[0, 1, 2, 3, 4])
    args = ap.parse_args()
    runs = {}
    for seed in args.seeds:
        with tempfile.TemporaryDirectory() as tmp:
            runs[seed] = one_robot(seed, Path(tmp))
        print(f"robot {seed} done", file=sys.stderr)
    methods = ["as drawn", "uncorrected", *PROFILES]
    plate = Station().plate_spec()
    out = {"seeds": args.seeds, "spots": plate.cols * plate.rows,
           "repeatability_mean": round(float(np.mean([r["repeatability_mean"] for r in runs.values()])), 4),
           "methods": {}}
    for m in methods:
        t = [runs[s]["tables"][m] for s in args.seeds if m in runs[s]["tables"]]
        if not t:
            out["methods"][m] = {"refused": next(iter(r["refused"][m] for r in runs.values() if m in r["refused"]))}
            continue
        out["methods"][m] = {
            "robots_tested": len(t),
            **{f"{axis}_mean": round(float(np.mean([x[axis]["mean"] for x in t])), 4) for axis in ("total", "x", "y", "z")},
            "total_max": round(float(np.max([x["total"]["max"] for x in t])), 4),
            "worst_robot_total_mean": round(float(np.max([x["total"]["mean"] for x in t])), 4),
            "over_repeatability": round(float(np.mean([x["total"]["mean"] for x in t])) / out["repeatability_mean"], 2),
            "readings_left_out": int(sum(sum(runs[s]["left_out"][m].values()) for s in args.seeds if m in runs[s]["left_out"])),
            **({"fit_s_max": round(max(runs[s]["fit_s"][m] for s in args.seeds), 2)} if m in PROFILES else {}),
            **({"thesis_total_mean": THESIS_TOTAL_MEAN[m]} if m in THESIS_TOTAL_MEAN else {}),
        }
    print(json.dumps(out, indent=None if args.json else 2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
