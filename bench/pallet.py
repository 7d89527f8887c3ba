"""Pallet slots from four taught corners, on simulated robots the models were never tuned on.

    python bench/pallet.py --json [--seeds 10 11 12 13 14]

Each robot gathers the 26 × 11 board (direct probe); bilinear and hybrid profiles are fitted.
A simulated technician teaches each pallet's four corners by jogging the TCP onto them (the
command read off the pendant then carries the arm's error at the corner, scatter included).
The slots are then computed two ways — the plain blend of the taught commands (what
PalletCreate does) and `Profile.pallet` — and the robot moves to each from 10 mm above;
the error is where the TCP really lands against the true slot (mm, total). The taught corners
sent again show the floor: the arm's repeatability, which no correction gets under.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

from mgtui.cell import Simulator, open_cell
from mgtui.core.kinematics import Pose
from mgtui.core.pallet import blend_slots
from mgtui.procedures import frame, gather
from mgtui.procedures.export import export_profile
from mgtui.procedures.job import Job
from mgtui.storage.manifest import GatherSettings

METHODS = ("bilinear", "hybrid")
PALLETS = {  # rows × cols, slot pitch (row, col) mm, where slot (0, 0) lies on the board and the turn
    "3x12": {"rows": 3, "cols": 12, "pitch_mm": (45.0, 28.0), "at_mm": (30.0, 20.0), "turn_deg": 2.0},
    "4x9": {"rows": 4, "cols": 9, "pitch_mm": (32.0, 38.0), "at_mm": (35.0, 18.0), "turn_deg": -3.0},
    "2x5": {"rows": 2, "cols": 5, "pitch_mm": (60.0, 50.0), "at_mm": (90.0, 40.0), "turn_deg": 8.0},
}


def true_corners(board_frame, p: dict) -> np.ndarray:
    """The pallet's corner slots (PalletCreate's order) in the base frame, on the board's plane."""
    (pr, pc), (ox, oy), t = p["pitch_mm"], p["at_mm"], np.radians(p["turn_deg"])
    along, across = np.array([np.cos(t), np.sin(t)]), np.array([-np.sin(t), np.cos(t)])
    w, h = (p["cols"] - 1) * pc, (p["rows"] - 1) * pr
    local = [np.array([ox, oy]) + a * along + b * across for a, b in ((0, 0), (w, 0), (w, h), (0, h))]
    return board_frame.to_base(np.array([[x, y, 0.0] for x, y in local]))


def teach(robot, target, r_deg: float) -> np.ndarray:
    command = np.array(target, dtype=float)
    for _ in range(4):
        robot.move_to(Pose(*command, r_deg))
        command = command + (target - robot.true_tcp_mm())
    return command


def landing_errors(robot, commands, truth, r_deg: float) -> np.ndarray:
    errs = []
    for c, t in zip(commands.reshape(-1, 3), truth.reshape(-1, 3)):
        robot.move_to(Pose(c[0], c[1], c[2] + 10.0, r_deg))
        robot.move_to(Pose(*c, r_deg))
        errs.append(float(np.linalg.norm(robot.true_tcp_mm() - t)))
    return np.array(errs)


def run(seed: int, workdir: Path) -> dict:
    with open_cell(Simulator(seed=seed)) as cell, \
            cell.session(workdir / "s", "bench", gather=GatherSettings()) as session:
        job = Job(cell, session)
        frame.run(job)
        gather.run(job)
        profiles = {m: export_profile(workdir / "s", workdir / f"{m}.toml", m) for m in METHODS}
        robot = cell.robot
        out = {}
        for name, p in PALLETS.items():
            some = profiles[METHODS[0]]
            corners = true_corners(some.model.area.frame, p)
            taught = np.array([teach(robot, c, some.r_deg) for c in corners])
            truth = blend_slots(corners, p["rows"], p["cols"])[0]
            res = {"taught corners, sent again (the floor)": landing_errors(robot, taught, corners, some.r_deg),
                   "blend of taught corners": landing_errors(robot, blend_slots(taught, p["rows"], p["cols"])[0],
                                                             truth, some.r_deg)}
            for m, prof in profiles.items():
                res[f"Profile.pallet ({m})"] = landing_errors(robot, prof.pallet(taught, p["rows"], p["cols"]),
                                                              truth, prof.r_deg)
            out[name] = res
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print one JSON line instead of indented JSON")
    ap.add_argument("--seeds", type=int, nargs="+", default=[10, 11, 12, 13, 14],
                    help="simulated robots (not the 0–9 the other benches use)")
    args = ap.parse_args()
    runs = []
    for seed in args.seeds:
        with tempfile.TemporaryDirectory() as tmp:
            runs.append(run(seed, Path(tmp)))
    doc = {"seeds": args.seeds, "pallets": {}}
    for name in PALLETS:
        doc["pallets"][name] = {
            way: {"mean_mm": round(float(np.mean([r[name][way].mean() for r in runs])), 4),
                  "max_mm": round(float(np.max([r[name][way].max() for r in runs])), 4),
                  "worst_robot_mean_mm": round(float(np.max([r[name][way].mean() for r in runs])), 4)}
            for way in runs[0][name]}
    print(json.dumps(doc, indent=None if args.json else 2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
