"""What every command shares: value types, the options that name a cell, and the cell they open."""

from __future__ import annotations

import argparse
from pathlib import Path

from mgtui.cell import Cell, Mg400, Person, SimFaults, Simulator, open_cell
from mgtui.core.kinematics import Tool, check_tool_offsets
from mgtui.core.numbers import parse_integer, parse_number, parse_position
from mgtui.errors import MgtuiError
from mgtui.escaping import file_name
from mgtui.station import BOARD, Station, load_station


def _numbers(text: str, parse=parse_position) -> tuple:
    """Comma-separated positions or angles, strictly (core.numbers); ValueError naming the first bad one."""
    return tuple(parse(v) for v in text.split(","))


def point(text: str) -> tuple[float, float, float]:
    try:
        values = _numbers(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"{text!r} is not x,y,z in mm ({exc})") from None
    if len(values) != 3:
        raise argparse.ArgumentTypeError(f"{text!r} is not x,y,z in mm (three numbers)")
    return values  # type: ignore[return-value]


def teach_point(text: str) -> tuple[float, ...]:
    """x,y,z or x,y,z,r: a point as read off the pendant (mm, degrees)."""
    try:
        values = _numbers(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"{text!r} is not x,y,z or x,y,z,r in mm and degrees ({exc})") from None
    if len(values) not in (3, 4):
        raise argparse.ArgumentTypeError(f"{text!r} is not x,y,z or x,y,z,r (three or four numbers)")
    return values


def counts(text: str) -> tuple[int, ...]:
    """N, NX,NY or NX,NY,NZ: PalletCreate's counts."""
    try:
        values = _numbers(text, parse_integer)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not N, NX,NY or NX,NY,NZ (whole numbers)") from None
    if not 1 <= len(values) <= 3 or min(values) < 1:
        raise argparse.ArgumentTypeError(f"{text!r} is not N, NX,NY or NX,NY,NZ (one to three counts, each 1 or more)")
    return values


def tool(text: str) -> Tool:
    t = Tool(*point(text))
    try:
        return check_tool_offsets(t)
    except MgtuiError as exc:
        raise argparse.ArgumentTypeError(f"{text!r}: {exc.what}") from None


