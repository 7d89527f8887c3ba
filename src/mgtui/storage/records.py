"""The journal's records, one typed definition each (docs/formats.md lists them).

A record is a frozen dataclass; `Session.append` gives it its `seq` and `at` and writes it as one
JSON line (`to_json`); `from_json` reads one back, checking every field's shape and naming the
line and the field when it is wrong. Fields marked optional are left out of the line when None
(a skipped test landing has no `commanded_mm`); the others are written even when null.
"""

from __future__ import annotations

from dataclasses import MISSING, dataclass, field, fields
from typing import Any, Callable, ClassVar

from mgtui.core.camera import AxisMapping
from mgtui.core.numbers import is_finite_number, is_whole_number
from mgtui.errors import FileFormatError

TRAIN = "train"
"""The gathering's phase."""
TCP = "tcp"
"""The camera TCP's phase (its board frame)."""


def frame_phase(phase: str) -> str:
    """The phase of the landings that teach `phase`'s frame."""
    return f"{phase}:frame"


def moved_board_phase(name: str) -> str:
    """The phase of a test on a moved board named `name`."""
    return f"test:{name}"


class BadValue(ValueError):
    """A field's value is not of its shape (the reader turns it into a FileFormatError)."""


def _number(v) -> float:
    if not is_finite_number(v):
        raise BadValue(f"expected a finite number, found {v!r:.40}")
    return float(v)


def _integer(v) -> int:
    if not is_whole_number(v):
        raise BadValue(f"expected a whole number, found {v!r:.40}")
    return v


def _text(v) -> str:
    if not isinstance(v, str):
        raise BadValue(f"expected text, found {v!r}")
    return v


def _flag(v) -> bool:
    if not isinstance(v, bool):
        raise BadValue(f"expected true or false, found {v!r}")
    return v


def _numbers(n: int | None) -> Callable:
    def read(v) -> tuple[float, ...]:
        if not isinstance(v, list) or (n is not None and len(v) != n):
            raise BadValue(f"expected {n if n is not None else 'a list of'} numbers, found {v!r}")
        return tuple(_number(x) for x in v)
    return read


def _dot(v) -> tuple[int, int]:
    if not isinstance(v, list) or len(v) != 2:
        raise BadValue(f"expected [column, row], found {v!r}")
    return (_integer(v[0]), _integer(v[1]))


def _nullable(read: Callable) -> Callable:
    return lambda v: None if v is None else read(v)


def _frame_dots(v) -> tuple:
    if not isinstance(v, list) or len(v) != 2:
        raise BadValue(f"expected [origin dot, x-axis dot or null], found {v!r}")
    return (_dot(v[0]), None if v[1] is None else _dot(v[1]))


def _plain(v):
    return v


def _mapping(v) -> AxisMapping:
    try:
        m = AxisMapping.from_dict(v)
        ok = all(len(row) == 2 for row in m.image_from_base) and len(m.image_from_base) == 2
    except (KeyError, TypeError, ValueError):
        ok = False
    if not ok:
        raise BadValue(f"expected image_from_base (2 × 2) and r_deg, found {v!r}")
    return m


_XYZ = _numbers(3)
_XY = _numbers(2)


def _value(read: Callable, *, optional: bool = False, key: str | None = None):
    """A field read with `read`; `optional`: left out of the line when None; `key`: its JSON name."""
    return field(default=None if optional else MISSING, metadata={"read": read, "optional": optional, "key": key})


def _json(v):
    if isinstance(v, AxisMapping):
        return v.to_dict()
    if isinstance(v, tuple):
        return [_json(x) for x in v]
    return v


@dataclass(frozen=True, kw_only=True)
class Record:
    """What every journal line has besides its own fields."""

    TYPE: ClassVar[str] = ""
    seq: int = -1
    """Place in the journal (0, 1, 2, …); −1 until appended."""
    at: str = ""
    """ISO 8601 time it was appended."""

    def to_json(self) -> dict:
        out: dict[str, Any] = {"seq": self.seq, "at": self.at, "type": self.TYPE}
        for f in fields(self)[2:]:
            v = getattr(self, f.name)
            if v is None and f.metadata["optional"]:
                continue
            out[f.metadata["key"] or f.name] = _json(v)
        return out


def record(cls):
    """Register a record type (decorator)."""
    cls = dataclass(frozen=True, kw_only=True)(cls)
    TYPES[cls.TYPE] = cls
    return cls


