"""Error statistics as the thesis tables report them, and ISO 9283 AP / RP."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class AxisStats(NamedTuple):
    """Mean, standard deviation and maximum of |error| on one axis or in total (mm)."""

    mean: float
    std: float
    max: float


class ErrorTable(NamedTuple):
    """The thesis table: rows average/std/max, columns total, x, y, z (all of |error|)."""

    total: AxisStats
    x: AxisStats
    y: AxisStats
    z: AxisStats
    n: int
    """How many points the table summarises."""

    def as_dict(self) -> dict:
        return {
            "n": self.n,
            **{k: getattr(self, k)._asdict() for k in ("total", "x", "y", "z")},
        }

    def format(self, title: str = "Error (mm)") -> str:
        """Plain-text table in the thesis layout."""
        cols = ("total", "x", "y", "z")
        lines = [f"{title:<12}" + "".join(f"{c.capitalize():>9}" for c in cols)]
        for row, label in (("mean", "Average"), ("std", "Std"), ("max", "Max")):
            lines.append(
                f"{label:<12}" + "".join(f"{getattr(getattr(self, c), row):>9.3f}" for c in cols)
            )
        lines.append(f"{'points':<12}{self.n:>9d}")
        return "\n".join(lines)


def _axis(values: np.ndarray) -> AxisStats:
    a = np.abs(values)
    return AxisStats(float(a.mean()), float(a.std()), float(a.max()))


def error_table(errors_mm) -> ErrorTable:
    """Summarise (N, 3) error vectors the way the thesis tables do (population std)."""
    e = np.asarray(errors_mm, dtype=float).reshape(-1, 3)
    if len(e) == 0:
        raise ValueError("no errors to summarise")
    return ErrorTable(
        _axis(np.linalg.norm(e, axis=1)), _axis(e[:, 0]), _axis(e[:, 1]), _axis(e[:, 2]), len(e)
    )


class IsoPose(NamedTuple):
    """ISO 9283 positional accuracy and repeatability of one commanded pose (mm)."""

    ap_mm: float
    """AP_P: distance from the command to the barycentre of the attained positions."""
    ap_xyz_mm: tuple[float, float, float]
    """AP_x, AP_y, AP_z: barycentre minus command per axis."""
    rp_mm: float
    """RP_l = l̄ + 3·S_l, with S_l the sample standard deviation (n − 1)."""
    l_mean_mm: float
    """l̄: mean distance of the attained positions from their barycentre."""
    n: int


def iso9283_pose(commanded_mm, attained_mm) -> IsoPose:
    """AP and RP for one pose commanded n ≥ 2 times (ISO 9283:1998 §7.2.1, §7.2.2)."""
    c = np.asarray(commanded_mm, dtype=float).reshape(3)
    p = np.asarray(attained_mm, dtype=float).reshape(-1, 3)
    if len(p) < 2:
        raise ValueError("ISO 9283 repeatability needs at least two attained positions")
    bary = p.mean(axis=0)
    ap_xyz = bary - c
    l = np.linalg.norm(p - bary, axis=1)
    return IsoPose(float(np.linalg.norm(ap_xyz)), tuple(float(v) for v in ap_xyz), rp_mm(l), float(l.mean()), len(p))


def rp_mm(distances_mm) -> float:
    """RP = l̄ + 3·S_l over distances l from a reference (S_l the sample standard deviation,
    n − 1); NaN with fewer than two."""
    l = np.asarray(distances_mm, dtype=float).ravel()
    return float(l.mean() + 3.0 * l.std(ddof=1)) if len(l) > 1 else float("nan")
