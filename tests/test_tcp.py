import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mgtui.core.camera import CameraModel, Mount
from mgtui.core.kinematics import NOMINAL, Pose, Tool
from mgtui.core.tcp import solve_tcp, two_pose_tcp
from mgtui.devices.camera import SimCamera
from mgtui.devices.camera_probe import CameraProbe
from mgtui.devices.sim import SimCell
from mgtui.procedures.tcp import multi_pose_tcp
from mgtui.storage.manifest import CentringSettings


def rz(deg):
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    return np.array([[c, -s], [s, c]])


@settings(max_examples=50)
@given(st.floats(-80, 80), st.floats(-80, 80))
def test_least_squares_recovers_the_tool_from_exact_poses(tx, ty):
    t = np.array([tx, ty])
    dots = np.array([[300.0, 0.0], [320.0, 40.0], [280.0, -30.0]])
    F, r, idx = [], [], []
    for i, p in enumerate(dots):
        for a in (-30.0, 0.0, 30.0):
            F.append(p - rz(a) @ t)
            r.append(a)
            idx.append(i)
    fit = solve_tcp(F, r, idx)
    assert np.allclose(fit.tool_xy_mm, t, atol=1e-9) and np.allclose(fit.dots_xy_mm, dots, atol=1e-9)
    assert fit.residual_mm.max() < 1e-9 and np.isfinite(fit.condition)
    assert np.allclose(two_pose_tcp(F[0], r[0], F[1], r[1]), t, atol=1e-9)


def test_grid_solve_recovers_the_tool_and_the_arm_offsets():
    from mgtui.core.tcp import solve_tcp_on_grid

    t, theta, pitch = np.array([59.0, 6.0]), 90.3, 15.0
    offsets = [np.array([0.4, -0.2]), np.array([-0.3, 0.5])]          # the arm's error at each place
    F, r, grp, grid = [], [], [], []
    for j, place in enumerate((np.array([300.0, -50.0]), np.array([330.0, 20.0]))):
        for a in (-30.0, 0.0, 30.0):
            cam = place + rz(a) @ t
            g = np.rint(rz(-theta) @ cam / pitch) * pitch
            F.append(rz(theta) @ g - rz(a) @ t - offsets[j])
            r.append(a)
            grp.append(j)
            grid.append(g)
    fit = solve_tcp_on_grid(F, r, grp, grid, theta)
    assert np.allclose(fit.tool_xy_mm, t, atol=1e-6) and fit.residual_mm.max() < 1e-6


def test_multi_pose_tcp_on_a_perfect_arm_finds_the_camera():
    cell = SimCell.create(0)
    perfect = dataclasses.replace(cell.robot.model, joint_offsets_deg=(0, 0, 0, 0), geometry=NOMINAL, sag_mm=0.0,
                                  backlash_deg=(0, 0, 0), scatter_mm=(0, 0, 0), gear_scale=(0, 0, 0),
                                  j1_wobble_deg=(0, 0))
    cell.robot.model = perfect
    true = (60.2, 4.3)
    probe = CameraProbe(SimCamera(cell, CameraModel().binned(4), Mount((*true, 0.0))), 15.0, 3.0)
    guess = Tool(59.45, 4.905)
    cell.robot.set_tool(guess)
    d = cell.board.dot_mm(5, 3)
    probe.calibrate_axes(cell.robot, Pose(d[0], d[1], -20.0, 0.0))
    dots = [tuple(cell.board.dot_mm(c, r)[:2]) for c, r in ((5, 3), (9, 5))]
    res = multi_pose_tcp(cell.robot, probe, dots, -20.0, (-30.0, 0.0, 30.0), guess, CentringSettings(threshold_mm=0.005))
    assert res.fit.tool_xy_mm == pytest.approx(true, abs=0.02)
    assert len(res.poses) == 6 and res.fit.residual_mm.max() < 0.02
    assert cell.robot.tool.x_mm == pytest.approx(true[0], abs=0.02)               # pushed to the robot


def test_orientation_check_reads_the_mount_tilt_and_says_which_way():
    from mgtui.procedures.orientation import check_orientation

    cell = SimCell.create(0)
    cell.robot.set_tool(Tool(59.45, 4.905))
    probe = CameraProbe(SimCamera(cell, CameraModel(), Mount(tilt_x_deg=0.4, tilt_y_deg=-0.03)), 15.0, 3.0)
    centre = (cell.board.dot_mm(5, 3) + cell.board.dot_mm(6, 4)) / 2
    o = check_orientation(cell.robot, probe, Pose(centre[0], centre[1], -20.0, 0.0))
    assert o.tilt_x_deg == pytest.approx(0.4, abs=0.06) and abs(o.tilt_y_deg) < 0.08
    assert not o.ok and [t.axis for t in o.turns] == ["x"]
    assert "x-tilt screw (the flange's +y side)" in o.advice and "anticlockwise" in o.advice   # pull screws: let out
    from mgtui.errors import ProcedureError

    d = cell.board.dot_mm(5, 3)
    with pytest.raises(ProcedureError, match="four"):
        check_orientation(cell.robot, probe, Pose(d[0], d[1], -20.0, 0.0))


