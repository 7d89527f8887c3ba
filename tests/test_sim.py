import numpy as np
import pytest

from mgtui.core.kinematics import Pose, Tool
from mgtui.devices.sim import RobotErrorModel, SimCell, SimFaults
from mgtui.errors import LinkLost, NoDotInView, RobotAlarm


def test_a_seed_is_a_reproducible_robot_and_board():
    a, b, c = SimCell.create(3), SimCell.create(3), SimCell.create(4)
    assert a.robot.model == b.robot.model != c.robot.model
    assert np.array_equal(a.board.T_base_board, b.board.T_base_board)
    assert RobotErrorModel.from_seed(3) == a.robot.model


def test_error_model_is_plausible_for_an_mg400():
    for seed in range(20):
        m = RobotErrorModel.from_seed(seed)
        assert 0.8 <= m.joint_offsets_deg[1] <= 1.3 and 0.35 <= m.joint_offsets_deg[2] <= 0.65
        assert max(abs(m.geometry.l2_mm - 174.2076), abs(m.geometry.l3_mm - 175.0707)) <= 0.7
        assert all(0.001 <= b <= 0.004 for b in m.backlash_deg)          # a few to tens of µm at the TCP


def test_the_controller_reports_its_nominal_pose_not_the_truth():
    cell = SimCell.create(0)
    cell.robot.set_tool(Tool(59.45, 4.905))
    target = Pose(330.0, 20.0, -20.0, 0.0)
    cell.robot.move_to(target)
    assert np.allclose(cell.robot.pose(), target, atol=1e-9)
    miss = cell.robot.true_tcp_mm() - target.xyz
    assert 0.5 < np.linalg.norm(miss) < 10.0                          # millimetres off, as the thesis found


def test_landing_scatter_depends_on_the_path():
    cell = SimCell.create(0)
    r = cell.robot
    base = Pose(320.0, 0.0, -20.0, 0.0)
    r.move_to(base)
    first = r.true_tcp_mm()
    r.move_to(Pose(320.0, 0.0, -20.0, 0.0))                           # no motion: same landing
    assert np.allclose(r.true_tcp_mm(), first)
    far = []
    for k in range(60):
        r.move_to(Pose(250.0, 100.0 * (-1) ** k, -20.0, 0.0))
        r.move_to(base)
        far.append(r.true_tcp_mm())
    spread = np.std(far, axis=0)
    assert np.all(spread > 0.01) and np.all(spread < 0.06)             # repeatability of a few hundredths


def test_alarms_stick_until_cleared_and_unreachable_targets_alarm():
    cell = SimCell.create(0, faults=SimFaults(alarm_after_moves=2), bare=True)
    r = cell.robot
    r.move_to(Pose(300.0, 0.0, -20.0, 0.0))
    with pytest.raises(RobotAlarm, match="alarm 112: collision") as err:
        r.move_to(Pose(301.0, 0.0, -20.0, 0.0))
    assert err.value.alarm_id == 112
    with pytest.raises(RobotAlarm):
        r.move_to(Pose(302.0, 0.0, -20.0, 0.0))
    r.clear_alarm()
    r.move_to(Pose(302.0, 0.0, -20.0, 0.0))
    with pytest.raises(RobotAlarm, match="alarm 17") as err:
        r.move_to(Pose(900.0, 0.0, 0.0, 0.0))
    assert "out of the arm's reach" in err.value.meaning


def test_a_dropped_link_fails_every_call_until_reconnected():
    cell = SimCell.create(0, faults=SimFaults(link_drop_after_moves=1))
    with pytest.raises(LinkLost, match="link dropped"):
        cell.robot.move_to(Pose(300.0, 0.0, -20.0, 0.0))
    with pytest.raises(LinkLost):
        cell.robot.pose()
    cell.robot.reconnect()
    cell.robot.move_to(Pose(300.0, 0.0, -20.0, 0.0))


def test_no_dot_in_view_far_from_the_board():
    cell = SimCell.create(0)
    cell.robot.move_to(Pose(250.0, 250.0, -20.0, 0.0))
    with pytest.raises(NoDotInView, match="no dot in view"):
        cell.probe.measure()


def test_the_probe_sees_the_dot_under_the_camera_with_camera_like_noise():
    cell = SimCell.create(0)
    cell.robot.set_tool(Tool(59.45, 4.905))
    dot = cell.board.dot_mm(5, 5)
    cell.robot.move_to(Pose(dot[0] + 1.0, dot[1] - 0.5, -20.0, 0.0))
    m = cell.probe.measure()
    truth = dot - cell.robot.true_tcp_mm()
    assert abs(m.dx_mm - truth[0]) < 0.01 and abs(m.dy_mm - truth[1]) < 0.01
    assert m.height_mm == pytest.approx(-truth[2], abs=0.03)


def test_a_printed_paper_board_has_scattered_dots_and_waves():
    from mgtui.devices.sim import BoardSpec

    paper = SimCell.create(0, spec=BoardSpec(radius_scatter_mm=0.03, warp_mm=0.4))
    flat = SimCell.create(0)
    assert np.std(paper.board.radii_mm) == pytest.approx(0.03, rel=0.3) and np.ptp(flat.board.radii_mm) == 0
    heights = [paper.board.dot_mm(c, 0)[2] - flat.board.dot_mm(c, 0)[2] for c in range(26)]
    assert max(heights) == pytest.approx(0.4, abs=0.05) and min(heights) == pytest.approx(-0.4, abs=0.05)
    assert np.array_equal(paper.board.moved((3.0, 1.0)).radii_mm, paper.board.radii_mm)   # the same board, slid


def test_the_envelope_stands_in_front_of_the_simulated_arm():
    from mgtui.errors import MoveRefused

    cell = SimCell.create(0)
    r = cell.robot
    r.move_to(Pose(300.0, 0.0, -20.0, 0.0))
    for target, why in ((Pose(900.0, 0.0, 0.0, 0.0), "out of the arm's reach"),
                        (Pose(300.0, 0.0, -140.0, 0.0), "below the floor"),
                        (Pose(300.0, 0.0, float("nan"), 0.0), "not a finite pose")):
        with pytest.raises(MoveRefused, match=why):
            r.move_to(target)
    with pytest.raises(MoveRefused, match="correction of 12.00 mm"):
        r.move_to(Pose(312.0, 0.0, -20.0, 0.0), desired=Pose(300.0, 0.0, -20.0, 0.0))
    assert r.pose()[:3] == pytest.approx((300.0, 0.0, -20.0))          # nothing moved
