"""A DobotStudio Pro project folder carrying a profile: prj.json, src0.lua (an example pallet
program), global.lua (the `mgtui` module), point.json (no points: the technician teaches the
pallet's corners P1–P4) and fileCRCCode.json (CRC-32 of each file, as DobotStudio Pro 2.6+ keeps).
"""

from __future__ import annotations

import json
import zlib
from pathlib import Path

from mgtui.deploy.lua_module import global_lua
from mgtui.errors import MgtuiError
from mgtui.runtime import Profile
from mgtui.storage.atomic import write_atomic

PRJ = {"cpus": ["src0.lua"], "global": "global.lua", "teach_point": "point.json"}
FILES = ("global.lua", "point.json", "prj.json", "src0.lua")
"""In fileCRCCode.json's order (the samples list them so, after scratch.xml, which is not written)."""


def example_program(profile: Profile, tool_index: int, rows: int = 3, cols: int = 4) -> str:
    return f"""-- Version: Lua 5.3.5
-- Example pallet program with the mgtui correction of profile {ascii(profile.name)} ({profile.method}).
-- global.lua defines mgtui. Teach P1..P4 on the pallet's corner slots, in PalletCreate's order:
-- P1 = slot (1, 1), P2 = (1, COLS), P3 = (ROWS, COLS), P4 = (ROWS, 1), with user 0 and tool TOOL
-- (the tool whose offsets the correction is set for, see global.lua's header). The corners are
-- sent as taught; every slot in between is corrected to where the blend of the real corners is.

local ROWS, COLS = {rows}, {cols}
local TOOL = {tool_index}        -- the controller's tool index the corners were taught with
local LIFT_MM = 20      -- each slot is approached from straight above

if P1 == nil or P2 == nil or P3 == nil or P4 == nil then
  error("teach the pallet's corners P1, P2, P3 and P4 first (teach points)")
end

local slots = mgtui.pallet({{P1, P2, P3, P4}}, ROWS, COLS)
local r = P1.coordinate[4]
for i = 1, ROWS do
  for j = 1, COLS do
    local s = slots[i][j]
    MovL({{coordinate = {{s[1], s[2], s[3] + LIFT_MM, r}}, user = 0, tool = TOOL}})
    MovL({{coordinate = {{s[1], s[2], s[3], r}}, user = 0, tool = TOOL}})
    Sync()
    -- the work at the slot goes here, e.g. DO(1, ON) Wait(200) DO(1, OFF)
    MovL({{coordinate = {{s[1], s[2], s[3] + LIFT_MM, r}}, user = 0, tool = TOOL}})
  end
end
"""


def project_files(profile: Profile, tool_index: int = 0) -> dict[str, bytes]:
    """Every file of the project folder, fileCRCCode.json consistent with the others."""
    files = {"global.lua": global_lua(profile).encode("utf-8"), "point.json": b"[]",
             "prj.json": json.dumps(PRJ, separators=(",", ":")).encode("utf-8"),
             "src0.lua": example_program(profile, tool_index).encode("utf-8")}
    crc = {"fileName": list(FILES), "crcCode": [zlib.crc32(files[name]) for name in FILES]}
    files["fileCRCCode.json"] = json.dumps(crc, separators=(",", ":")).encode("utf-8")
    return files


def write_project(profile: Profile, folder: str | Path, tool_index: int = 0, replace: bool = False) -> Path:
    """Write the project folder (each file whole); an existing folder with other contents is
    refused unless `replace`."""
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise MgtuiError(f"{folder}: a file is in the way, not a project folder", "give a folder for the project")
    present = sorted(p.name for p in folder.iterdir()) if folder.is_dir() else []
    if present and not replace:
        listing = ", ".join(present[:4]) + ("…" if len(present) > 4 else "")
        raise MgtuiError(f"{folder}: the folder is not empty ({listing})",
                         "give a new folder, or --replace to write the project over it")
    files = project_files(profile, tool_index)
    for name, data in files.items():
        write_atomic(folder / name, data)
    return folder
