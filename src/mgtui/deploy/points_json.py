"""Filtering a DobotStudio Pro `point.json` through a profile (what RoboDK calls filtering a
program): each point's coordinate, taken as the desired position at its own r, replaced by its
correction, its joints recomputed with the nominal kinematics; the file written whole or not at all.

Only points typed in or computed belong here: a point taught by jogging already carries the
arm's error at that place, and correcting it again would double it.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from mgtui.core import kinematics as kin
from mgtui.core.numbers import POSITION_LIMIT, is_position, is_whole_number
from mgtui.errors import FileFormatError, MgtuiError, OutsideMappedArea
from mgtui.escaping import one_line
from mgtui.runtime import Profile
from mgtui.storage.atomic import write_text_atomic
from mgtui.storage.documents import load_json


def read_points_json(path: Path) -> list[dict]:
    doc = load_json(path)
    if not isinstance(doc, list):
        raise FileFormatError(path, "(file)", "expected a list of points, as DobotStudio Pro writes point.json")
    for n, p in enumerate(doc):
        where = f"[{n}] ({one_line(p.get('name', '?'))[:40]})" if isinstance(p, dict) else f"[{n}]"
        c = p.get("coordinate") if isinstance(p, dict) else None
        if not isinstance(c, list) or len(c) < 4 or not all(is_position(v) for v in c[:4]):
            raise FileFormatError(path, f"{where}.coordinate",
                                  f"expected [x, y, z, r, …] in mm and degrees, each within ±{POSITION_LIMIT:.0f}")
        joint = p.get("joint", [0.0] * 6)
        if not isinstance(joint, list) or not 4 <= len(joint) <= 6 or not all(is_position(v) for v in joint):
            raise FileFormatError(path, f"{where}.joint",
                                  f"expected [j1, j2, j3, j4, …] in degrees (4 to 6, each within ±{POSITION_LIMIT:.0f})")
        if not is_whole_number(p.get("tool", 0)) or not 0 <= p.get("tool", 0) <= 9:
            raise FileFormatError(path, f"{where}.tool", f"expected a tool index 0-9, found {p.get('tool')!r:.40}")
        if type(p.get("user", 0)) is not int or p.get("user", 0) != 0:
            raise FileFormatError(path, f"{where}.user", f"is {p.get('user')!r}: only base-frame points (user 0) "
                                  "can be corrected", "re-teach the point with user 0, or leave it out")
    return doc


def correct_points_json(profile: Profile, src: str | Path, out: str | Path, tool: kin.Tool | None = None,
                        extrapolate: bool = False, replace: bool = False) -> int:
    """Write `src` corrected to `out`; how many points. A point of tool index 0 is the flange's;
    any other index is the tool whose offset `tool` gives (refused without it)."""
    points = read_points_json(Path(src))
    fixed = []
    for n, p in enumerate(points):
        x, y, z, r = (float(v) for v in p["coordinate"][:4])
        where = f"{src}: [{n}] ({one_line(p.get('name', '?'))[:40]})"
        index = p.get("tool", 0)
        if index != 0 and tool is None:
            raise MgtuiError(f"{where}: is for tool {index!r}, whose offset from the flange mgtui does not know",
                             "give it with --tool X,Y,Z (nothing was written)")
        t = kin.FLANGE if index == 0 else tool
        try:
            cx, cy, cz = profile.with_tool(t).correct(x, y, z, r_deg=r, extrapolate=extrapolate)
            q = kin.inverse(np.array([cx, cy, cz, r]), tool=t)
        except OutsideMappedArea as exc:
            raise MgtuiError(f"{where}: {exc.what}", "keep the points on the gathered board area, or pass "
                             "--extrapolate (nothing was written)") from None
        except kin.Unreachable as exc:
            raise MgtuiError(f"{where}: {exc.what}", f"{exc.todo} (nothing was written)") from None
        joints = [round(float(v), 4) for v in q] + p.get("joint", [0, 0, 0, 0, 0, 0])[4:]
        fixed.append({**p, "coordinate": [round(cx, 4), round(cy, 4), round(cz, 4), r, *p["coordinate"][4:]],
                      "joint": joints})
    write_text_atomic(out, json.dumps(fixed, separators=(",", ":")), replace=replace)
    return len(fixed)
