"""`mgtui` commands that drive a cell: gather, test, camera, comparator, fake-robot, probe."""

from __future__ import annotations

import threading
from contextlib import closing

from mgtui.errors import MgtuiError

EXIT_ADJUST = 2
"""`camera orient`: the mount is over the tilt threshold; adjust it and run again."""


def _faults(args):
    from mgtui.devices.sim import SimFaults

    kind, n = getattr(args, "fault", None) or (None, None)
    return SimFaults(alarm_after_moves=n if kind == "alarm" else None,
                     link_drop_after_moves=n if kind == "link" else None)


def _open_sim_session(args, settings=None):
    from mgtui.procedures.sim_workflow import open_sim_session

    return open_sim_session(args.session, getattr(args, "seed", None), settings, args.command, _faults(args),
                            getattr(args, "seconds_per_move", 0.0))


def cmd_gather(args) -> int:
    from mgtui.cli_progress import StderrProgress
    from mgtui.procedures.settings import GatherSettings
    from mgtui.station import load_station

    board = load_station(args.config).board if args.host else None
    settings = GatherSettings(cols=args.cols or (board.cols if board else 26),
                              rows=args.rows or (board.rows if board else 11),
                              pitch_mm=args.pitch or (board.pitch_mm if board else 15.0),
                              threshold_mm=args.threshold, max_moves=args.max_moves, planes_dz_mm=args.planes,
                              camera_binning=args.camera,
                              **(dict(zip(("tool_x_mm", "tool_y_mm", "tool_z_mm"), args.tool)) if args.tool else {}))
    run = _mg400_run(args, settings) if args.host else _sim_run(args, settings)
    cancel = threading.Event()
    session = run.open()
    try:
        summary = run.gather(cancel, StderrProgress("gathering"))
        print(f"gathered {summary.points} points into {session.path} ({summary.gathered_now} this run, "
              f"{summary.moves_mean:.2f} landings per point, {summary.not_converged} not converged)")
        if args.repeatability:
            n = run.repeatability(cancel, StderrProgress("repeatability"))
            print(f"repeatability pass: {n} points")
    finally:
        run.close()
    return 0


def _sim_run(args, settings):
    from mgtui.procedures.sim_workflow import SimRun

    return SimRun(args.session, args.seed, settings, _faults(args), args.seconds_per_move, args.command)


def _mg400_run(args, settings):
    from mgtui.connect import Mg400Run
    from mgtui.station import load_station

    return Mg400Run(args.session, load_station(args.config), args.host, _ports(args),
                    frame_dot_guesses(args, settings.r_deg), settings, args.command)


def frame_dot_guesses(args, r_deg: float = 0.0):
    """The poses jogged over the two frame dots (`--origin`, `--x-point`), or None if neither."""
    from mgtui.core.kinematics import Pose

    if not (args.origin or args.x_point):
        return None
    if not (args.origin and args.x_point):
        raise MgtuiError("give both --origin and --x-point", "jog over both frame dots and note their poses")
    return Pose(*args.origin, r_deg), Pose(*args.x_point, r_deg)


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


def cmd_camera(args) -> int:
    from mgtui.cli_progress import StderrProgress
    from mgtui.core.camera import CameraModel, Mount
    from mgtui.core.kinematics import Pose
    from mgtui.devices.camera import SimCamera
    from mgtui.procedures.camera_probe import CameraProbe
    from mgtui.procedures.camera_setup import board_tcp, orientation_check
    from mgtui.procedures.cell_workflow import train_dots
    from mgtui.procedures.settings import GatherSettings
    from mgtui.procedures.sim_workflow import frame_guesses
    from mgtui.report import tcp_report

    if args.host:
        return _camera_on_mg400(args)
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


