"""`mgtui probe robot|camera|dial` (does each device answer?) and `mgtui fake-robot` (a fake cell to
point them at)."""

from __future__ import annotations

import threading
from dataclasses import replace
from pathlib import Path

from mgtui.cell import Cell, Mg400, open_cell
from mgtui.cli import options
from mgtui.errors import MgtuiError


def register(sub) -> None:
    fr = sub.add_parser("fake-robot", help="serve a simulated MG400 (and DobotVisionStudio) on TCP ports",
                        description="A protocol-faithful fake MG400 on loopback with a simulated arm behind it, "
                        "a fake DVS that answers its trigger with the dot under the simulated camera, and a fake "
                        "dial gauge. Everything that talks to a real cell can run against it. Stop it with Ctrl-C.")
    fr.add_argument("--seed", type=options.whole(0), default=0, help="simulated robot (default 0)")
    fr.add_argument("--host", default="127.0.0.1")
    fr.add_argument("--dashboard-port", type=options.PORT, default=29999)
    fr.add_argument("--motion-port", type=options.PORT, default=30003)
    fr.add_argument("--feedback-port", type=options.PORT, default=30004)
    fr.add_argument("--dvs-port", type=options.PORT, default=7930)
    fr.add_argument("--gauge-port", type=options.PORT, default=7931, help="the fake dial gauge (socket://host:port)")
    fr.add_argument("--dvs-pixels", action="store_true",
                    help="the fake DVS reports x;y;radius in pixels (the thesis's flow) instead of millimetres")
    fr.add_argument("--split-replies", action="store_true", help="send every reply in pieces of a few bytes")
    fr.add_argument("--fault", type=options.fault,
                    help="simulate a fault on the arm: alarm@N (link@N drops the dashboard)")
    fr.add_argument("--write-config", type=Path, metavar="PATH", help="write a station file for this fake cell")
    options.add_replace(fr, "write over the station file at --write-config if it exists")
    fr.set_defaults(run=cmd_fake_robot)

    pr = sub.add_parser("probe", help="check that a robot, camera or dial gauge answers",
                        description="`probe robot` prints mode, pose, joints and alarms (`--move-test`: enable, "
                        "move the TCP up 1 mm and back, print the change); `probe camera` takes one measurement; "
                        "`probe dial` one reading (`--list`: the serial ports). Exit 0 when all is well; "
                        "otherwise one line naming the fault.")
    pr.add_argument("device", choices=("robot", "camera", "dial"))
    options.add_station(pr)
    pr.add_argument("--host", help="robot: the MG400's address")
    pr.add_argument("--move-test", action="store_true", help="robot: enable and move 1 mm up and back")
    pr.add_argument("--clear-alarm", action="store_true",
                    help="robot: after fixing the cause, clear the alarms (ClearError, Continue)")
    pr.add_argument("--port", help="dial: serial port or pyserial URL")
    pr.add_argument("--format", choices=("mitutoyo", "id-h", "sylvac"), help="dial: reply format")
    pr.add_argument("--list", action="store_true", help="dial: list the serial ports")
    pr.set_defaults(run=cmd_probe)


def cmd_probe(args) -> int:
    return {"robot": _probe_robot, "camera": _probe_camera, "dial": _probe_dial}[args.device](args)


def _probe_robot(args) -> int:
    from mgtui.procedures.jog import jog

    with open_cell(options.target(args), options.station(args)) as cell:
        s = cell.state()
        print(f"{cell.robot.name}: mode {s.mode_id} ({s.mode})")
        p = cell.robot.pose()
        print(f"pose x {p.x_mm:.3f} y {p.y_mm:.3f} z {p.z_mm:.3f} mm, r {p.r_deg:.3f}°")
        print("joints " + " ".join(f"J{i + 1} {v:.3f}°" for i, v in enumerate(cell.robot.joints())))
        print("alarms: " + ("; ".join(f"{a}: {m}" for a, m in s.alarms) if s.alarms else "none"))
        if s.alarms and args.clear_alarm:
            cell.clear_alarm()
            s = cell.state()
            print("cleared" if not s.alarms else "still: " + "; ".join(f"{a}: {m}" for a, m in s.alarms))
        if s.alarm:
            a, m = s.alarm
            raise MgtuiError(f"{cell.robot.name}: alarm {a}: {m}", "clear the cause, then the alarm, and probe again")
        if args.move_test:
            up = jog(cell, "z", 1.0)
            back = jog(cell, "z", -1.0)
            print(f"move test: up {up.z_mm - p.z_mm:+.3f} mm, back to {back.z_mm - p.z_mm:+.3f} mm of the start")
    return 0


def _probe_camera(args) -> int:
    with Cell(Mg400(args.host), options.station(args)) as cell:
        print(cell.probe.check())
    return 0


def _probe_dial(args) -> int:
    if args.list:
        from serial.tools.list_ports import comports

        ports = comports()
        for p in ports:
            print(f"{p.device}: {p.description}" + (f" (VID {p.vid:04x} PID {p.pid:04x})" if p.vid else ""))
        if not ports:
            print("no serial ports")
        return 0
    station = options.station(args)
    dial = replace(station.dial, **{k: v for k, v in (("port", args.port), ("format", args.format)) if v})
    with Cell(Mg400(args.host), replace(station, dial=dial)) as cell:
        print(f"{cell.dial.name}: {cell.dial.read_mm():.4f} mm")
    return 0


def cmd_fake_robot(args) -> int:
    import signal

    from mgtui.cell import FakeFaults, SimFaults
    from mgtui.cell.fake import FakeServers
    from mgtui.station import Station, load_station
    from mgtui.storage.atomic import write_text_atomic
    from mgtui.storage.outputs import check_output

    if args.write_config:
        check_output(args.write_config, replace=args.replace)
    kind, n = args.fault or (None, None)
    station = Station()
    servers = FakeServers(args.seed, station, SimFaults(alarm_after_moves=n if kind == "alarm" else None),
                          FakeFaults(split_replies=args.split_replies, drop_dashboard_after=n if kind == "link" else None),
                          dvs_pixels=args.dvs_pixels)
    origin, x_point = servers.frame_poses(station.gather_settings().frame_dots)
    servers.serve(args.host, (args.dashboard_port, args.motion_port, args.feedback_port), args.dvs_port,
                  args.gauge_port)
    try:
        if args.write_config:
            write_text_atomic(args.write_config, servers.station_toml(), load_station, args.replace)
        ports = servers.mg400.ports
        print(f"fake MG400 (simulated robot {args.seed}) on {args.host}: dashboard {ports[0]}, "
              f"motion {ports[1]}, feedback {ports[2]}; fake DobotVisionStudio on {servers.dvs_port}; "
              f"dial gauge (ID-H format) at socket://{args.host}:{servers.gauge_port}")
        print(f"frame dots: --origin {_xyz(origin)} --x-point {_xyz(x_point)}", flush=True)
        stop = threading.Event()
        signal.signal(signal.SIGTERM, lambda *_: stop.set())
        try:
            stop.wait()
        except KeyboardInterrupt:
            pass
    finally:
        servers.stop()
    return 0


def _xyz(p) -> str:
    return f"{p.x_mm:.6f},{p.y_mm:.6f},{p.z_mm:.6f}"
