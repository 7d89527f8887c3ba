"""A session on disk: `manifest.toml` plus an append-only `journal.jsonl`.

Every record is one JSON line, flushed and fsynced before the call returns, so a
session killed at any instant loses at most the record being written — which was
never reported — and resumes from the last complete line. See docs/formats.md.

One process at a time writes a session: the writer holds OS locks on its `.lock` file and on
the journal itself (released when it closes the session or dies, kill -9 included), so deleting
`.lock` lets no second writer in; before each append the writer checks that `.lock` is still the
file it locked and stops, naming it, if not. Readers take no lock and never write: a torn last
line is left for the writer to repair.
"""

from __future__ import annotations

import fcntl
import json
import os
import socket
from dataclasses import replace
from datetime import datetime, timezone
from pathlib import Path
from typing import NamedTuple, Protocol, TypeVar

import numpy as np
import tomli_w

from mgtui.core.dataset import GatheredPoints
from mgtui.errors import FileFormatError, MgtuiError
from mgtui.escaping import one_line, terminal
from mgtui.storage.atomic import write_atomic
from mgtui.storage.documents import load_toml, parse_json, read_bytes
from mgtui.storage.manifest import Manifest
from mgtui.storage.records import TRAIN, Discard, Point, Record, from_json

MANIFEST = "manifest.toml"
JOURNAL = "journal.jsonl"
LOCK = ".lock"

R = TypeVar("R", bound=Record)


def now_iso() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def new_session_path(parent: Path, prefix: str = "") -> Path:
    """A session folder no run has used: `parent/PREFIX-YYYYmmdd-HHMMSS`, with -2, -3… when two runs
    start in one second (a new run never resumes, or reports, another's session)."""
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    base = f"{prefix}-{stamp}" if prefix else stamp
    path, n = Path(parent) / base, 1
    while os.path.lexists(path):
        n += 1
        path = Path(parent) / f"{base}-{n}"
    return path


def latest_gathering(parent: Path) -> Path | None:
    """The gathering session in `parent` whose journal was written last and holds something of the
    gathering itself (a verification beside it holds only its own phase; None: there is none)."""
    journals = []
    for d in Path(parent).iterdir() if Path(parent).is_dir() else ():
        try:
            if (d / JOURNAL).is_file():
                journals.append(((d / JOURNAL).stat().st_mtime, d))
        except OSError:
            continue
    for _, d in sorted(journals, reverse=True):          # newest first: read only as far as needed
        try:
            with Session.read(d) as s:
                if s.manifest.gather is not None and any(getattr(r, "phase", None) == TRAIN for r in s.records()):
                    return d
        except (MgtuiError, OSError):
            continue                                   # the station step lists it as unreadable
    return None


DELETED = ".deleted"
"""Where a deleted session is set aside, inside its sessions folder (taken back by moving it out)."""


def move_session(path: Path, to: Path) -> Path:
    """Rename the session at `path` to `to` (a new name beside it, or into DELETED), holding its lock
    meanwhile: refused, naming why, while another process has it or `to` exists."""
    path, to = Path(path), Path(to)
    if not ((path / MANIFEST).exists() or (path / JOURNAL).exists()):
        raise MgtuiError(f"{one_line(path)}: no session here", "choose a session from the list")
    if os.path.lexists(to):
        raise MgtuiError(f"{one_line(to)}: already exists", "choose another name (nothing was changed)")
    lock = _hold(path, create=False)
    try:
        to.parent.mkdir(exist_ok=True)
        os.rename(path, to)
    except OSError as exc:
        raise MgtuiError(f"{one_line(path)}: cannot be moved to {one_line(to)} ({exc.strerror})",
                         "check that you may write in the sessions folder (nothing was changed)") from None
    finally:
        _release(lock)
    return to


def deleted_path(path: Path) -> Path:
    """Where `move_session` sets the session at `path` aside when it is deleted."""
    return Path(path).parent / DELETED / f"{Path(path).name}-{datetime.now().strftime('%Y%m%d-%H%M%S')}"


