"""Sub-pixel centre and radius of board dots, with a verdict instead of a wrong number.

Method (../shared/reference/dot-measurement.md, method d): grey-level area and first
moments of the dot's darkness, with the light modelled by a cubic surface fitted
around the dot. Blur conserves the integral, so neither radius nor centre is biased by
defocus; only the rim band is measured (inside it the dot is fully dark, outside fully
light), which keeps the noise down. Needs a linear response (or its gamma, to undo it).
"""

from __future__ import annotations

from typing import NamedTuple

import cv2
import numpy as np

OK = "ok"
NO_DOT = "no dot"
CUT = "dot cut by the border"
RADIUS = "radius out of range"
NOT_ROUND = "not round"
LOW_CONTRAST = "low contrast"
AMBIGUOUS = "two dots near the centre"

MIN_CONTRAST = 0.3
COARSE_MAX_DARKNESS = 0.5
"""A blob counts as a dot only if it is this much darker than the frame's median level."""
REFINEMENTS = 2
"""Passes with the narrow band after the first, wide one (which gets within ~0.05 px)."""
RING_SLACK_PX = 4.0
MIN_ROUNDNESS = 0.85


class Dot(NamedTuple):
    u_px: float
    v_px: float
    radius_px: float
    contrast: float
    """1 − dot/background reflectance."""
    roundness: float
    """Ratio of the minor to the major axis of the darkness's second moments."""


class Detection(NamedTuple):
    verdict: str
    dot: Dot | None = None
    detail: str = ""

    @property
    def ok(self) -> bool:
        return self.verdict == OK


class _Blob(NamedTuple):
    u: float
    v: float
    r: float
    touches_border: bool
    roundness: float
    """Minor over major axis of the coarse blob."""


def _linear(img: np.ndarray, gamma: float) -> np.ndarray:
    full = 255.0 if img.dtype == np.uint8 else float(np.iinfo(img.dtype).max) if img.dtype.kind == "u" else 1.0
    f = img.astype(np.float32) / np.float32(full)
    return f ** np.float32(gamma) if gamma != 1.0 else f


