"""The centring loop (thesis §4.3.4): land, measure, correct by what was seen, until centred."""

from __future__ import annotations

import threading
from typing import Callable, NamedTuple

import numpy as np

from mgtui.core.kinematics import Pose
from mgtui.devices.protocols import DotProbe, Robot
from mgtui.errors import ProcedureError
from mgtui.procedures.job import check_cancel
from mgtui.storage.manifest import CentringSettings
from mgtui.storage.records import Iteration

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


class Landed(NamedTuple):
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
    iterations: list[Landed]
    converged: bool


def iteration_journal(session, phase: str, dot, plane: int | None = None,
                      approach: int | None = None) -> Callable[[Landed], None]:
    """An `on_iteration` callback that journals each landing the moment it is measured."""
    count = [0]

    def record(it: Landed) -> None:
        count[0] += 1
        session.append(Iteration(phase=phase, dot=tuple(dot), n=count[0], commanded_mm=it.commanded_mm,
                                 displacement_mm=it.displacement_mm, plane=plane, approach=approach))

    return record


def centre_on_dot(robot: Robot, probe: DotProbe, start_mm, r_deg: float, settings: CentringSettings,
                  height_ref_mm: float | None, cancel: threading.Event | None = None,
                  on_iteration: Callable[[Landed], None] | None = None,
                  max_first_offset_mm: float | None = None) -> Centred:
    """Move, measure, correct by the measured displacement, until under the threshold.

    With `height_ref_mm` None only x and y are centred (the reference dot itself).
    `max_first_offset_mm` refuses a first sighting that far off (likely a neighbouring dot).
    """
    cmd = np.array(start_mm, dtype=float)
    iterations: list[Landed] = []
    for move in range(1, settings.max_moves + 1):
        check_cancel(cancel)
        land(robot, float(cmd[0]), float(cmd[1]), float(cmd[2]), r_deg, settings.approach_mm)
        m = probe.measure()
        dz = 0.0 if height_ref_mm is None else height_ref_mm - m.height_mm
        d = np.array([m.dx_mm, m.dy_mm, dz])
        it = Landed(tuple(float(v) for v in cmd), tuple(float(v) for v in d))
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