def _camera_on_mg400(args) -> int:
    from mgtui.cli_progress import StderrProgress
    from mgtui.connect import open_probe, open_robot
    from mgtui.procedures.camera_probe import CameraProbe, DvsPixelProbe
    from mgtui.procedures.camera_setup import board_tcp, orientation_check
    from mgtui.procedures.cell_workflow import open_cell_session
    from mgtui.procedures.settings import GatherSettings
    from mgtui.report import tcp_report
    from mgtui.station import load_station

    station = load_station(args.config)
    b = station.board
    settings = GatherSettings(cols=b.cols, rows=b.rows, pitch_mm=b.pitch_mm)
    robot = open_robot(station, args.host, _ports(args))
    record = {"kind": "mg400", "host": robot.host, "name": robot.name}
    session = open_cell_session(args.session, record, settings.to_manifest(), args.command)
    with session, robot.connect(), closing(open_probe(station, settings.pitch_mm, b.dot_diameter_mm / 2)) as probe:
        robot.enable()
        if not isinstance(probe, CameraProbe):
            raise MgtuiError(f"{probe.name}: camera set-up needs the dot's place in the image",
                             "use a camera back-end, or a DVS flow that reports x, y, radius in pixels")
        robot.set_tool(settings.tool)
        if args.step == "orient":
            here = robot.pose()
            two_heights = isinstance(probe, DvsPixelProbe)        # DVS reports one circle, no pattern
            if two_heights:
                probe.calibrate_axes(robot, here)
            o = orientation_check(robot, probe, session, here, args.threshold, two_heights)
            print(f"tilt about the flange's x axis {o.tilt_x_deg:+.3f}°, y axis {o.tilt_y_deg:+.3f}° "
                  f"({'two heights' if two_heights else 'dot pattern'}): {o.advice}")
            return 0 if o.ok else EXIT_ADJUST
        guesses = frame_dot_guesses(args, settings.r_deg)
        if guesses is None:
            raise MgtuiError("camera tcp on a cell needs --origin and --x-point",
                             "jog the camera over dot (0, 0) and over the last dot of row 0 and note both poses")
        origin, x_point = guesses
        probe.calibrate_axes(robot, origin)
        res = board_tcp(robot, probe, session, settings, (origin, x_point), settings.tool,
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

    import numpy as np

    from mgtui.core.camera import CameraModel, Mount
    from mgtui.core.kinematics import Tool
    from mgtui.core.plate import PlateSpec
    from mgtui.devices.mg400.fake import FakeFaults, FakeMG400
    from mgtui.devices.sim import CAMERA_MOUNT_MM, SimCell, SimFaults
    from mgtui.devices.sim.dvs_server import FakeDvs, PixelFlow
    from mgtui.devices.sim.gauge_server import FakeGaugeServer
    from mgtui.procedures.cell_workflow import train_dots
    from mgtui.procedures.comparator import ComparatorSettings
    from mgtui.procedures.settings import GatherSettings
    from mgtui.procedures.sim_workflow import frame_guesses, sim_comparator_gauge

    kind, n = args.fault or (None, None)
    cell = SimCell.create(args.seed, faults=SimFaults(alarm_after_moves=n if kind == "alarm" else None), bare=True)
    settings = GatherSettings()
    origin, x_point = frame_guesses(cell, settings, train_dots(settings))
    cell.robot.set_tool(Tool())
    faults = FakeFaults(split_replies=args.split_replies, drop_dashboard_after=n if kind == "link" else None)
    ports = (args.dashboard_port, args.motion_port, args.feedback_port)
    with FakeMG400(cell, args.host, ports, faults) as fake:
        pixels = PixelFlow(cell, CameraModel(), Mount(CAMERA_MOUNT_MM), np.random.default_rng([args.seed, 7])) \
            if args.dvs_pixels else None
        dvs = FakeDvs(cell.probe, fake.lock, args.host, args.dvs_port, pixels=pixels).start()
        gauge = FakeGaugeServer(sim_comparator_gauge(cell, PlateSpec(), ComparatorSettings()), fake.lock,
                                args.host, args.gauge_port).start()
        try:
            if args.write_config:
                args.write_config.write_text(fake_station_toml(fake, dvs, gauge, cell), encoding="utf-8")
            print(f"fake MG400 (simulated robot {args.seed}) on {args.host}: dashboard {fake.ports[0]}, "
                  f"motion {fake.ports[1]}, feedback {fake.ports[2]}; fake DobotVisionStudio on {dvs.port}; "
                  f"dial gauge (ID-H format) at {gauge.url}")
            print(f"frame dots: --origin {_xyz(origin)} --x-point {_xyz(x_point)}", flush=True)
            stop = threading.Event()
            signal.signal(signal.SIGTERM, lambda *_: stop.set())
            try:
                stop.wait()
            except KeyboardInterrupt:
                pass
        finally:
            dvs.stop()
            gauge.stop()
    return 0


def _xyz(p) -> str:
    return f"{p.x_mm:.6f},{p.y_mm:.6f},{p.z_mm:.6f}"


def fake_station_toml(fake, dvs, gauge, cell) -> str:
    """A station file for a fake cell: its ports, its DVS (the reply layout it serves), its gauge, its board."""
    import tomli_w

    fields = ["x", "y", "radius"] if dvs.pixels is not None else ["dx_mm", "dy_mm", "height_mm"]
    return tomli_w.dumps({
        "robot": {"host": fake.host, "dashboard_port": fake.ports[0], "motion_port": fake.ports[1],
                  "feedback_port": fake.ports[2]},
        "camera": {"backend": "dvs", "host": fake.host, "port": dvs.port, "fields": fields},
        "dial": {"port": gauge.url, "format": "id-h"},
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
        with closing(open_probe(station, station.board.pitch_mm, station.board.dot_diameter_mm / 2)) as probe:
            fields = probe.link.ask()
        print(f"{probe.name}: {c.delimiter.join(fields)} ({', '.join(c.fields)})")
        return 0
    from mgtui.vision.detect import detect_all

    with closing(open_camera(station)) as camera:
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
