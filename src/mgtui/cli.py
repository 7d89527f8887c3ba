"""The `mgtui` command: `mgtui --sim` opens the terminal app; subcommands work headless.

Results go to stdout, progress to stderr; any failure exits non-zero with one line.
"""

from __future__ import annotations

import argparse
import sys
from datetime import datetime
from pathlib import Path

from mgtui import cli_cell, cli_data
from mgtui.errors import Cancelled, MgtuiError

EXIT_FAILURE = 1
EXIT_CANCELLED = 130


def _point(text: str) -> tuple[float, float, float]:
    parts = text.split(",")
    try:
        values = tuple(float(v) for v in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not x,y,z in mm") from None
    if len(values) != 3:
        raise argparse.ArgumentTypeError(f"{text!r} is not x,y,z in mm")
    return values  # type: ignore[return-value]


def _pair(text: str) -> tuple[float, float]:
    try:
        a, b = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not two numbers a,b") from None
    return a, b


def _fault(text: str):
    kind, _, n = text.partition("@")
    if kind not in ("alarm", "link") or not n.isdigit():
        raise argparse.ArgumentTypeError(f"{text!r}: use alarm@N or link@N (N = move number)")
    return kind, int(n)


def _floats(text: str) -> tuple[float, ...]:
    try:
        return tuple(float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a comma-separated list of numbers") from None


def build_parser() -> argparse.ArgumentParser:
    from mgtui.correction.methods import METHODS
    from mgtui.devices.sim import CAMERA_MOUNT_MM
    from mgtui.procedures.export import AUTO

    ap = argparse.ArgumentParser(prog="mgtui", description="Measure and compensate the absolute positioning "
                                 "error of a Dobot MG400 with a flange camera and a circle-grid board.")
    face = ap.add_mutually_exclusive_group()
    face.add_argument("--sim", action="store_true", help="open the terminal app on the built-in simulator")
    face.add_argument("--host", help="open the terminal app on the MG400 at this address (see --config)")
    ap.add_argument("--seed", type=int, default=0, help="simulated robot (with --sim; default 0)")
    ap.add_argument("--session", type=Path, help="session directory to open or resume")
    ap.add_argument("--camera", type=int, default=0, metavar="BINNING",
                    help="with --sim: measure from rendered camera images at this binning (e.g. 2); "
                         "default 0, a direct probe")
    ap.add_argument("--config", type=Path, help="with --host: station file (default ./mgtui.toml if present)")
    _frame_dot_options(ap, "with --host, a new session: ")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND")

    g = sub.add_parser("gather", help="teach the board frame and gather the grid (or resume a session)",
                       description="Gather on the simulator (--sim) or on an MG400 (--host, or the station file's "
                       "[robot] host). On a real cell, jog the camera over dot (0, 0) and over the last dot of "
                       "row 0 with the pendant and give both poses (--origin, --x-point) for a new session.")
    where = g.add_mutually_exclusive_group(required=True)
    where.add_argument("--sim", action="store_true", help="use the built-in simulator")
    where.add_argument("--host", help="the MG400's address (ports and camera from the station file)")
    _station_options(g)
    _frame_dot_options(g)
    g.add_argument("--seed", type=int, default=None, help="simulated robot for a new session (default 0)")
    g.add_argument("--session", type=Path, required=True, help="session directory (created, or resumed)")
    g.add_argument("--cols", type=int, default=None, help="dot columns (default: the station's board, 26)")
    g.add_argument("--rows", type=int, default=None, help="dot rows (default: the station's board, 11)")
    g.add_argument("--pitch", type=float, default=None, help="dot pitch in mm (default: the station's board, 15)")
    g.add_argument("--threshold", type=float, default=0.02, help="re-centre until under this, mm")
    g.add_argument("--max-moves", type=int, default=6, help="landings per dot at most")
    g.add_argument("--planes", type=_floats, default=(0.0,), metavar="DZ,DZ,...",
                   help="heights above the taught plane to gather at, mm (e.g. 0,10,20; default 0)")
    g.add_argument("--repeatability", action="store_true", help="then return to every point (thesis §4.4.2)")
    g.add_argument("--camera", type=int, default=0, metavar="BINNING",
                   help="measure from rendered camera images at this binning (1: the full 2592 × 1944 "
                        "sensor, 2 or 4 for speed); default 0, a direct probe")
    g.add_argument("--tool", type=_point, metavar="X,Y,Z",
                   help="camera TCP in the flange frame, mm, as `mgtui camera tcp` measured it "
                        "(new sessions; default the nominal 59.45,4.905,0)")
    g.add_argument("--fault", type=_fault, help="simulate a fault: alarm@N or link@N")
    g.add_argument("--seconds-per-move", type=float, default=0.0,
                   help="pace the simulated arm like a real one (default: instant)")

    method_help = "".join(f"\n  {k:<13} {v.description}" for k, v in METHODS.items())
    method_help += f"\n  {AUTO:<13} the best of these by `mgtui compare`, with the reason kept in the profile"
    f = sub.add_parser("fit", help="fit a correction and export a profile",
                       formatter_class=argparse.RawDescriptionHelpFormatter,
                       description="Fit a correction to a session or a points CSV.\n\nmethods:" + method_help)
    f.add_argument("source", type=Path, help="a session directory or a points CSV")
    f.add_argument("--method", choices=[*METHODS, AUTO], default="bilinear", metavar="METHOD",
                   help="one of the methods below (default bilinear)")
    f.add_argument("-o", "--output", type=Path, required=True, help="profile file to write (.toml)")
    _source_options(f)
    f.add_argument("--height-band", type=float, default=None,
                   help="mm beyond the gathered planes still accepted (default 25 for one plane, 2 for several)")

    c = sub.add_parser("compare", help="cross-validate every method on held-out points")
    c.add_argument("source", type=Path, help="a session directory or a points CSV")
    c.add_argument("--stride", type=int, default=2, help="train on every Nth row and column (default 2)")
    c.add_argument("--study", action="store_true", help="also thin the grid out: error against points used")
    _source_options(c)

    a = sub.add_parser("apply", help="correct points with a profile")
    a.add_argument("profile", type=Path)
    a.add_argument("points", nargs="*", type=_point, metavar="x,y,z", help="desired TCP positions, mm")
    a.add_argument("--csv", type=Path, help="read x,y,z rows from this CSV (header optional)")
    a.add_argument("--frame", nargs=2, type=_point, metavar=("ORIGIN", "XPOINT"),
                   help="points are in the frame taught by these two points (iterative counter-correction)")
    a.add_argument("--translated", type=_point, metavar="ORIGIN",
                   help="points are in the gathering frame slid to this taught origin (fixed offset)")
    a.add_argument("--extrapolate", action="store_true", help="extend the edge cells beyond the mapped area")

    r = sub.add_parser("report", help="print a session's tables")
    r.add_argument("session", type=Path)

    t = sub.add_parser("test", help="test a profile on the simulated board after moving it")
    t.add_argument("--sim", action="store_true", required=True)
    t.add_argument("--session", type=Path, required=True)
    t.add_argument("--profile", type=Path, required=True)
    t.add_argument("--name", default="test", help="name of this test in the session")
    t.add_argument("--shift", type=_pair, default=(7.3, 4.1), help="slide the board by dx,dy mm along its axes")
    t.add_argument("--x-dot", type=_pair, metavar="COL,ROW",
                   help="teach the test frame's x axis on this dot (iterative counter-correction); "
                        "without it only the origin is taught (fixed offset)")

    cam = sub.add_parser("camera", help="square the camera to the board, then measure its TCP",
                         description="Camera set-up on the simulator. `orient` reads the mount's tilt from the "
                         "dot pattern and says which way to turn it (exit 2 while it is over the threshold); "
                         "`tcp` teaches the board frame and measures the camera's TCP at five places and three "
                         "turns, then sets it as the robot's tool. Both are journaled in the session.")
    cam.add_argument("step", choices=("orient", "tcp"))
    where = cam.add_mutually_exclusive_group(required=True)
    where.add_argument("--sim", action="store_true", help="use the built-in simulator")
    where.add_argument("--host", help="the MG400's address (camera from the station file); orient checks where "
                       "the camera is now, tcp needs --origin and --x-point")
    _station_options(cam)
    _frame_dot_options(cam, "tcp on a cell: ")
    cam.add_argument("--seed", type=int, default=None, help="simulated robot for a new session (default 0)")
    cam.add_argument("--session", type=Path, required=True, help="session directory (created, or resumed)")
    cam.add_argument("--binning", type=int, default=2, help="camera binning (default 2)")
    cam.add_argument("--mount", type=_point, default=CAMERA_MOUNT_MM, metavar="X,Y,Z",
                     help="the simulated camera's true offset from the flange, mm (hidden from the procedure)")
    cam.add_argument("--tilt", type=_pair, default=(0.0, 0.0), metavar="TX,TY",
                     help="the simulated mount's tilt about the flange's x and y axes, degrees")
    cam.add_argument("--threshold", type=float, default=0.05, help="orient: tilt accepted, degrees")

    k = sub.add_parser("comparator", help="dial-gauge test on the milled plate, with and without corrections",
                       description="The comparator test (thesis §5.9–5.12) on the simulator: teach the plate frame "
                       "with the gauge, then press every spot's faces with no correction and with each profile, "
                       "and print the tables side by side. A stopped test resumes with the same command.")
    where = k.add_mutually_exclusive_group(required=True)
    where.add_argument("--sim", action="store_true", help="use the built-in simulator and its gauge")
    where.add_argument("--host", help="the MG400's address (plate, tools and dial from the station file)")
    _station_options(k)
    k.add_argument("--manual", action="store_true", help="with --host: type the readings in instead of the serial dial")
    k.add_argument("--seed", type=int, default=None, help="simulated robot for a new session (default 0)")
    k.add_argument("--session", type=Path, required=True, help="session directory (created, or resumed)")
    k.add_argument("--profile", action="append", default=[], metavar="[NAME=]PATH",
                   help="a profile to test (repeat for several; NAME defaults to the profile's name)")

    fr = sub.add_parser("fake-robot", help="serve a simulated MG400 (and DobotVisionStudio) on TCP ports",
                        description="A protocol-faithful fake MG400 on loopback with a simulated arm behind it, "
                        "and a fake DVS that answers its trigger with the dot under the simulated camera. "
                        "Everything that talks to a real cell can run against it. Stop it with Ctrl-C.")
    fr.add_argument("--seed", type=int, default=0, help="simulated robot (default 0)")
    fr.add_argument("--host", default="127.0.0.1")
    fr.add_argument("--dashboard-port", type=int, default=29999)
    fr.add_argument("--motion-port", type=int, default=30003)
    fr.add_argument("--feedback-port", type=int, default=30004)
    fr.add_argument("--dvs-port", type=int, default=7930)
    fr.add_argument("--gauge-port", type=int, default=7931, help="the fake dial gauge (socket://host:port)")
    fr.add_argument("--dvs-pixels", action="store_true",
                    help="the fake DVS reports x;y;radius in pixels (the thesis's flow) instead of millimetres")
    fr.add_argument("--split-replies", action="store_true", help="send every reply in pieces of a few bytes")
    fr.add_argument("--fault", type=_fault, help="simulate a fault on the arm: alarm@N (link@N drops the dashboard)")
    fr.add_argument("--write-config", type=Path, metavar="PATH", help="write a station file for this fake cell")

    pr = sub.add_parser("probe", help="check that a robot, camera or dial gauge answers",
                        description="`probe robot` prints mode, pose, joints and alarms (`--move-test`: enable, "
                        "move the TCP up 1 mm and back, print the change); `probe camera` takes one measurement; "
                        "`probe dial` one reading (`--list`: the serial ports). Exit 0 when all is well; "
                        "otherwise one line naming the fault.")
    pr.add_argument("device", choices=("robot", "camera", "dial"))
    _station_options(pr)
    pr.add_argument("--host", help="robot: the MG400's address")
    pr.add_argument("--move-test", action="store_true", help="robot: enable and move 1 mm up and back")
    pr.add_argument("--clear-alarm", action="store_true",
                    help="robot: after fixing the cause, clear the alarms (ClearError, Continue)")
    pr.add_argument("--port", help="dial: serial port or pyserial URL")
    pr.add_argument("--format", choices=("mitutoyo", "id-h", "sylvac"), help="dial: reply format")
    pr.add_argument("--list", action="store_true", help="dial: list the serial ports")

    p = sub.add_parser("points", help="export a session's points as CSV")
    p.add_argument("session", type=Path)
    p.add_argument("-o", "--output", type=Path, required=True)
    return ap


def _frame_dot_options(p: argparse.ArgumentParser, when: str = "") -> None:
    p.add_argument("--origin", type=_point, metavar="X,Y,Z", help=f"{when}rough TCP position over dot (0, 0), mm")
    p.add_argument("--x-point", type=_point, metavar="X,Y,Z",
                   help=f"{when}rough TCP position over the last dot of row 0, mm")


def _station_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", type=Path, help="station file (default ./mgtui.toml if present)")
    p.add_argument("--dashboard-port", type=int, help="override the station's dashboard port (29999)")
    p.add_argument("--motion-port", type=int, help="override the station's motion port (30003)")
    p.add_argument("--feedback-port", type=int, help="override the station's feedback port (30004)")


def _source_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--plane", type=int, help="fit only this plane (a session's plane number or a CSV's label)")
    p.add_argument("--tool", type=_point, metavar="X,Y,Z", help="for a CSV: the TCP the points were measured with")
    p.add_argument("--r", type=float, dest="r_deg", help="for a CSV: the tool orientation kept, degrees")


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if args.command is None:
            return _tui(args)
        return COMMANDS[args.command](args)
    except Cancelled as exc:
        print(f"mgtui: {exc}", file=sys.stderr)
        return EXIT_CANCELLED
    except KeyboardInterrupt:
        print("mgtui: interrupted — everything recorded is in the session; run the same command to resume",
              file=sys.stderr)
        return EXIT_CANCELLED
    except BrokenPipeError:          # the reader (e.g. `| head`) has gone: nothing left to tell it
        sys.stdout = None
        return EXIT_FAILURE
    except (MgtuiError, ValueError, OSError) as exc:
        print(f"mgtui: error: {exc}", file=sys.stderr)
        return EXIT_FAILURE


def _tui(args) -> int:
    if not (args.sim or args.host):
        print("mgtui: error: no robot given — `mgtui --sim` for the built-in simulator, "
              "`mgtui --host ADDRESS` for an MG400", file=sys.stderr)
        return EXIT_FAILURE
    from mgtui.tui.app import MgtuiApp

    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    if args.host:
        from mgtui.connect import Mg400Run
        from mgtui.station import load_station

        session = args.session or Path("sessions") / f"cell-{stamp}"
        run = Mg400Run(session, load_station(args.config), args.host, guesses=cli_cell.frame_dot_guesses(args))
    else:
        from mgtui.procedures.settings import GatherSettings
        from mgtui.procedures.sim_workflow import SimRun

        session = args.session or Path("sessions") / f"sim-{stamp}"
        run = SimRun(session, args.seed, GatherSettings(camera_binning=args.camera),
                     seconds_per_move=SIM_SECONDS_PER_MOVE)
    MgtuiApp(run).run(mouse=False)
    return 0


SIM_SECONDS_PER_MOVE = 0.01
"""The terminal app paces the simulated arm so a gathering can be watched (and cancelled)."""


COMMANDS = {"gather": cli_cell.cmd_gather, "test": cli_cell.cmd_test, "camera": cli_cell.cmd_camera,
            "comparator": cli_cell.cmd_comparator, "fake-robot": cli_cell.cmd_fake_robot, "probe": cli_cell.cmd_probe,
            "fit": cli_data.cmd_fit, "compare": cli_data.cmd_compare, "apply": cli_data.cmd_apply,
            "report": cli_data.cmd_report, "points": cli_data.cmd_points}
