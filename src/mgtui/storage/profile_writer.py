"""Writing profile files with tomli-w (the reader, numpy-only, is profile_format)."""

from __future__ import annotations

from pathlib import Path

import tomli_w

from mgtui.storage.atomic import write_atomic
from mgtui.storage.profile_format import FORMAT, SCHEMA, checksum, read_profile
from mgtui.storage.session import now_iso


def write_profile(path: str | Path, name: str, method: str, model, gathered: dict, frames: dict, statistics: dict,
                  max_correction_mm: float, selection: dict | None = None,
                  replace: bool = False) -> tuple[dict, object]:
    """Assemble, checksum and write a profile (whole, and only once it reads back; over an existing
    one only with `replace`); the document and model as read back."""
    doc = {
        "profile": {"format": FORMAT, "schema": SCHEMA, "name": name, "created": now_iso(), "method": method,
                    "max_correction_mm": max_correction_mm},
        "gathered": gathered,
        "frames": frames,
        "statistics": statistics,
        "model": model.to_table(),
    }
    if selection:
        doc["selection"] = selection
    doc["profile"]["checksum"] = checksum(doc)
    read_back: list[tuple[dict, object]] = []
    write_atomic(path, tomli_w.dumps(doc).encode("utf-8"),          # the old profile stays unless this one reads
                 lambda tmp: read_back.append(read_profile(tmp)), replace)
    return read_back[0]
