"""The hybrid's residual: what the identified kinematics leaves, kept only as far as it carries to rows
it was not fitted on.

Each axis is smoothed by a Gaussian process (squared-exponential kernel of length L; the residual's
variance α times its noise's). L and α are chosen on held-out rows: fitted on the even rows of the
gathered lattice and judged on the odd ones, and the other way round. Rows, because the arm's scatter
persists over short moves and a gathering runs along the rows (correction/compare.py): a smoother
judged on its own rows would keep that shared scatter as if it were the arm's. "No residual" is a
candidate too, and is kept unless a smooth residual predicts the held-out rows better, so from few or
noisy dots the hybrid is the kinematics alone.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

LENGTHS_PITCHES = (1.0, 2.0, 4.0, 8.0, 16.0)
"""Kernel lengths tried, in the lattice's pitch."""
STRENGTHS = tuple(float(a) for a in np.logspace(-2, 3, 11))
"""Residual-to-noise variance ratios tried."""


class Smoothing(NamedTuple):
    length_mm: float
    """0: no residual kept on this axis."""
    strength: float


def smooth(where_mm: np.ndarray, rows: np.ndarray, residual_mm: np.ndarray,
           pitch_mm: float) -> tuple[np.ndarray, list[Smoothing]]:
    """The residual (N, 3) at the points `where_mm` (N, D: their place on the board, and height),
    smoothed as far as held-out rows bear it out, and the smoothing chosen for each axis."""
    residual_mm = np.asarray(residual_mm, dtype=float)
    odd = rows % 2 == 1
    folds = [(~odd, odd), (odd, ~odd)] if odd.any() and (~odd).any() else []
    chosen = [_choose(where_mm, residual_mm[:, k], folds, pitch_mm) for k in range(3)]
    out = np.zeros_like(residual_mm)
    for k, s in enumerate(chosen):
        if s.length_mm > 0:
            out[:, k] = _predict(where_mm, residual_mm[:, k], where_mm, s)
    return out, chosen


def _choose(where: np.ndarray, r: np.ndarray, folds, pitch_mm: float) -> Smoothing:
    best, best_err = Smoothing(0.0, 0.0), sum(float(r[test] @ r[test]) for _, test in folds)
    for length in (f * pitch_mm for f in LENGTHS_PITCHES):
        for strength in STRENGTHS:
            s = Smoothing(length, strength)
            err = sum(float(np.sum((_predict(where[tr], r[tr], where[te], s) - r[te]) ** 2)) for tr, te in folds)
            if err < best_err:
                best, best_err = s, err
    return best


def _kernel(a: np.ndarray, b: np.ndarray, length_mm: float) -> np.ndarray:
    d2 = np.sum((a[:, None, :] - b[None, :, :]) ** 2, axis=-1)
    return np.exp(-d2 / (2.0 * length_mm * length_mm))


def _predict(train: np.ndarray, r: np.ndarray, at: np.ndarray, s: Smoothing) -> np.ndarray:
    """The process's mean at `at` given the residual `r` at `train`."""
    a = s.strength * _kernel(train, train, s.length_mm) + np.eye(len(train))
    return s.strength * _kernel(at, train, s.length_mm) @ np.linalg.solve(a, r)
