"""The CLI against the fake MG400 and fake DVS on loopback: probe, gather, faults."""

import json

import numpy as np
import pytest

from mgtui.cli import main
from mgtui.cli_cell import fake_station_toml
from mgtui.core.camera import CameraModel, Mount
from mgtui.core.plate import PlateSpec
from mgtui.devices.mg400.fake import FakeFaults, FakeMG400
from mgtui.devices.sim import CAMERA_MOUNT_MM, SimCell, SimFaults
from mgtui.devices.sim.dvs_server import FakeDvs, PixelFlow
from mgtui.devices.sim.gauge_server import FakeGaugeServer
from mgtui.procedures.cell_workflow import train_dots
from mgtui.procedures.comparator import ComparatorSettings
from mgtui.procedures.settings import GatherSettings
from mgtui.procedures.sim_workflow import frame_guesses, sim_comparator_gauge

SMALL = ["--cols", "6", "--rows", "4"]


@pytest.fixture
def fake_cell(tmp_path, request):
    faults = dict(getattr(request, "param", {}))
    pixels = faults.pop("pixels", False)
    cell = SimCell.create(0, faults=SimFaults(**faults), bare=True)
    guesses = frame_guesses(cell, GatherSettings(cols=6, rows=4), train_dots(GatherSettings(cols=6, rows=4)))
    from mgtui.core.kinematics import Tool

    cell.robot.set_tool(Tool())
    with FakeMG400(cell, faults=FakeFaults()) as fake:
        flow = PixelFlow(cell, CameraModel(), Mount(CAMERA_MOUNT_MM), np.random.default_rng(0)) if pixels else None
        dvs = FakeDvs(cell.probe, fake.lock, pixels=flow).start()
        gauge = FakeGaugeServer(sim_comparator_gauge(cell, PlateSpec(), ComparatorSettings()), fake.lock).start()
        station = tmp_path / "mgtui.toml"
        station.write_text(fake_station_toml(fake, dvs, gauge, cell))
        yield fake, station, guesses
        dvs.stop()
        gauge.stop()


def _xyz(p):
    return f"{p.x_mm!r},{p.y_mm!r},{p.z_mm!r}"


def _points(session):
    recs = [json.loads(line) for line in (session / "journal.jsonl").read_text().splitlines()]
    return {tuple(r["dot"]): np.array(r["commanded_mm"]) for r in recs if r["type"] == "point"}


def test_gathering_over_tcp_equals_the_in_process_simulator(tmp_path, fake_cell, capsys):
    fake, station, (origin, x_point) = fake_cell
    assert main(["gather", "--host", "127.0.0.1", "--config", str(station), "--session", str(tmp_path / "tcp"),
                 "--origin", _xyz(origin), "--x-point", _xyz(x_point), *SMALL]) == 0
    assert main(["gather", "--sim", "--seed", "0", "--session", str(tmp_path / "sim"), *SMALL]) == 0
    over_tcp, in_process = _points(tmp_path / "tcp"), _points(tmp_path / "sim")
    assert len(over_tcp) == len(in_process) == 24
    assert max(np.abs(over_tcp[k] - in_process[k]).max() for k in in_process) < 1e-9
    assert any(c.startswith("SetTool(1,{59.45") for c in fake.commands) and "SpeedFactor(10)" in fake.commands
    assert fake.robot.tool.x_mm == pytest.approx(59.45)


def test_probe_robot_prints_state_and_moves_a_millimetre(fake_cell, capsys):
    fake, station, _ = fake_cell
    assert main(["probe", "robot", "--config", str(station), "--move-test"]) == 0
    out = capsys.readouterr().out
    assert "mode 4 (disabled)" in out and "alarms: none" in out and "up +1.000 mm, back to +0.000 mm" in out
    assert main(["probe", "camera", "--config", str(station)]) == 0
    assert "dx_mm, dy_mm, height_mm" in capsys.readouterr().out


