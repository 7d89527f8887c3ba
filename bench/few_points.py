"""How few dots a profile needs: every method's held-out error against the dots gathered and robot time.

    python bench/few_points.py --json [--seeds 0 1 2 ...]

On each simulated robot (direct probe) the whole board is gathered once (26 × 11 at 15 mm), then, on
the same robot, a test board slid by half a pitch both ways is gathered: its dots lie between the
first board's, and where each lies in the first board's frame is known from the slide (the
simulator's truth); the offset all test dots share (the test board's frame taught with the arm's
own error, which a moved board's counter-correction takes out) is left out. For each plan of
`gather --dots N` (N = 9, 18, 36, 72, 143, 286: a lattice of every k-th column and row,
procedures.gather.steps_for) the plan's dots are taken out of the first gathering, every method
is fitted on them, and each is judged on the test dots inside every plan's map (the same test
points for all): the mean distance between the command it predicts and the one
the test gathering found (which holds the arm's scatter twice: the floor is about the mean
repeatability miss). `auto` is what the fit step's auto picks from the plan's dots alone (lowest mean
held-out error, training on every second row and column of the plan, or the arm's structure where
that leaves too few points: procedures.export.choose); `auto_said`: for each thing auto said of its
pick ("sure", "fairly sure", "a tie…", "not sure…", "not judged"), [how often that pick was the best on the
test board, how often it was said]; `auto_regret_mm`: how much worse than the best method on the test board auto's pick was, on
average. Robot time: the arm's clock
(Robot.motion_s) over the plan's points, and the moves they took. `target`: the board gathered once more with
`gather --target-mm 0.05` (its check landings counted in its minutes), judged the same way.
`--camera-binning 2` measures every landing from rendered images through the detector instead.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

from mgtui.cell import Simulator, open_cell
from mgtui.correction.compare import subset
from mgtui.correction.grid_fit import PlanarLayout
from mgtui.correction.methods import fit, for_planes
from mgtui.errors import MgtuiError
from mgtui.procedures import frame, gather, gather_target
from mgtui.procedures.export import choose, load_source
from mgtui.procedures.frame import frame_of, frame_record
from mgtui.procedures.gather_target import CHECK
from mgtui.procedures.job import Job
from mgtui.storage.manifest import GatherSettings
from mgtui.storage.records import TRAIN, Point
from mgtui.storage.session import Session, current_points

DOTS = (9, 18, 36, 72, 143, 286)
TARGET_MM = 0.05
"""The `gather --target-mm` run placed on the curve."""
SLIDE_MM = (7.5, 7.5)
"""The test board's slide along the board's axes: half a pitch, between the dots."""
THESIS = "thesis Fig. 5.47 (one MG400, camera-measured): error falls with the points until about 100, then levels"


def gathered(seed: int, work: Path, binning: int = 0, target_mm: float = TARGET_MM) -> tuple[Path, Path, Path]:
    """On robot `seed`: the board gathered, the test board half a pitch off, and the board gathered
    again to `target_mm` (gather --target-mm), measured with the direct probe or camera images."""
    cell = open_cell(Simulator(seed=seed))
    with cell:
        for name, shift in (("board", (0.0, 0.0)), ("test", SLIDE_MM), ("target", (0.0, 0.0))):
            with cell.session(work / name, "bench", gather=GatherSettings(camera_binning=binning)) as session:
                cell.sim.place_board(shift)                    # the session's own simulated cell, then the board
                job = Job(cell, session)
                frame.run(job)
                if name == "target":
                    gather_target.run(job, target_mm)
                else:
                    gather.run(job)
    return work / "board", work / "test", work / "target"


def plan_mask(layout: PlanarLayout, every: tuple[int, int]) -> np.ndarray:
    col, row = layout.index[:, 2], layout.index[:, 1]
    return (col % every[0] == 0) & (row % every[1] == 0)


def run_seed(seed: int, binning: int = 0) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        board_dir, test_dir, target_dir = gathered(seed, Path(tmp), binning)
        src, test = load_source(board_dir), load_source(test_dir)
        with Session.read(board_dir) as s:
            points = current_points(s, TRAIN)
            robot_s = np.array([p.robot_s for p in points])
            moves = np.array([p.moves for p in points])
            board_frame = frame_of(frame_record(s, TRAIN))
        with Session.read(test_dir) as s:
            pitch = s.manifest.needs_gather().pitch_mm
            on_board = np.array([[p.dot[0] * pitch + SLIDE_MM[0], p.dot[1] * pitch + SLIDE_MM[1], 0.0]
                                 for p in current_points(s, TRAIN)])
        p = board_frame.to_base(on_board)                      # the test dots where the map knows them
        plans = {n: gather.steps_for(26, 11, n) for n in DOTS}
        fitted: dict[int, dict] = {}
        for n, every in plans.items():
            mask = plan_mask(src.layout, every)
            train = subset(src.points, mask)
            fitted[n] = {"every": every, "dots": int(mask.sum()), "moves": int(moves[mask].sum()),
                         "robot_min": round(float(robot_s[mask].sum()) / 60, 2), "models": {}}
            for m in for_planes(1):
                try:
                    fitted[n]["models"][m] = fit(m, train, src.ctx).model
                except MgtuiError as exc:
                    fitted[n]["models"][m] = exc.what
            fitted[n]["auto"], sel = choose(train, src.ctx, PlanarLayout(train, src.ctx.axis_hint_deg))
            fitted[n]["sure"] = sel.get("certainty", "not judged").rsplit(": ", 1)[-1]    # what it said of its pick
        inside = np.ones(len(p), dtype=bool)
        for f in fitted.values():
            for model in f["models"].values():
                if not isinstance(model, str):
                    inside &= ~model.area.outside(model.area.to_grid(p))
        out = {"seed": seed, "test_points": int(inside.sum()), "plans": {}}
        for n, f in fitted.items():
            errs = {}
            for m, model in f["models"].items():
                if isinstance(model, str):
                    errs[m] = None
                    continue
                off = p[inside] + model.evaluate(p[inside], False, src.ctx.lookup) - test.points.commanded_mm[inside]
                errs[m] = round(float(np.linalg.norm(off - off.mean(axis=0), axis=1).mean()), 4)
            auto = f["auto"]
            out["plans"][str(n)] = {"every": list(f["every"]), "dots": f["dots"], "moves": f["moves"],
                                    "robot_min": f["robot_min"], "held_out_mean_mm": errs,
                                    "auto": auto, "auto_mm": errs.get(auto) if auto else None, "auto_sure": f["sure"],
                                    "best": min((v, k) for k, v in errs.items() if v is not None)[1]}
        off = p[inside] - test.points.commanded_mm[inside]
        unc = np.linalg.norm(off - off.mean(axis=0), axis=1).mean()
        out["uncorrected_mm"] = round(float(unc), 4)
        out["target"] = _target_row(target_dir, on_board, inside, test)
        return out


def _target_row(target_dir: Path, on_board: np.ndarray, inside: np.ndarray, test) -> dict:
    """Where `gather --target-mm` landed: its dots, the arm's minutes (check landings too), and the
    held-out error of the profile auto picks from them, on the test dots (in the target session's frame)."""
    src = load_source(target_dir)
    with Session.read(target_dir) as s:
        frame_t = frame_of(frame_record(s, TRAIN))
        every = list(s.manifest.needs_gather().every)
        clocked = [p.robot_s for p in s.records(Point) if p.robot_s is not None and p.phase in (TRAIN, CHECK)]
        copied = sum(p.robot_s for p in current_points(s, TRAIN)
                     if any(c.dot == p.dot for c in current_points(s, CHECK)))    # a check taken over is counted once
    method = choose(src.points, src.ctx, src.layout)[0]
    model = fit(method, src.points, src.ctx).model
    p = frame_t.to_base(on_board)
    keep = inside & ~model.area.outside(model.area.to_grid(p))
    off = p[keep] + model.evaluate(p[keep], False, src.ctx.lookup) - test.points.commanded_mm[keep]
    return {"target_mm": TARGET_MM, "every": every, "dots": src.points.count, "method": method,
            "robot_min": round((sum(clocked) - copied) / 60, 2),
            "held_out_mean_mm": round(float(np.linalg.norm(off - off.mean(axis=0), axis=1).mean()), 4)}


def summarise(runs: list[dict]) -> dict:
    """Per plan: the mean over robots of each method's held-out error, of auto's, and the robot time."""
    out = {}
    for n in DOTS:
        per = [r["plans"][str(n)] for r in runs]
        methods = per[0]["held_out_mean_mm"]
        means = {m: round(float(np.mean([q["held_out_mean_mm"][m] for q in per])), 4) for m in methods
                 if all(q["held_out_mean_mm"][m] is not None for q in per)}
        autos = [q["auto_mm"] for q in per if q["auto_mm"] is not None]
        out[str(n)] = {"every": per[0]["every"], "dots": per[0]["dots"],
                       "moves_mean": float(np.mean([q["moves"] for q in per])),
                       "robot_min_mean": round(float(np.mean([q["robot_min"] for q in per])), 2),
                       "held_out_mean_mm": means,
                       "auto_mm": round(float(np.mean(autos)), 4) if len(autos) == len(per) else None,
                       "auto_picked": [q["auto"] for q in per],
                       "auto_picked_the_best": sum(q["auto"] == q["best"] for q in per),
                       "auto_regret_mm": round(float(np.mean([q["auto_mm"] - q["held_out_mean_mm"][q["best"]]
                                                              for q in per])), 4) if len(autos) == len(per) else None,
                       "auto_said": {said: [sum(q["auto"] == q["best"] for q in per if q["auto_sure"] == said),
                                            sum(q["auto_sure"] == said for q in per)]
                                     for said in sorted({q["auto_sure"] for q in per})}}
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="one JSON line")
    ap.add_argument("--seeds", type=int, nargs="+", default=list(range(10)), help="simulated robots")
    ap.add_argument("--camera-binning", type=int, default=0,
                    help="measure from rendered camera images at this binning (0: the direct probe)")
    args = ap.parse_args()
    runs = [run_seed(s, args.camera_binning) for s in args.seeds]
    targets = [r["target"] for r in runs]
    doc = {"seeds": args.seeds, "measurement": f"camera, {args.camera_binning}×{args.camera_binning} binning"
           if args.camera_binning else "direct probe",
           "target": {"target_mm": TARGET_MM, "dots_mean": float(np.mean([t["dots"] for t in targets])),
                      "robot_min_mean": round(float(np.mean([t["robot_min"] for t in targets])), 2),
                      "held_out_mean_mm": round(float(np.mean([t["held_out_mean_mm"] for t in targets])), 4),
                      "per_seed": targets},
           "test_points_mean": float(np.mean([r["test_points"] for r in runs])),
           "uncorrected_mm": round(float(np.mean([r["uncorrected_mm"] for r in runs])), 4),
           "plans": summarise(runs), "thesis": THESIS}
    print(json.dumps(doc, indent=None if args.json else 2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
