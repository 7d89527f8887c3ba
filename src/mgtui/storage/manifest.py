"""A session's `manifest.toml` as typed values, read in one place (docs/formats.md).

`[robot]` says which arm the session belongs to, `[gather]` how its grid is gathered, and a
comparator session has `[comparator]` and `[plate]` instead. Every missing or malformed key
is a `FileFormatError` naming the file and the key.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from mgtui.core.camera import NOMINAL_CAMERA_TOOL
from mgtui.core.kinematics import Tool
from mgtui.core.numbers import is_finite_number, is_whole_number
from mgtui.core.plate import PlateSpec
from mgtui.errors import FileFormatError, MgtuiError

FORMAT = "mgtui-session"
VERSION = 1


@dataclass(frozen=True)
class CentringSettings:
    """Thesis §4.3.4: re-centre until the measured displacement is under the threshold."""

    threshold_mm: float = 0.02
    max_moves: int = 6
    max_step_mm: float = 5.0
    """A larger measured displacement means the wrong dot, a moved board, or a bad frame."""
    approach_mm: float = 0.3
    """Every landing comes from this far along (−x, −y, +z), so each joint takes up its
    backlash the same way every time (ISO 9283's unidirectional approach); 0 disables."""


MAX_DOTS, MAX_PLANES = 100_000, 100
"""The most dots (all planes) and planes a gathering may plan: far beyond any board, and bounded
before anything is laid out for them."""


@dataclass(frozen=True)
class GatherSettings:
    """What a gathering needs to know; `[gather]` in the manifest."""

    cols: int = 26
    rows: int = 11
    pitch_mm: float = 15.0
    threshold_mm: float = 0.02
    max_moves: int = 6
    max_step_mm: float = 5.0
    approach_mm: float = 0.3
    tool: Tool = NOMINAL_CAMERA_TOOL
    """The camera TCP in the flange frame (stored as `tool_x_mm`, `tool_y_mm`, `tool_z_mm`)."""
    frame_approaches: int = 8
    plane_z_mm: float = -20.0
    """Height the frame is taught at (the simulated technician jogs there)."""
    r_deg: float = 0.0
    """Tool orientation kept over the whole board (thesis: constant)."""
    planes_dz_mm: tuple[float, ...] = (0.0,)
    """Heights above the taught plane to gather the grid at (thesis §5.12 used several)."""
    camera_binning: int = 0
    """Simulator: 0 measures with the direct probe; n ≥ 1 renders images with n × n binning
    and measures them with the detector (1: the full 2592 × 1944 sensor)."""
    every: tuple[int, int] = (1, 1)
    """The dots planned: every k-th column and row from dot (0, 0) ((1, 1): the whole board)."""

    def __post_init__(self) -> None:
        if not self.planes_dz_mm or any(b <= a for a, b in zip(self.planes_dz_mm, self.planes_dz_mm[1:])):
            raise MgtuiError(f"planes {list(self.planes_dz_mm)}: list them from the lowest up, each once",
                             "e.g. --planes -10,0,10")
        for name in ("cols", "rows", "max_moves", "frame_approaches"):
            if getattr(self, name) < 1:
                raise MgtuiError(f"{name} = {getattr(self, name)}: must be 1 or more", "give a positive count")
        if len(self.every) != 2 or not all(1 <= k <= n for k, n in zip(self.every, (self.cols, self.rows))):
            steps = " × ".join(str(k) for k in self.every) if len(set(self.every)) > 1 else str(self.every[0])
            raise MgtuiError(f"every {steps}: each step must be 1 to the board's columns and rows "
                             f"({self.cols} × {self.rows})", "give a smaller step (1: every dot)")
        if self.total_points > MAX_DOTS or len(self.planes_dz_mm) > MAX_PLANES:
            raise MgtuiError(f"{self.cols} × {self.rows} dots on {len(self.planes_dz_mm)} plane(s): over {MAX_DOTS} "
                             f"dots or {MAX_PLANES} planes", "give the board's real size (a typo, or a forged file)")
        for name in ("pitch_mm", "threshold_mm", "max_step_mm"):
            if not getattr(self, name) > 0:
                raise MgtuiError(f"{name} = {getattr(self, name)}: must be above 0", "give a positive length")

    @property
    def centring(self) -> CentringSettings:
        return CentringSettings(self.threshold_mm, self.max_moves, self.max_step_mm, self.approach_mm)

    @property
    def frame_dots(self) -> tuple[tuple[int, int], tuple[int, int]]:
        """The dots the board frame is taught on: (0, 0) and the last dot of row 0."""
        return ((0, 0), (self.cols - 1, 0))

    @property
    def planned_cols(self) -> range:
        return range(0, self.cols, self.every[0])

    @property
    def planned_rows(self) -> range:
        return range(0, self.rows, self.every[1])

    def planned(self, dot) -> bool:
        """Whether the gathering takes `dot` (col, row)."""
        return dot[0] % self.every[0] == 0 and dot[1] % self.every[1] == 0 and 0 <= dot[0] < self.cols \
            and 0 <= dot[1] < self.rows

    @property
    def total_points(self) -> int:
        return len(self.planned_cols) * len(self.planned_rows) * len(self.planes_dz_mm)

    def to_table(self) -> dict:
        t = self.tool
        return {"cols": self.cols, "rows": self.rows, "pitch_mm": self.pitch_mm, "threshold_mm": self.threshold_mm,
                "max_moves": self.max_moves, "max_step_mm": self.max_step_mm, "approach_mm": self.approach_mm,
                "tool_x_mm": t.x_mm, "tool_y_mm": t.y_mm, "tool_z_mm": t.z_mm,
                "frame_approaches": self.frame_approaches, "plane_z_mm": self.plane_z_mm, "r_deg": self.r_deg,
                "planes_dz_mm": list(self.planes_dz_mm), "camera_binning": self.camera_binning,
                "every": list(self.every)}

    @classmethod
    def from_table(cls, t: "_Table") -> "GatherSettings":
        planes = t.numbers("planes_dz_mm")
        if not planes or any(b <= a for a, b in zip(planes, planes[1:])):
            raise t.bad("planes_dz_mm", f"expected distinct heights in mm from the lowest up, found {list(planes)!r}")
        return cls(cols=t.integer("cols"), rows=t.integer("rows"), pitch_mm=t.number("pitch_mm"),
                   threshold_mm=t.number("threshold_mm"), max_moves=t.integer("max_moves"),
                   max_step_mm=t.number("max_step_mm"), approach_mm=t.number("approach_mm"),
                   tool=Tool(t.number("tool_x_mm"), t.number("tool_y_mm"), t.number("tool_z_mm")),
                   frame_approaches=t.integer("frame_approaches"), plane_z_mm=t.number("plane_z_mm"),
                   r_deg=t.number("r_deg"), planes_dz_mm=planes, camera_binning=t.integer("camera_binning"),
                   every=t.whole_pair("every", default=(1, 1)))


@dataclass(frozen=True)
class ComparatorSettings:
    """How the comparator test presses the plate; `[comparator]` in the manifest."""

    side_tool: Tool = Tool(35.0, 0.0, -95.0)
    """Plunger tip (mm, flange frame) with the gauge horizontal, plunger along flange +x."""
    top_tool: Tool = Tool(30.0, 0.0, -90.0)
    """Plunger tip with the gauge raised by 90°, plunger pointing down."""
    preload_mm: dict = field(default_factory=lambda: {"x": 2.0, "y": 2.0, "z": 6.0})
    """Planned compression per axis: an error of either sign up to it keeps the plunger in
    contact and on scale (the thesis's z error went off scale: raise z's)."""
    standoff_mm: float = 3.0
    """Distance before the face where the straight approach starts."""
    clearance_mm: float = 10.0
    """Height above the bosses for moves between spots."""

    @property
    def tools(self) -> dict[str, Tool]:
        return {"side": self.side_tool, "top": self.top_tool}

    def to_table(self) -> dict:
        return {"side_tool": list(_xyz(self.side_tool)), "top_tool": list(_xyz(self.top_tool)),
                "preload_mm": dict(self.preload_mm), "standoff_mm": self.standoff_mm,
                "clearance_mm": self.clearance_mm}

    @classmethod
    def from_table(cls, t: "_Table") -> "ComparatorSettings":
        preload = t.sub("preload_mm")
        return cls(Tool(*t.numbers("side_tool", 3)), Tool(*t.numbers("top_tool", 3)),
                   {axis: preload.number(axis) for axis in "xyz"}, t.number("standoff_mm"), t.number("clearance_mm"))


def _xyz(tool: Tool) -> tuple[float, float, float]:
    return (tool.x_mm, tool.y_mm, tool.z_mm)


def plate_table(plate: PlateSpec) -> dict:
    return {"cols": plate.cols, "rows": plate.rows, "pitch_mm": plate.pitch_mm, "side_mm": plate.side_mm,
            "boss_height_mm": plate.boss_height_mm, "origin_mm": list(plate.origin_mm), "angle_deg": plate.angle_deg}


def plate_from(t: "_Table") -> PlateSpec:
    return PlateSpec(t.integer("cols"), t.integer("rows"), t.number("pitch_mm"), t.number("side_mm"),
                     t.number("boss_height_mm"), t.numbers("origin_mm", 3), t.number("angle_deg"))


@dataclass(frozen=True)
class RobotIdentity:
    """Which arm a session was made on; a session is only ever resumed on the same one."""

    kind: str
    """`sim` or `mg400`."""
    name: str
    seed: int | None = None
    """The simulated robot."""
    host: str | None = None
    """The MG400's address."""

    def to_table(self) -> dict:
        return {"kind": self.kind, "name": self.name, **({"seed": self.seed} if self.seed is not None else {}),
                **({"host": self.host} if self.host is not None else {})}

    @classmethod
    def from_table(cls, t: "_Table") -> "RobotIdentity":
        kind = t.text("kind")
        if kind == "sim":
            return cls(kind, t.text("name"), seed=t.integer("seed"))
        if kind == "mg400":
            return cls(kind, t.text("name"), host=t.text("host"))
        raise t.bad("kind", f"expected 'sim' or 'mg400', found {kind!r}")


@dataclass(frozen=True)
class Manifest:
    robot: RobotIdentity
    gather: GatherSettings | None = None
    comparator: ComparatorSettings | None = None
    plate: PlateSpec | None = None
    name: str = ""
    created: str = ""
    """ISO 8601 UTC time the session was made."""

    def to_dict(self) -> dict:
        doc = {"format": FORMAT, "version": VERSION, "name": self.name, "created": self.created,
               "robot": self.robot.to_table()}
        if self.gather is not None:
            doc["gather"] = self.gather.to_table()
        if self.comparator is not None:
            doc["comparator"] = self.comparator.to_table()
        if self.plate is not None:
            doc["plate"] = plate_table(self.plate)
        return doc

    @classmethod
    def from_dict(cls, path: Path, doc: dict) -> "Manifest":
        t = _Table(path, "", doc)
        if doc.get("format") != FORMAT:
            raise t.bad("format", f"expected {FORMAT!r}, found {doc.get('format')!r}")
        if doc.get("version") != VERSION:
            raise FileFormatError(path, "version", f"this mgtui reads version {VERSION}, found {doc.get('version')!r}",
                                  "use the mgtui that wrote it")
        known = {"format", "version", "name", "created", "robot", "gather", "comparator", "plate"}
        unknown = sorted(set(doc) - known)
        if unknown:
            raise t.bad(unknown[0], f"unknown key; known: {', '.join(sorted(known))}")
        if ("comparator" in doc) != ("plate" in doc):
            raise t.bad("comparator" if "plate" in doc else "plate", "a comparator session needs both "
                        "[comparator] and [plate]")
        parts = {}
        for key, read in (("gather", GatherSettings.from_table), ("comparator", ComparatorSettings.from_table),
                          ("plate", plate_from)):
            try:
                parts[key] = read(t.sub(key)) if key in doc else None
            except FileFormatError:
                raise
            except MgtuiError as exc:                   # a value out of bounds: named with the file and table
                raise t.bad(key, exc.what) from None
        return cls(RobotIdentity.from_table(t.sub("robot")), parts["gather"], parts["comparator"], parts["plate"],
                   t.text("name"), t.text("created"))

    def needs_gather(self) -> GatherSettings:
        """The gathering settings, or an error saying this session has none."""
        if self.gather is None:
            raise MgtuiError(f"session {self.name} is a comparator test, not a gathering",
                             "give a session made by `mgtui gather` (or choose a new session directory)")
        return self.gather


class _Table:
    """Typed access to one manifest table, every problem naming the file and the key."""

    def __init__(self, path: Path, prefix: str, doc) -> None:
        self.path, self.prefix = path, prefix
        if not isinstance(doc, dict):
            raise FileFormatError(path, prefix.rstrip("."), "missing table")
        self.doc = doc

    def bad(self, key: str, problem: str) -> FileFormatError:
        return FileFormatError(self.path, self.prefix + key, problem)

    def _get(self, key: str):
        if key not in self.doc:
            raise self.bad(key, "missing")
        return self.doc[key]

    def sub(self, key: str) -> "_Table":
        v = self._get(key)
        if not isinstance(v, dict):
            raise self.bad(key, "missing table")
        return _Table(self.path, f"{self.prefix}{key}.", v)

    def number(self, key: str) -> float:
        v = self._get(key)
        if not is_finite_number(v):
            raise self.bad(key, f"expected a number, found {v!r:.40}")
        return float(v)

    def integer(self, key: str) -> int:
        v = self._get(key)
        if not is_whole_number(v):
            raise self.bad(key, f"expected a whole number, found {v!r:.40}")
        return v

    def text(self, key: str) -> str:
        v = self._get(key)
        if not isinstance(v, str):
            raise self.bad(key, f"expected text, found {v!r}")
        return v

    def whole_pair(self, key: str, default: tuple[int, int]) -> tuple[int, int]:
        """Two whole numbers 1–1000 (`default` when the key is absent: written before it existed)."""
        if key not in self.doc:
            return default
        v = self.doc[key]
        if not (isinstance(v, list) and len(v) == 2 and all(is_whole_number(x) and 1 <= x <= 1000 for x in v)):
            raise self.bad(key, f"expected two whole numbers 1–1000, found {v!r:.40}")
        return (int(v[0]), int(v[1]))

    def numbers(self, key: str, n: int | None = None) -> tuple[float, ...]:
        v = self._get(key)
        ok = isinstance(v, list) and (n is None or len(v) == n) and all(is_finite_number(x) for x in v)
        if not ok:
            raise self.bad(key, f"expected {n if n is not None else 'a list of'} numbers, found {v!r}")
        return tuple(float(x) for x in v)
