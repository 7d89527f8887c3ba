"""Writing profile files with tomli-w (the reader, numpy-only, is profile_format)."""

from __future__ import annotations

import os
from pathlib import Path

import tomli_w

from mgtui.storage.profile_format import FORMAT, SCHEMA, checksum
from mgtui.storage.session import now_iso


def write_profile(path: str | Path, name: str, method: str, model, gathered: dict,
                  frames: dict, statistics: dict, selection: dict | None = None) -> dict:
    """Assemble, checksum and atomically write a profile; returns the document written."""
    doc = {
        "profile": {"format": FORMAT, "schema": SCHEMA, "name": name, "created": now_iso(), "method": method},
        "gathered": gathered,
        "frames": frames,
        "statistics": statistics,
        "model": model.to_table(),
    }
    if selection:
        doc["selection"] = selection
    doc["profile"]["checksum"] = checksum(doc)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    with open(tmp, "wb") as fh:
        tomli_w.dump(doc, fh)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)
    return doc
