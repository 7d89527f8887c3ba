"""Camera back-ends and the image-based measurement in the loop."""

import cv2
import numpy as np
import pytest

from mgtui.core.camera import CameraModel, Mount
from mgtui.core.kinematics import Pose, Tool
from mgtui.devices.camera import FolderCamera, OpenCVCamera, SimCamera
from mgtui.devices.sim import SimCell
from mgtui.errors import DeviceError, NoDotInView
from mgtui.procedures.camera_probe import CameraProbe
from mgtui.procedures.settings import GatherSettings
from mgtui.procedures.sim_workflow import sim_gather, sim_manifest
from mgtui.storage.session import Session

TOOL = Tool(59.45, 4.905)


def over_dot(cell, col=5, row=5, dx=0.0, dy=0.0):
    cell.robot.set_tool(TOOL)
    d = cell.board.dot_mm(col, row)
    pose = Pose(d[0] + dx, d[1] + dy, -20.0, 0.0)
    cell.robot.move_to(pose)
    return pose


def test_folder_camera_replays_in_order_and_says_when_done(tmp_path):
    for k in range(3):
        cv2.imwrite(str(tmp_path / f"{k:03d}.png"), np.full((8, 8), k * 10, np.uint8))
    (tmp_path / "notes.txt").write_text("not an image")
    cam = FolderCamera(tmp_path)
    assert [int(cam.grab()[0, 0]) for _ in range(3)] == [0, 10, 20]
    with pytest.raises(DeviceError, match="all 3 images replayed"):
        cam.grab()
    with pytest.raises(DeviceError, match="no images"):
        FolderCamera(tmp_path / "nowhere")


def test_an_absent_opencv_camera_is_a_device_error():
    with pytest.raises(DeviceError, match="cannot be opened"):
        OpenCVCamera(str("/nonexistent/stream.avi"))


def test_the_camera_probe_agrees_with_the_truth():
    cell = SimCell.create(0)
    pose = over_dot(cell)
    probe = CameraProbe(SimCamera(cell, CameraModel().binned(2), Mount()), 15.0, 3.0)
    mapping = probe.calibrate_axes(cell.robot, pose)
    M = np.array(mapping.image_from_base)
    assert np.allclose(M @ M.T, np.eye(2), atol=1e-9) and abs(M[0, 1]) < 0.01   # axes from the known moves
    for dx, dy in ((0.8, -0.4), (-1.5, 1.1)):
        over_dot(cell, dx=dx, dy=dy)
        m = probe.measure()
        truth = cell.probe.board.dot_mm(5, 5) - cell.robot.true_tcp_mm()
        assert m.dx_mm == pytest.approx(truth[0], abs=0.01) and m.dy_mm == pytest.approx(truth[1], abs=0.01)
        assert m.height_mm == pytest.approx(-truth[2], abs=0.01) and m.method == "spacing"


def test_no_dot_under_the_camera_is_no_dot_in_view():
    cell = SimCell.create(0)
    cell.robot.set_tool(TOOL)
    cell.robot.move_to(Pose(250.0, 250.0, -20.0, 0.0))
    probe = CameraProbe(SimCamera(cell, CameraModel().binned(4), Mount()), 15.0, 3.0)
    with pytest.raises(NoDotInView, match="no dot"):
        probe.locate()


def test_gathering_from_images(tmp_path):
    s = GatherSettings(cols=4, rows=3, frame_approaches=1, camera_binning=4)
    with Session.create(tmp_path / "cam", sim_manifest(0, s)) as session:
        summary = sim_gather(SimCell.create(0), session)
        assert summary.points == 12 and summary.not_converged == 0
        assert session.records("axes") and {p["height_method"] for p in session.records("point")} <= {"spacing", "radius"}