@pytest.mark.parametrize("fake_cell", [{"alarm_after_moves": 5}], indirect=True)
def test_an_alarm_mid_gathering_is_one_line_and_the_session_resumes(tmp_path, fake_cell, capsys):
    fake, station, (origin, x_point) = fake_cell
    args = ["gather", "--host", "127.0.0.1", "--config", str(station), "--session", str(tmp_path / "tcp"),
            "--origin", _xyz(origin), "--x-point", _xyz(x_point), *SMALL]
    assert main(args) == 1
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert "alarm 112: collision detected" in err and "Traceback" not in err
    assert "ClearError()" not in fake.commands                            # nothing cleared behind the back
    assert main(["probe", "robot", "--config", str(station), "--clear-alarm"]) == 0
    assert "cleared" in capsys.readouterr().out
    assert main(args) == 0
    assert len(_points(tmp_path / "tcp")) == 24


def test_a_dead_address_is_one_line_with_what_to_do(tmp_path, capsys):
    assert main(["probe", "robot", "--host", "127.0.0.1", "--dashboard-port", "9"]) == 1
    err = capsys.readouterr().err
    assert "cannot connect to the dashboard port 127.0.0.1:9" in err and "TCP/IP mode" in err


def test_a_bad_station_file_names_the_file_and_the_key(tmp_path, capsys):
    bad = tmp_path / "mgtui.toml"
    bad.write_text("[robot]\ndashboard_port = 70000\n")
    assert main(["probe", "robot", "--config", str(bad)]) == 1
    assert f"{bad}: robot.dashboard_port: 70000 is not allowed: must be a port number 1–65535" in capsys.readouterr().err
    bad.write_text("[robot]\nhots = 'x'\n")
    assert main(["probe", "robot", "--config", str(bad)]) == 1
    assert "robot.hots: unknown key" in capsys.readouterr().err


def test_the_comparator_over_tcp_with_typed_readings(tmp_path, fake_cell, full_profile, monkeypatch, capsys):
    from mgtui.core.plate import PlateSpec
    from mgtui.devices.sim.gauge import SimComparator
    from mgtui.procedures.comparator import ComparatorSettings

    fake, station, _ = fake_cell
    tools = ComparatorSettings().tools
    gauge = SimComparator(fake.robot, PlateSpec(), {tools["side"]: (1, 0, 0), tools["top"]: (0, 0, -1)},
                          np.random.default_rng(0))
    prompts = []
    monkeypatch.setattr("builtins.input",
                        lambda p: prompts.append(p) or ("" if p.startswith("mount") else f"{gauge.read_mm():.2f}"))
    _, profile_path, _, _ = full_profile
    assert main(["comparator", "--host", "127.0.0.1", "--config", str(station), "--session", str(tmp_path / "c"),
                 "--manual", "--profile", f"bilinear={profile_path}"]) == 0
    out = capsys.readouterr().out
    assert "uncorrected" in out and "bilinear" in out and len(prompts) == 10 + 80 + 2 * 3   # three mountings, each read at its zero
    assert prompts[0].startswith("mount the dial gauge horizontally") and "empty to skip" in prompts[1]


async def test_the_terminal_app_gathers_over_tcp(tmp_path, fake_cell):
    from mgtui.connect import Mg400Run
    from mgtui.station import load_station
    from mgtui.tui.app import MgtuiApp

    fake, station, guesses = fake_cell
    run = Mg400Run(tmp_path / "s", load_station(station), guesses=guesses, settings=GatherSettings(cols=6, rows=4))
    app = MgtuiApp(run, profiles_dir=tmp_path / "profiles")
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        await app.workers.wait_for_complete()
        await pilot.press("g")
        await pilot.pause()
        await app.workers.wait_for_complete()
        await pilot.pause()
        assert "MG400 at 127.0.0.1" in app.gather.sub_title
        assert len(app.gather.session.records("point")) == 24
    assert any(c == "RobotMode()" for c in fake.commands[-3:])          # closing checked the robot is still


