"""DobotStudio Pro project folders carrying a profile, laid out as DobotStudio Pro 2.6+ writes
them: prj.json, global.lua (the `mgtui` block), src0.lua, point.json with point.json.lua, and
fileCRCCode.json (CRC-32 of each file it lists).

Two projects: the example pallet program (`project_files`: P1..P4 are placeholders to be taught
again, the program refuses to move until they are), and the first-contact check (`check_files`:
no motion, it prints what the controller's Lua has and the correction of three points beside
the values mgtui expects).
"""

from __future__ import annotations

import json
import zlib
from pathlib import Path

import numpy as np

from mgtui.core import kinematics as kin
from mgtui.deploy.lua_module import DSP_HEADER, LUA_VERSIONS, check_tool, module_block
from mgtui.errors import MgtuiError
from mgtui.escaping import lua_comment, lua_string, terminal
from mgtui.runtime import Profile
from mgtui.storage.atomic import write_folder
from mgtui.storage.outputs import check_output, written_by_mgtui

PRJ = {"cpus": ["src0.lua"], "global": "global.lua", "teach_point": "point.json"}
CRC_FILES = ("global.lua", "point.json", "prj.json", "src0.lua")
"""fileCRCCode.json's list, in the order Script-mode projects keep it (point.json.lua is not in it)."""
INITIAL_POSE = {"id": "base", "alias": "", "armOrientation": "right", "coordinate": [350, 0, 0, 0, 0, 0],
                "name": "InitialPose", "tool": 0, "user": 0, "auxJoint": [0, 0, 0], "joint": [0, 32.29, 32.85, 0, 0, 0]}
"""The first entry of every point.json DobotStudio Pro writes."""
PLACEHOLDER_ALIAS = "teach again"
COUNTS = (4, 3)
"""The example's pallet: slots along P1 → P2, along P1 → P4."""
PLACEHOLDER_MATCH_MM = 0.01
"""A teach point this close to its placeholder in x, y and z has not been taught again."""


def placeholder_corners(profile: Profile) -> np.ndarray:
    """P1..P4 of a pallet in the middle of the mapped area, for the exported tool at the board's
    height: (4, 3) base-frame points, in PalletCreate's order."""
    a = profile.model.area
    (wx, wy), z = a.extent_mm, 0.0 if a.z_range_mm[0] <= 0.0 <= a.z_range_mm[1] else a.z_range_mm[0]
    local = np.array([[0.3 * wx, 0.3 * wy, z], [0.7 * wx, 0.3 * wy, z], [0.7 * wx, 0.7 * wy, z],
                      [0.3 * wx, 0.7 * wy, z]])
    return np.round(a.frame.to_base(local) - profile.lookup_shift_mm(), 4)


def _point(name: str, alias: str, xyz, r_deg: float, tool_index: int, tool: kin.Tool, n: int) -> dict:
    try:
        q = kin.inverse(np.array([*xyz, r_deg]), tool=tool)
        joint = [round(float(v), 4) for v in q] + [0, 0]
    except kin.Unreachable:
        joint = [0, 0, 0, 0, 0, 0]
    return {"id": 1700000000000 + n, "alias": alias, "armOrientation": "right",
            "coordinate": [float(v) for v in xyz] + [round(r_deg, 4), 0, 0], "name": name, "tool": tool_index,
            "user": 0, "auxJoint": [0, 0, 0], "joint": joint}


def point_files(points: list[dict]) -> dict[str, bytes]:
    """point.json and point.json.lua for these points, InitialPose first, as DobotStudio Pro writes them."""
    every = [INITIAL_POSE, *points]
    lua = "".join(f'{p["name"]}={{armOrientation={lua_string(p["armOrientation"])}, coordinate={{'
                  + ", ".join(f"{float(v):.6f}" for v in p["coordinate"]) + "}, joint={"
                  + ", ".join(f"{float(v):.6f}" for v in p["joint"]) + f'}}, tool={p["tool"]}, user={p["user"]} }}\n'
                  for p in every)
    return {"point.json": json.dumps(every, separators=(",", ":")).encode("utf-8"),
            "point.json.lua": lua.encode("utf-8")}


