"""A session on disk: `manifest.toml` plus an append-only `journal.jsonl`.

Every record is one JSON line, flushed and fsynced before the call returns, so a
session killed at any instant loses at most the record being written — which was
never reported — and resumes from the last complete line. See docs/formats.md.
"""

from __future__ import annotations

import json
import os
import tomllib
from dataclasses import replace
from datetime import datetime, timezone
from pathlib import Path
from typing import Protocol, TypeVar

import numpy as np
import tomli_w

from mgtui.core.dataset import GatheredPoints
from mgtui.errors import FileFormatError, MgtuiError
from mgtui.storage.manifest import Manifest
from mgtui.storage.records import TRAIN, Point, Record, from_json

MANIFEST = "manifest.toml"
JOURNAL = "journal.jsonl"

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
    """Open with `Session.create` (new) or `Session.open` (existing, repairs a torn tail)."""

    def __init__(self, path: Path, manifest: Manifest, records: list[Record]) -> None:
        self.path = path
        self.manifest = manifest
        self._records = records
        self._fh = open(path / JOURNAL, "a", encoding="utf-8")

    @property
    def name(self) -> str:
        return self.path.name

    @classmethod
    def create(cls, path: str | Path, manifest: Manifest) -> "Session":
        path = Path(path)
        if (path / MANIFEST).exists():
            raise MgtuiError(f"{path}: a session already exists here",
                             "resume it, or choose another session directory")
        try:
            path.mkdir(parents=True, exist_ok=True)
        except (FileExistsError, NotADirectoryError):
            raise MgtuiError(f"{path}: a file is in the way, not a session directory",
                             "give a directory for the session (a new one is created)") from None
        full = replace(manifest, name=path.name, created=now_iso())
        _write_atomic(path / MANIFEST, tomli_w.dumps(full.to_dict()).encode())
        (path / JOURNAL).touch()
        return cls(path, full, [])

    @classmethod
    def open(cls, path: str | Path) -> "Session":
        path = Path(path)
        mpath = path / MANIFEST
        if not mpath.exists():
            raise MgtuiError(f"{path}: no session here ({MANIFEST} missing)",
                             "give the directory a gathering created")
        try:
            doc = tomllib.loads(mpath.read_text(encoding="utf-8"))
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
            raise FileFormatError(mpath, "(file)", f"not valid TOML: {exc}") from None
        return cls(path, Manifest.from_dict(mpath, doc), _read_journal(path / JOURNAL))

    def append(self, record: R) -> R:
        rec = replace(record, seq=len(self._records), at=now_iso())
        self._fh.write(json.dumps(rec.to_json(), separators=(",", ":")) + "\n")
        self._fh.flush()
        os.fsync(self._fh.fileno())
        self._records.append(rec)
        return rec

    def records(self, kind: type[R] | None = None, **match) -> list[R]:
        return [r for r in self._records
                if (kind is None or type(r) is kind) and all(getattr(r, k) == v for k, v in match.items())]

    def update_manifest(self, manifest: Manifest) -> None:
        """Rewrite the manifest atomically (the camera TCP measured before the gathering began)."""
        self.manifest = replace(manifest, name=self.manifest.name, created=self.manifest.created)
        _write_atomic(self.path / MANIFEST, tomli_w.dumps(self.manifest.to_dict()).encode())

    def close(self) -> None:
        self._fh.close()

    def __enter__(self) -> "Session":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _read_journal(path: Path) -> list[Record]:
    """Parse the journal; drop a torn final line (the write the kill interrupted)."""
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
            doc = json.loads(line)
            if not isinstance(doc, dict) or "type" not in doc:
                raise ValueError("not a record")
        except (ValueError, UnicodeDecodeError) as exc:
            if is_last:  # no newline yet: an interrupted append, which was never reported
                with open(path, "r+b") as fh:
                    fh.truncate(good_bytes)
                break
            raise FileFormatError(path, f"line {number}", f"unreadable record ({exc})",
                                  "the journal was edited or damaged; restore it from a backup") from None
        records.append(from_json(doc, f"{path}: line {number}"))
        good_bytes += len(line) + 1
    return records


def _write_atomic(path: Path, data: bytes) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    with open(tmp, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def gathered_points(session: Journal, phase: str = TRAIN) -> GatheredPoints:
    """The session's gathered points as arrays, in gathering order."""
    pts = session.records(Point, phase=phase)
    if not pts:
        raise MgtuiError(f"{session.path}: no gathered points yet", "run or resume the gathering first")
    return GatheredPoints(
        desired_mm=np.array([p.desired_mm for p in pts], dtype=float),
        commanded_mm=np.array([p.commanded_mm for p in pts], dtype=float),
        joints_deg=np.array([p.joints_deg for p in pts], dtype=float),
        plane=np.array([p.plane for p in pts], dtype=int),
    )
