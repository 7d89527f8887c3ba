"""`export-lua --into`: the mgtui block written into an existing DobotStudio Pro project.

Only two files change: the project's global module (named by prj.json, usually global.lua)
gets the marked block — an earlier block is replaced in place, otherwise the block is added at
the end — and fileCRCCode.json gets every file it lists checksummed again (scratch.xml too).
The programs, the teach points and every byte of global.lua outside the block are left as
they are. The two change as one: a copy of the folder is changed and swapped in whole
(storage.atomic.update_folder). A project that defines `mgtui` anywhere else (in code, not in a comment or a string)
is refused, and so is anything that would not leave a project DobotStudio Pro can load.
"""

from __future__ import annotations

import json
import os
import re
import zlib
from pathlib import Path
from typing import Iterable, NamedTuple

from mgtui.deploy.lua_module import BEGIN, DSP_HEADER, END, module_block
from mgtui.deploy.lua_source import defines_mgtui, ends_with_return, scan
from mgtui.errors import FileFormatError, MgtuiError
from mgtui.runtime import Profile
from mgtui.storage.atomic import update_folder
from mgtui.storage.documents import load_json, read_bytes
from mgtui.storage.session import session_holding

NOT_GLOBAL = ("prj.json", "fileCRCCode.json", "scratch.xml", "point.json", "point.json.lua")
"""Project files that are never the global module."""
_TOOL = re.compile(rb"tool_index = (\d+),\s*tool_mm = \{([^}]*)\}")


class Merged(NamedTuple):
    global_file: Path
    replaced: bool
    """True when an earlier mgtui block was replaced, False when the block was added."""
    checksummed: tuple[str, ...]
    """The files fileCRCCode.json lists, checksummed again (empty without that file)."""
    previous_tool: str | None
    """The tool the replaced block was set for, when it was another than the new one's."""


def _refuse(what: str, todo: str = "repair the project, or export it again from DobotStudio Pro") -> MgtuiError:
    return MgtuiError(what, todo + "; nothing was written")


def _read_json(path: Path):
    try:
        return load_json(path)
    except FileFormatError as exc:
        raise _refuse(exc.what) from None


def _file_name(source: Path, name: object, field: str) -> Path:
    """`name`, read from `source`'s `field`, as a file of the project folder."""
    if not isinstance(name, str) or name in ("", ".", "..") or "\0" in name or Path(name).name != name \
            or "\\" in name:
        raise _refuse(f"{source}: {field} is {name!r}, not the name of a file in the project folder")
    return source.parent / name


def _folder(folder: Path) -> Path:
    session = session_holding(folder)
    if session is not None:
        raise _refuse(f"{folder}: {'a session' if session == folder else f'in the session {session}'}, not a project "
                      "folder to change", "give the project folder (outside every session)")
    if not folder.exists():
        raise _refuse(f"{folder}: no such folder", "give the folder that holds the project's prj.json")
    if not folder.is_dir():
        raise _refuse(f"{folder}: a file, not a project folder", "give the folder that holds prj.json")
    if not (folder / "prj.json").is_file():
        raise _refuse(f"{folder}: no prj.json here, so not a DobotStudio Pro project folder",
                      "give the folder that holds the project's prj.json (the folder you imported, or one "
                      "DobotStudio Pro exported)")
    for root, dirs, _ in os.walk(folder):
        held = next((Path(root) / d for d in dirs if session_holding(Path(root) / d) is not None), None)
        if held is not None:
            raise _refuse(f"{folder}: holds the session {held}, which changing the project would disturb",
                          "move the session out of the project folder, then merge again")
    return folder


def _global_file(folder: Path, prj) -> tuple[Path, list[Path]]:
    if not isinstance(prj, dict) or "global" not in prj:
        raise _refuse(f"{folder / 'prj.json'}: no \"global\" module named", "open the project in DobotStudio Pro 2.6 "
                      "or later and save it, then merge again")
    cpus = prj.get("cpus", [])
    if not isinstance(cpus, list):
        raise _refuse(f"{folder / 'prj.json'}: cpus is {cpus!r}, not a list of program files")
    programs = [_file_name(folder / "prj.json", name, "cpus") for name in cpus]
    target = _file_name(folder / "prj.json", prj["global"], "global")
    if not target.name.endswith(".lua") or target.name in NOT_GLOBAL or target in programs \
            or target.name == prj.get("teach_point"):
        raise _refuse(f"{folder / 'prj.json'}: global is {target.name!r}, not a global module of its own "
                      "(a .lua file that is not a program or the points)")
    if target.is_symlink() or (target.exists() and not target.is_file()):
        raise _refuse(f"{target}: not a plain file (a link or a folder)", "make it the project's own global.lua")
    return target, programs


def _block_lines(text: bytes, path: Path) -> tuple[int, int] | None:
    """The line numbers of the block's start and end markers (None: no block)."""
    code_lines = scan(text).code_lines
    lines = text.splitlines()
    begins = [n for n, line in enumerate(lines) if line.rstrip() == BEGIN.encode() and n in code_lines]
    ends = [n for n, line in enumerate(lines) if line.rstrip() == END.encode() and n in code_lines]
    if not begins and not ends:
        return None
    if len(begins) != 1 or len(ends) != 1 or ends[0] < begins[0]:
        raise _refuse(f"{path}: its mgtui block is damaged ({len(begins)} start and {len(ends)} end marker(s))",
                      "delete every line from the mgtui start marker to the end marker, then merge again")
    return begins[0], ends[0]


