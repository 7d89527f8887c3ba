"""Camera back-ends behind one `Camera` protocol: the simulator, OpenCV capture, a folder of images."""

from __future__ import annotations

from pathlib import Path
from typing import Protocol

import cv2
import numpy as np

from mgtui.core.camera import CameraModel, Mount, camera_pose
from mgtui.errors import DeviceError
from mgtui.vision.render import Dot, Look, render

IMAGE_SUFFIXES = (".png", ".tif", ".tiff", ".bmp", ".jpg", ".jpeg")


class Camera(Protocol):
    name: str
    model: CameraModel

    def grab(self) -> np.ndarray:
        """One grey frame (uint8 or uint16); raise DeviceError when there is none."""

    def close(self) -> None: ...


class SimCamera:
    """Renders what the simulated camera sees from the simulated arm's true pose."""

    def __init__(self, cell, model: CameraModel = CameraModel(), mount: Mount = Mount(), look: Look = Look(),
                 seed: int = 0, name: str = "simulated camera") -> None:
        self.name = name
        self.model = model
        self.mount = mount
        """The true mount (the software knows only the tool it was told)."""
        self.look = look
        self.cell = cell
        self._rng = np.random.default_rng([seed, 6])

    def grab(self) -> np.ndarray:
        flange, r = self.cell.robot.true_flange()
        R, t = camera_pose(flange, r, self.mount)
        board = self.cell.board
        spec = board.spec
        n_cam = R.T @ board.T_base_board[:3, 2]
        axis = R[:, 2]
        hit = t + axis * ((board.dot_mm(0, 0) - t) @ board.T_base_board[:3, 2]) / (axis @ board.T_base_board[:3, 2])
        c0, r0 = board.nearest_dot(hit)
        dots = []
        for c in range(max(0, c0 - 2), min(spec.cols, c0 + 3)):
            for rr in range(max(0, r0 - 2), min(spec.rows, r0 + 3)):
                p_cam = R.T @ (board.dot_mm(c, rr) - t)
                dots.append(Dot(c, rr, p_cam, float(board.radii_mm[c, rr])))
        img, _ = render(self.model, dots, n_cam, self.look, self._rng)
        return img

    def close(self) -> None:
        pass


class OpenCVCamera:
    """A camera OpenCV can open: a device index or a stream URL."""

    def __init__(self, source: int | str, model: CameraModel = CameraModel()) -> None:
        self.name = f"camera {source!r}"
        self.model = model
        self._cap = cv2.VideoCapture(source)
        if not self._cap.isOpened():
            raise DeviceError(f"{self.name}: cannot be opened", "check the cable, the index or the URL, and that no "
                              "other program holds the camera")

    def grab(self) -> np.ndarray:
        ok, frame = self._cap.read()
        if not ok or frame is None:
            raise DeviceError(f"{self.name}: no frame", "check the camera's trigger mode and exposure")
        return frame if frame.ndim == 2 else cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)

    def close(self) -> None:
        self._cap.release()


class FolderCamera:
    """Replays the images of a folder in name order (offline work and tests)."""

    def __init__(self, folder: str | Path, model: CameraModel = CameraModel(), loop: bool = False) -> None:
        self.folder = Path(folder)
        self.name = f"image folder {self.folder}"
        self.model = model
        self.loop = loop
        self._files = sorted(p for p in self.folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES) \
            if self.folder.is_dir() else []
        if not self._files:
            raise DeviceError(f"{self.name}: no images ({', '.join(IMAGE_SUFFIXES)})", "check the folder")
        self._next = 0

    def grab(self) -> np.ndarray:
        if self._next >= len(self._files):
            if not self.loop:
                raise DeviceError(f"{self.name}: all {len(self._files)} images replayed", "start the replay again")
            self._next = 0
        path = self._files[self._next]
        self._next += 1
        img = cv2.imread(str(path), cv2.IMREAD_ANYDEPTH | cv2.IMREAD_GRAYSCALE)
        if img is None:
            raise DeviceError(f"{self.name}: {path.name} cannot be read as an image", "remove or replace the file")
        return img

    def close(self) -> None:
        pass
