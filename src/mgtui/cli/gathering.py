"""`mgtui gather` and `mgtui test`: gather the board, then test a profile on the moved board."""

from __future__ import annotations

import sys
import threading
from dataclasses import replace
from pathlib import Path

from mgtui.cli import options
from mgtui.cli.progress import StderrProgress
from mgtui.escaping import one_line
from mgtui.procedures import frame, gather, moved_board, repeatability, verify
from mgtui.procedures.job import Job


def register(sub) -> None:
    g = sub.add_parser("gather", help="teach the board frame and gather the grid (or resume a session)",
                       description="Gather on the simulator (--sim) or on an MG400 (--host, or the station file's "
                       "[robot] host). On a real cell, jog the camera over dot (0, 0) and over the last dot of "
                       "row 0 with the pendant and give both poses (--origin, --x-point) for a new session.")
    options.add_cell(g)
    options.add_frame_dots(g)
    g.add_argument("--session", type=Path, required=True, help="session directory (created, or resumed)")
    g.add_argument("--cols", type=options.whole(2), default=None, help="dot columns (default: the station's board, 26)")
    g.add_argument("--rows", type=options.whole(2), default=None, help="dot rows (default: the station's board, 11)")
    g.add_argument("--pitch", type=options.finite(above=0), default=None, help="dot pitch in mm (default: the station's board, 15)")
    g.add_argument("--threshold", type=options.finite(above=0), default=0.02, help="re-centre until under this, mm")
    g.add_argument("--max-moves", type=options.whole(1), default=6, help="landings per dot at most")
    g.add_argument("--planes", type=options.heights, default=(0.0,), metavar="DZ,DZ,...",
                   help="heights above the taught plane to gather at, mm (e.g. 0,10,20; default 0)")
    subset = g.add_mutually_exclusive_group()
    subset.add_argument("--every", type=options.whole(1, 1000), metavar="K",
                        help="a new session: gather every K-th dot of each row and column from dot (0, 0) "
                             "(a lattice K pitches apart; default 1, every dot)")
    subset.add_argument("--dots", type=options.whole(1, 100_000), metavar="N",
                        help="a new session: gather a well-spread lattice of about N dots")
    subset.add_argument("--target-mm", type=options.finite(above=0), metavar="T",
                        help="start on a sparse lattice, check the profile on dots between, and gather finer "
                             "lattices until that check's mean error is within T mm (or every dot is in)")
    g.add_argument("--redo", type=options.dot, action="append", metavar="COL,ROW",
                   help="gather this dot again (every plane), e.g. one `fit` refused as an outlier; repeat for more")
    g.add_argument("--repeatability", action="store_true", help="then return to every point (thesis §4.4.2)")
    g.add_argument("--camera", type=options.whole(0, 8), default=0, metavar="BINNING",
                   help="simulator: measure from rendered camera images at this binning (1: the full "
                        "2592 × 1944 sensor, 2 or 4 for speed); default 0, a direct probe")
    g.add_argument("--tool", type=options.tool, metavar="X,Y,Z",
                   help="camera TCP in the flange frame, mm, for a new session (default: the one "
                        "`mgtui camera tcp` kept in the station file, else the nominal 59.45,4.905,0)")
    g.add_argument("--fault", type=options.fault, help="simulate a fault: alarm@N or link@N")
    g.add_argument("--seconds-per-move", type=options.finite(at_least=0), default=0.0,
                   help="pace the simulated arm like a real one (default: instant)")
    g.set_defaults(run=cmd_gather)

    t = sub.add_parser("test", help="test a profile on the board after moving it",
                       description="Move the board, teach its frame, and land on every dot uncorrected and "
                       "corrected (single landings, thesis §5.5–5.8). On the simulator the board is slid by "
                       "--shift; on a cell, move it when asked and give the jogged poses over its frame dots.")
    options.add_cell(t)
    options.add_frame_dots(t, "on a cell, the moved board: ", "the --x-dot dot")
    t.add_argument("--session", type=Path, required=True, help="the session the profile was gathered in")
    t.add_argument("--profile", type=Path, required=True, help="the profile to test")
    t.add_argument("--name", type=options.plain_name("test name"), default="test",
                   help="name of this test in the session (a plain name: letters, digits, - _ and spaces)")
    t.add_argument("--shift", type=options.pair, default=(7.3, 4.1),
                   help="simulator: slide the board by dx,dy mm along its axes (default 7.3,4.1)")
    t.add_argument("--x-dot", type=options.dot, metavar="COL,ROW",
                   help="teach the test frame's x axis on this dot (iterative counter-correction); "
                        "without it only the origin is taught (fixed offset)")
    t.set_defaults(run=cmd_test)

    v = sub.add_parser("verify", help="check a profile still holds, on a few dots instead of a full gathering",
                       description="With the board where it was gathered, re-centre on a few dots spread over the "
                       "map and compare each with what the profile predicts, beside the arm's repeatability "
                       "today. Exit 0 when the profile still holds, 3 when it no longer does.")
    options.add_cell(v)
    v.add_argument("profile", type=Path)
    v.add_argument("--session", type=Path, help="where to journal it (default sessions/verify-PROFILE-TIME)")
    v.add_argument("--dots", type=options.whole(1, 100), default=verify.DOTS,
                   help=f"about this many dots (default {verify.DOTS})")
    v.add_argument("--camera", type=options.whole(0, 8), default=0, metavar="BINNING",
                   help="simulator: measure from rendered camera images at this binning, as the gathering did "
                        "(default 0, the direct probe)")
    v.add_argument("--disturb", type=options.finite(), nargs="?", const=0.1, default=None, metavar="DEG",
                   help="simulator: shift the arm's J2 zero by DEG (default 0.1) since the profile, to see a "
                        "failing check")
    v.set_defaults(run=cmd_verify)