def find_blobs(img: np.ndarray) -> list[_Blob]:
    """Coarse dark blobs on a downsampled copy: position and size to within a few pixels."""
    H, W = img.shape
    s = max(1, min(H, W) // 400)
    small = cv2.resize(img, (W // s, H // s), interpolation=cv2.INTER_AREA) if s > 1 else img
    small8 = cv2.normalize(small, None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)
    _, mask = cv2.threshold(small8, 0, 255, cv2.THRESH_BINARY_INV + cv2.THRESH_OTSU)
    n, labels, stats, cents = cv2.connectedComponentsWithStats(mask, connectivity=8)
    level = float(np.median(small8))
    blobs = []
    for k in range(1, n):
        x, y, w, h, area = stats[k]
        if area < 12:
            continue
        if float(np.mean(small8[labels == k])) > COARSE_MAX_DARKNESS * level:
            continue  # a dim corner or a shadow, not a printed dot
        border = x == 0 or y == 0 or x + w >= small.shape[1] or y + h >= small.shape[0]
        m = cv2.moments((labels[y:y + h, x:x + w] == k).astype(np.uint8), binaryImage=True)
        ev = np.linalg.eigvalsh(np.array([[m["mu20"], m["mu11"]], [m["mu11"], m["mu02"]]]))
        roundness = float(np.sqrt(max(ev[0], 0.0) / ev[1])) if ev[1] > 0 else 0.0
        blobs.append(_Blob(float(cents[k][0] * s + (s - 1) / 2), float(cents[k][1] * s + (s - 1) / 2),
                           float(np.sqrt(area / np.pi) * s), bool(border), roundness))
    return blobs


def measure(img: np.ndarray, blob: _Blob, radius_range_px: tuple[float, float], gamma: float = 1.0) -> Detection:
    """Refine one blob to sub-pixel centre and radius, or say why not."""
    if blob.touches_border:
        return Detection(CUT, detail=f"blob at ({blob.u:.0f}, {blob.v:.0f}) px touches the border")
    if blob.roundness < MIN_ROUNDNESS:
        return Detection(NOT_ROUND, detail=f"blob axis ratio {blob.roundness:.2f} below {MIN_ROUNDNESS}")
    H, W = img.shape
    u, v, r = blob.u, blob.v, blob.r
    band = 0.05 * r + 8.0
    """Half-width of the rim band that is measured; blur up to σ ≈ band/4 fits inside it."""
    half = int(np.ceil(r + band + 0.1 * r + 10))
    u0, v0, u1, v1 = int(u) - half, int(v) - half, int(u) + half + 1, int(v) + half + 1
    if u0 < 0 or v0 < 0 or u1 > W or v1 > H:
        return Detection(CUT, detail=f"dot at ({u:.0f}, {v:.0f}) px is too close to the border to measure")
    roi = _linear(img[v0:v1, u0:u1], gamma)
    xs = (np.arange(u0, u1) - u).astype(np.float32)                # relative to the coarse centre
    ys = (np.arange(v0, v1) - v).astype(np.float32)
    uu, vv = np.meshgrid(xs, ys)
    d = np.hypot(uu, vv)
    fit = d > r + band + 2
    fit[1::2, :] = False                                          # every other row is plenty
    coef, *_ = np.linalg.lstsq(_light_terms(uu[fit].astype(np.float64), vv[fit].astype(np.float64)),
                               roi[fit].astype(np.float64), rcond=None)
    q = (roi / np.maximum(_light_grid(coef, xs, ys), 1e-6)).ravel()
    uu, vv = uu.ravel(), vv.ravel()
    d = d.ravel()
    inner = d < r - band
    if inner.sum() < 20:
        return Detection(RADIUS, detail=f"dot radius about {r:.1f} px is too small to measure")
    contrast = 1.0 - float(np.mean(q[inner]))  # the mean: a median of quantised levels is biased
    if contrast < MIN_CONTRAST:
        return Detection(LOW_CONTRAST, detail=f"contrast {contrast:.2f} below {MIN_CONTRAST}")
    # later passes only look at a ring around the rim; inside it everything counts as dark
    ring = (d >= r - band - RING_SLACK_PX) & (d <= r + band + RING_SLACK_PX)
    core = d < r - band - RING_SLACK_PX
    n_core, su_core, sv_core = int(core.sum()), float(uu[core].sum(dtype=np.float64)), float(vv[core].sum(dtype=np.float64))
    uu, vv, q = uu[ring], vv[ring], q[ring]
    cu = cv = 0.0
    for k in range(REFINEMENTS + 1):
        d = np.hypot(uu - np.float32(cu), vv - np.float32(cv))
        inner = d < r - band
        rim = ~inner & (d <= r + band)
        c = ((1.0 - q[rim]) / contrast).astype(np.float64)
        total = n_core + inner.sum() + c.sum()
        cu = float((su_core + uu[inner].sum(dtype=np.float64) + (c * uu[rim]).sum()) / total)
        cv = float((sv_core + vv[inner].sum(dtype=np.float64) + (c * vv[rim]).sum()) / total)
        r = float(np.sqrt(total / np.pi))
        if k == 0:  # the blur, from the width of the rim, sets the band for the fine passes
            cc = np.clip(c, 0.0, 1.0)
            blur = float(np.sqrt(np.pi) * np.sum(cc * (1.0 - cc)) / (2 * np.pi * r))
            band = min(band, max(3.0 * blur + 3.0, 6.0))
    du, dv = uu[rim] - cu, vv[rim] - cv
    w = np.clip(c, 0.0, 1.0) * (1.0 - np.clip(c, 0.0, 1.0))       # weight the rim itself
    cov = np.array([[np.sum(w * du * du), np.sum(w * du * dv)], [np.sum(w * du * dv), np.sum(w * dv * dv)]])
    ev = np.linalg.eigvalsh(cov)
    roundness = float(np.sqrt(max(ev[0], 0.0) / ev[1])) if ev[1] > 0 else 0.0
    dot = Dot(u + cu, v + cv, r, contrast, roundness)
    if roundness < MIN_ROUNDNESS:
        return Detection(NOT_ROUND, dot, f"axis ratio {roundness:.2f} below {MIN_ROUNDNESS}")
    if not radius_range_px[0] <= r <= radius_range_px[1]:
        return Detection(RADIUS, dot, f"radius {r:.1f} px outside {radius_range_px[0]:g}…{radius_range_px[1]:g} px")
    return Detection(OK, dot)


def _light_grid(coef: np.ndarray, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    """`_light_terms(...) @ coef` on the whole xs × ys grid, by outer products of the 1-D powers."""
    x, y = (xs / 100.0).astype(np.float32), (ys / 100.0).astype(np.float32)[:, None]
    c = coef.astype(np.float32)
    return (c[0] + c[1] * x + c[2] * y + c[3] * x * x + c[4] * (y * x) + c[5] * y * y
            + c[6] * x ** 3 + c[7] * (y * x * x) + c[8] * (y * y * x) + c[9] * y ** 3)


def _light_terms(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Cubic surface terms: enough for a light gradient times a ring-light falloff over one dot."""
    x, y = x / 100.0, y / 100.0
    return np.column_stack([np.ones_like(x), x, y, x * x, x * y, y * y, x ** 3, x * x * y, x * y * y, y ** 3])


def detect_nearest(img: np.ndarray, radius_range_px: tuple[float, float], gamma: float = 1.0) -> Detection:
    """The dot nearest the image centre — refused when another is about as near."""
    blobs = [b for b in find_blobs(img) if b.r >= 0.5 * radius_range_px[0]]
    if not blobs:
        return Detection(NO_DOT, detail="no dark blob of dot size in the image")
    H, W = img.shape
    cu, cv = (W - 1) / 2, (H - 1) / 2
    blobs.sort(key=lambda b: np.hypot(b.u - cu, b.v - cv))
    if len(blobs) > 1:
        d1, d2 = (np.hypot(b.u - cu, b.v - cv) for b in blobs[:2])
        if d2 - d1 < 0.5 * blobs[0].r:
            return Detection(AMBIGUOUS, detail=f"two dots {d1:.0f} and {d2:.0f} px from the centre")
    return measure(img, blobs[0], radius_range_px, gamma)


def detect_all(img: np.ndarray, radius_range_px: tuple[float, float], gamma: float = 1.0) -> list[Detection]:
    """Every dot in view, each with its verdict."""
    return [measure(img, b, radius_range_px, gamma) for b in find_blobs(img) if b.r >= 0.5 * radius_range_px[0]]
