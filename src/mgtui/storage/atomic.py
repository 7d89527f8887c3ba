"""The one writer of files: each output whole or not at all, never through a planted link.

- `write_atomic(path, data, check, replace)`: a unique temporary name beside the target, created
  with O_CREAT|O_EXCL|O_NOFOLLOW (nothing already there, file or link, is ever opened), written,
  fsynced, read back and compared, `check(tmp)`, renamed over the target (without `replace`: linked
  in only if nothing is there yet, so of two racing writers one gets OutputExists), the directory
  fsynced.
- `write_folder(folder, files, replace)`: a folder output (a Lua project, an HTML report) built whole
  in a temporary folder beside it, then swapped in by one rename (an exchange where the kernel has it).
- `update_folder(folder, changes)`: some files of an existing folder changed as one transaction
  (a copy changed, then swapped in; a link to the folder updates the folder it points to).
A kill leaves the old output or the new, never a mix. Temporaries are removed on failure, and on
SIGTERM by `remove_temporaries` (the faces install it); after kill -9 a hidden `.NAME.….tmp` may stay.
"""

from __future__ import annotations

import ctypes
import errno
import fcntl
import os
import secrets
import shutil
import threading
from pathlib import Path
from typing import Callable

from mgtui.errors import FileFormatError, MgtuiError, OutputExists
from mgtui.escaping import one_line

_live: set[Path] = set()
_live_lock = threading.RLock()
"""Reentrant: the SIGTERM handler takes it on the thread that may hold it."""


def _register(path: Path) -> Path:
    with _live_lock:
        _live.add(path)
    return path


def _forget(path: Path) -> None:
    with _live_lock:
        _live.discard(path)


def remove_temporaries() -> None:
    """Remove every temporary file and folder this process is still building (SIGTERM, exit)."""
    with _live_lock:
        paths = list(_live)
        _live.clear()
    for p in paths:
        _remove(p)


def _remove(p: Path) -> None:
    if p.is_dir() and not p.is_symlink():
        shutil.rmtree(p, ignore_errors=True)
    else:
        try:
            p.unlink()
        except OSError:
            pass


def _temporary_name(target: Path, suffix: str = ".tmp") -> Path:
    stem = target.name[:60]
    return target.with_name(f".{stem}.{secrets.token_hex(6)}{suffix}")


def _write_new(path: Path, data: bytes) -> None:
    """Create `path` (refused if anything is there, a link included), write, fsync, read back."""
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW | os.O_CLOEXEC, 0o666)
    try:
        view = memoryview(data)
        while view:
            view = view[os.write(fd, view):]
        os.fsync(fd)
    finally:
        os.close(fd)
    fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_CLOEXEC)
    try:
        with os.fdopen(fd, "rb", closefd=False) as fh:
            back = fh.read()
    finally:
        os.close(fd)
    if back != data:
        raise OSError(errno.EIO, f"{path}: the file did not read back as written ({len(back)} of {len(data)} bytes)")


def _fsync_dir(folder: Path) -> None:
    fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _cannot_write(path: Path, exc: OSError) -> MgtuiError:
    if exc.errno == errno.ENAMETOOLONG:
        return MgtuiError(f"{one_line(path)}: cannot be written ({NAME_TOO_LONG})",
                          "give a shorter name (nothing was written)")
    return MgtuiError(f"{one_line(path)}: cannot be written ({exc.strerror or exc})",
                      f"check that you may write in {one_line(path.parent)} and that the disk is not full; the "
                      "output there (if any) is unchanged")


NAME_TOO_LONG = "a name in this path is longer than the file system allows, 255 bytes"


def os_error_text(exc: OSError) -> str:
    """What an OSError no reader or writer named says, in words: the path and what is wrong with it."""
    what = NAME_TOO_LONG if exc.errno == errno.ENAMETOOLONG else (exc.strerror or str(exc))
    return f"{exc.filename}: {what}" if exc.filename else what


def write_atomic(path: str | Path, data: bytes, check: Callable[[Path], object] | None = None,
                 replace: bool = True) -> Path:
    """Write `data` to `path` through a temporary file of its own; `check(tmp)` (e.g. reading it back
    as the format it is) may raise to refuse it, and then the file at `path` is left as it was.
    Without `replace` a file that appeared at `path` meanwhile is kept (OutputExists)."""
    path = Path(path)
    if path.is_dir() and not path.is_symlink():
        raise MgtuiError(f"{one_line(path)}: a folder is in the way, not a file", "give a file name")
    made = _make_parents(path)
    try:
        _write_file(path, data, check, replace)
    except BaseException:
        _remove_empty(made)
        raise
    return path


