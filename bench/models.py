"""Every correction method on the simulator, judged by ground truth on points it never saw.

    python bench/models.py --json [--seeds N ...]   (default: robots 0–4)

one_plane    26 × 11 grid, board slid 7.3 × 4.1 mm, fixed-offset frame (§4.6.1)
subsample    the same with only a 9 × 4 subsample (every third row and column)
three_planes planes 0, +10, +20 mm; tested at +5 and +15 mm with another tool, on a slid
             board whose frame that tool's tip is taught on (thesis §5.12); iterative frame (§4.6.2).
             The pointer's tip is 40, −15, 0 mm from the flange (side-mounted: the flange stays
             inside the gathered heights); three_planes_low_tip repeats it with the tip 30 mm
             below the flange, so the flange works 30 mm above every gathered plane
Errors are true TCP errors of single landings (mm, total). Fit times are wall-clock on one core.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

from mgtui.cell import Cell, Simulator, open_cell
from mgtui.core.kinematics import Tool
from mgtui.core.stats import error_table
from mgtui.correction.compare import split, subset
from mgtui.correction.grid_fit import PlanarLayout
from mgtui.devices.sim.technician import SimTechnician
from mgtui.devices.sim.truth import true_error_mm
from mgtui.procedures import frame, gather, repeatability
from mgtui.procedures.centring import land
from mgtui.procedures.export import export_profile, load_source
from mgtui.procedures.frame import teach_frame
from mgtui.procedures.job import Job
from mgtui.storage.manifest import GatherSettings
from mgtui.storage.points_csv import write_points_csv
from mgtui.storage.records import TRAIN, Frame, Repeat
from mgtui.storage.session import Session

ONE_PLANE = ("bilinear", "nn-cartesian", "nn-joint", "hybrid")
SEVERAL_PLANES = ("trilinear", "nn-cartesian", "nn-joint", "hybrid")
POINTERS = {"three_planes": Tool(40.0, -15.0, 0.0), "three_planes_low_tip": Tool(40.0, -15.0, -30.0)}
SHIFT_MM = (7.3, 4.1)
THESIS = {"one_plane": 0.119, "three_planes": 0.275, "three_planes_low_tip": 0.275}  # Table 5.5 (camera), §5.12 best (dial gauge)


def gather_board(seed: int, workdir: Path, planes=(0.0,)) -> tuple[Path, Cell, float]:
    """Gather (and return to every point); the cell stays open for the tests that follow."""
    cell = open_cell(Simulator(seed=seed))
    with cell.session(workdir, "bench", gather=GatherSettings(planes_dz_mm=tuple(planes))) as s:
        job = Job(cell, s)
        frame.run(job)
        gather.run(job)
        repeatability.run(job)
        rep = error_table([r.displacement_mm for r in s.records(Repeat)]).total.mean
    return workdir, cell, float(rep)


def slid_board_errors(cell: Cell, sdir: Path, profile, label: str) -> np.ndarray:
    """Teach the slid board's origin with the camera, then land on every dot corrected."""
    settings = GatherSettings()
    with Session.open(sdir) as s:
        cell.robot.set_tool(settings.tool)
        guess = SimTechnician(cell.sim).frame_poses(((0, 0), None), settings.plane_z_mm, settings.r_deg)[0]
        rec = teach_frame(cell.robot, cell.probe, s, f"bench:{label}", guess, None, ((0, 0), None),
                          settings.centring, settings.frame_approaches)
    slid = profile.translated_frame(rec.origin_mm)
    errs = []
    for c in range(settings.cols):
        for r in range(settings.rows):
            try:
                cmd = slid.correct(c * settings.pitch_mm, r * settings.pitch_mm, 0.0)
            except ValueError:
                continue
            land(cell.robot, *cmd, settings.r_deg, settings.approach_mm)
            errs.append(true_error_mm(cell.sim, rec.height_ref_mm))
    return np.array(errs)


def teach_by_truth(cell: Cell, target_mm: np.ndarray, approaches: int = 8) -> np.ndarray:
    """A technician zeroing a pointer on a plate feature: iterate on the true error, average approaches."""
    estimates = []
    cmd = target_mm.copy()
    for _ in range(approaches):
        land(cell.robot, cmd[0], cmd[1], cmd[2] + 30.0, 0.0, 0.0)
        for _ in range(10):
            land(cell.robot, *cmd, 0.0, 0.3)
            err = target_mm - cell.sim.robot.true_tcp_mm()
            if np.linalg.norm(err) < 0.002:
                break
            cmd = cmd + err
        estimates.append(cmd + err)
    return np.mean(estimates, axis=0)


POINTER_FRAME_DOTS = ((0, 2), (0, 9))
"""Far enough in that the gathering tool's equivalent of the pointer tip stays on the map."""


def pointer_errors(cell: Cell, profile, href_mm: float, pointer: Tool, heights=(5.0, 15.0)) -> np.ndarray | None:
    """With the pointer tool: frame taught on the slid board at +5 mm, landings at +5 and +15 mm.

    None if the profile refuses the frame (its taught points are off the mapped area).
    """
    settings = GatherSettings()
    cell.robot.set_tool(pointer)
    prof = profile.with_tool(pointer, settings.r_deg)
    lift = np.array([0.0, 0.0, href_mm + heights[0]])
    (c0, r0), x_dot = POINTER_FRAME_DOTS
    board = cell.sim.board
    o = teach_by_truth(cell, board.dot_mm(c0, r0) + lift)
    x = teach_by_truth(cell, board.dot_mm(*x_dot) + lift)
    try:
        taught = prof.frame(o, x)
    except ValueError:
        cell.robot.set_tool(settings.tool)
        return None
    errs = []
    for h in heights:
        for c in range(settings.cols):
            for r in range(settings.rows):
                p_frame = ((r - r0) * settings.pitch_mm, -(c - c0) * settings.pitch_mm, h - heights[0])
                try:
                    cmd = taught.correct(*p_frame)
                except ValueError:
                    continue
                land(cell.robot, *cmd, settings.r_deg, settings.approach_mm)
                target = board.dot_mm(c, r) + np.array([0.0, 0.0, href_mm + h])
                errs.append(cell.sim.robot.true_tcp_mm() - target)
    cell.robot.set_tool(settings.tool)
    return np.array(errs) if errs else None


