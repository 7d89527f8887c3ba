"""The station file `mgtui.toml`: what is connected where, and how the arm may move.

Every section and key is optional (the defaults suit the thesis's cell); an unknown key, a
wrong type or a value out of range is an error naming the file and the key. docs/station.md
documents every key.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field, fields
from pathlib import Path

import tomli_w

from mgtui.core.camera import NOMINAL_CAMERA_TOOL
from mgtui.core.kinematics import Tool
from mgtui.core.mount_screws import PULL, PUSH, MountScrews
from mgtui.core.numbers import is_finite_number, is_whole_number
from mgtui.core.plate import PlateSpec
from mgtui.devices.safety import Envelope
from mgtui.errors import FileFormatError, MgtuiError
from mgtui.storage.atomic import write_text_atomic
from mgtui.storage.documents import load_toml, read_text
from mgtui.storage.manifest import ComparatorSettings, GatherSettings
from mgtui.storage.outputs import check_output

DEFAULT_PATH = Path("mgtui.toml")
BOARD, PLATE = "board", "plate"
"""What lies on the table: the dot board (gathering, camera set-up, tests) or the milled plate
(the comparator test). It sets the floor of the safety envelope."""


def _check(rule: str):
    return {"rule": rule}


@dataclass(frozen=True)
class RobotConfig:
    host: str = "192.168.1.6"
    dashboard_port: int = field(default=29999, metadata=_check("port"))
    motion_port: int = field(default=30003, metadata=_check("port"))
    feedback_port: int = field(default=30004, metadata=_check("port"))
    timeout_s: float = field(default=5.0, metadata=_check("positive"))
    move_timeout_s: float = field(default=60.0, metadata=_check("positive"))
    tool_index: int = field(default=1, metadata=_check("tool index"))


@dataclass(frozen=True)
class CameraConfig:
    backend: str = field(default="sim", metadata=_check("one of sim, opencv, folder, dvs, genicam"))
    source: str = "0"
    """opencv: a device index or a stream URL."""
    folder: str = ""
    """folder: images replayed in name order."""
    host: str = "127.0.0.1"
    port: int = field(default=7930, metadata=_check("port"))
    """dvs: where DobotVisionStudio's TCP server listens."""
    trigger: str = "TRIGGER"
    fields: tuple = ("x", "y", "radius")
    """dvs: the reply's fields in order: x, y, radius (pixels) or dx_mm, dy_mm, height_mm."""
    delimiter: str = ";"
    terminator: str = "\r\n"
    cti: str = "/opt/MVS/lib/64/MvProducerU3V.cti"
    """genicam: the GenTL producer."""
    serial: str = ""
    """genicam: the camera's serial number (empty: the first one found)."""
    binning: int = field(default=1, metadata=_check("binning"))
    tcp_mm: tuple = (NOMINAL_CAMERA_TOOL.x_mm, NOMINAL_CAMERA_TOOL.y_mm, NOMINAL_CAMERA_TOOL.z_mm)
    """The camera's TCP in the flange frame: new gatherings use it; `mgtui camera tcp` writes it."""
    mount_screw_pitch_mm: float = field(default=MountScrews().pitch_mm, metadata=_check("positive"))
    """The mount's adjusting screws (core/mount_screws.py): their thread's pitch (M3: 0.5 mm)."""
    mount_x_screw_mm: float = field(default=MountScrews().x_lever_mm, metadata=_check("not zero"))
    """The screw that tilts the camera about the flange's x axis: its offset from the pivot along y."""
    mount_y_screw_mm: float = field(default=MountScrews().y_lever_mm, metadata=_check("not zero"))
    """The screw that tilts it about the flange's y axis: its offset from the pivot along x."""
    mount_screws: str = field(default=MountScrews().sense, metadata=_check(f"one of {PULL}, {PUSH}"))
    """pull: clockwise draws the screw's side toward the flange; push: clockwise pushes it away."""

    @property
    def tool(self) -> Tool:
        return Tool(*self.tcp_mm)

    @property
    def screws(self) -> MountScrews:
        return MountScrews(self.mount_screw_pitch_mm, self.mount_x_screw_mm, self.mount_y_screw_mm,
                           self.mount_screws)


