"""The cell layer: one way to build and open a cell, sessions that belong to it, what it keeps."""

import numpy as np
import pytest
from conftest import SMALL, gather_board, sim_session

from mgtui.cell import PLATE, Cell, FakeCell, Mg400, Person, Simulator, noise_draw, open_cell
from mgtui.core.kinematics import Tool
from mgtui.devices.mg400.fake import FakeFaults
from mgtui.devices.sim import SimFaults
from mgtui.errors import LinkLost, MgtuiError, RobotAlarm
from mgtui.procedures import frame, gather
from mgtui.procedures.job import Job
from mgtui.station import Station, keep_camera_tcp, load_station
from mgtui.storage.records import Point


def commands(session):
    return {p.dot: np.array(p.commanded_mm) for p in session.records(Point)}


def test_the_fake_cell_in_memory_gathers_what_the_simulator_gathers(tmp_path):
    fake_cell = FakeCell(seed=0, run=noise_draw(tmp_path / "sim", 0))       # the noise of the session "sim" below
    with open_cell(fake_cell) as fake, fake.session(tmp_path / "fake", "gather", gather=SMALL) as over_wire:
        assert "fake cell" in fake.label and fake.identity.kind == "mg400"
        gather_board(fake, over_wire)
        cell, in_process = sim_session(tmp_path / "sim", SMALL)
        with cell, in_process:
            gather_board(cell, in_process)
            a, b = commands(over_wire), commands(in_process)
    assert len(a) == len(b) == 24 and max(np.abs(a[k] - b[k]).max() for k in a) < 1e-9


def test_an_alarm_is_shown_and_cleared_only_when_asked(tmp_path):
    cell, session = sim_session(tmp_path / "s", faults=SimFaults(alarm_after_moves=20))
    with cell, session:
        with pytest.raises(RobotAlarm, match="alarm 112"):
            gather_board(cell, session)
        assert cell.state().alarm[0] == 112
        with pytest.raises(RobotAlarm):                      # going on does not clear it
            gather_board(cell, session)
        cell.clear_alarm()
        assert cell.state().alarm is None
        assert gather_board(cell, session).points == 24


def test_the_fake_cell_reconnects_after_its_dashboard_link_drops(tmp_path):
    with open_cell(FakeCell(fake_faults=FakeFaults(drop_dashboard_after=60))) as cell, \
            cell.session(tmp_path / "s", "gather", gather=SMALL) as session:
        with pytest.raises(LinkLost, match="dashboard"):
            gather_board(cell, session)
        assert not cell.state().connected
        assert gather_board(cell, session).points == 24         # ready() reconnected


def test_a_session_is_only_resumed_on_the_robot_it_was_made_on(tmp_path):
    cell, session = sim_session(tmp_path / "s", seed=3)
    session.close()
    with pytest.raises(MgtuiError, match="simulated robot 3, not 4"):
        open_cell(Simulator(seed=4)).session(tmp_path / "s", "gather")
    resumed = open_cell(Simulator()).session(tmp_path / "s", "gather")
    assert resumed.manifest.robot.seed == 3 and "seed 3" in cell.label
    resumed.close()
    with open_cell(FakeCell()) as fake, pytest.raises(MgtuiError, match="not on MG400 at 127.0.0.1"):
        fake.session(tmp_path / "s", "gather")
    with pytest.raises(MgtuiError, match="no session here"):
        cell.session(tmp_path / "nowhere", "gather")


def test_a_real_cell_asks_the_person_for_what_only_a_person_can_do(tmp_path):
    person = Person(None, (None, None), "--origin and --x-point")
    with pytest.raises(MgtuiError, match="rough poses over dot \\(0, 0\\) and over dot \\(5, 0\\)") as err:
        person.frame_poses(SMALL.frame_dots, -20.0, 0.0)
    assert "--origin and --x-point" in err.value.todo
    with pytest.raises(MgtuiError, match="over dot \\(0, 0\\) and over dot \\(25, 0\\)"):
        Person(None, ((1.0, 2.0, 3.0), None)).frame_poses(((0, 0), (25, 0)), -20.0, 0.0)
    assert Person(None, ((1.0, 2.0, 3.0), None)).frame_poses(((0, 0), None), -20.0, 0.0)[1] is None
    with pytest.raises(MgtuiError, match="needs a person at the cell"):
        person.mount_gauge("side")
    asked = []
    Person(lambda p: asked.append(p) or "").mount_gauge("top")
    assert asked == ["mount the dial gauge raised, plunger pointing down, then press Enter"]


