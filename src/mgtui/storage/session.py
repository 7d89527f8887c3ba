"""A gathering session on disk: `manifest.toml` plus an append-only `journal.jsonl`.

Every record is one JSON line, flushed and fsynced before the call returns, so a
session killed at any instant loses at most the record being written — which was
never reported — and resumes from the last complete line. See docs/formats.md.
"""

from __future__ import annotations

import json
import os
import tomllib
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import tomli_w

from mgtui.core.dataset import GatheredPoints
from mgtui.errors import FileFormatError, MgtuiError

FORMAT = "mgtui-session"
VERSION = 1
MANIFEST = "manifest.toml"
JOURNAL = "journal.jsonl"


def now_iso() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


class Session:
    """Open with `Session.create` (new) or `Session.open` (existing, repairs a torn tail)."""

    def __init__(self, path: Path, manifest: dict, records: list[dict]) -> None:
        self.path = path
        self.manifest = manifest
        self._records = records
        self._fh = open(path / JOURNAL, "a", encoding="utf-8")

    @property
    def name(self) -> str:
        return self.path.name

    @classmethod
    def create(cls, path: str | Path, manifest: dict) -> "Session":
        path = Path(path)
        if (path / MANIFEST).exists():
            raise MgtuiError(f"{path}: a session already exists here",
                             "resume it, or choose another session directory")
        path.mkdir(parents=True, exist_ok=True)
        full = {"format": FORMAT, "version": VERSION, "name": path.name, "created": now_iso(), **manifest}
        _write_atomic(path / MANIFEST, tomli_w.dumps(full).encode())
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
            manifest = tomllib.loads(mpath.read_text(encoding="utf-8"))
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
            raise FileFormatError(mpath, "(file)", f"not valid TOML: {exc}") from None
        if manifest.get("format") != FORMAT:
            raise FileFormatError(mpath, "format", f"expected {FORMAT!r}, found {manifest.get('format')!r}")
        if manifest.get("version") != VERSION:
            raise FileFormatError(mpath, "version", f"this mgtui reads version {VERSION}, "
                                  f"found {manifest.get('version')!r}", "use the mgtui that wrote it")
        return cls(path, manifest, _read_journal(path / JOURNAL))

    def append(self, record: dict) -> dict:
        """Write one record durably, then return it with its sequence number."""
        rec = {"seq": len(self._records), "at": now_iso(), **record}
        self._fh.write(json.dumps(rec, separators=(",", ":")) + "\n")
        self._fh.flush()
        os.fsync(self._fh.fileno())
        self._records.append(rec)
        return rec

    def records(self, kind: str | None = None, **match) -> list[dict]:
        """Records of one kind (all if None) whose fields equal `match`."""
        return [r for r in self._records
                if (kind is None or r.get("type") == kind) and all(r.get(k) == v for k, v in match.items())]

    def update_manifest(self, **fields) -> None:
        self.manifest.update(fields)
        _write_atomic(self.path / MANIFEST, tomli_w.dumps(self.manifest).encode())

    def close(self) -> None:
        self._fh.close()

    def __enter__(self) -> "Session":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _read_journal(path: Path) -> list[dict]:
    """Parse the journal; drop a torn final line (the write the kill interrupted)."""
    if not path.exists():
        raise FileFormatError(path, "(file)", "journal missing", "the session directory is incomplete")
    data = path.read_bytes()
    lines = data.split(b"\n")
    records: list[dict] = []
    good_bytes = 0
    for number, line in enumerate(lines, start=1):
        is_last = number == len(lines)
        if not line.strip():
            good_bytes += len(line) + (0 if is_last else 1)
            continue
        try:
            if is_last:
                raise ValueError("no newline: torn write")
            rec = json.loads(line)
            if not isinstance(rec, dict) or "type" not in rec:
                raise ValueError("not a record")
        except (ValueError, UnicodeDecodeError) as exc:
            if is_last:  # no newline yet: an interrupted append, which was never reported
                with open(path, "r+b") as fh:
                    fh.truncate(good_bytes)
                break
            raise FileFormatError(path, f"line {number}", f"unreadable record ({exc})",
                                  "the journal was edited or damaged; restore it from a backup") from None
        records.append(rec)
        good_bytes += len(line) + 1
    return records


def _write_atomic(path: Path, data: bytes) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    with open(tmp, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def gathered_points(session: Session, phase: str = "train") -> GatheredPoints:
    """The session's gathered points as arrays, in gathering order."""
    pts = session.records("point", phase=phase)
    if not pts:
        raise MgtuiError(f"{session.path}: no gathered points yet", "run or resume the gathering first")
    return GatheredPoints(
        desired_mm=np.array([p["desired_mm"] for p in pts], dtype=float),
        commanded_mm=np.array([p["commanded_mm"] for p in pts], dtype=float),
        joints_deg=np.array([p["joints_deg"] for p in pts], dtype=float),
        plane=np.array([p["plane"] for p in pts], dtype=int),
    )