@dataclass(frozen=True)
class DialConfig:
    port: str = "/dev/ttyUSB0"
    format: str = field(default="mitutoyo", metadata=_check("one of mitutoyo, id-h, sylvac"))
    baud: int = field(default=0, metadata=_check("baud"))
    """0: the format's usual rate."""
    timeout_s: float = field(default=2.0, metadata=_check("positive"))
    range_mm: tuple = field(default=(0.0, 12.7), metadata=_check("low, high"))
    resolution_mm: float = field(default=0.001, metadata=_check("positive"))


@dataclass(frozen=True)
class BoardConfig:
    cols: int = field(default=26, metadata=_check("count"))
    rows: int = field(default=11, metadata=_check("count"))
    pitch_mm: float = field(default=15.0, metadata=_check("positive"))
    dot_diameter_mm: float = field(default=6.0, metadata=_check("positive"))
    surface_z_mm: float = -120.0
    """Base-frame z of the board's surface (sets the floor)."""
    target_mm: float = field(default=0.0, metadata=_check("not negative"))
    """The app's gather step gathers to this checked mean error from a sparse lattice up (0: every dot)."""


@dataclass(frozen=True)
class PlateConfig:
    cols: int = field(default=4, metadata=_check("count"))
    rows: int = field(default=2, metadata=_check("count"))
    pitch_mm: float = field(default=40.0, metadata=_check("positive"))
    side_mm: float = field(default=20.0, metadata=_check("positive"))
    boss_height_mm: float = field(default=20.0, metadata=_check("positive"))
    origin_mm: tuple = (300.0, -60.0, -120.0)
    angle_deg: float = 90.0


@dataclass(frozen=True)
class SafetyConfig:
    x_mm: tuple = field(default=(-440.0, 440.0), metadata=_check("low, high"))
    y_mm: tuple = field(default=(-440.0, 440.0), metadata=_check("low, high"))
    z_mm: tuple = field(default=(-150.0, 150.0), metadata=_check("low, high"))
    reach_mm: tuple = field(default=(150.0, 440.0), metadata=_check("low, high"))
    floor_clearance_mm: float = field(default=30.0, metadata=_check("not negative"))
    """How close the TCP may come to the board's surface."""
    max_step_mm: float = field(default=450.0, metadata=_check("positive"))
    max_correction_mm: float = field(default=10.0, metadata=_check("positive"))
    max_speed_percent: int = field(default=30, metadata=_check("percent"))
    default_speed_percent: int = field(default=10, metadata=_check("percent"))


@dataclass(frozen=True)
class ComparatorConfig:
    side_tool_mm: tuple = (35.0, 0.0, -95.0)
    """Plunger tip with the gauge horizontal (plunger along the flange's +x)."""
    top_tool_mm: tuple = (30.0, 0.0, -90.0)
    """Plunger tip with the gauge raised, pressing down."""
    preload_mm: tuple = (2.0, 2.0, 6.0)
    """Planned compression for x, y and z readings."""
    standoff_mm: float = field(default=3.0, metadata=_check("positive"))
    clearance_mm: float = field(default=10.0, metadata=_check("positive"))
    floor_clearance_mm: float = 1.0
    """The floor during the test, above the plate's surface (the tip presses the bosses' sides)."""


SECTIONS = {"robot": RobotConfig, "camera": CameraConfig, "dial": DialConfig, "board": BoardConfig,
            "plate": PlateConfig, "safety": SafetyConfig, "comparator": ComparatorConfig}


