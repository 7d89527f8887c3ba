"""Measurement from images (thesis §4.3): where the dot under the camera is, in millimetres.

x/y: the detected dot's offset from the image centre, turned into base-frame millimetres:
the image axes' directions come from two small known moves (instead of lining axes up by
hand, thesis §4.3.2), the scale from the board itself in every frame (the dots' spacing, or
the dot's radius) — the robot's own moves are off by its error gradient, the board is not.
Height: the camera's distance to the board from the spacing of the dots in view (pinhole,
absolute), or from the one dot's radius when it is alone in view; the method used is part
of every measurement.
"""

from __future__ import annotations

import numpy as np

from mgtui.core.camera import AxisMapping, CameraModel
from mgtui.core.kinematics import Pose
from mgtui.core.optics import px_per_mm_from_grid
from mgtui.devices.camera import Camera
from mgtui.devices.dvs import MM_FIELDS, PIXEL_FIELDS, DvsLink, DvsProbe, reply_numbers
from mgtui.devices.protocols import DotMeasurement, Robot
from mgtui.errors import DeviceError, NoDotInView
from mgtui.vision.detect import detect_all, detect_nearest

AXIS_STEP_MM = 1.0


class CameraProbe:
    """An `ImageProbe` made of a camera and the detector."""

    sees_images = True

    def __init__(self, camera: Camera, pitch_mm: float, dot_radius_mm: float,
                 radius_range_px: tuple[float, float] | None = None, gamma: float = 1.0) -> None:
        self.camera = camera
        self.name = camera.name
        self.pitch_mm = pitch_mm
        self.dot_radius_mm = dot_radius_mm
        m = camera.model
        nominal = m.f_px * dot_radius_mm / m.focus_distance_mm
        self.radius_range_px = radius_range_px or (0.6 * nominal, 1.6 * nominal)
        self.gamma = gamma
        self.mapping: AxisMapping | None = None
        self.last_method = ""
        """How the last height was measured: "spacing" or "radius"."""

    @property
    def model(self) -> CameraModel:
        return self.camera.model

    def locate(self) -> tuple[np.ndarray, float]:
        """Pixel offset of the nearest dot from the image centre, and the scale (px per mm)."""
        img = self.camera.grab()
        det = detect_nearest(img, self.radius_range_px, self.gamma)
        if not det.ok:
            raise NoDotInView(f"{self.name}: {det.verdict}" + (f" ({det.detail})" if det.detail else ""),
                              "jog the camera over a dot of the board, check the light and the focus")
        m = self.camera.model
        others = [d for d in detect_all(img, self.radius_range_px, self.gamma) if d.ok]
        if len(others) >= 2:
            scale = px_per_mm_from_grid(np.array([[d.dot.u_px, d.dot.v_px] for d in others]), self.pitch_mm)
            self.last_method = "spacing"
        else:
            scale = det.dot.radius_px / self.dot_radius_mm
            self.last_method = "radius"
        cx, cy = m.centre_px
        return np.array([det.dot.u_px - cx, det.dot.v_px - cy]), scale

    def dots_in_view(self) -> np.ndarray:
        """(N, 2) pixel centres of the whole dots in one frame (for the orientation check)."""
        found = detect_all(self.camera.grab(), self.radius_range_px, self.gamma)
        return np.array([[d.dot.u_px, d.dot.v_px] for d in found if d.ok]).reshape(-1, 2)

    def calibrate_axes(self, robot: Robot, pose: Pose) -> AxisMapping:
        """Two small known moves from `pose` (over a dot): how image motion maps to base x/y."""
        robot.move_to(pose)
        p0, _ = self.locate()
        cols = []
        for dx, dy in ((AXIS_STEP_MM, 0.0), (0.0, AXIS_STEP_MM)):
            robot.move_to(Pose(pose.x_mm + dx, pose.y_mm + dy, pose.z_mm, pose.r_deg))
            p, _ = self.locate()
            cols.append((p - p0) / AXIS_STEP_MM)
        robot.move_to(pose)
        A = np.column_stack(cols)                      # px of dot motion per mm of camera motion
        if abs(np.linalg.det(A)) < 1e-6:
            raise DeviceError(f"{self.name}: the dot did not move with the robot",
                              "check that the camera is fixed to the flange and sees the board")
        U, _, Vt = np.linalg.svd(A)
        Q = U @ Vt                                     # the nearest pure rotation (or reflection)
        self.mapping = AxisMapping(tuple(tuple(float(v) for v in r) for r in Q), pose.r_deg)
        return self.mapping

    def close(self) -> None:
        self.camera.close()

    def check(self) -> str:
        img = self.camera.grab()
        found = [d for d in detect_all(img, self.radius_range_px, self.gamma) if d.ok]
        if not found:
            raise NoDotInView(f"{self.name}: no dot in view", "put the camera over the board at the working height")
        return f"{self.name}: frame {img.shape[1]} × {img.shape[0]} {img.dtype}, {len(found)} whole dots in view"

    def measure(self) -> DotMeasurement:
        if self.mapping is None:
            raise DeviceError(f"{self.name}: the image axes are not mapped to the robot's yet",
                              "run the axis calibration (two small known moves over a dot) first")
        offset_px, px_per_mm = self.locate()
        # the camera must move by m to centre the dot: offset + s·Q·m = 0
        d = -np.array(self.mapping.image_from_base).T @ offset_px / px_per_mm
        return DotMeasurement(float(d[0]), float(d[1]), self.camera.model.f_px / px_per_mm, self.last_method)


class _DvsView:
    """What `CameraProbe` needs of a camera when the image stays inside DVS."""

    def __init__(self, link: DvsLink, model: CameraModel) -> None:
        self.name = link.name
        self.model = model
        self.link = link

    def grab(self) -> np.ndarray:
        raise DeviceError(f"{self.name}: DVS reports circles, not images", "use the camera directly for image work")

    def close(self) -> None:
        self.link.close()


class DvsPixelProbe(CameraProbe):
    """A flow that reports the circle in pixels (`x, y, radius`); everything else as a camera."""

    sees_images = False

    def __init__(self, link: DvsLink, model: CameraModel, pitch_mm: float, dot_radius_mm: float) -> None:
        super().__init__(_DvsView(link, model), pitch_mm, dot_radius_mm)
        self.link = link

    def locate(self) -> tuple[np.ndarray, float]:
        x, y, radius = reply_numbers(self.link, self.link.ask(), 3)
        lo, hi = self.radius_range_px
        if not lo <= radius <= hi:
            raise NoDotInView(f"{self.name}: circle radius {radius:.1f} px outside {lo:.0f}…{hi:.0f} px",
                              "check the flow's circle search and the camera's height over the board")
        self.last_method = "radius"
        cx, cy = self.camera.model.centre_px
        return np.array([x - cx, y - cy]), radius / self.dot_radius_mm

    def check(self) -> str:
        return f"{self.name}: {self.link.delimiter.join(self.link.ask())} ({', '.join(PIXEL_FIELDS)})"


def dvs_probe(link: DvsLink, fields: tuple[str, ...], model: CameraModel, pitch_mm: float, dot_radius_mm: float):
    if tuple(fields) == MM_FIELDS:
        return DvsProbe(link)
    if tuple(fields) == PIXEL_FIELDS:
        return DvsPixelProbe(link, model, pitch_mm, dot_radius_mm)
    raise DeviceError(f"DVS reply fields {list(fields)} not understood",
                      f"use {list(PIXEL_FIELDS)} or {list(MM_FIELDS)} in [camera] fields")