class Journal(Protocol):
    """What procedures journal into: a `Session`, or the simulator's truth journal around one."""

    path: Path
    manifest: Manifest

    @property
    def name(self) -> str: ...

    def append(self, record: R) -> R:
        """Write one record durably; the record with its `seq` and `at`."""

    def records(self, kind: type[R] | None = None, **match) -> list[R]:
        """Records of one type (all if None) whose fields equal `match`."""

    def update_manifest(self, manifest: Manifest) -> None: ...


class Session:
    """Open with `Session.create` (new) or `Session.open` (existing, repairs a torn tail), both
    holding the session's lock; `Session.read` for a look without writing."""

    def __init__(self, path: Path, manifest: Manifest, records: list[Record], lock: "_Lock | None") -> None:
        self.path = path
        self.manifest = manifest
        self._records = records
        self._lock = lock
        self._fh = os.fdopen(lock.journal_fd, "a", encoding="utf-8", closefd=False) if lock is not None else None

    @property
    def name(self) -> str:
        return self.path.name

    @classmethod
    def create(cls, path: str | Path, manifest: Manifest) -> "Session":
        path = Path(path)
        outer = session_holding(path.parent)
        if outer is not None:
            raise MgtuiError(f"{one_line(path)}: inside the session {one_line(outer)}, whose record it would mix "
                             "with", "give a session folder outside every other session")
        try:
            path.mkdir(parents=True, exist_ok=True)
        except (FileExistsError, NotADirectoryError):
            raise MgtuiError(f"{path}: a file is in the way, not a session directory",
                             "give a directory for the session (a new one is created)") from None
        except PermissionError:
            raise MgtuiError(f"{path}: no permission to make the session folder",
                             "give a session folder where you may write") from None
        lock = _hold(path, create=True)
        try:
            if (path / MANIFEST).exists() or os.fstat(lock.journal_fd).st_size > 0:
                _read_manifest(path)                      # names a journal whose manifest is missing
                raise MgtuiError(f"{path}: a session already exists here",
                                 "resume it, or choose another session directory")
            full = replace(manifest, name=path.name, created=now_iso())
            write_atomic(path / MANIFEST, tomli_w.dumps(full.to_dict()).encode())
        except BaseException:
            if not (path / MANIFEST).exists() and os.fstat(lock.journal_fd).st_size == 0:
                (path / JOURNAL).unlink(missing_ok=True)      # no half-made session is left behind
            _release(lock)
            raise
        return cls(path, full, [], lock)

    @classmethod
    def open(cls, path: str | Path) -> "Session":
        """The session at `path`, to write (resume); refused while another process holds it."""
        path = Path(path)
        manifest = _read_manifest(path)
        lock = _hold(path, create=False)
        try:
            return cls(path, manifest, _read_journal(path / JOURNAL, repair=True), lock)
        except BaseException:
            _release(lock)
            raise

    @classmethod
    def read(cls, path: str | Path) -> "Session":
        """The session at `path` as it stands, to read only (a gathering may be writing it)."""
        path = Path(path)
        return cls(path, _read_manifest(path), _read_journal(path / JOURNAL, repair=False), None)

    def append(self, record: R) -> R:
        if self._fh is None:
            raise MgtuiError(f"{self.path}: opened to read only", "open it with Session.open to write")
        _check_held(self.path, self._lock)
        rec = replace(record, seq=len(self._records), at=now_iso())
        try:                     # only what reads back is written: a NaN from a device never enters the journal
            line = json.dumps(rec.to_json(), separators=(",", ":"), allow_nan=False)
            from_json(json.loads(line), f"{self.path / JOURNAL}: new record")
        except ValueError as exc:
            raise MgtuiError(f"{self.path}: a {rec.TYPE} record was not written: {exc}",
                             "a device gave a value that is not a finite number; the session is unchanged: check "
                             "the device and resume") from None
        self._fh.write(line + "\n")
        self._fh.flush()
        os.fsync(self._fh.fileno())
        self._records.append(rec)
        return rec

    def records(self, kind: type[R] | None = None, **match) -> list[R]:
        return [r for r in self._records
                if (kind is None or type(r) is kind) and all(getattr(r, k) == v for k, v in match.items())]

    def update_manifest(self, manifest: Manifest) -> None:
        """Rewrite the manifest atomically (the camera TCP measured before the gathering began)."""
        if self._fh is None:
            raise MgtuiError(f"{self.path}: opened to read only", "open it with Session.open to write")
        _check_held(self.path, self._lock)
        self.manifest = replace(manifest, name=self.manifest.name, created=self.manifest.created)
        write_atomic(self.path / MANIFEST, tomli_w.dumps(self.manifest.to_dict()).encode())

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()                        # the descriptor itself is the lock's, closed below
            self._fh = None
        if self._lock is not None:
            _release(self._lock)
            self._lock = None

    def __enter__(self) -> "Session":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _read_manifest(path: Path) -> Manifest:
    mpath = path / MANIFEST
    if not mpath.exists():
        if (path / JOURNAL).exists():
            raise MgtuiError(f"{path}: the journal is here but its {MANIFEST} is missing",
                             f"restore {MANIFEST} from a backup; a new gathering needs another directory")
        raise MgtuiError(f"{path}: no session here ({MANIFEST} missing)", "give the directory a gathering created")
    return Manifest.from_dict(mpath, load_toml(mpath))


