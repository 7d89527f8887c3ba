"""A fake DobotVisionStudio, so a cell can run entirely over TCP (`mgtui fake-robot`) or in memory.

Two flows, as `[camera] fields` names them:
- millimetres: `dx_mm;dy_mm;height_mm` from the simulator's direct probe (every digit, so a
  gathering over TCP equals the in-process one) — a flow with its own calibration;
- pixels: `x;y;radius` of the dot nearest the image centre, as the thesis's flow reported
  it: the true dot centre projected through the camera model from the camera's true pose,
  radius from its distance, 0.02 px noise (what a good circle fit reaches).
`NG` when no dot is in view.
"""

from __future__ import annotations

import threading

import numpy as np

from mgtui.core.camera import CameraModel, Mount, camera_pose
from mgtui.devices.protocols import DotProbe
from mgtui.devices.sim.loopback import LineConversation
from mgtui.errors import NoDotInView


class PixelFlow:
    """What the thesis's DVS flow measured: the circle nearest the image centre, in pixels."""

    def __init__(self, cell, model: CameraModel, mount: Mount, rng: np.random.Generator) -> None:
        self.cell, self.model, self.mount, self.rng = cell, model, mount, rng

    def reply(self) -> str:
        flange, r = self.cell.robot.true_flange()
        R, t = camera_pose(flange, r, self.mount)
        board = self.cell.board
        n = board.T_base_board[:3, 2]
        axis = R[:, 2]
        hit = t + axis * ((board.dot_mm(0, 0) - t) @ n) / (axis @ n)
        c, row = board.nearest_dot(hit)
        p_cam = R.T @ (board.dot_mm(c, row) - t)
        u, v = self.model.project(p_cam)[0]
        radius = self.model.f_px * float(board.radii_mm[c, row]) / float(p_cam[2])
        if not (0 <= u < self.model.width_px and 0 <= v < self.model.height_px):
            return "NG"
        u, v = (float(w) + 0.02 * float(self.rng.standard_normal()) for w in (u, v))
        return f"{u!r};{v!r};{radius!r}"


class FakeDvs:
    """Answers its trigger string with the dot under the simulated camera (other lines: nothing)."""

    def __init__(self, probe: DotProbe, lock: threading.RLock, trigger: str = "TRIGGER", terminator: str = "\r\n",
                 pixels: PixelFlow | None = None) -> None:
        """`pixels`: answer in pixels with this flow instead of the probe's millimetres."""
        self.probe, self.lock, self.trigger, self.terminator, self.pixels = probe, lock, trigger, terminator, pixels

    @property
    def fields(self) -> list[str]:
        """The reply's layout, as `[camera] fields` must name it."""
        return ["x", "y", "radius"] if self.pixels is not None else ["dx_mm", "dy_mm", "height_mm"]

    def conversation(self) -> LineConversation:
        return LineConversation(self.answer, self.terminator)

    def answer(self, line: str) -> str | None:
        if line != self.trigger:
            return None                    # DVS ignores strings that are not its trigger
        with self.lock:
            if self.pixels is not None:
                return self.pixels.reply()
            try:
                m = self.probe.measure()
            except NoDotInView:
                return "NG"
        return f"{m.dx_mm!r};{m.dy_mm!r};{m.height_mm!r}"
