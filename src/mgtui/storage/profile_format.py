"""Reading and checking profile files (`profiles/<name>.toml`). numpy and the stdlib only:
`mgtui.runtime` loads profiles through this module. The format is in docs/formats.md."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np

from mgtui.core.model_kinds import KINDS
from mgtui.core.numbers import WHOLE_MAX, is_finite_number, is_whole_number
from mgtui.errors import FileFormatError
from mgtui.storage.documents import load_toml

FORMAT = "mgtui-profile"
SCHEMA = 1


MAX_CORRECTION_BOUND_MM = 100.0
"""The largest correction bound a profile may record: an MG400 misses by millimetres, not decimetres."""


def checksum(doc: dict) -> str:
    """sha256 over the canonical JSON of everything except profile.checksum."""
    body = {k: v for k, v in doc.items()}
    body["profile"] = {k: v for k, v in doc.get("profile", {}).items() if k != "checksum"}
    blob = json.dumps(body, sort_keys=True, separators=(",", ":"), ensure_ascii=False)
    return "sha256:" + hashlib.sha256(blob.encode()).hexdigest()


def read_profile(path: str | Path) -> tuple[dict, object]:
    """Parse, verify and decode a profile; every problem names the file and the field."""
    path = Path(path)
    doc = load_toml(path)
    f = Fields(path, doc)
    fmt = f.get("profile.format", str)
    if fmt != FORMAT:
        raise FileFormatError(path, "profile.format", f"expected {FORMAT!r}, found {fmt!r}")
    schema = f.get("profile.schema", int)
    if schema > SCHEMA:
        raise FileFormatError(path, "profile.schema", f"written by a newer mgtui (schema {schema}); this mgtui "
                              f"reads schema {SCHEMA}", "update mgtui on this machine, or re-export the profile "
                              "with the version here")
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
    f.get("profile.name", str)
    f.get("profile.created", str)
    if f.has("profile.max_correction_mm") and f.positive("profile.max_correction_mm") > MAX_CORRECTION_BOUND_MM:
        raise FileFormatError(path, "profile.max_correction_mm", f"{f.number('profile.max_correction_mm'):g} mm is "
                              f"over {MAX_CORRECTION_BOUND_MM:g} mm, a bound that guards nothing",
                              "re-export the profile with `mgtui fit`; never edit a profile by hand")
    _check_meta(f)
    kind = f.get("model.kind", str)
    if kind not in KINDS:
        raise FileFormatError(path, "model.kind", f"unknown model kind {kind!r} (this mgtui knows {', '.join(KINDS)})")
    model = KINDS[kind].model.from_table(f, "model")
    if model.kind != method:
        raise FileFormatError(path, "model.kind", f"{model.kind!r} does not match profile.method {method!r}")
    f.refuse_unread("model")
    return doc, model


def _check_meta(f: "Fields") -> None:
    """Every table but the model: required fields typed, informative ones typed if present, no others."""
    f.keys("", {"profile", "gathered", "frames", "statistics", "selection", "model"})
    f.keys("profile", {"format", "schema", "name", "created", "method", "checksum", "max_correction_mm"})
    f.floats("gathered.tool_mm", 3)
    f.number("gathered.r_deg")
    f.whole("gathered.points", 1)
    f.keys("gathered.mapped_area", {"origin_mm", "angle_deg", "extent_mm", "z_range_mm"})
    f.floats("gathered.mapped_area.origin_mm", 3)
    f.number("gathered.mapped_area.angle_deg")
    f.floats("gathered.mapped_area.extent_mm", 2)
    f.floats("gathered.mapped_area.z_range_mm", 2)
    f.keys("gathered", {"tool_mm", "r_deg", "points", "mapped_area", "source", "robot", "date", "grid", "threshold_mm"})
    for key in ("source", "robot", "date"):
        if f.has(f"gathered.{key}"):
            f.get(f"gathered.{key}", str)
    if f.has("gathered.threshold_mm"):
        f.positive("gathered.threshold_mm")
    if f.has("gathered.grid"):
        f.keys("gathered.grid", {"cols", "rows", "pitch_mm", "planes_dz_mm"})
        f.whole("gathered.grid.cols", 2)
        f.whole("gathered.grid.rows", 2)
        f.positive("gathered.grid.pitch_mm")
        f.floats("gathered.grid.planes_dz_mm", len(f.get("gathered.grid.planes_dz_mm", list)))
    f.keys("frames", {"train"})
    f.keys("frames.train", {"origin_mm", "x_point_mm", "angle_deg"})
    f.floats("frames.train.origin_mm", 3)
    f.floats("frames.train.x_point_mm", 3)
    f.number("frames.train.angle_deg")
    f.keys("statistics", {"position_error", "repeatability", "largest_correction_mm", "fit"})
    _error_table(f, "statistics.position_error")
    if f.has("statistics.repeatability"):
        _error_table(f, "statistics.repeatability")
    f.positive("statistics.largest_correction_mm", zero_ok=True)
    if f.has("statistics.fit"):
        _numbers_only(f, "statistics.fit", f.get("statistics.fit", dict))
    if f.has("selection"):
        f.keys("selection", {"chosen", "by", "held_out_mean_mm", "report", "certainty"})
        for key in ("chosen", "by", "report"):
            f.get(f"selection.{key}", str)
        if f.has("selection.certainty"):
            f.get("selection.certainty", str)
        _numbers_only(f, "selection.held_out_mean_mm", f.get("selection.held_out_mean_mm", dict))


def _error_table(f: "Fields", key: str) -> None:
    """A thesis table: n, and mean/std/max of total, x, y, z."""
    axes = ("total", "x", "y", "z")
    f.keys(key, {"n", *axes})
    f.whole(f"{key}.n", 1)
    for axis in axes:
        f.keys(f"{key}.{axis}", {"mean", "std", "max"})
        for stat in ("mean", "std", "max"):
            f.number(f"{key}.{axis}.{stat}")


def _numbers_only(f: "Fields", key: str, table: dict) -> None:
    """A table of figures (a fit's notes, scores by method): finite numbers, or tables of them,
    whatever their names."""
    for name, value in table.items():
        if isinstance(value, dict):
            _numbers_only(f, f"{key}.{name}", value)
        elif not is_finite_number(value):
            raise FileFormatError(f.path, f"{key}.{name}", f"expected a finite number, found {value!r}")


class Fields:
    """Typed access to a profile's dotted keys, raising FileFormatError with the key's name
    (what every model's `from_table` reads through)."""

    def __init__(self, path: Path, doc: dict) -> None:
        self.path = path
        self.doc = doc
        self.read: set[str] = set()
        """Every key asked for, so what no reader asked for can be refused (`refuse_unread`)."""

    def has(self, key: str) -> bool:
        try:
            self.get(key, object)
        except FileFormatError:
            return False
        return True

    def get(self, key: str, kind: type):
        self.read.add(key)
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
            raise FileFormatError(self.path, key, f"expected {wanted}, found {type(node).__name__} {node!r:.40}")
        if kind is int and not is_whole_number(node):
            raise FileFormatError(self.path, key, f"expected a whole number within ±{WHOLE_MAX}, found {node!r:.40}")
        return node

    def keys(self, key: str, known: set[str]) -> None:
        """The table at `key` ("" for the document) holds no key outside `known`."""
        table = self.get(key, dict) if key else self.doc
        unknown = sorted(set(table) - known)
        if unknown:
            where = f"{key}.{unknown[0]}" if key else unknown[0]
            raise FileFormatError(self.path, where, f"unknown key (this mgtui knows {', '.join(sorted(known))})",
                                  "a profile from another program or a newer mgtui? re-export it with this one")

    def refuse_unread(self, key: str) -> None:
        """Every field under `key` was read by the model's reader: anything else is unknown."""
        stack: list[tuple[str, object]] = [(key, self.get(key, dict))]
        while stack:
            name, node = stack.pop()
            if isinstance(node, dict):
                stack.extend((f"{name}.{k}", v) for k, v in node.items())
            elif isinstance(node, list) and node and all(isinstance(v, dict) for v in node):
                stack.extend((f"{name}[{n}]", v) for n, v in enumerate(node))
            elif name not in self.read:
                raise FileFormatError(self.path, name, "unknown key: this model has no such field",
                                      "a profile from another program or a newer mgtui? re-export it with this one")

    def whole(self, key: str, least: int) -> int:
        node = self.get(key, int)
        if node < least:
            raise FileFormatError(self.path, key, f"expected a whole number ≥ {least}, found {node}")
        return node

    def positive(self, key: str, zero_ok: bool = False) -> float:
        v = self.number(key)
        if v < 0 or (v == 0 and not zero_ok):
            raise FileFormatError(self.path, key, f"must be {'≥ 0' if zero_ok else 'positive'}, found {v!r}")
        return v

    def number(self, key: str) -> float:
        node = self.get(key, (int, float))  # type: ignore[arg-type]
        if not is_finite_number(node):
            raise FileFormatError(self.path, key, f"expected a finite number, found {node!r}")
        return float(node)

    def floats(self, key: str, n: int) -> list[float]:
        node = self.get(key, list)
        if len(node) != n or not all(is_finite_number(v) for v in node):
            raise FileFormatError(self.path, key, f"expected {n} finite numbers, found {node!r}")
        return [float(v) for v in node]

    def matrix(self, key: str, rows: int, cols: int) -> np.ndarray:
        node = self.get(key, list)
        if len(node) != rows:
            raise FileFormatError(self.path, key, f"expected {rows} rows, found {len(node)}")
        for k, row in enumerate(node):
            if not isinstance(row, list) or len(row) != cols or not all(is_finite_number(v) for v in row):
                raise FileFormatError(self.path, f"{key}[{k}]", f"expected {cols} finite numbers, found {row!r}")
        return np.array(node, dtype=float)


