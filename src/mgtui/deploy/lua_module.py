"""A profile as a Lua module for DobotStudio Pro's `global.lua`.

The module is one marked block that defines one global table `mgtui` and nothing else (no other
globals, no top-level locals), so it can stand in a project's own `global.lua`:

    mgtui.correct(x, y, z [, r]) -> x, y, z      desired TCP (base frame, mm, user 0) → command
    mgtui.point(P) -> P'                          a taught point table, corrected
    mgtui.PalletCreate(teachPoints, counts, result)   Dobot's PalletCreate, every slot corrected
    mgtui.frame(origin, x_point) -> f             a frame taught by two points; f:correct(x, y, z [, r])

with the same arithmetic as `mgtui.runtime` (the same model, the same counter-correction and
the same stopping rule for the inverse), so both agree to rounding. The code is `mgtui.lua`
beside this file, in the subset Lua 5.1 to 5.5 and LuaJIT share; it refuses to load, naming
`_VERSION`, where a function it needs is missing. Data are table constructors (Lua allows at
most 200 locals per function), every number printed so it reads back exactly (%.17g), long
tables a row per line.
"""

from __future__ import annotations

import math
from importlib import resources

import numpy as np

from mgtui.core.grid_map import GridMap
from mgtui.core.hybrid import REACH_SCALE_MM, Hybrid, KinematicParams
from mgtui.core.kinematics import FLANGE, NOMINAL, Geometry, check_tool_offsets, tcp_offset_mm
from mgtui.core.mlp import MLP
from mgtui.errors import MgtuiError
from mgtui.escaping import lua_comment, lua_string
from mgtui.runtime import Profile

BEGIN = "-- >>> mgtui correction: written by mgtui export-lua; it replaces this whole block (do not edit inside) >>>"
END = "-- <<< mgtui correction <<<"
LUA_VERSIONS = "Lua 5.1, 5.2, 5.3, 5.4, 5.5 and LuaJIT"
"""What the module is tested in (tests/test_lua.py, lupa's builds)."""
DSP_HEADER = ("-- Global variable module is only used to define global variables and module functions. "
              "The motion command cannot be called here.\n-- Version: Lua 5.3.5\n")
"""The first lines of every global.lua DobotStudio Pro writes."""


def lua_number(v: float) -> str:
    v = float(v)
    if not math.isfinite(v):
        raise ValueError(f"{v} cannot be written as a Lua number")
    return f"{v:.17g}"


def _depth(v) -> int:
    return 1 + max((_depth(x) for x in v), default=0) if isinstance(v, (list, tuple)) else 0


def lua_value(v, indent: str = "") -> str:
    """Nested lists, numbers, booleans and strings as Lua constructors; a list of lists of lists
    puts each element on a line of its own, so a long table comes a row per line."""
    if isinstance(v, np.ndarray):
        v = v.tolist()
    if isinstance(v, (list, tuple)):
        if _depth(v) <= 2:
            return "{" + ", ".join(lua_value(x) for x in v) + "}"
        inner = indent + "  "
        return "{\n" + ",\n".join(inner + lua_value(x, inner) for x in v) + "\n" + indent + "}"
    if isinstance(v, str):
        return lua_string(v)
    if isinstance(v, bool):
        return "true" if v else "false"
    return lua_number(v)


def lua_table(fields: dict, indent: str = "") -> str:
    inner = indent + "  "
    body = ",\n".join(f"{inner}{k} = {lua_table(v, inner) if isinstance(v, dict) else lua_value(v, inner)}"
                      for k, v in fields.items())
    return "{\n" + body + "\n" + indent + "}"


def check_tool(profile: Profile, tool_index: int) -> None:
    """Tool index 0 is the flange on the controller; any other index (up to 9) needs its offsets."""
    t = check_tool_offsets(profile.tool)
    if isinstance(tool_index, bool) or tool_index not in range(10):
        raise MgtuiError(f"tool index {tool_index!r} is not 0-9", "give the controller's tool index (0: the flange)")
    if tool_index == 0 and t != FLANGE:
        raise MgtuiError(f"tool index 0 is the flange, but the correction is set for a tool at {_xyz(t)} mm",
                         "give the controller's index of that tool with --tool-index N (1-9), or leave --tool out "
                         "for the flange")


def tool_words(tool_index: int, tool) -> str:
    """"the flange (tool 0)" or "tool 1 at 40, -10, -30 mm", for messages."""
    return "the flange (tool 0)" if tool_index == 0 else f"tool {tool_index} at {_xyz(tool)} mm"


