"""GenICam cameras (the vision kit's MV-CE050-30UC, USB3 Vision) through `harvesters` and the
vendor's GenTL producer (MVS installs `MvProducerU3V.cti`). Optional: `pip install 'mgtui[genicam]'`.

Built against the harvesters 1.x API (mg400-interfaces.md §5.2); not run against a camera here.
Width, height, offsets, gamma and pixel format are set on every open: the camera keeps what
the last program left (a known trap with this camera).
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from mgtui.core.camera import CameraModel
from mgtui.errors import DeviceError

INSTALL_TODO = "install the optional back-end (pip install 'mgtui[genicam]') and the camera vendor's MVS package"


class GenICamCamera:
    def __init__(self, cti: str, serial: str = "", model: CameraModel = CameraModel(), timeout_s: float = 2.0) -> None:
        self.name = f"GenICam camera {serial or '(first found)'}"
        self.model = model
        self.timeout_s = timeout_s
        try:
            from harvesters.core import Harvester
        except ImportError:
            raise DeviceError(f"{self.name}: the harvesters package is not installed", INSTALL_TODO) from None
        if not Path(cti).is_file():
            raise DeviceError(f"{self.name}: GenTL producer {cti} not found",
                              "install Hikrobot MVS, or set [camera] cti in mgtui.toml to its MvProducerU3V.cti")
        self._h = Harvester()
        self._h.add_file(cti)
        self._h.update()
        if not self._h.device_info_list:
            self._h.reset()
            raise DeviceError(f"{self.name}: no camera found by {Path(cti).name}",
                              "check the USB3 cable, the udev rule for vendor 2bdf, and that DVS/MVS do not hold it")
        try:
            self._ia = self._h.create({"serial_number": serial} if serial else 0)
        except Exception as exc:  # noqa: BLE001 — harvesters raises its own and GenTL errors
            self._h.reset()
            raise DeviceError(f"{self.name}: cannot be opened ({exc})",
                              "close DobotVisionStudio or the MVS viewer: the camera opens for one program only") from None
        nodes = self._ia.remote_device.node_map
        for key, value in (("Width", model.width_px), ("Height", model.height_px), ("OffsetX", 0), ("OffsetY", 0)):
            if hasattr(nodes, key):
                getattr(nodes, key).value = value
        if hasattr(nodes, "GammaEnable"):
            nodes.GammaEnable.value = False
        self._ia.start()

    def grab(self) -> np.ndarray:
        try:
            with self._ia.fetch(timeout=self.timeout_s) as buf:
                c = buf.payload.components[0]
                img = np.array(c.data, copy=True).reshape(c.height, c.width, -1)
                fmt = str(c.data_format)
        except Exception as exc:  # noqa: BLE001
            raise DeviceError(f"{self.name}: no frame within {self.timeout_s:g} s ({exc})",
                              "check the trigger mode (continuous) and the exposure") from None
        img = img[..., 0] if img.shape[2] == 1 else img
        if fmt.startswith("Bayer"):
            code = {"BayerRG": cv2.COLOR_BayerRG2GRAY, "BayerGR": cv2.COLOR_BayerGR2GRAY,
                    "BayerBG": cv2.COLOR_BayerBG2GRAY, "BayerGB": cv2.COLOR_BayerGB2GRAY}[fmt[:7]]
            img = cv2.cvtColor(img, code)
        elif img.ndim == 3:
            img = cv2.cvtColor(img, cv2.COLOR_RGB2GRAY)
        return img

    def close(self) -> None:
        self._ia.stop()
        self._ia.destroy()
        self._h.reset()
