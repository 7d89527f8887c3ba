"""The `mgtui` command: `mgtui --sim` opens the terminal app; subcommands work headless.

Results go to stdout, progress to stderr; any failure exits non-zero with one line.
"""

from __future__ import annotations

import argparse
import sys
import threading
from datetime import datetime
from pathlib import Path

from mgtui.errors import Cancelled, MgtuiError

EXIT_FAILURE = 1
EXIT_CANCELLED = 130
EXIT_ADJUST = 2
"""`camera orient`: the mount is over the tilt threshold; adjust it and run again."""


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
    ap.add_argument("--origin", type=_point, metavar="X,Y,Z",
                    help="with --host, a new session: rough TCP position over dot (0, 0), mm")
    ap.add_argument("--x-point", type=_point, metavar="X,Y,Z",
                    help="with --host, a new session: rough TCP position over the last dot of row 0")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND")

    g = sub.add_parser("gather", help="teach the board frame and gather the grid (or resume a session)",
                       description="Gather on the simulator (--sim) or on an MG400 (--host, or the station file's "
                       "[robot] host). On a real cell, jog the camera over dot (0, 0) and over the last dot of "
                       "row 0 with the pendant and give both poses (--origin, --x-point) for a new session.")
    where = g.add_mutually_exclusive_group(required=True)
    where.add_argument("--sim", action="store_true", help="use the built-in simulator")
    where.add_argument("--host", help="the MG400's address (ports and camera from the station file)")
    _station_options(g)
    g.add_argument("--origin", type=_point, metavar="X,Y,Z", help="rough TCP position over dot (0, 0), mm")
    g.add_argument("--x-point", type=_point, metavar="X,Y,Z", help="rough TCP position over the last dot of row 0")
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
    cam.add_argument("--sim", action="store_true", required=True, help="use the built-in simulator")
    cam.add_argument("--seed", type=int, default=None, help="simulated robot for a new session (default 0)")
    cam.add_argument("--session", type=Path, required=True, help="session directory (created, or resumed)")
    cam.add_argument("--binning", type=int, default=2, help="camera binning (default 2)")
    cam.add_argument("--mount", type=_point, default=(60.2, 4.3, 0.0), metavar="X,Y,Z",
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
        from mgtui.core.kinematics import Pose
        from mgtui.station import load_station

        session = args.session or Path("sessions") / f"cell-{stamp}"
        guesses = (Pose(*args.origin, 0.0), Pose(*args.x_point, 0.0)) if args.origin and args.x_point else None
        run = Mg400Run(session, load_station(args.config), args.host, guesses=guesses)
    else:
        from mgtui.procedures.sim_workflow import SimRun

        session = args.session or Path("sessions") / f"sim-{stamp}"
        run = SimRun(session, args.seed, args.camera, seconds_per_move=SIM_SECONDS_PER_MOVE)
    MgtuiApp(run).run(mouse=False)
    return 0


SIM_SECONDS_PER_MOVE = 0.01
"""The terminal app paces the simulated arm so a gathering can be watched (and cancelled)."""


def _open_sim_session(args, settings=None):
    from mgtui.devices.sim import SimFaults
    from mgtui.procedures.sim_workflow import open_sim_session

    faults = SimFaults()
    if getattr(args, "fault", None):
        kind, n = args.fault
        faults = SimFaults(alarm_after_moves=n) if kind == "alarm" else SimFaults(link_drop_after_moves=n)
    return open_sim_session(args.session, getattr(args, "seed", None), settings, args.command, faults,
                            getattr(args, "seconds_per_move", 0.0))


def cmd_gather(args) -> int:
    from mgtui.procedures.settings import GatherSettings
    from mgtui.station import load_station

    board = load_station(args.config).board if args.host else None
    settings = GatherSettings(cols=args.cols or (board.cols if board else 26),
                              rows=args.rows or (board.rows if board else 11),
                              pitch_mm=args.pitch or (board.pitch_mm if board else 15.0),
                              threshold_mm=args.threshold, max_moves=args.max_moves, planes_dz_mm=args.planes,
                              camera_binning=args.camera)
    return _gather_on_mg400(args, settings) if args.host else _gather_on_sim(args, settings)


def _gather_on_sim(args, settings) -> int:
    from mgtui.cli_progress import StderrProgress
    from mgtui.procedures.sim_workflow import sim_gather, sim_probe

    session, cell = _open_sim_session(args, settings)
    cancel = threading.Event()
    with session:
        summary = sim_gather(cell, session, cancel, StderrProgress("gathering"))
        _print_gathered(session, summary)
        if args.repeatability:
            _repeatability(cell.robot, sim_probe(cell, session, settings, cell.robot.pose()), session, cancel)
    return 0


def _gather_on_mg400(args, settings) -> int:
    from mgtui.cli_progress import StderrProgress
    from mgtui.connect import open_probe, open_robot
    from mgtui.core.kinematics import Pose
    from mgtui.procedures.cell_workflow import gather_session, mapped_probe, open_cell_session
    from mgtui.station import load_station

    station = load_station(args.config)
    robot = open_robot(station, args.host, _ports(args))
    guesses = None
    if args.origin or args.x_point:
        if not (args.origin and args.x_point):
            raise MgtuiError("give both --origin and --x-point", "jog over both frame dots and note their poses")
        guesses = (Pose(*args.origin, settings.r_deg), Pose(*args.x_point, settings.r_deg))
    record = {"kind": "mg400", "host": robot.host, "name": robot.name}
    session = open_cell_session(args.session, record, settings.to_manifest(), "gather")
    cancel = threading.Event()
    with session, robot.connect():
        robot.enable()
        probe = open_probe(station, settings.pitch_mm, station.board.dot_diameter_mm / 2)
        summary = gather_session(robot, lambda pose: mapped_probe(probe, robot, session, pose), session, guesses,
                                 cancel, StderrProgress("gathering"))
        _print_gathered(session, summary)
        if args.repeatability:
            _repeatability(robot, probe, session, cancel)
    return 0


def _print_gathered(session, summary) -> None:
    print(f"gathered {summary.points} points into {session.path} ({summary.gathered_now} this run, "
          f"{summary.moves_mean:.2f} landings per point, {summary.not_converged} not converged)")


def _repeatability(robot, probe, session, cancel) -> None:
    from mgtui.cli_progress import StderrProgress
    from mgtui.procedures.repeatability import repeatability_pass

    n = repeatability_pass(robot, probe, session, cancel=cancel, progress=StderrProgress("repeatability"))
    print(f"repeatability pass: {n} points")


def _ports(args) -> dict:
    return {"dashboard": args.dashboard_port, "motion": args.motion_port, "feedback": args.feedback_port}


def cmd_test(args) -> int:
    from mgtui.cli_progress import StderrProgress
    from mgtui.procedures.frame import frame_record
    from mgtui.procedures.settings import GatherSettings
    from mgtui.procedures.sim_workflow import frame_guesses, sim_probe
    from mgtui.procedures.test_run import test_run
    from mgtui.report import test_tables
    from mgtui.runtime import load_profile

    profile = load_profile(args.profile)
    session, cell = _open_sim_session(args)
    with session:
        settings = GatherSettings.from_manifest(session.manifest)
        cell.move_board(args.shift)
        x_dot = tuple(int(v) for v in args.x_dot) if args.x_dot else None
        dots = ((0, 0), x_dot)
        phase = f"test:{args.name}"
        guesses = None if frame_record(session, phase) else frame_guesses(cell, settings, dots)
        probe = sim_probe(cell, session, settings, guesses[0] if guesses else cell.robot.pose())
        test_run(cell.robot, probe, session, phase, profile, guesses, dots, progress=StderrProgress("test"))
        print(test_tables(session, phase))
    return 0


def _tool(args):
    from mgtui.core.kinematics import Tool

    return Tool(*args.tool) if args.tool else None


def cmd_fit(args) -> int:
    from mgtui.procedures.export import export_profile
    from mgtui.report import profile_summary

    profile = export_profile(args.source, args.output, args.method, plane=args.plane,
                             height_band_mm=args.height_band, tool=_tool(args), r_deg=args.r_deg)
    print(f"wrote {args.output}: {profile_summary(profile)}")
    if "selection" in profile.meta:
        print(profile.meta["selection"]["report"])
    return 0


def cmd_compare(args) -> int:
    from mgtui.correction.compare import subsample_study
    from mgtui.procedures.export import compare, load_source

    print(compare(args.source, args.plane, _tool(args), args.r_deg, args.stride))
    if args.study:
        src = load_source(args.source, args.plane, _tool(args), args.r_deg)
        print("\nmean held-out error (mm) against the points trained on:")
        for method, rows in subsample_study(src.points, src.ctx).items():
            print(f"  {method:<13}" + "  ".join(f"{n:>4} pts {e:.3f}" for n, e in rows))
    return 0


def cmd_apply(args) -> int:
    import numpy as np

    from mgtui.runtime import load_profile

    profile = load_profile(args.profile)
    pts = list(args.points)
    if args.csv:
        pts += _read_xyz_csv(args.csv)
    if not pts:
        raise MgtuiError("no points given", "pass x,y,z arguments or --csv FILE")
    if args.frame and args.translated:
        raise MgtuiError("--frame and --translated are two different frames", "give one of them")
    if args.frame:
        target = profile.frame(*args.frame, extrapolate=args.extrapolate)
        out = target.correct_many(np.array(pts))
    elif args.translated:
        out = profile.translated_frame(args.translated, extrapolate=args.extrapolate).correct_many(np.array(pts))
    else:
        out = profile.correct_many(np.array(pts), extrapolate=args.extrapolate)
    print("desired_x,desired_y,desired_z,command_x,command_y,command_z")
    for p, c in zip(pts, out, strict=True):
        print(",".join(f"{v:.4f}" for v in (*p, *c)))
    return 0


def _read_xyz_csv(path: Path) -> list[tuple[float, float, float]]:
    from mgtui.errors import FileFormatError

    out = []
    for n, line in enumerate(path.read_text(encoding="utf-8-sig").splitlines(), start=1):
        cells = [c.strip() for c in line.split(",")]
        if not line.strip() or (n == 1 and not _is_number(cells[0])):
            continue
        if len(cells) < 3 or not all(_is_number(c) for c in cells[:3]):
            raise FileFormatError(path, f"line {n}", f"expected x,y,z in mm, found {line.strip()!r}")
        out.append(tuple(float(c) for c in cells[:3]))
    return out


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def cmd_report(args) -> int:
    from mgtui.report import session_report
    from mgtui.storage.session import Session

    with Session.open(args.session) as session:
        print(session_report(session))
    return 0


def cmd_camera(args) -> int:
    from mgtui.cli_progress import StderrProgress
    from mgtui.core.camera import CameraModel, Mount
    from mgtui.core.kinematics import Pose
    from mgtui.devices.camera import SimCamera
    from mgtui.procedures.camera_probe import CameraProbe
    from mgtui.procedures.camera_setup import board_tcp, orientation_check
    from mgtui.procedures.settings import GatherSettings
    from mgtui.procedures.cell_workflow import train_dots
    from mgtui.procedures.sim_workflow import frame_guesses
    from mgtui.report import tcp_report

    settings = GatherSettings(camera_binning=args.binning)
    session, cell = _open_sim_session(args, settings)
    with session:
        settings = GatherSettings.from_manifest(session.manifest)
        mount = Mount(args.mount, tilt_x_deg=args.tilt[0], tilt_y_deg=args.tilt[1])
        probe = CameraProbe(SimCamera(cell, CameraModel().binned(args.binning), mount), settings.pitch_mm,
                            cell.board.spec.dot_diameter_mm / 2)
        origin, x_point = frame_guesses(cell, settings, train_dots(settings))
        if args.step == "orient":
            cell.robot.set_tool(settings.tool)
            corner = cell.jog_over_dot(5, 3, settings.plane_z_mm)
            diagonal = cell.jog_over_dot(6, 4, settings.plane_z_mm)
            centre = Pose((corner.x_mm + diagonal.x_mm) / 2, (corner.y_mm + diagonal.y_mm) / 2,
                          settings.plane_z_mm, 0.0)
            o = orientation_check(cell.robot, probe, session, centre, args.threshold)
            print(f"tilt about the flange's x axis {o.tilt_x_deg:+.3f}°, y axis {o.tilt_y_deg:+.3f}°: {o.advice}")
            return 0 if o.ok else EXIT_ADJUST
        probe.calibrate_axes(cell.robot, origin)
        res = board_tcp(cell.robot, probe, session, settings, (origin, x_point), settings.tool,
                        progress=StderrProgress("tcp"))
        print(tcp_report(res, settings.tool))
    return 0


def cmd_comparator(args) -> int:
    from mgtui.cli_progress import StderrProgress
    from mgtui.core.plate import PlateSpec
    from mgtui.procedures.comparator import ComparatorSettings, run_comparator
    from mgtui.report import comparator_report
    from mgtui.runtime import load_profile
    from mgtui.station import load_station

    profiles = {}
    for spec in args.profile:
        name, _, path = spec.rpartition("=")
        profile = load_profile(path)
        profiles[name or profile.name] = profile
    station = load_station(args.config)
    plate, settings = station.plate_spec(), station.comparator_settings()
    if args.sim:
        from mgtui.procedures.sim_workflow import open_sim_comparator

        session, cell, dial = open_sim_comparator(args.session, args.seed, plate, settings, args.command)
        robot, link, mount = cell.robot, None, lambda kind: None
    else:
        from mgtui.connect import open_dial, open_robot
        from mgtui.devices.dial import ManualDial
        from mgtui.procedures.cell_workflow import open_cell_session

        robot = link = open_robot(station, args.host, _ports(args))
        robot.envelope = station.envelope(plate.origin_mm[2], station.comparator.floor_clearance_mm)
        record = {"kind": "mg400", "host": robot.host, "name": robot.name}
        session = open_cell_session(args.session, record, {"comparator": settings.to_manifest(),
                                                           "plate": plate.to_manifest()}, "comparator")
        def mount(kind: str) -> None:
            how = "horizontally, plunger along the flange's x" if kind == "side" else "raised, plunger pointing down"
            input(f"mount the dial gauge {how}, then press Enter: ")

        d = station.dial
        dial = ManualDial(lambda prompt: input(f"{prompt}: "), d.range_mm, d.resolution_mm) if args.manual \
            else open_dial(station)
    with session:
        plate = PlateSpec.from_manifest(session.manifest["plate"])
        settings = ComparatorSettings.from_manifest(session.manifest["comparator"])
        if link is not None:
            link.connect()
            link.enable()
        try:
            run_comparator(robot, dial, session, plate, settings, profiles, progress=StderrProgress("comparator"),
                           mount=mount)
        finally:
            if link is not None:
                link.close()
            dial.close()
        print(comparator_report(session))
    return 0


def cmd_fake_robot(args) -> int:
    import signal

    from mgtui.devices.mg400.fake import FakeFaults, FakeMG400
    from mgtui.devices.sim import SimCell, SimFaults
    from mgtui.devices.sim.dvs_server import FakeDvs
    from mgtui.procedures.cell_workflow import train_dots
    from mgtui.procedures.settings import GatherSettings
    from mgtui.procedures.sim_workflow import frame_guesses

    from mgtui.core.kinematics import Tool

    kind, n = args.fault or (None, None)
    cell = SimCell.create(args.seed, faults=SimFaults(alarm_after_moves=n if kind == "alarm" else None), bare=True)
    settings = GatherSettings()
    origin, x_point = frame_guesses(cell, settings, train_dots(settings))
    cell.robot.set_tool(Tool())
    faults = FakeFaults(split_replies=args.split_replies, drop_dashboard_after=n if kind == "link" else None)
    ports = (args.dashboard_port, args.motion_port, args.feedback_port)
    with FakeMG400(cell, args.host, ports, faults) as fake:
        dvs = FakeDvs(cell.probe, fake.lock, args.host, args.dvs_port).start()
        try:
            if args.write_config:
                args.write_config.write_text(fake_station_toml(fake, dvs.port, cell), encoding="utf-8")
            print(f"fake MG400 (simulated robot {args.seed}) on {args.host}: dashboard {fake.ports[0]}, "
                  f"motion {fake.ports[1]}, feedback {fake.ports[2]}; fake DobotVisionStudio on {dvs.port}")
            print(f"frame dots: --origin {_xyz(origin)} --x-point {_xyz(x_point)}", flush=True)
            stop = threading.Event()
            signal.signal(signal.SIGTERM, lambda *_: stop.set())
            try:
                stop.wait()
            except KeyboardInterrupt:
                pass
        finally:
            dvs.stop()
    return 0


def _xyz(p) -> str:
    return f"{p.x_mm:.6f},{p.y_mm:.6f},{p.z_mm:.6f}"


def fake_station_toml(fake, dvs_port: int, cell) -> str:
    """A station file for a fake cell: its ports, its DVS (millimetre replies), its board."""
    import tomli_w

    return tomli_w.dumps({
        "robot": {"host": fake.host, "dashboard_port": fake.ports[0], "motion_port": fake.ports[1],
                  "feedback_port": fake.ports[2]},
        "camera": {"backend": "dvs", "host": fake.host, "port": dvs_port, "fields": ["dx_mm", "dy_mm", "height_mm"]},
        "board": {"surface_z_mm": float(cell.board.dot_mm(0, 0)[2])},
    })


def cmd_probe(args) -> int:
    from mgtui.station import load_station

    station = load_station(args.config)
    return {"robot": _probe_robot, "camera": _probe_camera, "dial": _probe_dial}[args.device](args, station)


def _probe_robot(args, station) -> int:
    from mgtui.connect import open_robot
    from mgtui.core.kinematics import Pose
    from mgtui.devices.mg400.codes import ROBOT_MODES

    robot = open_robot(station, args.host, _ports(args))
    with robot.connect():
        mode = robot.mode()
        print(f"{robot.name}: mode {mode} ({ROBOT_MODES.get(mode, 'unknown')})")
        p = robot.pose()
        print(f"pose x {p.x_mm:.3f} y {p.y_mm:.3f} z {p.z_mm:.3f} mm, r {p.r_deg:.3f}°")
        print("joints " + " ".join(f"J{i + 1} {v:.3f}°" for i, v in enumerate(robot.joints())))
        alarms = robot.alarms()
        print("alarms: " + ("; ".join(f"{a}: {m}" for a, m in alarms) if alarms else "none"))
        if alarms and args.clear_alarm:
            robot.clear_alarm()
            alarms = robot.alarms()
            print("cleared" if not alarms else "still: " + "; ".join(f"{a}: {m}" for a, m in alarms))
        if alarms:
            a, m = alarms[0]
            raise MgtuiError(f"{robot.name}: alarm {a}: {m}", "clear the cause, then the alarm, and probe again")
        if args.move_test:
            robot.enable()
            robot.move_to(Pose(p.x_mm, p.y_mm, p.z_mm + 1.0, p.r_deg))
            up = robot.pose()
            robot.move_to(p)
            back = robot.pose()
            print(f"move test: up {up.z_mm - p.z_mm:+.3f} mm, back to {back.z_mm - p.z_mm:+.3f} mm of the start")
    return 0


def _probe_camera(args, station) -> int:
    from mgtui.connect import open_camera, open_probe

    c = station.camera
    if c.backend == "dvs":
        probe = open_probe(station, station.board.pitch_mm, station.board.dot_diameter_mm / 2)
        fields = probe.link.ask()
        print(f"{probe.name}: {c.delimiter.join(fields)} ({', '.join(c.fields)})")
        return 0
    from mgtui.vision.detect import detect_all

    camera = open_camera(station)
    img = camera.grab()
    m = camera.model
    nominal = m.f_px * station.board.dot_diameter_mm / 2 / m.focus_distance_mm
    found = [d for d in detect_all(img, (0.6 * nominal, 1.6 * nominal)) if d.ok]
    print(f"{camera.name}: frame {img.shape[1]} × {img.shape[0]} {img.dtype}, {len(found)} whole dots in view")
    if not found:
        raise MgtuiError(f"{camera.name}: no dot in view", "put the camera over the board at the working height")
    return 0


def _probe_dial(args, station) -> int:
    if args.list:
        from serial.tools.list_ports import comports

        ports = comports()
        for p in ports:
            print(f"{p.device}: {p.description}" + (f" (VID {p.vid:04x} PID {p.pid:04x})" if p.vid else ""))
        if not ports:
            print("no serial ports")
        return 0
    from mgtui.connect import open_dial

    dial = open_dial(station, args.port, args.format)
    try:
        print(f"{dial.name}: {dial.read_mm():.4f} mm")
    finally:
        dial.close()
    return 0


def cmd_points(args) -> int:
    from mgtui.storage.points_csv import write_points_csv
    from mgtui.storage.session import Session, gathered_points

    with Session.open(args.session) as session:
        points = gathered_points(session)
    write_points_csv(args.output, points)
    print(f"wrote {points.count} points to {args.output}")
    return 0


COMMANDS = {"gather": cmd_gather, "fit": cmd_fit, "compare": cmd_compare, "apply": cmd_apply,
            "report": cmd_report, "test": cmd_test, "points": cmd_points,
            "camera": cmd_camera, "comparator": cmd_comparator, "fake-robot": cmd_fake_robot, "probe": cmd_probe}