def pair(text: str) -> tuple[float, float]:
    try:
        a, b = _numbers(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not two numbers a,b") from None
    return a, b


def dot(text: str) -> tuple[int, int]:
    try:
        c, r = _numbers(text, parse_integer)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a dot COL,ROW (two whole numbers)") from None
    return c, r


def integer(text: str) -> int:
    """An argument type: a whole number of either sign, written plainly."""
    try:
        return parse_integer(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def whole(low: int, high: int | None = None):
    """An argument type: a whole number from `low` (to `high`)."""
    span = f"from {low} to {high}" if high is not None else f"{low} or more"

    def parse(text: str) -> int:
        try:
            value = parse_integer(text)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
        if value < low or (high is not None and value > high):
            raise argparse.ArgumentTypeError(f"{value} is out of range: {span}")
        return value
    return parse


def finite(above: float | None = None, at_least: float | None = None):
    """An argument type: a finite number, above `above` or at least `at_least` when given."""
    def parse(text: str) -> float:
        try:
            value = parse_number(text)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
        if above is not None and not value > above:
            raise argparse.ArgumentTypeError(f"{value:g} is out of range: above {above:g}")
        if at_least is not None and value < at_least:
            raise argparse.ArgumentTypeError(f"{value:g} is out of range: {at_least:g} or more")
        return value
    return parse


PORT = whole(1, 65535)


def fault(text: str) -> tuple[str, int]:
    kind, _, n = text.partition("@")
    if kind not in ("alarm", "link") or not (n.isascii() and n.isdigit()) or len(n) > 9:
        raise argparse.ArgumentTypeError(f"{text!r}: use alarm@N or link@N (N = move number)")
    return kind, int(n)


def heights(text: str) -> tuple[float, ...]:
    try:
        return _numbers(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"{text!r} is not a comma-separated list of heights in mm ({exc})") from None


def add_cell(p: argparse.ArgumentParser, sim_help: str = "use the built-in simulator",
             host_help: str = "the MG400's address (ports, camera and dial from the station file)",
             required: bool = True) -> None:
    """`--sim` or `--host`, the station file and its port overrides, and the simulated robot."""
    where = p.add_mutually_exclusive_group(required=required)
    where.add_argument("--sim", action="store_true", help=sim_help)
    where.add_argument("--host", help=host_help)
    add_station(p)
    p.add_argument("--seed", type=whole(0), default=None, help="simulated robot for a new session (default 0)")


def plain_name(what: str):
    """An argument type: a name that may become a file name (escaping.file_name)."""
    def parse(text: str) -> str:
        try:
            return file_name(text, what)
        except MgtuiError as exc:
            raise argparse.ArgumentTypeError(exc.what) from None
    return parse


def output_file(text: str) -> Path:
    """An argument type: the path of a file to write; `out/` names a folder, so it is refused, not
    written as the file `out`."""
    if text.endswith(("/", "/.", "/..")) or text in ("", ".", ".."):
        raise argparse.ArgumentTypeError(f"{text!r} names a folder: give the name of the file to write in it")
    return Path(text)


def add_replace(p: argparse.ArgumentParser, what: str = "write over the output if it exists (else refused)") -> None:
    """--replace: the one way every command is told to write over an output that exists."""
    p.add_argument("--replace", action="store_true", help=what)


def add_station(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", type=Path, help="station file (default ./mgtui.toml if present)")
    p.add_argument("--dashboard-port", type=PORT, help="override the station's dashboard port (29999)")
    p.add_argument("--motion-port", type=PORT, help="override the station's motion port (30003)")
    p.add_argument("--feedback-port", type=PORT, help="override the station's feedback port (30004)")


def add_frame_dots(p: argparse.ArgumentParser, when: str = "", x_dot: str = "the last dot of row 0") -> None:
    p.add_argument("--origin", type=point, metavar="X,Y,Z", help=f"{when}rough TCP position over dot (0, 0), mm")
    p.add_argument("--x-point", type=point, metavar="X,Y,Z", help=f"{when}rough TCP position over {x_dot}, mm")


def target(args, **simulator) -> Simulator | Mg400:
    """The cell the options name: the simulator (with `simulator`'s settings) or an MG400."""
    if getattr(args, "sim", False):
        kind, n = getattr(args, "fault", None) or (None, None)
        faults = SimFaults(alarm_after_moves=n if kind == "alarm" else None,
                           link_drop_after_moves=n if kind == "link" else None)
        return Simulator(seed=getattr(args, "seed", None), faults=faults,
                         seconds_per_move=getattr(args, "seconds_per_move", 0.0), **simulator)
    ports = {"dashboard": args.dashboard_port, "motion": args.motion_port, "feedback": args.feedback_port}
    return Mg400(args.host, ports, manual_dial=getattr(args, "manual", False))


def person(args, on_terminal: bool = True) -> Person:
    """The technician at a real cell as the command line stands in for them: the jogged frame poses
    given as options, every other question asked on the terminal (`on_terminal`; the terminal app
    owns its screen and asks nothing this way)."""
    origin, x_point = getattr(args, "origin", None), getattr(args, "x_point", None)
    if x_point and not origin:
        raise MgtuiError("--x-point without --origin", "jog over the frame's origin dot too and give its pose")
    ask = (lambda prompt: input(f"{prompt}: ")) if on_terminal else None
    return Person(ask, (origin, x_point), "--origin and --x-point")


def station(args) -> Station:
    return load_station(getattr(args, "config", None))


def open_cell_for(args, station: Station, fixture: str = BOARD, **simulator) -> Cell:
    """The cell the command's options name, built from `station` and connected."""
    return open_cell(target(args, **simulator), station, fixture=fixture, person=person(args))