def cmd_gather(args) -> int:
    station = options.station(args)
    settings = station.gather_settings(cols=args.cols, rows=args.rows, pitch_mm=args.pitch,
                                       threshold_mm=args.threshold, max_moves=args.max_moves,
                                       planes_dz_mm=args.planes, camera_binning=args.camera, tool=args.tool)
    if args.every is not None or args.dots is not None:
        every = (args.every, args.every) if args.every is not None else \
            gather.steps_for(settings.cols, settings.rows, args.dots)
        settings = replace(settings, every=every)
    with options.open_cell_for(args, station) as cell, cell.session(args.session, args.command, gather=settings) as session:
        plan = f"to a checked mean error of {args.target_mm:g} mm, from a sparse lattice up" \
            if args.target_mm is not None else gather.plan_text(session.manifest.needs_gather())
        print(one_line(f"{session.path}: {plan}"), file=sys.stderr)
        job = Job(cell, session, threading.Event(), StderrProgress("gathering"))
        if args.redo:
            gather.redo(session, args.redo, "asked for with --redo")
        frame.run(job)
        if args.target_mm is not None:
            from mgtui.procedures import gather_target

            rounds = gather_target.run(job, args.target_mm)
            for r in rounds:
                print(one_line(r.text()))
        summary = gather.run(job)
        print(one_line(f"gathered {summary.points} points into {session.path} ({summary.gathered_now} this run, "
                       f"{summary.moves_mean:.2f} landings per point, {summary.not_converged} not converged)"))
        if args.repeatability:
            job.progress = StderrProgress("repeatability")
            print(f"repeatability pass: {repeatability.run(job)} points")
    return 0


def cmd_test(args) -> int:
    from mgtui.report import moved_board_tables
    from mgtui.runtime import load_profile
    from mgtui.storage.records import moved_board_phase

    profile = load_profile(args.profile)
    with options.open_cell_for(args, options.station(args), board_shift_mm=args.shift) as cell, \
            cell.session(args.session, args.command) as session:
        moved_board.run(Job(cell, session, progress=StderrProgress("test")), args.name, profile, args.x_dot)
        print(moved_board_tables(session, moved_board_phase(args.name)))
    return 0


EXIT_NO_LONGER_HOLDS = 3


def cmd_verify(args) -> int:
    from mgtui.errors import MgtuiError
    from mgtui.runtime import load_profile
    from mgtui.storage.session import new_session_path

    profile = load_profile(args.profile)
    if args.disturb is not None and not args.sim:
        raise MgtuiError("--disturb is for the simulator", "add --sim, or leave --disturb out on a real arm")
    station = options.station(args)
    settings = verify.settings_for(profile, station.gather_settings(camera_binning=args.camera))
    session = args.session or new_session_path(Path("sessions"), f"verify-{args.profile.stem}")
    shift = {} if args.disturb is None else {"joint_zero_shift_deg": (0.0, args.disturb, 0.0, 0.0)}
    with options.open_cell_for(args, station, **shift) as cell, \
            cell.session(session, "verify", gather=settings) as journal:
        result = verify.run(Job(cell, journal, threading.Event(), StderrProgress("verify")), profile, args.dots)
    print(verify.table(result))
    print(result.text)
    print(one_line(f"journaled in {session}"))
    return 0 if result.holds else EXIT_NO_LONGER_HOLDS