class _Lock(NamedTuple):
    """A writer's hold on a session: `.lock` and the journal, each flocked."""

    lock_fd: int
    journal_fd: int


HELD_TEXT = ("held by a running mgtui process: pid {pid} on {host}, since {since}. It is released when that "
             "process ends; deleting this file does not release it.\n")
"""What `.lock` says while a process holds it."""


def _hold(path: Path, create: bool) -> _Lock:
    """Take the session's locks (held until `_release` or the process's end); refused, naming the
    holder, while another process has them. `create`: the journal may be made."""
    try:
        fd = os.open(path / LOCK, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC, 0o644)
    except OSError as exc:
        raise MgtuiError(f"{path}: cannot take the session's lock ({exc.strerror})",
                         "the session folder must be one you may write in to gather or resume; `mgtui report` "
                         "and `mgtui points` read it without writing") from None
    if not _try_lock(fd):
        holder = os.pread(fd, 300, 0).decode("utf-8", "replace").split(". It is released")[0].strip() \
            or "held by another process"
        os.close(fd)
        raise MgtuiError(f"{path}: the session is in use ({terminal(holder)})",
                         "close mgtui there (or let it finish), then try again; or use another session")
    flags = os.O_WRONLY | os.O_APPEND | os.O_NOFOLLOW | os.O_CLOEXEC | (os.O_CREAT if create else 0)
    try:
        journal_fd = os.open(path / JOURNAL, flags, 0o644)
    except OSError as exc:
        os.close(fd)
        raise MgtuiError(f"{path / JOURNAL}: cannot be opened to write ({exc.strerror})",
                         "the session folder must be one you may write in to gather or resume") from None
    if not _try_lock(journal_fd):
        os.close(fd)
        os.close(journal_fd)
        raise MgtuiError(f"{path}: another process is writing this session's journal (its {LOCK} was deleted "
                         "or replaced)", "stop the other mgtui on this session, then try again")
    os.ftruncate(fd, 0)
    os.pwrite(fd, HELD_TEXT.format(pid=os.getpid(), host=socket.gethostname(), since=now_iso()).encode(), 0)
    return _Lock(fd, journal_fd)


def _check_held(path: Path, lock: _Lock) -> None:
    """Stop, naming it, if `.lock` is no longer the file this process locked (deleted or replaced)."""
    mine = os.fstat(lock.lock_fd)
    try:
        now = os.stat(path / LOCK, follow_symlinks=False)
    except FileNotFoundError:
        now = None
    if now is None or (now.st_dev, now.st_ino) != (mine.st_dev, mine.st_ino):
        raise MgtuiError(f"{path}: its {LOCK} was deleted or replaced while this process held it",
                         "nothing more was written; stop any other mgtui on this session, then resume it (every "
                         "record written so far is kept)")


