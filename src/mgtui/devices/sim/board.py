"""The simulated circle-grid board and the direct dot probe that stands in for the camera."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mgtui.core.frames import apply, invert_rz, rz_transform
from mgtui.devices.protocols import DotMeasurement
from mgtui.errors import NoDotInView


@dataclass(frozen=True)
class BoardSpec:
    """The dot grid (thesis §2.3: 26 columns × the first 11 rows, 15 mm pitch, 6 mm dots)."""

    cols: int = 26
    rows: int = 11
    pitch_mm: float = 15.0
    dot_diameter_mm: float = 6.0
    radius_scatter_mm: float = 0.0
    """Printing defects: σ of each dot's radius (a printed paper board; the LDPE board: 0)."""
    warp_mm: float = 0.0
    """A paper board not lying flat: amplitude of an undulation along the board's x (Fig. 5.10)."""
    warp_period_mm: float = 70.0


class SimBoard:
    """A board lying on the table at a pose the software never reads."""

    def __init__(self, spec: BoardSpec, T_base_board: np.ndarray, radii_mm: np.ndarray | None = None) -> None:
        self.spec = spec
        self.T_base_board = T_base_board
        self.radii_mm = radii_mm if radii_mm is not None else np.full((spec.cols, spec.rows), spec.dot_diameter_mm / 2)
        """Each dot's printed radius."""

    @classmethod
    def placed(cls, spec: BoardSpec, rng: np.random.Generator,
               first_dot_mm=(420.0, -187.5, -120.0), angle_deg: float = 90.0) -> "SimBoard":
        """Put the board down roughly where asked: a few mm and a fraction of a degree off.

        The default matches the thesis set-up: first dot far right, x along the far edge
        to the left, rows running toward the robot.
        """
        offset = np.array([*rng.uniform(-3.0, 3.0, 2), 0.0])
        angle = angle_deg + float(rng.uniform(-0.5, 0.5))
        radii = spec.dot_diameter_mm / 2 + spec.radius_scatter_mm * rng.standard_normal((spec.cols, spec.rows))
        return cls(spec, rz_transform(angle, np.asarray(first_dot_mm) + offset), radii)

    def moved(self, shift_mm=(0.0, 0.0), rotate_deg: float = 0.0) -> "SimBoard":
        """The same board slid by `shift_mm` along its own axes and turned about its first dot."""
        T_shift = rz_transform(rotate_deg, (shift_mm[0], shift_mm[1], 0.0))
        return SimBoard(self.spec, self.T_base_board @ T_shift, self.radii_mm)

    def dot_mm(self, col: int, row: int) -> np.ndarray:
        """True centre of dot (col, row) in the base frame (on the warped surface, if warped)."""
        return self.point_mm(col * self.spec.pitch_mm, row * self.spec.pitch_mm)

    def point_mm(self, x_mm: float, y_mm: float) -> np.ndarray:
        """The board surface's point at (x, y) in the board's own frame, in the base frame."""
        s = self.spec
        z = s.warp_mm * math.sin(2 * math.pi * x_mm / s.warp_period_mm) if s.warp_mm else 0.0
        return apply(self.T_base_board, np.array([x_mm, y_mm, z]))

    def nearest_dot(self, p_base_mm: np.ndarray) -> tuple[int, int]:
        s = self.spec
        b = apply(invert_rz(self.T_base_board), p_base_mm)
        col = min(max(round(b[0] / s.pitch_mm), 0), s.cols - 1)
        row = min(max(round(b[1] / s.pitch_mm), 0), s.rows - 1)
        return col, row


class SimProbe:
    """Direct probe of the TCP-to-dot displacement with camera-like noise.

    Noise: σ 2 µm in x/y (0.02 px centroid error at ~16 µm/px) and 5 µm in height
    (radius-based height at 100 mm stand-off, ../shared/reference/dot-measurement.md).
    """

    def __init__(self, robot, board: SimBoard, rng: np.random.Generator,
                 fov_radius_mm: float = 12.0, sigma_xy_mm: float = 0.002,
                 sigma_height_mm: float = 0.005, name: str = "simulated camera") -> None:
        self.name = name
        self.robot = robot
        self.board = board
        self._rng = rng
        self.fov_radius_mm = fov_radius_mm
        self.sigma_xy_mm = sigma_xy_mm
        self.sigma_height_mm = sigma_height_mm

    def measure(self) -> DotMeasurement:
        p = self.robot.true_tcp_mm()
        dot = self.board.dot_mm(*self.board.nearest_dot(p))
        d = dot - p
        if math.hypot(d[0], d[1]) > self.fov_radius_mm:
            raise NoDotInView(
                f"{self.name}: no dot in view (nearest dot centre is {math.hypot(d[0], d[1]):.1f} mm away)",
                "jog the camera over a dot of the board and try again",
            )
        n = self._rng.standard_normal(3)
        return DotMeasurement(
            float(d[0] + self.sigma_xy_mm * n[0]),
            float(d[1] + self.sigma_xy_mm * n[1]),
            float(-d[2] + self.sigma_height_mm * n[2]),
        )

    def check(self) -> str:
        m = self.measure()
        return f"{self.name}: dot at {m.dx_mm:+.3f}, {m.dy_mm:+.3f} mm, {m.height_mm:.3f} mm above the board"

    def close(self) -> None:
        pass
