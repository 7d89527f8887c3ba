"""The rules every command's output obeys, checked once before anything is computed or written.

An output is refused when it is one of the command's inputs, a file of a session (or a session
itself), a folder where a file goes or a file where a folder goes; an output that exists is written
over only with `replace` (the CLI's --replace; the app asks first). A folder output replaced whole
must also hold nothing but what its writer would write (`owned`): `--html ~ --replace` never
deletes a home directory.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path
from typing import Callable, Iterable

from mgtui.errors import MgtuiError, OutputExists
from mgtui.escaping import one_line
from mgtui.storage.session import session_holding


def _not_a_file(path: Path) -> str | None:
    """What stands at `path` (or where its link leads) if it is neither a plain file nor a folder:
    a device, a pipe or a socket, which writing would replace with a file."""
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return None
    if stat.S_ISREG(mode) or stat.S_ISDIR(mode):
        return None
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    return "a pipe" if stat.S_ISFIFO(mode) else "a socket" if stat.S_ISSOCK(mode) else "a special file"


def _same(a: Path, b: Path) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.abspath(a) == os.path.abspath(b)


def check_output(path: str | Path, inputs: Iterable[str | Path] = (), replace: bool = False,
                 folder: bool = False, owned: Callable[[Path], str | None] | None = None) -> Path:
    """`path` if the command may write it; else a named refusal (nothing has been written).
    `folder`: the output is a folder; `owned(existing)` names what in an existing folder is not the
    writer's own (None when all of it is)."""
    path = Path(path)
    shown = one_line(path)
    session = session_holding(path)
    if session is not None:
        part = "is a session" if session == path else f"is in the session {one_line(session)}"
        raise MgtuiError(f"{shown}: the output {part}; writing there would damage its record",
                         "give an output outside every session folder (nothing was written)")
    for given in inputs:
        given = Path(given)
        if os.path.lexists(path) and (_same(path, given) or (given.is_dir() and _inside(path, given))
                                      or (folder and _inside(given, path))):
            raise MgtuiError(f"{shown}: the output is or holds this command's input {one_line(given)}",
                             "give another output (nothing was written)")
    if not os.path.lexists(path):
        return path
    special = _not_a_file(path)
    if special is not None:
        raise MgtuiError(f"{shown}: {special} is in the way, not a file", "give the name of a file to write "
                         "(nothing was written)")
    is_dir = path.is_dir() and not path.is_symlink()
    if path.is_symlink():                       # replacing it would replace the link, not what it points to
        raise MgtuiError(f"{shown}: a link is in the way, not a {'folder' if folder else 'file'}",
                         f"give the {'folder' if folder else 'file'} itself, or a new name (nothing was written)")
    if folder and not is_dir:
        raise MgtuiError(f"{shown}: a file is in the way, not a folder", "give a folder (a new one is made)")
    if not folder and is_dir:
        raise MgtuiError(f"{shown}: a folder is in the way, not a file", "give a file name")
    if folder and not any(path.iterdir()):
        return path
    foreign = owned(path) if folder and owned is not None else None
    if foreign is not None:
        raise MgtuiError(f"{shown}: {foreign}, so it is never replaced", "give a new folder, or empty this one "
                         "first (nothing was written)")
    if not replace:
        raise OutputExists(f"{shown}: already exists", "give --replace to write over it, or another name "
                           "(nothing was written)")
    return path


def _inside(path: Path, folder: Path) -> bool:
    try:
        Path(os.path.realpath(path)).relative_to(os.path.realpath(folder))
    except ValueError:
        return False
    return True


def written_by_mgtui(allowed: Callable[[str], bool], what: str, marker_file: str,
                     marker: str) -> Callable[[Path], str | None]:
    """An `owned` check: the folder holds only plain files whose names `allowed` accepts, and its
    `marker_file` holds `marker` (what mgtui writes into it), so a user's files of the same names stay."""
    def foreign(folder: Path) -> str | None:
        for entry in sorted(folder.iterdir()):
            if entry.is_symlink() or not entry.is_file() or not allowed(entry.name):
                return f"it holds {one_line(entry.name)}, which is not part of {what}"
        try:
            mine = marker in (folder / marker_file).read_text(encoding="utf-8", errors="replace")
        except OSError:
            mine = False
        return None if mine else f"it is not {what} (its {marker_file} is not mgtui's)"
    return foreign
