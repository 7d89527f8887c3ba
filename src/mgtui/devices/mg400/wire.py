"""The MG400's text protocol on ports 29999/30003: commands, replies and their framing.

A reply is `ErrorID,{values},Echo(...);` — it may carry newlines and tabs, arrive split over
several reads or merged with the next one, and its echo may itself hold braces, so replies
are framed on a `;` outside every bracket and the value block is taken brace-balanced
(mg400-interfaces.md §1.2). The controller's side, `CommandFramer`, serves the fake controller.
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
MAX_COMMAND_BYTES = 4096
"""The longest command the controller's side reads (real ones stay under 300 bytes)."""
_AT_TOP = re.compile(rb"[^A-Za-z0-9_ \t\r]")
"""Outside brackets, what is not part of a command name or blank."""
_IN_BRACKETS = re.compile(rb"[(){}\[\]\n]")
_JUNK_END = re.compile(rb"[A-Za-z_\n]")
"""What a run of bytes that cannot start a command ends at: the start of a name, or a newline."""
_PRINTABLE = re.compile(rb"[\t -~]*")
_CLOSER = dict(zip(b"({[", b")}]"))
"""Opening bracket → its closing one."""
_NEWLINE, _PAREN = ord("\n"), ord("(")
_ECHOED = frozenset(b for b in range(0x20, 0x7F) if b not in b"(){}[];\\")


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


MAX_REPLY_BYTES = 65536
"""No controller reply is near this long; a longer one is a wrong peer, not a reply."""


class ReplyFramer:
    """Feed it bytes as they arrive; it hands back complete replies, one per `;` outside brackets.
    Each byte is looked at once; a reply over MAX_REPLY_BYTES is a ValueError."""

    def __init__(self) -> None:
        self._part: list[str] = []
        self._size = 0
        self._depth = 0

    def feed(self, data: bytes) -> list[str]:
        text = data.decode("ascii", errors="replace")
        out, start = [], 0
        for i, ch in enumerate(text):
            if ch in "{([":
                self._depth += 1
            elif ch in "})]":
                self._depth = max(0, self._depth - 1)
            elif ch == ";" and self._depth == 0:
                out.append(("".join(self._part) + text[start:i + 1]).strip())
                self._part, self._size, start = [], 0, i + 1
        self._part.append(text[start:])
        self._size += len(text) - start
        if self._size > MAX_REPLY_BYTES:
            raise ValueError(f"a reply over {MAX_REPLY_BYTES} bytes without its end")
        return out


class Frame(NamedTuple):
    raw: bytes
    """One command as it arrived, without the blanks around it (its first MAX_COMMAND_BYTES if longer)."""
    problem: str = ""
    """Why it is not a command ('' when it is one)."""


class CommandFramer:
    """The controller's side: feed it bytes as they arrive; it hands back one `Frame` per command.

    A command is a name and a `(...)` in which `()`, `[]` and `{}` nest; it ends at its closing `)`.
    So that no bytes can stall the stream, a newline ends the text before it, a closing bracket that
    does not match ends the text up to it, and a run of bytes no name starts with is a frame of its
    own: frames with a problem. Blanks between commands are dropped. Each byte is looked at once.
    After a frame over MAX_COMMAND_BYTES nothing more is read (`overflowed`): hang up.
    """

    def __init__(self) -> None:
        self._buf = bytearray()
        self._scan = 0
        """Where the next byte to look at is; the pending frame starts at 0."""
        self._closers = bytearray()
        """The closing brackets the open ones wait for, innermost last."""
        self._junk = False
        """The pending frame has a byte no command has outside brackets."""
        self.overflowed = False

    def feed(self, data: bytes) -> list[Frame]:
        if self.overflowed:
            return []
        buf = self._buf
        buf += data
        out, start, i = [], 0, self._scan
        while True:
            mark = (_IN_BRACKETS if self._closers else _JUNK_END if self._junk else _AT_TOP).search(buf, i)
            i = len(buf) if mark is None else mark.start()
            if i - start > MAX_COMMAND_BYTES:
                return out + [self._overflow(start)]
            if mark is None:
                break
            end, resume, problem = self._take(start, i)
            if end is None:
                i = resume
                continue
            if end - start > MAX_COMMAND_BYTES:
                return out + [self._overflow(start)]
            raw = bytes(buf[start:end]).strip()
            if raw:
                out.append(Frame(raw, problem or ("" if _PRINTABLE.fullmatch(raw) else "not printable ASCII")))
            self._closers.clear()
            self._junk = False
            start = i = resume
        del buf[:start]
        self._scan = len(buf)
        return out

    def _take(self, start: int, i: int) -> tuple[int | None, int, str]:
        """Take in the marked byte at `i`: where the frame begun at `start` ends (None: it goes on),
        where to look next, and what is wrong with the frame."""
        b, closers = self._buf[i], self._closers
        if self._junk:
            return i, i, "not a command"
        if b == _NEWLINE:
            return i, i + 1, "a newline inside brackets" if closers else "not a command"
        if not closers:
            if b == _PAREN and self._buf[start:i].strip():
                closers.append(_CLOSER[b])
            else:
                self._junk = True
            return None, i + 1, ""
        if b in _CLOSER:
            closers.append(_CLOSER[b])
            return None, i + 1, ""
        if b != closers.pop():
            return i + 1, i + 1, "brackets that do not match"
        return (None, i + 1, "") if closers else (i + 1, i + 1, "")

    def _overflow(self, start: int) -> Frame:
        self.overflowed = True
        head = bytes(self._buf[start:start + MAX_COMMAND_BYTES]).strip()
        self._buf.clear()
        return Frame(head, f"longer than {MAX_COMMAND_BYTES} bytes")


def echo_text(raw: bytes) -> str:
    """Bytes made safe to echo in a reply: brackets, `;`, `\\` and all but printable ASCII as `\\xNN`, so
    the reply frames as it should."""
    return "".join(chr(b) if b in _ECHOED else f"\\x{b:02x}" for b in raw)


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