TYPES: dict[str, type[Record]] = {}


def from_json(doc: dict, where: str) -> Record:
    """One journal line's object → its record; `where` names it in errors ("journal.jsonl: line 7")."""
    kind = doc.get("type")
    cls = TYPES.get(kind) if isinstance(kind, str) else None
    if cls is None:
        raise FileFormatError(where, "type", f"unknown record type {kind!r} (this mgtui knows {', '.join(TYPES)})",
                              "the journal was written by another mgtui; open it with that one")
    values = {}
    for f in fields(cls):
        key = f.metadata.get("key") or f.name
        if f.name in ("seq", "at"):
            read = _integer if f.name == "seq" else _text
        else:
            read = f.metadata["read"]
        if key not in doc:
            if f.name in ("seq", "at") or f.metadata["optional"]:
                continue
            raise FileFormatError(where, f"{kind}.{key}", "missing")
        try:
            values[f.name] = read(doc[key])
        except BadValue as exc:
            raise FileFormatError(where, f"{kind}.{key}", str(exc)) from None
    return cls(**values)


@record
class Start(Record):
    """One per run of a command on the session (gather, test, tui, …)."""

    TYPE: ClassVar[str] = "start"
    command: str = _value(_text)


@record
class Axes(Record):
    """How the camera's image axes lie in the base frame, found once by two known moves."""

    TYPE: ClassVar[str] = "axes"
    camera: str = _value(_text)
    mapping: AxisMapping = _value(_mapping)


@record
class Frame(Record):
    """A board frame taught on two dots (or on its origin dot alone, for a slid board)."""

    TYPE: ClassVar[str] = "frame"
    phase: str = _value(_text)
    dots: tuple = _value(_frame_dots)
    """(origin dot, x-axis dot or None)."""
    origin_mm: tuple[float, float, float] = _value(_XYZ)
    x_point_mm: tuple[float, float, float] | None = _value(_nullable(_XYZ))
    angle_deg: float | None = _value(_nullable(_number))
    r_deg: float = _value(_number)
    height_ref_mm: float = _value(_number)
    """TCP height above the board at the origin: the z reference."""


@record
class Iteration(Record):
    """One landing of a centring loop and what the camera saw after it."""

    TYPE: ClassVar[str] = "iteration"
    phase: str = _value(_text)
    dot: tuple[int, int] = _value(_dot)
    n: int = _value(_integer)
    """Landing number on this dot, from 1."""
    commanded_mm: tuple[float, float, float] = _value(_XYZ)
    displacement_mm: tuple[float, float, float] = _value(_XYZ)
    """Dot − TCP in x, y; reference height − measured height in z."""
    plane: int | None = _value(_integer, optional=True)
    approach: int | None = _value(_integer, optional=True)
    """Frame landings: which of the fresh approaches."""


@record
class Point(Record):
    """A gathered dot: the command that centred the TCP on it."""

    TYPE: ClassVar[str] = "point"
    phase: str = _value(_text)
    plane: int = _value(_integer)
    """Index into the gathering's `planes_dz_mm`."""
    dot: tuple[int, int] = _value(_dot)
    desired_mm: tuple[float, float, float] = _value(_XYZ)
    commanded_mm: tuple[float, float, float] = _value(_XYZ)
    """Best estimate of the command that centres: last command + last residual."""
    last_sent_mm: tuple[float, float, float] = _value(_XYZ)
    residual_mm: tuple[float, float, float] = _value(_XYZ)
    joints_deg: tuple[float, float, float, float] = _value(_numbers(4))
    moves: int = _value(_integer)
    converged: bool = _value(_flag)
    height_method: str = _value(_text)
    robot_s: float | None = _value(_number, optional=True)
    """The arm's time on this point's moves, by its own clock (Robot.motion_s; None in older sessions)."""

    @property
    def key(self) -> tuple[int, int, int]:
        """(plane, column, row): a point exists at most once per key and phase."""
        return (self.plane, *self.dot)


@record
class Discard(Record):
    """A gathered point set aside, to be gathered again (`mgtui gather --redo`, an outlier): the
    point before it no longer counts; the next `point` for the key takes its place."""

    TYPE: ClassVar[str] = "discard"
    phase: str = _value(_text)
    plane: int = _value(_integer)
    dot: tuple[int, int] = _value(_dot)
    reason: str = _value(_text)

    @property
    def key(self) -> tuple[int, int, int]:
        return (self.plane, *self.dot)