def module_block(profile: Profile, tool_index: int) -> str:
    """The marked block of `global.lua` that defines `mgtui` for `profile` (with the tool it is
    set for, see `Profile.with_tool`) and the controller's `tool_index` of that tool."""
    check_tool(profile, tool_index)
    m, t = profile.model, profile.tool
    a = m.area.frame.T_frame_base
    info = {"name": profile.name, "method": profile.method, "checksum": profile.meta["profile"]["checksum"],
            "tool_index": tool_index, "tool_mm": [t.x_mm, t.y_mm, t.z_mm], "r_deg": profile.r_deg,
            "gathered_tool_mm": list(profile.meta["gathered"]["tool_mm"]), "gathered_r_deg": profile.gathered_r_deg,
            "max_correction_mm": profile.max_correction_mm, "lua": LUA_VERSIONS}
    area = {"a": a[0, 0], "b": a[0, 1], "tx": a[0, 3], "c": a[1, 0], "d": a[1, 1], "ty": a[1, 3], "tz": a[2, 3],
            "wx": m.area.extent_mm[0], "wy": m.area.extent_mm[1], "lo": m.area.z_range_mm[0],
            "hi": m.area.z_range_mm[1],
            "gathered_offset": list(tcp_offset_mm(profile.gathered_tool, profile.gathered_r_deg))}
    tool = "0 (the flange)" if tool_index == 0 else f"{tool_index}, {_xyz(t)} mm from the flange"
    header = "\n".join([
        BEGIN,
        f"-- mgtui correction for DobotStudio Pro ({LUA_VERSIONS}), profile {lua_comment(repr(profile.name))}, "
        f"method {profile.method}, checksum {info['checksum']}.",
        f"-- Set for tool {tool}; points taught in user 0 with that tool. Gathered with a tool at "
        f"{_xyz(profile.gathered_tool)} mm, r {profile.gathered_r_deg:g} deg.",
        f"-- mgtui.correct(x, y, z [, r]) -> x, y, z    desired TCP (base frame, mm; r in deg, default "
        f"{profile.r_deg:g}) -> command",
        "-- mgtui.point(P) -> corrected copy of the point table P (r, tool, user, armOrientation, joint kept)",
        "-- mgtui.PalletCreate(teachPoints, counts, result)   DobotStudio Pro's PalletCreate, every slot corrected",
        "-- mgtui.frame(origin, x_point) -> f          a frame taught by two points; f:correct(x, y, z [, r])",
        "-- A point off the mapped area, in another user frame or for another tool raises error() naming it.",
    ])
    return "\n".join([
        header,
        "mgtui = (function()",
        "local M = {}",
        "M.info = " + lua_table(info),
        "M.area = " + lua_table(area),
        "M.model = " + lua_table(_model(m)),
        _CODE.strip("\n"),
        "return M",
        "end)()",
        END,
    ]) + "\n"


def global_lua(profile: Profile, tool_index: int) -> str:
    """A whole `global.lua` as DobotStudio Pro writes one, holding the mgtui block."""
    return DSP_HEADER + "\n" + module_block(profile, tool_index)


def _xyz(v) -> str:
    if hasattr(v, "x_mm"):
        v = (v.x_mm, v.y_mm, v.z_mm)
    return ", ".join(f"{float(c):g}" for c in v)


def _grid(g: GridMap) -> dict:
    T = g.frame.T_frame_base
    planes, rows, cols, _ = g.values_mm.shape
    return {"a": T[0, 0], "b": T[0, 1], "tx": T[0, 3], "c": T[1, 0], "d": T[1, 1], "ty": T[1, 3], "tz": T[2, 3],
            "px": g.pitch_mm[0], "py": g.pitch_mm[1], "rows": rows, "cols": cols, "zs": list(g.plane_z_mm),
            "nodes": g.values_mm.tolist()}


def _net(n: MLP) -> dict:
    return {"W": [w.tolist() for w in n.weights], "b": [b.tolist() for b in n.biases], "xm": n.x_mean.tolist(),
            "xs": n.x_std.tolist(), "ym": n.y_mean.tolist(), "ys": n.y_std.tolist()}


def _geometry(g: Geometry) -> dict:
    return {"l1x": g.l1x_mm, "l1z": g.l1z_mm, "l2": g.l2_mm, "l3": g.l3_mm}


def _kinematics(p: KinematicParams) -> dict:
    return {"j2": p.j2_offset_deg, "j3": p.j3_offset_deg, "geometry": _geometry(p.geometry), "sag": p.sag_mm,
            "reach": REACH_SCALE_MM, "rot": p.map_rotation_deg, "t": list(p.map_translation_mm)}


def _hybrid(m: Hybrid) -> dict:
    return {"kind": "hybrid", "kinematics": _kinematics(m.params), "residual": _grid(m.residual),
            "nominal": _geometry(NOMINAL)}


_MODELS = {
    "bilinear": lambda m: {"kind": "grid", "grid": _grid(m)},
    "trilinear": lambda m: {"kind": "grid", "grid": _grid(m)},
    "nn-cartesian": lambda m: {"kind": "nn-cartesian", "net": _net(m.net), "use_z": m.use_z},
    "nn-joint": lambda m: {"kind": "nn-joint", "net": _net(m.net), "nominal": _geometry(NOMINAL)},
    "kinematic": lambda m: {"kind": "kinematic", "kinematics": _kinematics(m.params), "nominal": _geometry(NOMINAL)},
    "hybrid": _hybrid,
}
"""Each model kind's numbers as mgtui.lua reads them (`kind` picks its code there)."""


def _model(m) -> dict:
    if m.kind not in _MODELS:
        raise MgtuiError(f"no Lua for a {m.kind} model", "export it with a mgtui that knows the kind")
    return _MODELS[m.kind](m)


_CODE = resources.files("mgtui.deploy").joinpath("mgtui.lua").read_text(encoding="utf-8")
