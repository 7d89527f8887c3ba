"""From dots in an image to millimetres: scale, and the camera's distance to the board.

Three ways to the distance, each relative to a reference frame taken at a known height:
- `distance_thin_lens` is the thesis's (eqs. 4.16–4.23): similar triangles plus the thin lens
  equation, which assumes the lens refocuses; a fixed-focus camera does not, so its slope is
  off by f/d (about 12 % at 100 mm with a 12 mm lens) — kept to compare against;
- `distance_from_radius`: pinhole with a fixed image distance, Z = Z_ref · r_ref / r;
- `distance_from_spacing`: the same ratio on the spacing between dot centres, which are
  far less sensitive to blur and response than a radius (dot-measurement.md §0).
"""

from __future__ import annotations

import numpy as np


def distance_thin_lens(radius_px: float, dot_radius_mm: float, pixel_um: float, focal_mm: float) -> float:
    """Object distance d0 = f (1 + r_dot / r_sensor) (thesis eqs. 4.16–4.23)."""
    r_sensor_mm = radius_px * pixel_um / 1000.0
    return focal_mm * (1.0 + dot_radius_mm / r_sensor_mm)


def distance_from_radius(radius_px: float, ref_radius_px: float, ref_distance_mm: float) -> float:
    return ref_distance_mm * ref_radius_px / radius_px


def px_per_mm_from_grid(centres_px: np.ndarray, pitch_mm: float) -> float:
    """Image scale from the spacing of grid dots in view: each pair's pixel distance over its
    grid distance (the grid steps between two dots are read off their rough offset)."""
    c = np.asarray(centres_px, dtype=float)
    if len(c) < 2:
        raise ValueError("the spacing needs at least two dots in view")
    d = c[:, None, :] - c[None, :, :]
    dist = np.linalg.norm(d, axis=-1)
    iu = np.triu_indices(len(c), 1)
    nearest = float(dist[iu].min())
    axis = d[iu][np.argmin(dist[iu])] / nearest           # one grid axis, from the closest pair
    R = np.array([axis, [-axis[1], axis[0]]])
    steps = np.rint(d[iu] @ R.T / nearest)
    grid = np.linalg.norm(steps, axis=1) * pitch_mm
    return float(np.sum(dist[iu]) / np.sum(grid))


def distance_from_spacing(px_per_mm: float, ref_px_per_mm: float, ref_distance_mm: float) -> float:
    return ref_distance_mm * ref_px_per_mm / px_per_mm