@dataclass(frozen=True)
class Station:
    robot: RobotConfig = RobotConfig()
    camera: CameraConfig = CameraConfig()
    dial: DialConfig = DialConfig()
    board: BoardConfig = BoardConfig()
    plate: PlateConfig = PlateConfig()
    safety: SafetyConfig = SafetyConfig()
    comparator: ComparatorConfig = ComparatorConfig()
    path: str = ""
    """The file it was read from ("" for the defaults)."""

    def envelope(self, fixture: str = BOARD) -> Envelope:
        """The safety envelope over what lies on the table: the board, with `[safety]
        floor_clearance_mm` above its surface, or the plate, with `[comparator] floor_clearance_mm`."""
        s = self.safety
        if fixture == PLATE:
            floor = self.plate.origin_mm[2] + self.comparator.floor_clearance_mm
        else:
            floor = self.board.surface_z_mm + s.floor_clearance_mm
        return Envelope(x_mm=s.x_mm, y_mm=s.y_mm, z_mm=s.z_mm, floor_z_mm=floor,
                        reach_mm=s.reach_mm, max_step_mm=s.max_step_mm, max_correction_mm=s.max_correction_mm,
                        max_speed_percent=s.max_speed_percent, default_speed_percent=s.default_speed_percent)

    def gather_settings(self, **overrides) -> GatherSettings:
        """A new gathering on this station's board with its camera TCP; `overrides` (those not None) win."""
        b = self.board
        given = {k: v for k, v in overrides.items() if v is not None}
        return GatherSettings(**{"cols": b.cols, "rows": b.rows, "pitch_mm": b.pitch_mm, "tool": self.camera.tool,
                                 **given})

    def comparator_settings(self) -> ComparatorSettings:
        c = self.comparator
        return ComparatorSettings(Tool(*c.side_tool_mm), Tool(*c.top_tool_mm), dict(zip("xyz", c.preload_mm)),
                                  c.standoff_mm, c.clearance_mm)

    def plate_spec(self) -> PlateSpec:
        p = self.plate
        return PlateSpec(p.cols, p.rows, p.pitch_mm, p.side_mm, p.boss_height_mm, tuple(p.origin_mm), p.angle_deg)


def load_station(path: str | Path | None = None) -> Station:
    """Read `path` (or ./mgtui.toml if it exists); the defaults when there is no file."""
    if path is None:
        if not DEFAULT_PATH.exists():
            return Station()
        path = DEFAULT_PATH
    path = Path(path)
    if not path.exists():
        raise FileFormatError(path, "(file)", "not found", "give the station file's path, or drop --config")
    doc = load_toml(path)
    unknown = set(doc) - set(SECTIONS)
    if unknown:
        raise FileFormatError(path, sorted(unknown)[0], f"unknown section; known: {', '.join(SECTIONS)}")
    parts = {}
    for name, cls in SECTIONS.items():
        table = doc.get(name, {})
        if not isinstance(table, dict):
            raise FileFormatError(path, name, "must be a table ([" + name + "])")
        parts[name] = _section(path, name, cls, table)
    if parts["safety"].default_speed_percent > parts["safety"].max_speed_percent:
        raise FileFormatError(path, "safety.default_speed_percent", "must not exceed safety.max_speed_percent")
    return Station(**parts, path=str(path))


def _section(path: Path, name: str, cls, table: dict):
    known = {f.name: f for f in fields(cls)}
    for key in table:
        if key not in known:
            raise FileFormatError(path, f"{name}.{key}", f"unknown key; known: {', '.join(known)}")
    values = {}
    for key, value in table.items():
        f = known[key]
        values[key] = _value(path, f"{name}.{key}", f.default, value, f.metadata.get("rule"))
    return cls(**values)


UNIT_BOUNDS = {"_mm": 2000.0, "_deg": 360.0, "_s": 3600.0}
"""The largest magnitude a value may have, by the unit its name ends in: no station has a length
beyond 2 m (the MG400 reaches 0.44 m), an angle beyond a turn, or a wait beyond an hour."""


def _value(path: Path, key: str, default, value, rule: str | None):
    bad = lambda why: FileFormatError(path, key, why)  # noqa: E731
    if isinstance(default, bool):
        raise AssertionError("no boolean keys")
    if isinstance(default, int):
        if not is_whole_number(value):
            raise bad(f"must be a whole number, not {value!r:.40}")
    elif isinstance(default, float):
        if not is_finite_number(value):
            raise bad(f"must be a finite number, not {value!r:.40}")
        value = float(value)
    elif isinstance(default, str):
        if not isinstance(value, (str, int)) or isinstance(value, bool):
            raise bad(f"must be text, not {value!r}")
        value = str(value)
    elif isinstance(default, tuple):
        if not isinstance(value, list) or len(value) != len(default):
            raise bad(f"must be a list of {len(default)} values, not {value!r}")
        if all(isinstance(d, str) for d in default):
            if not all(isinstance(v, str) for v in value):
                raise bad(f"must be {len(default)} names, not {value!r}")
        elif not all(is_finite_number(v) for v in value):
            raise bad(f"must be {len(default)} finite numbers, not {value!r}")
        else:
            value = [float(v) for v in value]
        value = tuple(value)
    bound = next((b for suffix, b in UNIT_BOUNDS.items() if key.endswith(suffix)), None)
    if bound is not None and any(abs(v) > bound for v in (value if isinstance(value, tuple) else (value,))):
        unit = key.rsplit("_", 1)[1]
        raise bad(f"{value!r} is out of range: no {unit} value here is beyond ±{bound:g} {unit}")
    if rule and not _rule_ok(rule, value):
        raise bad(f"{value!r} is not allowed: must be {RULE_TEXT.get(rule, rule)}")
    return value


