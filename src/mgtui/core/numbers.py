"""Numbers as mgtui takes them from people and files: strict text, finite values, huge integers refused.

`float()` alone takes `3_30` as 330, `nan`, `inf` and ` 1e5 `; `math.isfinite(10**400)` raises
OverflowError. Every reader and every typed-in field goes through these instead.
"""

from __future__ import annotations

import math
import re
import sys

_NUMBER = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d{1,4})?", re.ASCII)
_INTEGER = re.compile(r"[+-]?\d{1,18}", re.ASCII)


def is_finite_number(v: object) -> bool:
    """True for an int or float a float can hold exactly enough (not bool, NaN, ±inf or 10**400)."""
    if isinstance(v, bool):
        return False
    if isinstance(v, int):
        return abs(v) <= sys.float_info.max
    return isinstance(v, float) and math.isfinite(v)


WHOLE_MAX = 2**31 - 1
"""The largest whole number any mgtui file holds (a count, an index, a sequence number)."""


def is_whole_number(v: object) -> bool:
    """True for an int (not bool) within ±WHOLE_MAX."""
    return isinstance(v, int) and not isinstance(v, bool) and abs(v) <= WHOLE_MAX


def parse_number(text: str) -> float:
    """A finite decimal number written plainly (`-1.5`, `2e-3`; not `3_30`, `nan`, `0x10`, `1e999`)."""
    t = text.strip()
    if _NUMBER.fullmatch(t):
        v = float(t)
        if math.isfinite(v):
            return v
    elif t.lower().lstrip("+-") not in ("nan", "inf", "infinity"):
        raise ValueError(f"{t!r:.40} is not a number")
    raise ValueError(f"{t!r:.40} is not a finite number")


POSITION_LIMIT = 10_000.0
"""No coordinate of a point for a bench-top arm (mm), a joint or an angle (degrees) is larger."""


def is_position(v: object) -> bool:
    """A finite number within ±POSITION_LIMIT: a coordinate in mm or an angle in degrees."""
    return is_finite_number(v) and abs(v) <= POSITION_LIMIT


def parse_position(text: str) -> float:
    """parse_number, and within ±POSITION_LIMIT (a 1e308 mm point is a typing error, not a position)."""
    v = parse_number(text)
    if not is_position(v):
        raise ValueError(f"{text.strip()[:24]} is out of range: a position or angle within ±{POSITION_LIMIT:.0f}")
    return v


def parse_integer(text: str) -> int:
    """A whole number written plainly, at most 18 digits (not `1_000`, `1.0`, `٣`)."""
    t = text.strip()
    if not _INTEGER.fullmatch(t):
        if re.fullmatch(r"[+-]?\d+", t, re.ASCII):
            raise ValueError(f"{t[:24]}{'…' if len(t) > 24 else ''} is out of range (more than 18 digits)")
        raise ValueError(f"{t!r:.40} is not a whole number")
    return int(t)
