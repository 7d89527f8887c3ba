"""Camera back-ends and the image-based measurement in the loop."""

import cv2
import numpy as np
import pytest
from conftest import gather_board, sim_session

from mgtui.core.camera import CameraModel, Mount
from mgtui.core.kinematics import Pose, Tool
from mgtui.devices.camera import FolderCamera, OpenCVCamera, SimCamera
from mgtui.devices.camera_probe import CameraProbe
from mgtui.devices.sim import SimCell
from mgtui.errors import DeviceError, NoDotInView
from mgtui.storage.manifest import GatherSettings
from mgtui.storage.records import Axes, Point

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
    cell, session = sim_session(tmp_path / "cam", GatherSettings(cols=4, rows=3, frame_approaches=1, camera_binning=4))
    with cell, session:
        summary = gather_board(cell, session)
        assert summary.points == 12 and summary.not_converged == 0 and "camera 4×4 binning" in cell.label
        assert session.records(Axes) and {p.height_method for p in session.records(Point)} <= {"spacing", "radius"}


class ScriptedDvs:
    """A DVS TCP server that answers each trigger with the next scripted line."""

    def __init__(self, replies):
        import socket
        import threading

        self.replies = list(replies)
        self.server = socket.create_server(("127.0.0.1", 0))
        self.port = self.server.getsockname()[1]
        threading.Thread(target=self._serve, daemon=True).start()

    def _serve(self):
        conn, _ = self.server.accept()
        with conn:
            buf = b""
            while data := conn.recv(100):                  # until the client closes
                buf += data
                while b"\r\n" in buf:
                    _, _, buf = buf.partition(b"\r\n")
                    reply = self.replies.pop(0) if self.replies else None
                    if reply is not None:                  # None: the flow never answers
                        conn.sendall(reply.encode() + b"\r\n")


def test_dvs_pixel_replies_become_millimetres_and_ng_is_no_dot():
    from mgtui.core.camera import AxisMapping
    from mgtui.devices.camera_probe import DvsPixelProbe, dvs_probe
    from mgtui.devices.dvs import DvsLink
    from mgtui.errors import LinkLost

    model = CameraModel()
    cx, cy = model.centre_px
    r_px = model.f_px * 3.0 / model.focus_distance_mm
    dvs = ScriptedDvs([f"{cx + 2 * r_px / 3:.4f};{cy:.4f};{r_px:.4f}", "NG", f"{cx};{cy};{r_px * 5}", f"nan;{cy};{r_px}",
                       None])
    probe = dvs_probe(DvsLink("127.0.0.1", dvs.port, timeout_s=0.5), ("x", "y", "radius"), model, 15.0, 3.0)
    assert isinstance(probe, DvsPixelProbe)
    probe.mapping = AxisMapping(((1.0, 0.0), (0.0, 1.0)))
    m = probe.measure()
    assert m.dx_mm == pytest.approx(-2.0, abs=1e-3) and m.dy_mm == pytest.approx(0.0, abs=1e-3)
    assert m.method == "radius" and m.height_mm == pytest.approx(model.focus_distance_mm, rel=1e-3)
    with pytest.raises(NoDotInView, match="no circle found"):
        probe.measure()
    with pytest.raises(NoDotInView, match="radius .* outside"):
        probe.measure()
    with pytest.raises(NoDotInView, match="no circle found .*'nan;"):     # a NaN never becomes a measurement
        probe.measure()
    with pytest.raises(LinkLost, match="no reply within 0.5 s"):
        probe.measure()


def test_an_absent_genicam_stack_is_a_device_error_naming_the_fix():
    try:
        import harvesters  # noqa: F401
        pytest.skip("harvesters is installed here")
    except ImportError:
        pass
    from mgtui.devices.genicam import GenICamCamera

    with pytest.raises(DeviceError, match="harvesters package is not installed") as err:
        GenICamCamera("/opt/MVS/lib/64/MvProducerU3V.cti")
    assert "mgtui[genicam]" in err.value.todo
