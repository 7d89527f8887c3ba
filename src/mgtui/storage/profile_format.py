"""Reading and checking profile files (`profiles/<name>.toml`). numpy and the stdlib only:
`mgtui.runtime` loads profiles through this module. The format is in docs/formats.md."""

from __future__ import annotations

import hashlib
import json
import math
import tomllib
from pathlib import Path

import numpy as np

from mgtui.core.model_kinds import KINDS
from mgtui.errors import FileFormatError

FORMAT = "mgtui-profile"
SCHEMA = 1


def checksum(doc: dict) -> str:
    """sha256 over the canonical JSON of everything except profile.checksum."""
    body = {k: v for k, v in doc.items()}
    body["profile"] = {k: v for k, v in doc.get("profile", {}).items() if k != "checksum"}
    blob = json.dumps(body, sort_keys=True, separators=(",", ":"), ensure_ascii=False)
    return "sha256:" + hashlib.sha256(blob.encode()).hexdigest()


def read_profile(path: str | Path) -> tuple[dict, object]:
    """Parse, verify and decode a profile; every problem names the file and the field."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise FileFormatError(path, "(file)", f"cannot be read: {exc.strerror}", "check the path") from None
    try:
        doc = tomllib.loads(raw.decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise FileFormatError(path, "(file)", f"not valid TOML: {exc}") from None
    f = Fields(path, doc)
    if f.get("profile.format", str) != FORMAT:
        raise FileFormatError(path, "profile.format", f"expected {FORMAT!r}, found {doc['profile']['format']!r}")
    schema = f.get("profile.schema", int)
    if schema != SCHEMA:
        raise FileFormatError(path, "profile.schema", f"this mgtui reads schema {SCHEMA}, found {schema}",
                              "use the mgtui version that wrote the profile, or re-export it")
    stored = f.get("profile.checksum", str)
    if stored != checksum(doc):
        raise FileFormatError(path, "profile.checksum", "does not match the content: the file was edited or damaged",
                              "re-export the profile with `mgtui fit`; never edit a profile by hand")
    method = f.get("profile.method", str)
    if method not in KINDS:
        raise FileFormatError(path, "profile.method", f"unknown method {method!r} (this mgtui knows {', '.join(KINDS)})")
    f.floats("frames.train.origin_mm", 3)
    f.number("frames.train.angle_deg")
    f.floats("gathered.tool_mm", 3)
    f.number("gathered.r_deg")
    kind = f.get("model.kind", str)
    if kind not in KINDS:
        raise FileFormatError(path, "model.kind", f"unknown model kind {kind!r} (this mgtui knows {', '.join(KINDS)})")
    model = KINDS[kind].model.from_table(f, "model")
    if model.kind != method:
        raise FileFormatError(path, "model.kind", f"{model.kind!r} does not match profile.method {method!r}")
    return doc, model


class Fields:
    """Typed access to a profile's dotted keys, raising FileFormatError with the key's name
    (what every model's `from_table` reads through)."""

    def __init__(self, path: Path, doc: dict) -> None:
        self.path = path
        self.doc = doc

    def get(self, key: str, kind: type):
        node = self.doc
        for part in key.split("."):
            name, _, index = part.partition("[")
            if not isinstance(node, dict) or name not in node:
                raise FileFormatError(self.path, key, "missing")
            node = node[name]
            if index:
                k = int(index.rstrip("]"))
                if not isinstance(node, list) or k >= len(node):
                    raise FileFormatError(self.path, key, "missing")
                node = node[k]
        if kind is int and isinstance(node, bool) or not isinstance(node, kind):
            wanted = "number" if isinstance(kind, tuple) else kind.__name__
            raise FileFormatError(self.path, key, f"expected {wanted}, found {type(node).__name__} {node!r}")
        return node

    def number(self, key: str) -> float:
        node = self.get(key, (int, float))  # type: ignore[arg-type]
        if isinstance(node, bool) or not math.isfinite(node):
            raise FileFormatError(self.path, key, f"expected a finite number, found {node!r}")
        return float(node)

    def floats(self, key: str, n: int) -> list[float]:
        node = self.get(key, list)
        if len(node) != n or not all(_finite(v) for v in node):
            raise FileFormatError(self.path, key, f"expected {n} finite numbers, found {node!r}")
        return [float(v) for v in node]

    def matrix(self, key: str, rows: int, cols: int) -> np.ndarray:
        node = self.get(key, list)
        if len(node) != rows:
            raise FileFormatError(self.path, key, f"expected {rows} rows, found {len(node)}")
        for k, row in enumerate(node):
            if not isinstance(row, list) or len(row) != cols or not all(_finite(v) for v in row):
                raise FileFormatError(self.path, f"{key}[{k}]", f"expected {cols} finite numbers, found {row!r}")
        return np.array(node, dtype=float)


def _finite(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
