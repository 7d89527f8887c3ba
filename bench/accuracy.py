"""Accuracy of the whole pipeline on the simulator, against the simulator's ground truth.

    python bench/accuracy.py --json [--seeds N ...]   (default: robots 0–9)

Gathers the 26 × 11 board, returns to every point (repeatability), fits the profile (bilinear, the
thesis's, unless --method names another), moves the board and runs the test uncorrected and corrected:
  translated — board slid so no dot coincides; fixed-offset counter-correction (§4.6.1)
  rotated    — board slid, test frame rotated by 90° (§5.8); iterative counter-correction
All errors are true errors (mm, total) of single landings, as a perfect instrument sees them.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from mgtui.cell import Simulator, open_cell
from mgtui.cell.truth import TruthJournal
from mgtui.core.inverse import invert
from mgtui.core.stats import error_table
from mgtui.devices.sim.technician import SimTechnician
from mgtui.procedures import frame, gather, moved_board, repeatability
from mgtui.procedures.export import export_profile
from mgtui.procedures.job import Job
from mgtui.storage.manifest import GatherSettings
from mgtui.storage.records import TRAIN, BoardLanding, Point, Repeat, moved_board_phase

THESIS = {  # Tables 5.1, 5.7 and 5.8: corrected mean, repeatability mean (mm)
    "translated": {"corrected_mean": 0.153, "repeatability_mean": 0.066, "ratio": 2.32},
    "rotated": {"corrected_mean": 0.111, "repeatability_mean": 0.066, "ratio": 1.68},
}
SCENARIOS = {
    "translated": {"shift_mm": (7.3, 4.1), "frame_dots": ((0, 0), None), "counter": "fixed offset"},  # §4.6.1
    "rotated": {"shift_mm": (6.2, 5.4), "frame_dots": ((0, 0), (0, 9)), "counter": "iterative"},  # §4.6.2
}


def stats(errors) -> dict:
    t = error_table(errors)
    return {"mean": round(t.total.mean, 4), "max": round(t.total.max, 4), "table": t.as_dict()}


def run(seed: int, workdir: Path, camera_binning: int = 0, method: str = "bilinear") -> dict:
    settings = GatherSettings(camera_binning=camera_binning)
    with open_cell(Simulator(seed=seed)) as cell, cell.session(workdir / "session", "bench", gather=settings) as session:
        journal = TruthJournal(session, cell.sim)
        job = Job(cell, journal)
        t0 = time.monotonic()
        frame.run(job)
        gather.run(job)
        gather_s = time.monotonic() - t0
        repeatability.run(job)
        repeat_truth = [e for r, e in journal.truth if isinstance(r, Repeat)]
        moves = [p.moves for p in session.records(Point, phase=TRAIN)]
        profile = export_profile(workdir / "session", workdir / "profile.toml", method)
        out = {"seed": seed, "points": len(moves), "gather_s": round(gather_s, 2), "method": profile.method}
        for name, sc in SCENARIOS.items():
            journal.truth.clear()
            technician = SimTechnician(cell.sim, sc["shift_mm"])     # slides the board from where it first lay
            moved_board.run(Job(cell, journal, technician=technician), name, profile, sc["frame_dots"][1])
            by_method = {m: [e for r, e in journal.truth if r.method == m] for m in ("uncorrected", "corrected")}
            unc, cor, rep = stats(by_method["uncorrected"]), stats(by_method["corrected"]), stats(repeat_truth)
            skipped = len([r for r in session.records(BoardLanding, phase=moved_board_phase(name))
                           if r.skipped is not None])
            out[name] = {
                "uncorrected_mean": unc["mean"], "uncorrected_max": unc["max"],
                "corrected_mean": cor["mean"], "corrected_max": cor["max"],
                "repeatability_mean": rep["mean"], "repeatability_max": rep["max"],
                "corrected_over_repeatability": round(cor["mean"] / rep["mean"], 3),
                "iterations_mean": round(float(np.mean(moves)), 3),
                "counter_correction": sc["counter"],
                "points_tested": len(by_method["corrected"]), "points_outside_map": skipped,
            }
        out["inverse_schemes"] = inverse_schemes(profile)
    return out


def inverse_schemes(profile) -> dict:
    """How well each inverse scheme solves correct(p) = target on interior points of the map."""
    rng = np.random.default_rng(0)
    a = profile.model.area
    wx, wy = a.extent_mm
    local = np.stack([rng.uniform(0.2 * wx, 0.8 * wx, 200), rng.uniform(0.2 * wy, 0.8 * wy, 200), np.zeros(200)], 1)
    targets = a.frame.to_base(local)
    res = {}
    for scheme in ("single-jump", "thesis", "fixed-point"):
        inv = invert(lambda p: profile.correct_many(p), targets, scheme)
        res[scheme] = {"iterations": inv.iterations, "worst_residual_mm": float(f"{inv.residual_mm:.3g}")}
    return res


def summarise(runs: list[dict]) -> dict:
    """Average the per-robot figures; keep each robot's ratio so no average hides a bad one."""
    scenarios = {}
    for name in SCENARIOS:
        per = [r[name] for r in runs]
        keys = [k for k in per[0] if isinstance(per[0][k], (int, float))]
        agg = {k: round(float(np.mean([p[k] for p in per])), 4) for k in keys}
        for k in ("uncorrected_max", "corrected_max", "repeatability_max"):
            agg[k] = round(float(np.max([p[k] for p in per])), 4)
        agg["corrected_over_repeatability"] = round(agg["corrected_mean"] / agg["repeatability_mean"], 3)
        agg["counter_correction"] = per[0]["counter_correction"]
        agg["moves_per_landing"] = 2  # the approach point, then the target (unidirectional approach)
        agg["thesis"] = THESIS[name]
        agg["per_seed"] = {str(r["seed"]): {"corrected_mean": r[name]["corrected_mean"],
                                             "repeatability_mean": r[name]["repeatability_mean"],
                                             "ratio": r[name]["corrected_over_repeatability"]} for r in runs}
        scenarios[name] = agg
    return scenarios


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print one JSON line instead of indented JSON")
    ap.add_argument("--seeds", type=int, nargs="+", default=list(range(10)),
                    help="simulated robots to run (each seed is one robot and board placement)")
    ap.add_argument("--camera-binning", type=int, default=0,
                    help="measure with rendered images and the detector, this binning (0: direct probe)")
    ap.add_argument("--method", default="bilinear", help="the profile's method (auto: what the fit step picks)")
    args = ap.parse_args()
    runs = []
    for seed in args.seeds:
        with tempfile.TemporaryDirectory() as tmp:
            runs.append(run(seed, Path(tmp), args.camera_binning, args.method))
    doc = {"seeds": args.seeds, "measurement": f"camera, {args.camera_binning}×{args.camera_binning} binning"
           if args.camera_binning else "direct probe", "points": runs[0]["points"],
           "gather_s_mean": round(float(np.mean([r["gather_s"] for r in runs])), 2),
           "method": args.method, "methods_fitted": [r["method"] for r in runs],
           "scenarios": summarise(runs), "inverse_schemes": runs[0]["inverse_schemes"]}
    print(json.dumps(doc, indent=None if args.json else 2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
