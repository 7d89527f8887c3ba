"""Inverting a correction: find the desired point whose correction is a given command.

Used for the thesis's counter-correction on a rototranslated board (§4.6.2): the taught
frame points are commands; their inverse is where they really are in the map's terms.
"""

from __future__ import annotations

from typing import Callable, NamedTuple

import numpy as np

CorrectFn = Callable[[np.ndarray], np.ndarray]
SCHEMES = ("fixed-point", "thesis", "single-jump")


class Inverse(NamedTuple):
    points_mm: np.ndarray
    """(N, 3) points p with correct(p) ≈ target."""
    iterations: int
    residual_mm: float
    """Largest |correct(p) − target| left."""


def invert(correct: CorrectFn, target_mm, scheme: str = "fixed-point", tol_mm: float = 1e-5,
           max_iter: int = 50) -> Inverse:
    """Solve correct(p) = target.

    fixed-point: p ← p + (target − correct(p)), which contracts because the correction's
    gradient is ≪ 1 (a few hundredths); reaches 1e-5 mm in 3–5 steps.
    thesis: the same step damped by a decay starting at 0.9 and then set to half the last
    residual in mm, stopping when the residual grows (§4.6.2).
    single-jump: p = target − (correct(target) − target), one evaluation.
    """
    t = np.asarray(target_mm, dtype=float).reshape(-1, 3)
    if scheme == "single-jump":
        p = t - (correct(t) - t)
        return Inverse(p, 1, _worst(correct(p) - t))
    if scheme not in SCHEMES:
        raise ValueError(f"unknown inverse scheme {scheme!r}; choose one of {', '.join(SCHEMES)}")
    p = t.copy()
    r = t - correct(p)
    worst = _worst(r)
    decay = 0.9 if scheme == "thesis" else 1.0
    n = 0
    while worst > tol_mm and n < max_iter:
        candidate = p + decay * r
        r_new = t - correct(candidate)
        n += 1
        if scheme == "thesis" and _worst(r_new) >= worst:
            break
        p, r, worst = candidate, r_new, _worst(r_new)
        if scheme == "thesis":
            decay = worst / 2.0
    return Inverse(p, n, worst)


def _worst(r: np.ndarray) -> float:
    return float(np.max(np.linalg.norm(r, axis=1))) if len(r) else 0.0