def _write_file(path: Path, data: bytes, check: Callable[[Path], object] | None, replace: bool) -> None:
    try:
        for _ in range(8):
            tmp = _register(_temporary_name(path))
            try:
                _write_new(tmp, data)
                break
            except FileExistsError:                 # another writer's temporary: take another name
                _forget(tmp)
            except BaseException:
                _forget(tmp)
                _remove(tmp)
                raise
        else:
            raise FileExistsError(errno.EEXIST, "no free temporary name beside the output", str(path))
    except OSError as exc:
        raise _cannot_write(path, exc) from None
    try:
        if check is not None:
            try:
                check(tmp)
            except FileFormatError as exc:              # named after the output, not its temporary
                raise FileFormatError(path, exc.field, f"as written, it would not read back: {exc.problem}",
                                      "nothing was written; report this") from None
        try:
            _put(tmp, path, replace)
            _fsync_dir(path.parent)
        except OSError as exc:
            raise _cannot_write(path, exc) from None
    finally:
        _forget(tmp)
        _remove(tmp)


def _make_parents(target: Path) -> list[Path]:
    """Make the missing folders above `target`; the ones made, deepest first (for _remove_empty)."""
    made, p = [], target.parent
    while not os.path.lexists(p) and p != p.parent:
        made.append(p)
        p = p.parent
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        _remove_empty(made)
        raise _cannot_write(target, exc) from None
    return made


def _remove_empty(made: list[Path]) -> None:
    """Take away folders a failed write made (deepest first), as long as they are still empty."""
    for folder in made:
        try:
            folder.rmdir()
        except OSError:
            return


def _put(tmp: Path, path: Path, replace: bool) -> None:
    """Rename `tmp` to `path`; without `replace` only if nothing is at `path` (a hard link, which
    fails on an existing name, stands in for a rename that would not replace)."""
    if replace:
        os.replace(tmp, path)
        return
    try:
        os.link(tmp, path, follow_symlinks=False)
    except FileExistsError:
        raise OutputExists(f"{one_line(path)}: already exists (written meanwhile by another process)",
                           "give --replace to write over it, or another name") from None
    except OSError as exc:
        if exc.errno not in (errno.EPERM, errno.EOPNOTSUPP, errno.EXDEV, errno.EMLINK):
            raise
        if os.path.lexists(path):                  # no hard links here: the narrow race is taken
            raise OutputExists(f"{one_line(path)}: already exists", "give --replace to write over it") from None
        os.rename(tmp, path)


def write_text_atomic(path: str | Path, text: str, check: Callable[[Path], object] | None = None,
                      replace: bool = True) -> Path:
    return write_atomic(path, text.encode("utf-8"), check, replace)


def _build_folder(target: Path, files: dict[str, bytes], base: Path | None = None) -> Path:
    """A temporary folder beside `target` holding a copy of `base` (if given) with `files` written in."""
    for name in files:
        if Path(name).name != name or name in ("", ".", ".."):
            raise ValueError(f"{name!r} is not a plain file name")
    tmp = _register(_temporary_name(target))
    try:
        if base is not None:
            odd = _special_entry(base)
            if odd is not None:
                raise MgtuiError(f"{one_line(base)}: holds {one_line(odd)}, which is not a file, a folder or a "
                                 "link (a pipe, a socket or a device)", "take it out of the project folder")
            shutil.copytree(base, tmp, symlinks=True)
        else:
            tmp.mkdir(mode=0o777)
        for name, data in files.items():
            f = tmp / name
            if base is not None and os.path.lexists(f):
                _replace_in(f, data)
            else:
                _write_new(f, data)
        _fsync_dir(tmp)
    except BaseException as exc:
        _forget(tmp)
        _remove(tmp)
        if isinstance(exc, (OSError, shutil.Error)) and not isinstance(exc, MgtuiError):
            raise _cannot_write(target, exc if isinstance(exc, OSError) else OSError(str(exc))) from None
        raise
    return tmp


def _special_entry(base: Path) -> str | None:
    """The path (relative to `base`) of the first entry at any depth that a copy cannot take: a pipe,
    a socket or a device (links are copied as links, never followed)."""
    for root, dirs, names in os.walk(base):
        for name in sorted(dirs + names):
            entry = Path(root) / name
            if not (entry.is_symlink() or entry.is_file() or entry.is_dir()):
                return str(entry.relative_to(base))
    return None


_FS_IOC_GETFLAGS, _FS_IMMUTABLE_FL, _FS_APPEND_FL = 0x80086601, 0x10, 0x20