def test_the_plate_on_the_table_lowers_the_floor_and_a_real_cell_builds_without_connecting():
    station = Station()
    assert open_cell(Simulator(), station, fixture=PLATE).envelope.floor_z_mm == -119.0
    assert open_cell(Simulator(), station).envelope.floor_z_mm == -90.0
    cell = Cell(Mg400("192.0.2.1"), station)
    assert cell.envelope.floor_z_mm == -90.0 and not cell.state().connected and "192.0.2.1" in cell.label
    with pytest.raises(MgtuiError, match="backend is sim, but the robot is real"):
        _ = cell.probe


def test_the_measured_camera_tcp_is_kept_in_the_station_file_and_nothing_else_changes(tmp_path):
    path = tmp_path / "mgtui.toml"
    path.write_text("# cell A\n[robot]\nhost = '10.0.0.2'  # LAN1\n\n[camera]\nbackend = 'dvs'\n\n[board]\ncols = 26\n")
    keep_camera_tcp(path, Tool(60.19, 4.33, 0.0))
    text = path.read_text()
    assert "# cell A" in text and "host = '10.0.0.2'  # LAN1" in text
    assert load_station(path).camera.tcp_mm == (60.19, 4.33, 0.0) and load_station(path).board.cols == 26
    keep_camera_tcp(path, Tool(60.2, 4.3, 0.0))
    assert load_station(path).camera.tcp_mm == (60.2, 4.3, 0.0) and path.read_text().count("tcp_mm") == 1
    bare = tmp_path / "bare.toml"
    bare.write_text("[robot]\nhost = '10.0.0.3'\n")
    keep_camera_tcp(bare, Tool(1.0, 2.0, 3.0))
    assert load_station(bare).camera.tool == Tool(1.0, 2.0, 3.0) and load_station(bare).robot.host == "10.0.0.3"
    assert load_station(bare).gather_settings().tool == Tool(1.0, 2.0, 3.0)
    with open_cell(Simulator(), load_station(bare)) as cell:
        assert cell.keep_camera_tool(Tool(9.0, 9.0, 0.0)) is None           # the simulated camera is not the cell's
    with open_cell(FakeCell(), load_station(bare)) as cell:
        assert cell.keep_camera_tool(Tool(9.0, 8.0, 0.0)) == bare and cell.station.camera.tool == Tool(9.0, 8.0, 0.0)


def test_a_job_on_a_comparator_session_is_refused_for_gathering(tmp_path):
    with open_cell(Simulator(), fixture=PLATE) as cell, \
            cell.session(tmp_path / "c", "comparator", comparator=Station().comparator_settings()) as session:
        with pytest.raises(MgtuiError, match="is a comparator test, not a gathering"):
            frame.run(Job(cell, session))
        with pytest.raises(MgtuiError, match="is a comparator test"):
            gather.run(Job(cell, session))


def test_jogging_goes_in_gated_steps_on_any_cell():
    from mgtui.errors import MoveRefused
    from mgtui.procedures.jog import jog

    for target in (Simulator(), FakeCell()):
        with open_cell(target) as cell:
            cell.robot.set_tool(Tool(59.45, 4.905, 0.0))
            start = cell.robot.pose()
            up = jog(cell, "z", 1.0)
            assert up.z_mm == pytest.approx(start.z_mm + 1.0, abs=1e-5)
            assert jog(cell, "r", -5.0).r_deg == pytest.approx(start.r_deg - 5.0, abs=1e-5)
            with pytest.raises(MoveRefused, match="below the floor"):
                jog(cell, "z", -200.0)
            assert cell.robot.pose().z_mm == pytest.approx(up.z_mm, abs=1e-5)
            with pytest.raises(MgtuiError, match="jog along x, y, z or r"):
                jog(cell, "w", 1.0)
