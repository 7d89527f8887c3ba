"""The camera's tilt from the dots in view: their perspective, solved as a planar pose (PnP).

With four dots of the 15 mm grid around the image centre (camera over the middle of a
cell), 0.01 px centres give the board's normal to a few thousandths of a degree — once the
measured centroids are moved from the ellipses' centres to the projected dot centres (they
differ by a fraction of a pixel off axis; the pose is re-solved with that correction).
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from mgtui.core.camera import CameraModel
from mgtui.errors import NoDotInView

TILT_TODO = "put the camera over the middle of a cell of the board, at the working height"


def board_normal_in_camera(centres_px: np.ndarray, pitch_mm: float, camera: CameraModel,
                           dot_radius_mm: float, refinements: int = 3) -> np.ndarray:
    """Unit normal of the board plane in the camera frame, pointing away from the camera."""
    c = np.asarray(centres_px, dtype=float)
    if len(c) < 4:
        raise NoDotInView(f"{len(c)} whole dots in view, the tilt needs four", TILT_TODO)
    d = c - c[0]
    dist = np.linalg.norm(d[1:], axis=1)
    nearest = float(dist.min())
    axis = d[1:][np.argmin(dist)] / nearest
    R = np.array([axis, [-axis[1], axis[0]]])
    steps = np.rint(d @ R.T / nearest)
    obj = np.column_stack([steps * pitch_mm, np.zeros(len(c))]).astype(np.float64)
    cx, cy = camera.centre_px
    K = np.array([[camera.f_px, 0, cx], [0, camera.f_px, cy], [0, 0, 1.0]])
    dist_coef = np.array([camera.k1, camera.k2, 0.0, 0.0])
    image = c.astype(np.float64)
    for _ in range(refinements + 1):
        ok, rvec, tvec = cv2.solvePnP(obj, image, K, dist_coef, flags=cv2.SOLVEPNP_IPPE)
        if not ok:
            raise NoDotInView("the dots in view do not give a board pose", TILT_TODO)
        rot, _ = cv2.Rodrigues(rvec)
        H = K @ np.column_stack([rot[:, 0], rot[:, 1], tvec.ravel()])
        image = c - np.array([_ellipse_centre(H, p[:2], dot_radius_mm) - _project(H, p[:2]) for p in obj])
    n = rot[:, 2]
    return n if n[2] > 0 else -n


def _project(H: np.ndarray, xy: np.ndarray) -> np.ndarray:
    p = H @ np.array([xy[0], xy[1], 1.0])
    return p[:2] / p[2]


def _ellipse_centre(H: np.ndarray, xy: np.ndarray, radius: float) -> np.ndarray:
    """Centre of the image of the circle (centre xy, radius) under the plane homography H."""
    C = np.array([[1.0, 0, -xy[0]], [0, 1.0, -xy[1]], [-xy[0], -xy[1], xy[0] ** 2 + xy[1] ** 2 - radius ** 2]])
    Hi = np.linalg.inv(H)
    E = Hi.T @ C @ Hi
    return np.linalg.solve(E[:2, :2], -E[:2, 2])


def mount_tilt_deg(normal_cam: np.ndarray) -> tuple[float, float]:
    """The mount's tilts about the flange's x and y axes (core.camera.Mount's tilt_x_deg,
    tilt_y_deg), assuming the board lies parallel to the flange, as a level board does."""
    n = np.asarray(normal_cam, dtype=float)
    return (math.degrees(math.atan2(n[1], n[2])), math.degrees(math.atan2(n[0], n[2])))