def _fixed_entry(base: Path) -> str | None:
    """The path (relative to `base`, "." for itself) of the first entry at any depth marked immutable
    or append-only (chattr +i, +a), which a swap would move but never delete; None where there is
    none or the file system keeps no such marks."""
    for root, dirs, names in os.walk(base):
        for name in (".", *sorted(dirs + names)) if root == str(base) else sorted(dirs + names):
            entry = Path(root) / name
            if entry.is_symlink() or not (entry.is_file() or entry.is_dir()):
                continue
            try:
                fd = os.open(entry, os.O_RDONLY | os.O_NONBLOCK | os.O_NOFOLLOW)
            except OSError:
                continue
            try:
                flags = int.from_bytes(fcntl.ioctl(fd, _FS_IOC_GETFLAGS, bytes(8))[:4], "little")
            except OSError:
                flags = 0
            finally:
                os.close(fd)
            if flags & (_FS_IMMUTABLE_FL | _FS_APPEND_FL):
                return os.path.normpath(entry.relative_to(base))
    return None


def _check_not_fixed(folder: Path) -> None:
    fixed = _fixed_entry(folder) if folder.is_dir() and not folder.is_symlink() else None
    if fixed is not None:
        raise MgtuiError(f"{one_line(folder / fixed)}: cannot be written (marked immutable or append-only)",
                         f"clear the mark (chattr -i -a) or give another output; {one_line(folder)} is unchanged")


def _replace_in(f: Path, data: bytes) -> None:
    """Write over `f` inside a temporary folder only this process writes (a link in the copy is replaced)."""
    f.unlink()
    _write_new(f, data)


def _swap_in(tmp: Path, target: Path, replace: bool) -> None:
    """Put the folder `tmp` at `target` by one rename; what was at `target` is removed (only with
    `replace`, or an empty folder: of two racing writers one gets OutputExists)."""
    try:
        empty = target.is_dir() and not target.is_symlink() and not any(target.iterdir())
        if not os.path.lexists(target) or not (replace or empty):
            if not _rename(tmp, target, _RENAME_NOREPLACE):
                raise OutputExists(f"{one_line(target)}: already exists (written meanwhile by another process)",
                                   "give --replace to write over it, or another name")
            _forget(tmp)
        elif _rename(tmp, target, _RENAME_EXCHANGE):
            _forget(tmp)                                # tmp now holds the old folder
            _remove(tmp)
        else:
            old = _register(_temporary_name(target, ".old"))
            os.rename(target, old)
            os.rename(tmp, target)
            _forget(tmp)
            _forget(old)
            _remove(old)
        _fsync_dir(target.parent)
    except BaseException:
        _forget(tmp)
        _remove(tmp)
        raise


_RENAME_NOREPLACE, _RENAME_EXCHANGE = 1, 2
_AT_FDCWD = -100


def _rename(a: Path, b: Path, flag: int) -> bool:
    """Linux renameat2: with RENAME_NOREPLACE, False when `b` exists; with RENAME_EXCHANGE, swap `a`
    and `b` (False where the system cannot). Where renameat2 is missing: a plain rename for
    NOREPLACE (if nothing is at `b`), False for EXCHANGE."""
    try:
        renameat2 = ctypes.CDLL(None, use_errno=True).renameat2
    except (AttributeError, OSError):
        renameat2 = None
    if renameat2 is not None:
        if renameat2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), flag) == 0:
            return True
        err = ctypes.get_errno()
        if err == errno.EEXIST or (err == errno.ENOTEMPTY and flag == _RENAME_NOREPLACE):
            return False
        if err not in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP):
            raise OSError(err, os.strerror(err), str(b))
    if flag == _RENAME_EXCHANGE or os.path.lexists(b):
        return False
    os.rename(a, b)
    return True


def write_folder(folder: str | Path, files: dict[str, bytes], replace: bool = False) -> Path:
    """Make `folder` hold exactly `files` (name → bytes), built beside it and swapped in whole. With
    `replace` whatever is at `folder` goes (the caller has checked it may: storage.outputs)."""
    folder = Path(folder)
    if replace:
        _check_not_fixed(folder)
    made = _make_parents(folder)
    try:
        _swap_in(_build_folder(folder, files), folder, replace)
    except BaseException as exc:
        _remove_empty(made)
        if isinstance(exc, OSError):
            raise _cannot_write(folder, exc) from None
        raise
    return folder


def update_folder(folder: str | Path, changes: dict[str, bytes]) -> Path:
    """Change (or add) `changes` in the existing `folder` as one transaction: a copy of it with the
    changes is swapped in, so a kill leaves every file old or every file new."""
    folder = Path(os.path.realpath(folder))            # through a link: the folder it points to
    _check_not_fixed(folder)
    try:
        _swap_in(_build_folder(folder, changes, base=folder), folder, replace=True)
    except OSError as exc:
        raise _cannot_write(folder, exc) from None
    return folder
