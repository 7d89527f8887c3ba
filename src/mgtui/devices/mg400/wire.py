"""The MG400's text protocol on ports 29999/30003: commands, replies and their framing.

A reply is `ErrorID,{values},Echo(...);` — it may carry newlines and tabs, arrive split over
several reads or merged with the next one, and its echo may itself hold braces, so replies
are framed on a `;` outside every bracket and the value block is taken brace-balanced
(mg400-interfaces.md §1.2).
"""

from __future__ import annotations

import re
from typing import NamedTuple

import numpy as np

GENERIC_ERRORS = {
    -1: "the command failed (is the controller in TCP/IP mode? DobotStudio Pro → Remote Control)",
    -2: "the robot is in an alarm state",
    -3: "the robot is in emergency stop",
    -4: "the robot is powered off",
    -10000: "the command does not exist",
    -20000: "wrong number of parameters",
}
_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


class Reply(NamedTuple):
    error_id: int
    values: str
    """The text between the outer braces of the value block (may be empty)."""
    echo: str
    """The command as the controller echoed it."""

    def numbers(self) -> list[float]:
        """Every number in the value block, in order (4- and 6-value poses alike)."""
        return [float(m) for m in _NUMBER.findall(self.values)]


def error_meaning(error_id: int) -> str:
    if error_id in GENERIC_ERRORS:
        return GENERIC_ERRORS[error_id]
    if -39999 <= error_id <= -30001:
        return f"parameter {-error_id - 30000} has the wrong type"
    if -49999 <= error_id <= -40001:
        return f"parameter {-error_id - 40000} is out of range"
    return "unknown error code"


def command(name: str, *args, **options) -> str:
    """`MovL(300.5,-2.25,...,SpeedL=10)`: numbers as plain decimals (no exponent), options as key=value."""
    parts = [_fmt(a) for a in args] + [f"{k}={_fmt(v)}" for k, v in options.items()]
    return f"{name}({','.join(parts)})"


def _fmt(v) -> str:
    if isinstance(v, bool):
        return str(int(v))
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return np.format_float_positional(v, unique=True, trim="-")   # shortest exact decimals, no exponent
    if isinstance(v, (tuple, list)):
        return "{" + ",".join(_fmt(x) for x in v) + "}"
    return str(v)


class ReplyFramer:
    """Feed it bytes as they arrive; it hands back complete replies, one per `;` outside brackets."""

    def __init__(self) -> None:
        self._buf = ""
        self._depth = 0
        self._scanned = 0

    def feed(self, data: bytes) -> list[str]:
        self._buf += data.decode("ascii", errors="replace")
        out = []
        i = self._scanned
        while i < len(self._buf):
            ch = self._buf[i]
            if ch in "{([":
                self._depth += 1
            elif ch in "})]":
                self._depth = max(0, self._depth - 1)
            elif ch == ";" and self._depth == 0:
                out.append(self._buf[:i + 1].strip())
                self._buf = self._buf[i + 1:]
                i = -1
            i += 1
        self._scanned = len(self._buf)
        return out


def parse_reply(text: str) -> Reply:
    """Parse one framed reply; raise ValueError naming what is wrong."""
    body = text.strip()
    if not body.endswith(";"):
        raise ValueError(f"reply does not end with ';': {text!r}")
    head, sep, rest = body.partition(",")
    try:
        error_id = int(head.strip())
    except ValueError:
        raise ValueError(f"reply does not start with an error id: {text!r}") from None
    if not sep:
        return Reply(error_id, "", "")
    rest = rest.lstrip()
    if not rest.startswith("{"):
        raise ValueError(f"reply has no value block: {text!r}")
    depth = 0
    for i, ch in enumerate(rest):
        depth += ch == "{"
        depth -= ch == "}"
        if depth == 0:
            values = rest[1:i]
            echo = rest[i + 1:].lstrip(",").rstrip(";").strip()
            return Reply(error_id, values, echo)
    raise ValueError(f"reply's value block is not closed: {text!r}")