def _release(lock: _Lock) -> None:
    os.close(lock.journal_fd)                       # closing the descriptors drops the locks
    os.close(lock.lock_fd)


def _try_lock(fd: int) -> bool:
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    return True


def session_holding(path: str | Path) -> Path | None:
    """The session folder `path` is (it holds a manifest, a journal or a lock) or is in at any
    depth (a folder holding both a manifest and a journal), if any, as written and with every link
    resolved."""
    path = Path(path)
    real = Path(os.path.realpath(path))
    for candidate in dict.fromkeys((path, real)):
        if any(os.path.lexists(candidate / name) for name in (MANIFEST, JOURNAL, LOCK)):
            return candidate
    for folder in dict.fromkeys((*Path(os.path.abspath(path)).parents, *real.parents)):
        if all(os.path.lexists(folder / name) for name in (MANIFEST, JOURNAL)):
            return folder
    return None


def _read_journal(path: Path, repair: bool) -> list[Record]:
    """Parse the journal; a torn final line (the write a kill interrupted) is left out, and cut
    off the file when `repair` (the writer's opening)."""
    if not path.exists():
        raise FileFormatError(path, "(file)", "journal missing", "the session directory is incomplete")
    data = read_bytes(path)
    lines = data.split(b"\n")
    records: list[Record] = []
    good_bytes = 0
    for number, line in enumerate(lines, start=1):
        is_last = number == len(lines)
        if not line.strip():
            good_bytes += len(line) + (0 if is_last else 1)
            continue
        try:
            if is_last:
                raise ValueError("no newline: torn write")
            doc = parse_json(line.decode("utf-8"), path, f"line {number}")
            if not isinstance(doc, dict) or "type" not in doc:
                raise ValueError("not a record")
        except (ValueError, UnicodeDecodeError) as exc:      # FileFormatError is a ValueError too
            if is_last:  # no newline yet: an interrupted append, which was never reported
                if repair:
                    with open(path, "r+b") as fh:
                        fh.truncate(good_bytes)
                break
            reason = exc.problem if isinstance(exc, FileFormatError) else exc
            raise FileFormatError(path, f"line {number}", f"unreadable record ({reason})",
                                  "the journal was edited or damaged; restore it from a backup") from None
        rec = from_json(doc, f"{path}: line {number}")
        if rec.seq != len(records):
            raise FileFormatError(path, f"line {number}", f"seq {rec.seq} where {len(records)} was due: records are "
                                  "missing, repeated or interleaved (two processes wrote at once, or it was edited)",
                                  "restore the journal from a backup, or gather again into a new session")
        records.append(rec)
        good_bytes += len(line) + 1
    return records


def current_points(session: Journal, phase: str = TRAIN) -> list[Point]:
    """The points of `phase` that count, in the order they were gathered: a `discard` sets a
    point aside until its dot is gathered again. A second point for a dot still held is refused."""
    held: dict[tuple[int, int, int], Point] = {}
    for rec in session.records():
        if getattr(rec, "phase", None) != phase:
            continue
        if isinstance(rec, Discard):
            held.pop(rec.key, None)
        elif isinstance(rec, Point):
            other = held.setdefault(rec.key, rec)
            if other is not rec:
                raise FileFormatError(session.path / JOURNAL, f"seq {rec.seq}",
                                      f"dot {rec.dot} on plane {rec.plane} was already gathered (seq {other.seq})",
                                      "the journal was edited; restore it from a backup, or gather again into a new "
                                      "session")
    return sorted(held.values(), key=lambda p: p.seq)


def gathered_points(session: Journal, phase: str = TRAIN) -> GatheredPoints:
    """The session's gathered points as arrays, in gathering order."""
    pts = current_points(session, phase)
    if not pts:
        raise MgtuiError(f"{session.path}: no gathered points yet", "run or resume the gathering first")
    return GatheredPoints(
        desired_mm=np.array([p.desired_mm for p in pts], dtype=float),
        commanded_mm=np.array([p.commanded_mm for p in pts], dtype=float),
        joints_deg=np.array([p.joints_deg for p in pts], dtype=float),
        plane=np.array([p.plane for p in pts], dtype=int),
    )
