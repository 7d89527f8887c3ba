"""Tool centre point from poses centred on the same dots at several orientations (thesis §4.2.2).

Each centred pose says: flange + Rz(r)·t = dot. With N dots × M orientations the system is
redundant (2NM equations, 2 + 2N unknowns); it is solved by least squares (SVD). An
uncalibrated arm misplaces the flange differently at each orientation, and that limits the
answer (the residual per pose shows by how much).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from mgtui.core.frames import rot2


class TcpFit(NamedTuple):
    tool_xy_mm: tuple[float, float]
    dots_xy_mm: np.ndarray
    """(N, 2) where each dot is, in the base frame."""
    residual_mm: np.ndarray
    """Per pose, how far the fit leaves it."""
    condition: float
    """Condition number of the least-squares system (large: orientations too alike)."""


def solve_tcp(flange_xy_mm, r_deg, dot_index) -> TcpFit:
    F = np.asarray(flange_xy_mm, dtype=float).reshape(-1, 2)
    r = np.asarray(r_deg, dtype=float).ravel()
    idx = np.asarray(dot_index, dtype=int).ravel()
    n_dots = int(idx.max()) + 1
    A = np.zeros((2 * len(F), 2 + 2 * n_dots))
    for k in range(len(F)):
        A[2 * k:2 * k + 2, 0:2] = rot2(r[k])
        A[2 * k:2 * k + 2, 2 + 2 * idx[k]:4 + 2 * idx[k]] = -np.eye(2)
    b = -F.ravel()
    x, *_ = np.linalg.lstsq(A, b, rcond=None)
    s = np.linalg.svd(A, compute_uv=False)
    res = (A @ x - b).reshape(-1, 2)
    return TcpFit((float(x[0]), float(x[1])), x[2:].reshape(-1, 2), np.linalg.norm(res, axis=1), float(s[0] / s[-1]))


def two_pose_tcp(flange_a_xy, r_a_deg: float, flange_b_xy, r_b_deg: float, dot_b_minus_a_mm=(0.0, 0.0)) -> tuple[float, float]:
    """DobotStudio's method: one dot, two orientations — (Rz(a) − Rz(b))·t = F_b − F_a
    (plus the known step between the dots when the second pose is centred on another one)."""
    M = rot2(r_a_deg) - rot2(r_b_deg)
    t = np.linalg.solve(M, np.asarray(flange_b_xy, dtype=float) - np.asarray(flange_a_xy, dtype=float)
                        - np.asarray(dot_b_minus_a_mm, dtype=float))
    return float(t[0]), float(t[1])


def solve_tcp_on_grid(flange_xy_mm, r_deg, group, grid_xy_mm, board_angle_deg: float) -> TcpFit:
    """TCP from poses centred on different dots of a grid of known pitch and angle.

    The poses come in groups that keep the flange within a few mm of one place while the tool
    turns, so the arm's own error is the same within a group: one unknown offset per group
    takes it, and the tool is left clean. `grid_xy_mm`: each pose's dot in board coordinates.
    The board's angle must come from elsewhere — a frame taught on two far dots: the few dots
    of one group cannot tell a turn of the board from a turn of the tool (tried: solving for it
    too left 0.28 mm on simulated robot 0, fixing it from the taught frame 0.03 mm).
    Unknowns: the tool (2) and an offset per group (2 each).
    """
    F = np.asarray(flange_xy_mm, dtype=float).reshape(-1, 2)
    r = np.asarray(r_deg, dtype=float).ravel()
    grp = np.asarray(group, dtype=int).ravel()
    g = np.asarray(grid_xy_mm, dtype=float).reshape(-1, 2)
    n_groups = int(grp.max()) + 1
    Rb = rot2(board_angle_deg)
    A = np.zeros((2 * len(F), 2 + 2 * n_groups))
    b = np.zeros(2 * len(F))
    for k in range(len(F)):
        rows = slice(2 * k, 2 * k + 2)
        A[rows, 0:2] = rot2(r[k])
        A[rows, 2 + 2 * grp[k]:4 + 2 * grp[k]] = -np.eye(2)
        b[rows] = Rb @ g[k] - F[k]
    x, *_ = np.linalg.lstsq(A, b, rcond=None)
    s = np.linalg.svd(A, compute_uv=False)
    res = (A @ x - b).reshape(-1, 2)
    return TcpFit((float(x[0]), float(x[1])), x[2:].reshape(-1, 2), np.linalg.norm(res, axis=1), float(s[0] / s[-1]))
