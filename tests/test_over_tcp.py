"""The CLI and the app against the fake cell on loopback TCP (the fake MG400, DVS and serial gauge
of `mgtui fake-robot`): probe, gather, camera set-up, comparator, faults."""

import json

import numpy as np
import pytest
from conftest import SMALL as SMALL_SETTINGS
from conftest import settle

from mgtui.cell import Mg400, noise_draw
from mgtui.cell.fake import FakeServers
from mgtui.cli import main
from mgtui.devices.sim import CAMERA_MOUNT_MM, SimFaults
from mgtui.devices.sim.gauge import plate_gauge
from mgtui.station import Station, load_station
from mgtui.storage.manifest import GatherSettings
from mgtui.storage.records import Point
from mgtui.tui.app import MgtuiApp
from mgtui.tui.person import TuiPerson

SMALL = ["--cols", "6", "--rows", "4"]


class Fake:
    """The served fake cell, as the tests look at it."""

    def __init__(self, servers: FakeServers):
        self.servers, self.mg400 = servers, servers.mg400
        self.commands, self.robot, self.cell = servers.mg400.commands, servers.sim.robot, servers.sim


@pytest.fixture
def fake_cell(tmp_path, request):
    faults = dict(getattr(request, "param", {}))
    pixels = faults.pop("pixels", False)
    servers = FakeServers(0, Station(), SimFaults(**faults), dvs_pixels=pixels,
                          run=noise_draw(tmp_path / "sim", 0))    # the noise of the simulator's session "sim"
    guesses = servers.frame_poses(SMALL_SETTINGS.frame_dots)
    servers.serve()
    station = tmp_path / "mgtui.toml"
    station.write_text(servers.station_toml())
    yield Fake(servers), station, guesses
    servers.stop()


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
    assert main(["probe", "dial", "--config", str(station)]) == 0          # the flange's tool, the gauge as mounted
    assert " mm" in capsys.readouterr().out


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
    fake, station, _ = fake_cell
    c = Station().comparator_settings()
    gauge = plate_gauge(fake.cell, Station().plate_spec(), c.side_tool, c.top_tool)
    prompts = []
    monkeypatch.setattr("builtins.input",
                        lambda p: prompts.append(p) or ("" if p.startswith("mount") else f"{gauge.read_mm():.2f}"))
    _, profile_path, _, _ = full_profile
    assert main(["comparator", "--host", "127.0.0.1", "--config", str(station), "--session", str(tmp_path / "c"),
                 "--manual", "--profile", f"bilinear={profile_path}"]) == 0
    out = capsys.readouterr().out
    assert "uncorrected" in out and "bilinear" in out and len(prompts) == 10 + 80 + 2 * 3   # three mountings, each read at its zero
    assert prompts[0].startswith("mount the dial gauge horizontally") and "empty or s REASON skips" in prompts[1]


async def test_the_terminal_app_gathers_over_tcp(tmp_path, fake_cell):
    fake, station, guesses = fake_cell
    person = TuiPerson(origin=guesses[0].xyz, x_point=guesses[1].xyz)      # as if taken on the jog screen
    app = MgtuiApp(Mg400(), load_station(station), tmp_path / "s", GatherSettings(cols=6, rows=4), person,
                   tmp_path / "profiles", step="gather")
    async with app.run_test(size=(80, 24)) as pilot:
        await settle(app, pilot)
        await pilot.press("g")
        await settle(app, pilot)
        assert app.bench.cell.label.startswith("MG400 at 127.0.0.1")
        assert len(app.bench.session.records(Point)) == 24
    app.bench.close()
    assert any(c == "RobotMode()" for c in fake.commands[-3:])          # closing checked the robot is still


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
    with fake.mg400.lock:                    # the board angle comes from the whole first row
        origin, x_point = fake.servers.frame_poses(GatherSettings().frame_dots)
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