async def test_after_a_dropped_link_the_app_reconnects_when_asked_to_go_on(tmp_path, fake_cell):
    from mgtui.connect import Mg400Run
    from mgtui.station import load_station
    from mgtui.tui.app import MgtuiApp
    from mgtui.tui.dialogs import ErrorDialog

    fake, station, guesses = fake_cell
    fake.faults.drop_dashboard_after = 450                             # after the frame, mid-grid
    run = Mg400Run(tmp_path / "s", load_station(station), guesses=guesses, settings=GatherSettings(cols=6, rows=4))
    app = MgtuiApp(run, profiles_dir=tmp_path / "profiles")
    async with app.run_test(size=(80, 24)) as pilot:
        for key in ("", "g"):
            if key:
                await pilot.press(key)
            await pilot.pause()
            await app.workers.wait_for_complete()
            await pilot.pause()
        assert isinstance(app.screen, ErrorDialog) and "dashboard" in str(app.screen.query_one("#text").render())
        kept = len(app.gather.session.records("point"))
        await pilot.press("enter")
        await pilot.press("g")
        await pilot.pause()
        await app.workers.wait_for_complete()
        await pilot.pause()
        assert not isinstance(app.screen, ErrorDialog)
        assert 0 < kept < 24 and len(app.gather.session.records("point")) == 24


@pytest.mark.parametrize("fake_cell", [{"alarm_after_moves": 3}], indirect=True)   # after the two jogs
def test_probe_move_test_on_an_alarm_is_one_line_naming_it(fake_cell, capsys):
    _, station, _ = fake_cell
    assert main(["probe", "robot", "--config", str(station), "--move-test"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "alarm 112: collision detected" in err[0]
    assert main(["probe", "robot", "--config", str(station)]) == 1             # the alarm is still there
    assert "alarms: 112: collision detected" in capsys.readouterr().out


@pytest.mark.parametrize("fake_cell", [{"pixels": True}], indirect=True)
def test_camera_set_up_over_tcp_with_the_thesis_dvs_flow(tmp_path, fake_cell, capsys):
    fake, station, _ = fake_cell
    full = GatherSettings()                  # the board angle comes from the whole first row
    origin, x_point = frame_guesses(fake.cell, full, train_dots(full))
    s = str(tmp_path / "cam")
    assert main(["camera", "tcp", "--host", "127.0.0.1", "--config", str(station), "--session", s,
                 "--origin", _xyz(origin), "--x-point", _xyz(x_point)]) == 0
    assert "condition number" in capsys.readouterr().out
    tcp = [json.loads(line) for line in (tmp_path / "cam" / "journal.jsonl").read_text().splitlines()
           if json.loads(line)["type"] == "tcp"][-1]
    seen = np.array(CAMERA_MOUNT_MM[:2])           # the J4 offset turns it by 0.02–0.08°: ≤ 0.09 mm
    assert np.hypot(*(np.array(tcp["tool_mm"][:2]) - seen)) < 0.1
    assert fake.robot.tool.x_mm == pytest.approx(tcp["tool_mm"][0])
    assert main(["camera", "orient", "--host", "127.0.0.1", "--config", str(station), "--session", s]) in (0, 2)
    assert "(two heights)" in capsys.readouterr().out


def test_the_comparator_over_tcp_with_a_serial_gauge(tmp_path, fake_cell, full_profile, monkeypatch, capsys):
    fake, station, _ = fake_cell
    monkeypatch.setattr("builtins.input", lambda prompt: "")          # Enter after each re-mounting
    _, profile_path, _, _ = full_profile
    assert main(["comparator", "--host", "127.0.0.1", "--config", str(station), "--session", str(tmp_path / "c"),
                 "--profile", f"bilinear={profile_path}"]) == 0
    out = capsys.readouterr().out
    assert "as drawn" in out and "uncorrected" in out and "bilinear" in out
    readings = [json.loads(line) for line in (tmp_path / "c" / "journal.jsonl").read_text().splitlines()]
    readings = [r for r in readings if r["type"] == "reading"]
    assert len(readings) == 90 and sum("raw_mm" in r for r in readings) >= 85