RULE_TEXT = {"port": "a port number 1–65535", "positive": "above 0", "not negative": "0 or more",
             "percent": "1–100", "not zero": "a length other than 0", "tool index": "a tool index 1–9", "low, high": "[low, high] with low < high",
             "count": "a count 1–1000", "binning": "1–16", "baud": "0 (the format's usual rate) or 50–4000000"}


def _rule_ok(rule: str, value) -> bool:
    if rule == "low, high":
        return value[0] < value[1]
    if rule == "port":
        return 1 <= value <= 65535
    if rule == "positive":
        return value > 0
    if rule == "not negative":
        return value >= 0
    if rule == "not zero":
        return value != 0
    if rule == "percent":
        return 1 <= value <= 100
    if rule == "tool index":
        return 1 <= value <= 9
    if rule == "count":
        return 1 <= value <= 1000
    if rule == "binning":
        return 1 <= value <= 16
    if rule == "baud":
        return value == 0 or 50 <= value <= 4_000_000
    if rule.startswith("one of "):
        return value in rule.removeprefix("one of ").split(", ")
    raise AssertionError(rule)


def keep_camera_tcp(path: str | Path, tool: Tool) -> None:
    """Write `[camera] tcp_mm` into the station file at `path` (through a link, the file it points
    to), leaving every other line as it is."""
    path = _station_output(path)
    value = f"tcp_mm = [{tool.x_mm!r}, {tool.y_mm!r}, {tool.z_mm!r}]"
    old = read_text(path) if path.exists() else ""
    lines = old.splitlines()
    section = None
    where = None
    for i, line in enumerate(lines):
        head = line.split("#", 1)[0].strip()
        if head.startswith("["):
            if section == "camera" and where is None:
                where = ("insert", i)
            section = head.strip("[] ")
        elif section == "camera" and head.split("=", 1)[0].strip() == "tcp_mm":
            where = ("replace", i)
            break
    if where is None and section == "camera":
        where = ("insert", len(lines))
    if where is None:
        lines += ([""] if lines else []) + ["[camera]", value]
    elif where[0] == "replace":
        lines[where[1]] = value
    else:
        k = where[1]
        while k > 0 and not lines[k - 1].strip():
            k -= 1
        lines.insert(k, value)
    def check(tmp: Path) -> None:
        try:
            kept = load_station(tmp).camera.tcp_mm
        except FileFormatError as exc:
            raise MgtuiError(f"{path}: the camera TCP could not be written in ({exc.what})",
                             f"add `{value}` under [camera] by hand") from None
        if tuple(kept) != (tool.x_mm, tool.y_mm, tool.z_mm):
            raise MgtuiError(f"{path}: [camera] tcp_mm did not read back as written",
                             f"add `{value}` under [camera] by hand")

    write_text_atomic(path, "\n".join(lines) + "\n", check)


def keep_station(station: Station, path: str | Path) -> Path:
    """Write every value of `station` to the station file at `path` (replaced whole, atomically)."""
    def plain(v):
        return list(v) if isinstance(v, tuple) else v

    doc = {name: {f.name: plain(getattr(getattr(station, name), f.name)) for f in fields(cls)}
           for name, cls in SECTIONS.items()}
    return write_text_atomic(_station_output(path), tomli_w.dumps(doc), load_station)


def _station_output(path: str | Path) -> Path:
    """Where a station file at `path` is updated: the file itself (through a link), never in a
    session nor over a device (storage.outputs)."""
    return check_output(os.path.realpath(path), replace=True)