def example_program(profile: Profile, tool_index: int, placeholders: np.ndarray) -> str:
    nx, ny = COUNTS
    tool = "tool 0 (the flange)" if tool_index == 0 else f"tool {tool_index}"
    guard = " or\n   ".join(f"placeholder(P{n + 1}, {{{', '.join(f'{v:.4f}' for v in c)}}})"
                           for n, c in enumerate(placeholders))
    return f"""-- Version: Lua 5.3.5
-- Example pallet program with the mgtui correction of profile {lua_comment(repr(profile.name))} ({profile.method}),
-- set for {tool}. Teach P1..P4 on the pallet's corner slots with User 0 and {tool}:
-- P1 the first slot, P2 the last slot of its row (NX slots), P3 the opposite corner, P4 the last
-- slot of P1's column (NY slots). mgtui.PalletCreate takes what DobotStudio Pro's PalletCreate
-- takes and numbers the slots the same way; the teach points come back as taught, every slot
-- between them corrected. See docs/commissioning.md in mgtui.

local NX, NY = {nx}, {ny}        -- slots along P1 -> P2, along P1 -> P4
local LIFT_MM = 20          -- each slot is approached from straight above

if mgtui == nil then
  error("global.lua has no mgtui block: import the project again, or run mgtui export-lua --into", 0)
end
local function placeholder(P, c)
  if P == nil then error("teach P1, P2, P3 and P4 first (teach points)", 0) end
  local k = P.coordinate
  return math.abs(k[1] - c[1]) < {PLACEHOLDER_MATCH_MM} and math.abs(k[2] - c[2]) < {PLACEHOLDER_MATCH_MM} and
         math.abs(k[3] - c[3]) < {PLACEHOLDER_MATCH_MM}
end
if {guard} then
  error("P1..P4 still hold the places mgtui wrote: teach them on the pallet's corner slots first", 0)
end

local slots = {{}}
mgtui.PalletCreate({{P1, P2, P3, P4}}, {{NX, NY}}, slots)
for m = 1, #slots do
  local P = slots[m]
  MovJ(RelPoint(P, {{0, 0, LIFT_MM, 0}}))
  MovL(P)
  Sync()
  -- the work at the slot goes here, e.g. DO(1, ON) Wait(200) DO(1, OFF)
  MovL(RelPoint(P, {{0, 0, LIFT_MM, 0}}))
end
"""


def _with_crc(files: dict[str, bytes]) -> dict[str, bytes]:
    crc = {"fileName": list(CRC_FILES), "crcCode": [zlib.crc32(files[name]) for name in CRC_FILES]}
    return {**files, "fileCRCCode.json": json.dumps(crc, separators=(",", ":")).encode("utf-8")}


def _prj() -> bytes:
    return json.dumps(PRJ, separators=(",", ":")).encode("utf-8")


def project_files(profile: Profile, tool_index: int = 0) -> dict[str, bytes]:
    """Every file of the example pallet project, fileCRCCode.json consistent with the others."""
    check_tool(profile, tool_index)
    corners = placeholder_corners(profile)
    points = [_point(f"P{n + 1}", PLACEHOLDER_ALIAS, c, profile.r_deg, tool_index, profile.tool, n + 1)
              for n, c in enumerate(corners)]
    return _with_crc({"global.lua": (DSP_HEADER + "\n" + module_block(profile, tool_index)).encode("utf-8"),
                      **point_files(points), "prj.json": _prj(),
                      "src0.lua": example_program(profile, tool_index, corners).encode("utf-8")})


def check_points(profile: Profile) -> list[tuple[tuple[float, float, float, float], tuple[float, float, float]]]:
    """Three points on the map (its middle and two of the placeholders' corners, at their r and
    r + 30°) and the commands mgtui gives for them."""
    c = placeholder_corners(profile)
    middle = c.mean(axis=0)
    out = []
    for xyz, r in ((middle, profile.r_deg), (c[0], profile.r_deg), (c[2], profile.r_deg + 30.0)):
        try:
            cmd = profile.correct(*xyz, r_deg=r)
        except (ValueError, MgtuiError):
            cmd = profile.correct(*middle, r_deg=profile.r_deg)
            xyz, r = middle, profile.r_deg
        out.append(((*(float(v) for v in xyz), float(r)), tuple(float(v) for v in cmd)))
    return out


