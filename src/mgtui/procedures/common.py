"""What every procedure shares: progress reports, cancellation, the centring loop."""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from typing import Callable, NamedTuple

import numpy as np

from mgtui.core.kinematics import Pose
from mgtui.devices.protocols import DotProbe, Robot
from mgtui.errors import Cancelled, ProcedureError


class Progress(NamedTuple):
    """One progress report; `eta_s` is None until there is a rate to go by."""

    done: int
    total: int
    message: str
    eta_s: float | None = None


ProgressFn = Callable[[Progress], None]


def no_progress(_: Progress) -> None:
    pass


def check_cancel(cancel: threading.Event | None) -> None:
    if cancel is not None and cancel.is_set():
        raise Cancelled("cancelled", "everything measured so far is in the session; resume it to go on")


@dataclass
class Eta:
    """Estimates the time left from the pace of the items done in this run."""

    total: int
    done_before: int = 0
    _start: float = field(default_factory=time.monotonic)

    def report(self, done: int, message: str) -> Progress:
        ran = done - self.done_before
        elapsed = time.monotonic() - self._start
        eta = elapsed / ran * (self.total - done) if ran > 0 else None
        return Progress(done, self.total, message, eta)


@dataclass(frozen=True)
class CentringSettings:
    """Thesis §4.3.4: re-centre until the measured displacement is under the threshold."""

    threshold_mm: float = 0.02
    max_moves: int = 6
    max_step_mm: float = 5.0
    """A larger measured displacement means the wrong dot, a moved board, or a bad frame."""
    approach_mm: float = 0.3
    """Every landing comes from this far along (−x, −y, +z), so each joint takes up its
    backlash the same way every time (ISO 9283's unidirectional approach); 0 disables."""


APPROACH_DIRECTION = (-1.0, -1.0, 1.0)


def land(robot: Robot, x_mm: float, y_mm: float, z_mm: float, r_deg: float, approach_mm: float,
         desired: Pose | None = None) -> None:
    """Move to a pose through the approach point, so backlash is always taken up the same way.
    `desired`: the point a corrected pose stands for (the envelope checks the correction)."""
    if approach_mm > 0:
        k = approach_mm / 3 ** 0.5
        a = APPROACH_DIRECTION
        robot.move_to(Pose(x_mm + k * a[0], y_mm + k * a[1], z_mm + k * a[2], r_deg), desired)
    robot.move_to(Pose(x_mm, y_mm, z_mm, r_deg), desired)


class Iteration(NamedTuple):
    """One landing of the centring loop and what the camera saw after it."""

    commanded_mm: tuple[float, float, float]
    displacement_mm: tuple[float, float, float]
    """Dot minus TCP in x, y; reference height minus measured height in z."""


class Centred(NamedTuple):
    """Result of centring on one dot."""

    commanded_mm: tuple[float, float, float]
    """Best estimate of the command that puts the TCP on the dot: last command + last residual."""
    last_sent_mm: tuple[float, float, float]
    residual_mm: tuple[float, float, float]
    height_mm: float
    height_method: str
    iterations: list[Iteration]
    converged: bool


def iteration_journal(session, phase: str, dot, **extra) -> Callable[[Iteration], None]:
    """An `on_iteration` callback that journals each landing the moment it is measured."""
    count = [0]

    def record(it: Iteration) -> None:
        count[0] += 1
        session.append({"type": "iteration", "phase": phase, "dot": list(dot), **extra, "n": count[0],
                        "commanded_mm": list(it.commanded_mm), "displacement_mm": list(it.displacement_mm)})

    return record


def centre_on_dot(robot: Robot, probe: DotProbe, start_mm, r_deg: float, settings: CentringSettings,
                  height_ref_mm: float | None, cancel: threading.Event | None = None,
                  on_iteration: Callable[[Iteration], None] | None = None,
                  max_first_offset_mm: float | None = None) -> Centred:
    """Move, measure, correct by the measured displacement, until under the threshold.

    With `height_ref_mm` None only x and y are centred (the reference dot itself).
    `max_first_offset_mm` refuses a first sighting that far off (likely a neighbouring dot).
    """
    cmd = np.array(start_mm, dtype=float)
    iterations: list[Iteration] = []
    for move in range(1, settings.max_moves + 1):
        check_cancel(cancel)
        land(robot, float(cmd[0]), float(cmd[1]), float(cmd[2]), r_deg, settings.approach_mm)
        m = probe.measure()
        dz = 0.0 if height_ref_mm is None else height_ref_mm - m.height_mm
        d = np.array([m.dx_mm, m.dy_mm, dz])
        it = Iteration(tuple(float(v) for v in cmd), tuple(float(v) for v in d))
        iterations.append(it)
        if on_iteration is not None:
            on_iteration(it)
        size = float(np.linalg.norm(d))
        limit = max_first_offset_mm if move == 1 and max_first_offset_mm is not None else settings.max_step_mm
        if size > limit:
            raise ProcedureError(
                f"the dot seen is {size:.2f} mm from where it was expected (limit {limit:g} mm)",
                "check that the board has not moved and that the frame points were taught on the right dots",
            )
        if size < settings.threshold_mm or move == settings.max_moves:
            best = cmd + d
            return Centred(tuple(float(v) for v in best), it.commanded_mm, it.displacement_mm,
                           float(m.height_mm), m.method, iterations, size < settings.threshold_mm)
        cmd = cmd + d
    raise AssertionError("unreachable")