def run(seed: int, tmp: Path) -> dict:
    out = {}
    sdir, cell, rep = gather_board(seed, tmp / "one")
    cell.sim.place_board(SHIFT_MM)
    one, sub = {}, {}
    for m in ONE_PLANE:
        prof = export_profile(sdir, tmp / f"one-{m}.toml", m)
        one[m] = {"mean": float(error_table(slid_board_errors(cell, sdir, prof, m)).total.mean),
                  "fit_s": prof.meta["statistics"]["fit"]["seconds"]}
    src = load_source(sdir)
    train = split(PlanarLayout(src.points, src.ctx.axis_hint_deg), 3)[0]
    write_points_csv(tmp / "sub.csv", subset(src.points, train))
    for m in ONE_PLANE:
        prof = export_profile(tmp / "sub.csv", tmp / f"sub-{m}.toml", m, tool=src.ctx.tool, r_deg=src.ctx.r_deg)
        sub[m] = {"mean": float(error_table(slid_board_errors(cell, sdir, prof, f"sub-{m}")).total.mean),
                  "fit_s": prof.meta["statistics"]["fit"]["seconds"], "points": int(train.sum())}
    out["one_plane"] = {"repeatability_mean": rep, "methods": one}
    out["subsample"] = {"repeatability_mean": rep, "methods": sub}

    cell.close()
    sdir3, cell3, rep3 = gather_board(seed, tmp / "three", (0.0, 10.0, 20.0))
    with Session.open(sdir3) as s:
        href = s.records(Frame, phase=TRAIN)[-1].height_ref_mm
    cell3.sim.place_board(SHIFT_MM)
    profiles = {m: export_profile(sdir3, tmp / f"three-{m}.toml", m) for m in SEVERAL_PLANES}
    for name, pointer in POINTERS.items():
        three = {}
        for m, prof in profiles.items():
            errs = pointer_errors(cell3, prof, href, pointer)
            three[m] = {"mean": None if errs is None else float(error_table(errs).total.mean),
                        "points": 0 if errs is None else len(errs), "fit_s": prof.meta["statistics"]["fit"]["seconds"]}
        unc = pointer_errors(cell3, _Uncorrected(), href, pointer)
        out[name] = {"repeatability_mean": rep3, "methods": three, "uncorrected_mean": float(error_table(unc).total.mean),
                     "pointer_mm": [pointer.x_mm, pointer.y_mm, pointer.z_mm]}
    cell3.close()
    return out


class _Uncorrected:
    """Stands in for a profile: sends every point as it is."""

    def with_tool(self, *args, **kw):
        return self

    def frame(self, origin, x_point):
        from mgtui.core.frames import two_point_frame

        f = two_point_frame(origin, x_point)
        return type("Taught", (), {"correct": staticmethod(lambda *p: f.to_base(np.array(p)))})()


def summarise(runs: list[dict]) -> dict:
    doc = {}
    for name in ("one_plane", "subsample", *POINTERS):
        rep = float(np.mean([r[name]["repeatability_mean"] for r in runs]))
        methods = {}
        for m in runs[0][name]["methods"]:
            if any(r[name]["methods"][m]["mean"] is None for r in runs):
                methods[m] = {"refused": "the flange poses for this tool's points are off the mapped area"}
                continue
            mean = float(np.mean([r[name]["methods"][m]["mean"] for r in runs]))
            methods[m] = {"corrected_mean": round(mean, 4), "over_repeatability": round(mean / rep, 3),
                          "worst_seed_ratio": round(max(r[name]["methods"][m]["mean"] / r[name]["repeatability_mean"]
                                                        for r in runs), 3),
                          "fit_s_max": round(max(r[name]["methods"][m]["fit_s"] for r in runs), 2)}
        tested = [m for m in methods if "corrected_mean" in methods[m]]
        best = min(tested, key=lambda m: methods[m]["corrected_mean"]) if tested else None
        doc[name] = {"repeatability_mean": round(rep, 4), "best": best,
                     "best_over_repeatability": methods[best]["over_repeatability"] if best else None,
                     "methods": methods}
        if name == "subsample":
            doc[name]["training_points"] = runs[0][name]["methods"][best]["points"]
        if name in POINTERS:
            doc[name]["uncorrected_mean"] = round(float(np.mean([r[name]["uncorrected_mean"] for r in runs])), 4)
            doc[name]["pointer_mm"] = runs[0][name]["pointer_mm"]
        if name in THESIS:
            doc[name]["thesis_best_mean"] = THESIS[name]
    return doc


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print one JSON line")
    ap.add_argument("--seeds", type=int, nargs="+", default=list(range(5)))
    args = ap.parse_args()
    runs = []
    for seed in args.seeds:
        with tempfile.TemporaryDirectory() as tmp:
            runs.append(run(seed, Path(tmp)))
    doc = {"seeds": args.seeds, "scenarios": summarise(runs)}
    print(json.dumps(doc, indent=None if args.json else 2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
