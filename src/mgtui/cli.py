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
    ap.add_argument("--sim", action="store_true", help="open the terminal app on the built-in simulator")
    ap.add_argument("--seed", type=int, default=0, help="simulated robot (with --sim; default 0)")
    ap.add_argument("--session", type=Path, help="session directory to open or resume (with --sim)")
    ap.add_argument("--camera", type=int, default=0, metavar="BINNING",
                    help="with --sim: measure from rendered camera images at this binning (e.g. 2); "
                         "default 0, a direct probe")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND")

    g = sub.add_parser("gather", help="teach the board frame and gather the grid (or resume a session)")
    g.add_argument("--sim", action="store_true", required=True, help="use the built-in simulator")
    g.add_argument("--seed", type=int, default=None, help="simulated robot for a new session (default 0)")
    g.add_argument("--session", type=Path, required=True, help="session directory (created, or resumed)")
    g.add_argument("--cols", type=int, default=26)
    g.add_argument("--rows", type=int, default=11)
    g.add_argument("--pitch", type=float, default=15.0, help="dot pitch in mm")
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
    k.add_argument("--sim", action="store_true", required=True, help="use the built-in simulator")
    k.add_argument("--seed", type=int, default=None, help="simulated robot for a new session (default 0)")
    k.add_argument("--session", type=Path, required=True, help="session directory (created, or resumed)")
    k.add_argument("--profile", action="append", default=[], metavar="[NAME=]PATH",
                   help="a profile to test (repeat for several; NAME defaults to the profile's name)")

    p = sub.add_parser("points", help="export a session's points as CSV")
    p.add_argument("session", type=Path)
    p.add_argument("-o", "--output", type=Path, required=True)
    return ap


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
    if not args.sim:
        print("mgtui: error: no robot given — use `mgtui --sim` for the built-in simulator "
              "(real MG400 support arrives with the hardware release)", file=sys.stderr)
        return EXIT_FAILURE
    from mgtui.tui.app import MgtuiApp

    session = args.session or Path("sessions") / datetime.now().strftime("sim-%Y%m%d-%H%M%S")
    MgtuiApp(session_dir=session, seed=args.seed, camera_binning=args.camera).run(mouse=False)
    return 0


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
    from mgtui.cli_progress import StderrProgress
    from mgtui.procedures.repeatability import repeatability_pass
    from mgtui.procedures.settings import GatherSettings
    from mgtui.procedures.sim_workflow import sim_gather, sim_probe

    settings = GatherSettings(cols=args.cols, rows=args.rows, pitch_mm=args.pitch,
                              threshold_mm=args.threshold, max_moves=args.max_moves, planes_dz_mm=args.planes,
                              camera_binning=args.camera)
    session, cell = _open_sim_session(args, settings)
    cancel = threading.Event()
    with session:
        summary = sim_gather(cell, session, cancel, StderrProgress("gathering"))
        print(f"gathered {summary.points} points into {session.path} ({summary.gathered_now} this run, "
              f"{summary.moves_mean:.2f} landings per point, {summary.not_converged} not converged)")
        if args.repeatability:
            probe = sim_probe(cell, session, settings, cell.robot.pose())
            n = repeatability_pass(cell.robot, probe, session, cancel=cancel,
                                   progress=StderrProgress("repeatability"))
            print(f"repeatability pass: {n} points")
    return 0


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
    from mgtui.procedures.sim_workflow import open_sim_comparator
    from mgtui.report import comparator_report
    from mgtui.runtime import load_profile

    profiles = {}
    for spec in args.profile:
        name, _, path = spec.rpartition("=")
        profile = load_profile(path)
        profiles[name or profile.name] = profile
    session, cell, gauge = open_sim_comparator(args.session, args.seed, PlateSpec(), ComparatorSettings(),
                                               args.command)
    with session:
        plate = PlateSpec.from_manifest(session.manifest["plate"])
        settings = ComparatorSettings.from_manifest(session.manifest["comparator"])
        run_comparator(cell.robot, gauge, session, plate, settings, profiles, progress=StderrProgress("comparator"))
        print(comparator_report(session))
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
            "camera": cmd_camera, "comparator": cmd_comparator}
