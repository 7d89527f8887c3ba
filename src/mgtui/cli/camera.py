"""`mgtui camera orient|tcp`: square the camera to the board, then measure its TCP."""

from __future__ import annotations

from pathlib import Path

from mgtui.cell import CAMERA_MOUNT_MM
from mgtui.cli import options
from mgtui.cli.progress import StderrProgress
from mgtui.procedures import orientation, tcp
from mgtui.procedures.job import Job

EXIT_ADJUST = 2
"""`camera orient`: the mount is over the tilt threshold; adjust it and run again."""


def register(sub) -> None:
    cam = sub.add_parser("camera", help="square the camera to the board, then measure its TCP",
                         description="Camera set-up. `orient` reads the mount's tilt (from the dot pattern, or "
                         "from two heights when DVS reports one circle) and says which way to turn it (exit 2 "
                         "while it is over the threshold); `tcp` teaches the board frame and measures the camera's "
                         "TCP at five places and three turns, then makes it the robot's tool, the session's, and "
                         "on a cell the station file's. Both are journaled in the session.")
    cam.add_argument("step", choices=("orient", "tcp"))
    options.add_cell(cam, host_help="the MG400's address (camera from the station file); orient checks where "
                     "the camera is now, tcp needs --origin and --x-point")
    options.add_frame_dots(cam, "tcp on a cell: ")
    cam.add_argument("--session", type=Path, required=True, help="session directory (created, or resumed)")
    cam.add_argument("--binning", type=options.whole(1, 8), default=2, help="simulator: camera binning, 1 to 8 (default 2)")
    cam.add_argument("--mount", type=options.point, default=CAMERA_MOUNT_MM, metavar="X,Y,Z",
                     help="simulator: the camera's true offset from the flange, mm (hidden from the procedure)")
    cam.add_argument("--tilt", type=options.pair, default=(0.0, 0.0), metavar="TX,TY",
                     help="simulator: the mount's tilt about the flange's x and y axes, degrees")
    cam.add_argument("--threshold", type=options.finite(above=0), default=orientation.DEFAULT_THRESHOLD_DEG,
                     help="orient: tilt accepted, degrees")
    cam.set_defaults(run=cmd_camera)


def cmd_camera(args) -> int:
    from mgtui.report import tcp_report

    station = options.station(args)
    settings = station.gather_settings(camera_binning=args.binning)
    with options.open_cell_for(args, station, camera_binning=args.binning, camera_mount_mm=args.mount,
                               camera_tilt_deg=args.tilt) as cell, \
            cell.session(args.session, args.command, gather=settings) as session:
        job = Job(cell, session, progress=StderrProgress(args.step))
        if args.step == "orient":
            o = orientation.run(job, args.threshold, station.camera.screws)
            scatter = f" ±{o.scatter_deg:.3f}°" if o.scatter_deg is not None else ""
            print(f"tilt about the flange's x axis {o.tilt_x_deg:+.3f}°, y axis {o.tilt_y_deg:+.3f}°{scatter} "
                  f"({o.method}): {o.advice}")
            return 0 if o.ok else EXIT_ADJUST
        guess = job.settings.tool
        print(tcp_report(tcp.run(job), guess))
    return 0