def test_two_heights_read_the_tilt_on_a_perfect_arm():
    from mgtui.procedures.orientation import check_orientation_two_heights

    cell = SimCell.create(0)
    cell.robot.model = dataclasses.replace(cell.robot.model, joint_offsets_deg=(0, 0, 0, 0), geometry=NOMINAL,
                                           sag_mm=0.0, backlash_deg=(0, 0, 0), scatter_mm=(0, 0, 0),
                                           gear_scale=(0, 0, 0), j1_wobble_deg=(0, 0))
    cell.robot.set_tool(Tool(59.45, 4.905))
    probe = CameraProbe(SimCamera(cell, CameraModel().binned(4), Mount(tilt_x_deg=0.4, tilt_y_deg=-0.2)), 15.0, 3.0)
    d = cell.board.dot_mm(5, 3)
    over = Pose(d[0], d[1], -20.0, 0.0)
    probe.calibrate_axes(cell.robot, over)
    o = check_orientation_two_heights(cell.robot, probe, over)
    assert o.tilt_x_deg == pytest.approx(0.4, abs=0.02) and o.tilt_y_deg == pytest.approx(-0.2, abs=0.02)


@settings(max_examples=200)
@given(st.floats(30, 90), st.floats(-20, 20), st.floats(-180, 180))
def test_the_chosen_turns_land_the_camera_no_further_from_a_dot_than_thirty_degrees(tx, ty, board_deg):
    from mgtui.core.frames import rot2
    from mgtui.procedures.tcp import tcp_turns_deg

    t = np.array([tx, ty])

    def miss(r):
        m = rot2(board_deg).T @ (rot2(r) @ t - t) / 15.0
        return np.hypot(*(m - np.rint(m))) * 15.0

    low, zero, high = tcp_turns_deg(Tool(tx, ty), board_deg, 15.0)
    assert zero == 0.0 and low < -19.9 and high > 19.9
    assert miss(low) <= miss(-30.0) + 0.1 and miss(high) <= miss(30.0) + 0.1


def test_camera_commands_journal_the_tilt_and_set_the_measured_tool(tmp_path, capsys):
    import json

    from mgtui.cli import main
    from mgtui.cli.camera import EXIT_ADJUST
    from mgtui.storage.session import Session

    s = tmp_path / "cam"
    assert main(["camera", "orient", "--sim", "--session", str(tmp_path / "o"), "--binning", "1",
                 "--tilt", "0.4,0"]) == EXIT_ADJUST
    assert "about the flange's x axis" in capsys.readouterr().out
    assert main(["camera", "tcp", "--sim", "--session", str(s), "--binning", "4", "--mount", "60.2,4.3,0"]) == 0
    out = capsys.readouterr().out
    records = [json.loads(line) for line in (s / "journal.jsonl").read_text().splitlines()]
    orient = [json.loads(line) for line in (tmp_path / "o" / "journal.jsonl").read_text().splitlines()
              if json.loads(line)["type"] == "orientation"]
    tcp = [r for r in records if r["type"] == "tcp"]
    assert len(orient) == 1 and orient[0]["tilt_x_deg"] == pytest.approx(0.4, abs=0.06) and not orient[0]["ok"]
    assert len(tcp) == 1 and tcp[0]["tool_mm"][:2] == pytest.approx([60.2, 4.3], abs=0.1)
    assert len(tcp[0]["poses"]) == 15 and "condition number" in out and "two-pose" in out
    assert "this session gathers with it" in out
    with Session.open(s) as session:                    # the session's tool: gather uses it without --tool
        assert session.manifest.gather.tool == Tool(*tcp[0]["tool_mm"])


@pytest.mark.parametrize("tilt_deg, scatter_deg, ok, says", [
    (0.04, 0.01, True, "within 0.05°"),                      # square, and the check resolves it
    (0.06, 0.01, True, "own scatter"),                       # over, but not by more than the check can tell
    (0.20, 0.01, False, "turn the x-tilt screw"),
    (0.04, 0.15, True, "cannot confirm it"),                 # the check cannot tell 0.05° apart: it says so
])
def test_the_orientation_verdict_weighs_the_checks_own_scatter(tilt_deg, scatter_deg, ok, says):
    from mgtui.procedures.orientation import verdict

    o = verdict(tilt_deg, 0.0, 0.05, "dot pattern", scatter_deg)
    assert o.ok == ok and says in o.advice


def test_turning_the_screws_as_the_check_says_squares_the_camera(tmp_path):
    """The screw, the way and the turns the check names, turned by the simulated technician's hand
    (a little off), take the tilt the simulated camera really has under the threshold in a few rounds."""
    from conftest import sim_session

    from mgtui.procedures import orientation
    from mgtui.procedures.job import Job

    cell, session = sim_session(tmp_path / "s", camera_binning=2, camera_tilt_deg=(0.35, -0.25))
    with cell, session:
        job = Job(cell, session)
        checks = [orientation.run(job)]
        while not checks[-1].ok and len(checks) < 4:
            checks.append(orientation.run(job, adjusted=True))
    assert not checks[0].ok and {t.axis for t in checks[0].turns} == {"x", "y"}
    assert checks[-1].ok and len(checks) <= 3
    assert max(abs(checks[1].tilt_x_deg), abs(checks[1].tilt_y_deg)) < 0.1        # the first round took most out


def test_screw_turns_follow_the_station_file():
    from mgtui.core.mount_screws import PUSH, MountScrews, screw_turns

    pull = screw_turns(0.2, 0.0, MountScrews(pitch_mm=0.5, x_lever_mm=30.0))[0]
    assert pull.turns == pytest.approx(30 * np.sin(np.radians(0.2)) / 0.5) and not pull.clockwise
    other_side = screw_turns(0.2, 0.0, MountScrews(x_lever_mm=-30.0))[0]
    assert other_side.side == "−y" and other_side.clockwise                   # the −y side must come up
    assert screw_turns(0.2, 0.0, MountScrews(x_lever_mm=30.0, sense=PUSH))[0].clockwise
    assert screw_turns(0.04, -0.04, MountScrews(), threshold_deg=0.05) == []
