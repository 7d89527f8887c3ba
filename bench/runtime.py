"""Cost of the pallet-program runtime: import + load, one correct(), correct_many on 100 000 points.

    python bench/runtime.py --json

Import and load are timed in fresh interpreters (best of 5); the rest with timeit.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import timeit
from pathlib import Path

import numpy as np

from mgtui.cell import Simulator, open_cell
from mgtui.procedures import frame, gather
from mgtui.procedures.export import export_profile
from mgtui.procedures.job import Job
from mgtui.runtime import load_profile
from mgtui.storage.manifest import GatherSettings

IMPORT_AND_LOAD = """
import time, sys
t0 = time.perf_counter()
from mgtui.runtime import load_profile
p = load_profile(sys.argv[1])
print(time.perf_counter() - t0)
"""


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print one JSON line")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        with open_cell(Simulator(seed=0)) as cell, cell.session(tmp / "s", "bench", gather=GatherSettings()) as session:
            job = Job(cell, session)
            frame.run(job)
            gather.run(job)
        path = tmp / "p.toml"
        export_profile(tmp / "s", path)
        loads = [float(subprocess.run([sys.executable, "-c", IMPORT_AND_LOAD, str(path)], capture_output=True,
                                      text=True, check=True).stdout) for _ in range(5)]
        profile = load_profile(path)
        g = profile.model
        wx, wy = g.extent_mm
        rng = np.random.default_rng(0)
        pts = g.frame.to_base(np.stack([rng.uniform(0, wx, 100_000), rng.uniform(0, wy, 100_000),
                                        rng.uniform(-5, 5, 100_000)], 1))
        x, y, z = (float(v) for v in pts[0])
        n = 20_000
        one_s = min(timeit.repeat(lambda: profile.correct(x, y, z), number=n, repeat=5)) / n
        many_s = min(timeit.repeat(lambda: profile.correct_many(pts), number=3, repeat=5)) / 3
        taught = profile.frame(profile.correct(*pts[1]), profile.correct(*pts[2]))
        frame_s = min(timeit.repeat(lambda: taught.correct(10.0, 5.0, 0.0), number=n, repeat=5)) / n
        size = path.stat().st_size
    doc = {
        "import_and_load_s": round(min(loads), 4),
        "profile_bytes": size,
        "correct_us": round(one_s * 1e6, 2),
        "frame_correct_us": round(frame_s * 1e6, 2),
        "correct_many_100k_s": round(many_s, 4),
        "correct_many_points_per_s": int(100_000 / many_s),
    }
    print(json.dumps(doc, indent=None if args.json else 2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