def check_program(profile: Profile, tool_index: int) -> str:
    rows = ",\n".join("  {{{}}}".format(", ".join(f"{v:.17g}" for v in (*p, *cmd))) for p, cmd in check_points(profile))
    return f"""-- Version: Lua 5.3.5
-- mgtui first-contact check for profile {lua_comment(repr(profile.name))} ({profile.method}): no motion. Run it
-- and read the log: what this controller's Lua has, and the correction of three points next to
-- the values mgtui computed. The last line says PASSED or FAILED.

local function has(v) if v ~= nil then return "yes" else return "no" end end
print("mgtui check: " .. tostring(_VERSION) .. " (mgtui's Lua is tested in {LUA_VERSIONS})")
local arctangent = "none: the correction cannot run here"
if math.atan2 ~= nil then arctangent = "math.atan2"
elseif math.atan ~= nil and math.abs(math.atan(1, -1) - 2.356194490192345) < 1e-9 then
  arctangent = "math.atan(y, x)"
end
print("mgtui check: two-argument arctangent " .. arctangent .. ", math.type " .. has(math.type))
print("mgtui check: string.pack " .. has(string.pack) .. ", io " .. has(io) .. ", os " .. has(os) ..
      ", require " .. has(require))
local failed = false
if mgtui_check.error ~= nil or mgtui == nil then
  print("mgtui check: the module did not load: " .. tostring(mgtui_check.error))
  failed = true
else
  print(string.format("mgtui check: module loaded, profile %s, checksum %s, tool %g", mgtui.info.name,
                      mgtui.info.checksum, mgtui.info.tool_index))
  local expected = {{
{rows}
  }}
  for n, e in ipairs(expected) do
    local ok, x, y, z = pcall(mgtui.correct, e[1], e[2], e[3], e[4])
    if not ok then
      print(string.format("mgtui check: point %d (%.3f, %.3f, %.3f, r %.2f): error %s", n, e[1], e[2], e[3], e[4], x))
      failed = true
    else
      local d = math.sqrt((x - e[5]) ^ 2 + (y - e[6]) ^ 2 + (z - e[7]) ^ 2)
      local verdict = "OK"
      if not (d < 1e-6) then verdict = "DIFFERS" failed = true end
      print(string.format("mgtui check: point %d (%.3f, %.3f, %.3f, r %.2f) -> (%.4f, %.4f, %.4f), mgtui " ..
                          "expects (%.4f, %.4f, %.4f): %.1e mm %s", n, e[1], e[2], e[3], e[4], x, y, z,
                          e[5], e[6], e[7], d, verdict))
    end
  end
end
if failed then
  print("mgtui check: FAILED: do not run corrected pallet programs on this controller; send these lines to " ..
        "whoever exported the profile")
else
  print("mgtui check: PASSED: the correction runs here as it does in mgtui")
end
"""


def check_global(profile: Profile, tool_index: int) -> str:
    """global.lua of the check: the module loaded inside pcall, so a refusal reaches the log."""
    return (DSP_HEADER + "\n" + CHECK_MARK + "\n"
            "local loaded, why = pcall(function()\n" + module_block(profile, tool_index) + "end)\n"
            "if not loaded then mgtui_check.error = tostring(why) end\n")


def check_files(profile: Profile, tool_index: int = 0) -> dict[str, bytes]:
    """Every file of the first-contact check project."""
    check_tool(profile, tool_index)
    return _with_crc({"global.lua": check_global(profile, tool_index).encode("utf-8"), **point_files([]),
                      "prj.json": _prj(), "src0.lua": check_program(profile, tool_index).encode("utf-8")})


CHECK_MARK = "mgtui_check = {}"
"""The line that tells a check project's global.lua from a program's."""


def holds_program(folder: Path) -> bool:
    """True when `folder` is a DobotStudio Pro project with a program of its own (not mgtui's check):
    writing a new project over it would lose its teach points and its program."""
    g = folder / "global.lua"
    if not (folder / "prj.json").exists():
        return False
    try:
        return CHECK_MARK not in g.read_text(encoding="utf-8", errors="replace")
    except OSError:
        return True


PROJECT_FILES = frozenset({*CRC_FILES, "point.json.lua", "fileCRCCode.json"})
"""Every file a project mgtui writes holds; a folder with anything else is never replaced."""


def _replaceable(folder: Path) -> str | None:
    """What keeps `folder` from being replaced whole (None: an mgtui check project and nothing else)."""
    return written_by_mgtui(PROJECT_FILES.__contains__, "a check project mgtui wrote", "global.lua",
                            CHECK_MARK)(folder)


def write_project(files: dict[str, bytes], folder: str | Path, replace: bool = False,
                  inputs: tuple[Path, ...] = ()) -> Path:
    """Write a project folder whole (built beside it, swapped in). An existing project folder is
    replaced only with `replace` and only if it holds nothing but a project's files and no program of
    its own (see `holds_program`: that one takes --into)."""
    folder = Path(folder)
    if folder.is_dir() and holds_program(folder):
        shown = terminal(str(folder))
        raise MgtuiError(f"{shown}: holds a DobotStudio Pro project; a new one over it would lose its teach points "
                         "and its program", f"give --into {shown} to update only its correction, or a new folder "
                         "(delete this one first to start over); nothing was written")
    check_output(folder, inputs, replace, folder=True, owned=_replaceable)
    return write_folder(folder, files, replace)