def _check_no_other_mgtui(path: Path, text: bytes, block: tuple[int, int] | None) -> None:
    lines = text.splitlines(keepends=True)
    if block is not None:                                # the block's own lines do not count
        lines = lines[:block[0]] + [b"\n"] * (block[1] - block[0] + 1) + lines[block[1] + 1:]
    code = scan(b"".join(lines)).code
    m = defines_mgtui(code)
    if m is not None:
        line = code[:m.start()].count(b"\n") + 1
        raise _refuse(f"{path}: line {line} defines mgtui outside mgtui's block "
                      f"({text.splitlines()[line - 1].strip().decode('utf-8', 'replace')[:60]!r})",
                      "remove that copy (or rename what it defines), then merge again")


def _tool_of(text: bytes) -> str | None:
    m = _TOOL.search(text)
    return None if m is None else f"tool {m.group(1).decode()} ({m.group(2).decode().strip()} mm)"


def block_tool(global_file: Path) -> str | None:
    """The tool the mgtui block in `global_file` is set for ("tool 1 (40, -10, -30 mm)"), if it has one."""
    try:
        return _tool_of(read_bytes(global_file))
    except (OSError, FileFormatError):
        return None


def merge_into(profile: Profile, tool_index: int, folder: str | Path, inputs: Iterable[str | Path] = ()) -> Merged:
    """Write the mgtui block for `profile` into the project in `folder` (see the module's docstring);
    refused when one of the command's `inputs` is a file the merge would change."""
    folder = _folder(Path(folder))
    target, programs = _global_file(folder, _read_json(folder / "prj.json"))
    text = read_bytes(target) if target.exists() else DSP_HEADER.encode("utf-8")
    if text.startswith((b"\xff\xfe", b"\xfe\xff")) or b"\0" in text:
        raise _refuse(f"{target}: not UTF-8 text (UTF-16, or NUL bytes in it)", "save it as UTF-8 in DobotStudio Pro")
    newline = b"\r\n" if b"\r\n" in text else b"\n"
    block = module_block(profile, tool_index).encode("utf-8").replace(b"\n", newline)
    where = _block_lines(text, target)
    lines = text.splitlines(keepends=True)
    if where is None:
        if ends_with_return(scan(text).code):
            raise _refuse(f"{target}: it ends with a return statement, and nothing may follow one in Lua",
                          "move the return, or end the file otherwise, then merge again")
        body = text if not text or text.endswith(b"\n") else text + newline
        merged = body + (newline if body else b"") + block
        previous = None
    else:
        old = b"".join(lines[where[0]:where[1] + 1])
        merged = b"".join(lines[:where[0]]) + block + b"".join(lines[where[1] + 1:])
        previous = _tool_of(old) if _tool_of(old) != _tool_of(block) else None
    for path in sorted({target, *programs, *folder.glob("*.lua")}):
        if path == target:
            _check_no_other_mgtui(path, text, where)
        elif path.is_file():
            _check_no_other_mgtui(path, read_bytes(path), None)
    crc_path = folder / "fileCRCCode.json"
    crc_doc = None
    if crc_path.exists():
        crc_doc = _read_json(crc_path)
        names = crc_doc.get("fileName") if isinstance(crc_doc, dict) else None
        if not isinstance(names, list):
            raise _refuse(f"{crc_path}: fileName is not a list of file names")
        names = names + ([target.name] if target.name not in names else [])
        codes = []
        for name in names:
            f = _file_name(crc_path, name, "fileName")
            if f == target:
                codes.append(zlib.crc32(merged))
            elif f.is_file():
                codes.append(zlib.crc32(read_bytes(f)))
            else:
                raise _refuse(f"{crc_path}: lists {name}, which is not a file in {folder}",
                              "give the whole project folder")
        crc_doc = {**crc_doc, "fileName": names, "crcCode": codes}
    changes = {target.name: merged}
    _check_not_inputs([target, crc_path], inputs)
    if crc_doc is not None:
        changes[crc_path.name] = json.dumps(crc_doc, separators=(",", ":"), allow_nan=False).encode("utf-8")
    update_folder(folder, changes)                  # both files or neither: a kill never leaves a mixed project
    return Merged(target, where is not None, tuple(crc_doc["fileName"]) if crc_doc else (), previous)


def _check_not_inputs(changed: list[Path], inputs: Iterable[str | Path]) -> None:
    for given in inputs:
        for path in changed:
            if path.exists() and os.path.exists(given) and os.path.samefile(path, given):
                raise _refuse(f"{path}: the merge would change it, and it is this command's input {given}",
                              "keep the profile outside the project folder, then merge again")


def merge_summary(merged: Merged, what: str) -> str:
    """What a merge did and what to do next, for the person who asked for it."""
    how = "replaced the mgtui block in" if merged.replaced else "added the mgtui block to"
    crc = (f"; fileCRCCode.json checksums {', '.join(merged.checksummed)} again" if merged.checksummed
           else "; no fileCRCCode.json (a project older than DobotStudio Pro 2.6)")
    turned = (f". Note: the block was set for {merged.previous_tool} before: teach the points again with the new "
              "tool, or merge again for the old one" if merged.previous_tool else "")
    return (f"{how} {merged.global_file}: {what}{crc}{turned}. Where the program calls PalletCreate(…), write "
            "mgtui.PalletCreate(…); then import the folder again (File > Import project) and Save.")
