"""The exported global.lua against mgtui.runtime: size and speed of one correction.

    python bench/lua.py --json

Profiles of every model kind from simulated robot 0 (bilinear: the 26 × 11 board; the others:
a 7 × 5 grid on three planes). Per kind: the module's bytes, microseconds per `mgtui.correct`
in Lua 5.4 (lupa, the loop inside Lua) and per `Profile.correct` in Python (numpy), the worst
disagreement over 500 points (mm).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import lupa.lua54
import numpy as np

from mgtui.cell import Simulator, open_cell
from mgtui.core.model_kinds import KINDS
from mgtui.deploy.lua_module import global_lua
from mgtui.procedures import frame, gather
from mgtui.procedures.export import export_profile
from mgtui.procedures.job import Job
from mgtui.storage.manifest import GatherSettings

PLANES = GatherSettings(cols=7, rows=5, frame_approaches=2, planes_dz_mm=(0.0, 10.0, 20.0))


def gathered(workdir: Path, settings: GatherSettings) -> Path:
    with open_cell(Simulator(seed=0)) as cell, cell.session(workdir, "bench", gather=settings) as session:
        job = Job(cell, session)
        frame.run(job)
        gather.run(job)
    return workdir


def points(profile, n: int) -> np.ndarray:
    a = profile.model.area
    rng = np.random.default_rng(0)
    (wx, wy), (lo, hi) = a.extent_mm, a.z_range_mm
    lo, hi = max(lo, -5.0), min(hi, 25.0)
    return a.frame.to_base(np.stack([rng.uniform(0, wx, n), rng.uniform(0, wy, n), rng.uniform(lo, hi, n)], 1))


def figures(profile, n: int = 500) -> dict:
    src = global_lua(profile)
    lua = lupa.lua54.LuaRuntime(unpack_returned_tuples=True)
    lua.execute(src)
    pts = points(profile, n)
    correct = lua.eval("mgtui.correct")
    worst = max(float(np.max(np.abs(np.array(correct(*q)) - profile.correct(*q)))) for q in pts)
    lua.execute("function bench(P, reps) local t = os.clock() for _ = 1, reps do for k = 1, #P do "
                "mgtui.correct(P[k][1], P[k][2], P[k][3]) end end return os.clock() - t end")
    table = lua.table(*[lua.table(*(float(v) for v in q)) for q in pts])
    reps = 3
    lua_s = lua.eval("bench")(table, reps)
    plain = pts.tolist()                                  # floats, as a pallet program has them
    t0 = time.perf_counter()
    for _ in range(reps):
        for q in plain:
            profile.correct(*q)
    py_s = time.perf_counter() - t0
    return {"module_bytes": len(src.encode()), "lua54_us_per_correct": round(lua_s / (reps * n) * 1e6, 2),
            "numpy_us_per_correct": round(py_s / (reps * n) * 1e6, 2), "worst_disagreement_mm": float(f"{worst:.3g}")}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print one JSON line instead of indented JSON")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        board, planes = gathered(tmp / "board", GatherSettings()), gathered(tmp / "planes", PLANES)
        out = {}
        for kind in KINDS:
            source = board if kind == "bilinear" else planes
            out[kind] = figures(export_profile(source, tmp / f"{kind}.toml", kind))
    print(json.dumps({"lua": "5.4 (lupa)", "kinds": out}, indent=None if args.json else 2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
