"""A session on disk: `manifest.toml` plus an append-only `journal.jsonl`.

Every record is one JSON line, flushed and fsynced before the call returns, so a
session killed at any instant loses at most the record being written — which was
never reported — and resumes from the last complete line. See docs/formats.md.

One process at a time writes a session: the writer holds an OS lock on its `.lock` file
(released when it closes the session or dies, kill -9 included). Readers take no lock and
never write: a torn last line is left for the writer to repair.
"""

from __future__ import annotations

import fcntl
import json
import os
import socket
from dataclasses import replace
from datetime import datetime, timezone
from pathlib import Path
from typing import Protocol, TypeVar

import numpy as np
import tomli_w

from mgtui.core.dataset import GatheredPoints
from mgtui.errors import FileFormatError, MgtuiError
from mgtui.storage.atomic import write_atomic
from mgtui.storage.documents import load_toml, parse_json
from mgtui.storage.manifest import Manifest
from mgtui.storage.records import TRAIN, Discard, Point, Record, from_json

MANIFEST = "manifest.toml"
JOURNAL = "journal.jsonl"
LOCK = ".lock"

R = TypeVar("R", bound=Record)


def now_iso() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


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

    def __init__(self, path: Path, manifest: Manifest, records: list[Record], lock: int | None) -> None:
        self.path = path
        self.manifest = manifest
        self._records = records
        self._lock = lock
        self._fh = open(path / JOURNAL, "a", encoding="utf-8") if lock is not None else None

    @property
    def name(self) -> str:
        return self.path.name

    @classmethod
    def create(cls, path: str | Path, manifest: Manifest) -> "Session":
        path = Path(path)
        try:
            path.mkdir(parents=True, exist_ok=True)
        except (FileExistsError, NotADirectoryError):
            raise MgtuiError(f"{path}: a file is in the way, not a session directory",
                             "give a directory for the session (a new one is created)") from None
        lock = _hold(path)
        if (path / MANIFEST).exists() or (path / JOURNAL).exists():
            _release(lock)
            _read_manifest(path)                      # names a journal whose manifest is missing
            raise MgtuiError(f"{path}: a session already exists here",
                             "resume it, or choose another session directory")
        full = replace(manifest, name=path.name, created=now_iso())
        write_atomic(path / MANIFEST, tomli_w.dumps(full.to_dict()).encode())
        (path / JOURNAL).touch()
        return cls(path, full, [], lock)

    @classmethod
    def open(cls, path: str | Path) -> "Session":
        """The session at `path`, to write (resume); refused while another process holds it."""
        path = Path(path)
        manifest = _read_manifest(path)
        lock = _hold(path)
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
        self.manifest = replace(manifest, name=self.manifest.name, created=self.manifest.created)
        write_atomic(self.path / MANIFEST, tomli_w.dumps(self.manifest.to_dict()).encode())

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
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


def _hold(path: Path) -> int:
    """Take the session's lock (held until `_release` or the process's end); refused, naming the
    holder, while another process has it."""
    fd = os.open(path / LOCK, os.O_RDWR | os.O_CREAT, 0o644)
    if not _try_lock(fd):
        holder = os.pread(fd, 200, 0).decode("utf-8", "replace").strip() or "another process"
        os.close(fd)
        raise MgtuiError(f"{path}: the session is in use by {holder}",
                         "close mgtui there (or let it finish), then try again; or use another session")
    os.ftruncate(fd, 0)
    os.pwrite(fd, f"mgtui (pid {os.getpid()} on {socket.gethostname()}, since {now_iso()})".encode(), 0)
    return fd


def _release(fd: int) -> None:
    os.close(fd)                                    # closing the descriptor drops the lock


def _try_lock(fd: int) -> bool:
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    return True


def _read_journal(path: Path, repair: bool) -> list[Record]:
    """Parse the journal; a torn final line (the write a kill interrupted) is left out, and cut
    off the file when `repair` (the writer's opening)."""
    if not path.exists():
        raise FileFormatError(path, "(file)", "journal missing", "the session directory is incomplete")
    data = path.read_bytes()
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