@record
class Repeat(Record):
    """A return to a gathered point and the miss measured there."""

    TYPE: ClassVar[str] = "repeat"
    phase: str = _value(_text)
    pass_no: int = _value(_integer, key="pass")
    plane: int = _value(_integer)
    dot: tuple[int, int] = _value(_dot)
    commanded_mm: tuple[float, float, float] = _value(_XYZ)
    displacement_mm: tuple[float, float, float] = _value(_XYZ)


@record
class BoardLanding(Record):
    """A landing of a test on a moved board, or why it was skipped."""

    TYPE: ClassVar[str] = "test"
    phase: str = _value(_text)
    dot: tuple[int, int] = _value(_dot)
    method: str = _value(_text)
    """`uncorrected` or `corrected`."""
    desired_mm: tuple[float, float, float] = _value(_XYZ)
    commanded_mm: tuple[float, float, float] | None = _value(_XYZ, optional=True)
    displacement_mm: tuple[float, float, float] | None = _value(_XYZ, optional=True)
    skipped: str | None = _value(_text, optional=True)


@record
class Orientation(Record):
    """A camera orientation check."""

    TYPE: ClassVar[str] = "orientation"
    camera: str = _value(_text)
    method: str = _value(_text)
    """`dot pattern` or `two heights`."""
    tilt_x_deg: float = _value(_number)
    tilt_y_deg: float = _value(_number)
    threshold_deg: float = _value(_number)
    ok: bool = _value(_flag)
    scatter_deg: float | None = _value(_number, optional=True)
    """σ of the tilt between the frames the check averaged."""
    advice: str | None = _value(_text, optional=True)
    """Which screws to turn, which way and how far (None: square, nothing to turn)."""


@record
class TcpMeasured(Record):
    """The camera's TCP from the multi-pose capture."""

    TYPE: ClassVar[str] = "tcp"
    camera: str = _value(_text)
    tool_mm: tuple[float, float, float] = _value(_XYZ)
    two_pose_mm: tuple[float, float] = _value(_XY)
    condition: float = _value(_number)
    residual_mm: tuple[float, ...] = _value(_numbers(None))
    poses: list = _value(_plain)
    """Per pose: `group`, `r_deg`, `dot`, `flange_mm`."""


@record
class Reading(Record):
    """A comparator reading (plate axis, method, spot, side), or why it was skipped."""

    TYPE: ClassVar[str] = "reading"
    axis: str = _value(_text)
    method: str = _value(_text)
    spot: tuple[int, int] = _value(_dot)
    side: str = _value(_text)
    plate_mm: tuple[float, float, float] = _value(_XYZ)
    r_deg: float = _value(_number)
    preload_mm: float = _value(_number)
    commanded_mm: tuple[float, float, float] | None = _value(_XYZ, optional=True)
    zero_mm: float | None = _value(_number, optional=True)
    raw_mm: float | None = _value(_number, optional=True)
    pressed_mm: float | None = _value(_number, optional=True)
    contact: bool | None = _value(_flag, optional=True)
    error_mm: float | None = _value(_number, optional=True)
    skipped: str | None = _value(_text, optional=True)

    @property
    def key(self) -> tuple[str, str, tuple[int, int], str]:
        return (self.axis, self.method, self.spot, self.side)


@record
class DialZero(Record):
    """The gauge with its plunger free, read after every re-mounting."""

    TYPE: ClassVar[str] = "dial_zero"
    tool: str = _value(_text)
    """`side` or `top`."""
    raw_mm: float = _value(_number)


@record
class PlateFrame(Record):
    """The plate frame a comparator method commands in, or why it has none."""

    TYPE: ClassVar[str] = "plate_frame"
    method: str = _value(_text)
    origin_mm: tuple[float, float, float] | None = _value(_XYZ, optional=True)
    angle_deg: float | None = _value(_number, optional=True)
    refused: str | None = _value(_text, optional=True)


@record
class TargetCheck(Record):
    """One round of gathering to a target: the profile auto chose from a lattice, checked on dots of the
    next finer one."""

    TYPE: ClassVar[str] = "target_check"
    step: int = _value(_integer)
    """The lattice: every `step`-th dot both ways."""
    method: str = _value(_text)
    dots: int = _value(_integer)
    """Check dots (each on every plane)."""
    checked_mean_mm: float = _value(_number)
    target_mm: float = _value(_number)
