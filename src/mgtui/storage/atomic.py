"""The one writer of files: each output whole or not at all, never through a planted link.

- `write_atomic(path, data, check)`: a unique temporary name beside the target, created with
  O_CREAT|O_EXCL|O_NOFOLLOW (nothing already there, file or link, is ever opened), written, fsynced,
  read back and compared, `check(tmp)`, renamed over the target, the directory fsynced.
- `write_folder(folder, files)`: a folder output (a Lua project, an HTML report) built whole in a
  temporary folder beside it, then swapped in by one rename (an exchange where the kernel has it).
- `update_folder(folder, changes)`: some files of an existing folder changed as one transaction
  (a copy changed, then swapped in).
A kill leaves the old output or the new, never a mix. Temporaries are removed on failure, and on
SIGTERM by `remove_temporaries` (the faces install it); after kill -9 a hidden `.NAME.….tmp` may stay.
"""

from __future__ import annotations

import ctypes
import errno
import os
import secrets
import shutil
import threading
from pathlib import Path
from typing import Callable

_live: set[Path] = set()
_live_lock = threading.Lock()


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


def write_atomic(path: str | Path, data: bytes, check: Callable[[Path], object] | None = None) -> Path:
    """Write `data` to `path` through a temporary file of its own; `check(tmp)` (e.g. reading it back
    as the format it is) may raise to refuse it, and then the file at `path` is left as it was."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.is_dir() and not path.is_symlink():
        raise IsADirectoryError(errno.EISDIR, "a folder is in the way of the file", str(path))
    for _ in range(8):
        tmp = _register(_temporary_name(path))
        try:
            _write_new(tmp, data)
            break
        except FileExistsError:                     # another writer's temporary: take another name
            _forget(tmp)
        except BaseException:
            _forget(tmp)
            _remove(tmp)
            raise
    else:
        raise FileExistsError(errno.EEXIST, "no free temporary name beside the output", str(path))
    try:
        if check is not None:
            check(tmp)
        os.replace(tmp, path)
        _forget(tmp)
        _fsync_dir(path.parent)
    except BaseException:
        _forget(tmp)
        _remove(tmp)
        raise
    return path


def write_text_atomic(path: str | Path, text: str, check: Callable[[Path], object] | None = None) -> Path:
    return write_atomic(path, text.encode("utf-8"), check)


def _build_folder(target: Path, files: dict[str, bytes], base: Path | None = None) -> Path:
    """A temporary folder beside `target` holding a copy of `base` (if given) with `files` written in."""
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = _register(_temporary_name(target))
    try:
        if base is not None:
            shutil.copytree(base, tmp, symlinks=True)
        else:
            tmp.mkdir(mode=0o777)
        for name, data in files.items():
            if Path(name).name != name or name in ("", ".", ".."):
                raise ValueError(f"{name!r} is not a plain file name")
            f = tmp / name
            if base is not None and f.exists():
                _replace_in(f, data)
            else:
                _write_new(f, data)
        _fsync_dir(tmp)
    except BaseException:
        _forget(tmp)
        _remove(tmp)
        raise
    return tmp


def _replace_in(f: Path, data: bytes) -> None:
    """Write over `f` inside a temporary folder only this process writes (a link in the copy is replaced)."""
    f.unlink()
    _write_new(f, data)


def _swap_in(tmp: Path, target: Path) -> None:
    """Put the folder `tmp` at `target` by one rename; what was at `target` is removed."""
    try:
        if not os.path.lexists(target):
            os.rename(tmp, target)
            _forget(tmp)
        elif _exchange(tmp, target):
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


_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def _exchange(a: Path, b: Path) -> bool:
    """Swap `a` and `b` atomically (Linux renameat2); False where the system cannot."""
    try:
        renameat2 = ctypes.CDLL(None, use_errno=True).renameat2
    except (AttributeError, OSError):
        return False
    if renameat2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP):
        return False
    raise OSError(err, os.strerror(err), str(b))


def write_folder(folder: str | Path, files: dict[str, bytes]) -> Path:
    """Make `folder` hold exactly `files` (name → bytes), built beside it and swapped in whole. The
    caller has decided that whatever is at `folder` may go (see storage.outputs.check_output)."""
    folder = Path(folder)
    _swap_in(_build_folder(folder, files), folder)
    return folder


def update_folder(folder: str | Path, changes: dict[str, bytes]) -> Path:
    """Change (or add) `changes` in the existing `folder` as one transaction: a copy of it with the
    changes is swapped in, so a kill leaves every file old or every file new."""
    folder = Path(folder)
    _swap_in(_build_folder(folder, changes, base=folder), folder)
    return folder
