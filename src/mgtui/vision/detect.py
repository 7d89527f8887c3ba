"""Sub-pixel centre and radius of board dots, with a verdict instead of a wrong number.

Method (../shared/reference/dot-measurement.md, method d): grey-level area and first
moments of the dot's darkness, with the light modelled by a cubic surface fitted
around the dot. Blur conserves the integral, so neither radius nor centre is biased by
defocus; only the rim band is measured (inside it the dot is fully dark, outside fully
light), which keeps the noise down. Needs a linear response (or its gamma, to undo it).

What is not a clean dot is refused or measured without it: candidates are found against the
local background (a morphological closing), so gradients, vignetting and dark clutter do not
hide a dot; the rim is then cut into sectors, each with its own radius, and fitted by a
shifted ellipse. Sectors off that fit (glare, dust, a bite) are left out and the centre taken
from the rest; too many of them is a "rim defect", and a rim with a 3-, 4- or 6-fold shape
(a square, a cross, a hexagon) is "not round".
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
RIM_DEFECT = "rim defect"

MIN_CONTRAST = 0.3
BLOB_DARKNESS = 0.15
"""A candidate is this much darker than the local background (half the least contrast measured)."""
BLANK_RANGE = 0.02
"""A frame whose levels span less than this fraction of full scale shows nothing."""
REFINEMENTS = 2
"""Passes with the narrow band after the first, wide one (which gets within ~0.05 px)."""
RING_SLACK_PX = 4.0
MIN_BAND_PX = 6.0
"""The narrowest rim band measured (beyond the rim it must fit in the frame)."""
MIN_ROUNDNESS = 0.85
"""Least axis ratio of the rim's ellipse (perspective makes dots ellipses)."""
SECTOR_ARC_PX = 12.0
"""Rim length per sector (12 to 36 sectors)."""
SECTOR_OUTLIER_PX = 0.25
SECTOR_OUTLIER_SIGMA = 4.0
"""A sector off the fitted ellipse by more than this many of the sectors' own scatter (and
SECTOR_OUTLIER_PX) is left out."""
MAX_LEFT_OUT = 1 / 6
"""Leaving out more of the rim than this (60°) is a rim defect, not a measurement."""
CONSENSUS_TRIES = 80
"""Samples of 7 sectors tried for the ellipse most sectors agree with."""
MAX_POLYGON = 0.015
"""A 3-, 4- or 6-fold wave in the rim larger than this fraction of the radius: not a dot."""


class Dot(NamedTuple):
    u_px: float
    v_px: float
    radius_px: float
    contrast: float
    """1 − dot/background reflectance."""
    roundness: float
    """Minor over major axis of the ellipse fitted to the rim."""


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


class _Frame(NamedTuple):
    """A frame made ready to measure: one channel, its full scale and response."""

    grey: np.ndarray
    full: float
    gamma: float

    def linear(self, v0: int, v1: int, u0: int, u1: int) -> np.ndarray:
        f = self.grey[v0:v1, u0:u1].astype(np.float32) / np.float32(self.full)
        return f ** np.float32(self.gamma) if self.gamma != 1.0 else f


def _prepare(img: np.ndarray, gamma: float) -> _Frame | Detection:
    """One channel (a colour frame's mean), or a verdict for a frame that cannot show a dot."""
    img = np.asarray(img)
    if img.ndim == 3 and img.shape[2] in (3, 4):
        img = img[..., :3].mean(axis=2, dtype=np.float32) if img.dtype.kind == "f" else \
            img[..., :3].mean(axis=2).round().astype(img.dtype)
    if img.ndim != 2:
        raise ValueError(f"a frame is (H, W) or (H, W, 3), not {img.shape}")
    if img.dtype.kind == "u":
        full = float(np.iinfo(img.dtype).max)
    elif img.dtype.kind == "f":
        full = 1.0
        if not np.isfinite(img).all():
            return Detection(NO_DOT, detail="the frame holds NaN or infinite values: a broken image")
    else:
        raise ValueError(f"a frame holds unsigned integers or floats, not {img.dtype}")
    return _Frame(img, full, gamma)


def _coarse(frame: _Frame, r_max_px: float) -> tuple[list[_Blob], str]:
    """Dark blobs against the local background on a downsampled copy (to within a few pixels),
    or why there can be none."""
    img = frame.grey
    H, W = img.shape
    s = max(1, min(H, W) // 400)
    src = img if img.dtype in (np.uint8, np.uint16, np.float32) else img.astype(np.float32)
    small = cv2.resize(src, (W // s, H // s), interpolation=cv2.INTER_AREA) if s > 1 else src
    small = small.astype(np.float32) / np.float32(frame.full)
    lo, hi = float(small.min()), float(small.max())
    if hi - lo < BLANK_RANGE:
        return [], f"the frame is blank (every level near {lo:.2f} of full scale)"
    # a closing wider than any dot (in range or not) takes the dots out and leaves the light on
    # the board (and anything larger than a dot, which is then no darker than its surroundings);
    # the light is smooth, so it is found on a copy four times coarser still
    h, w = small.shape
    coarse = cv2.resize(small, (max(w // 4, 1), max(h // 4, 1)), interpolation=cv2.INTER_AREA)
    k = 2 * int(np.ceil(max(1.15 * r_max_px, min(H, W) / 8) / (4 * s))) + 3
    closed = cv2.morphologyEx(coarse, cv2.MORPH_CLOSE, cv2.getStructuringElement(cv2.MORPH_RECT, (k, k)))
    background = cv2.resize(closed, (w, h), interpolation=cv2.INTER_LINEAR)
    darkness = 1.0 - small / np.maximum(background, np.float32(1e-3))
    mask = (darkness > BLOB_DARKNESS).astype(np.uint8)
    n, labels, stats, cents = cv2.connectedComponentsWithStats(mask, connectivity=8)
    blobs = []
    for j in range(1, n):
        x, y, w, h, area = stats[j]
        if area < 12:
            continue
        border = x == 0 or y == 0 or x + w >= small.shape[1] or y + h >= small.shape[0]
        m = cv2.moments((labels[y:y + h, x:x + w] == j).astype(np.uint8), binaryImage=True)
        ev = np.linalg.eigvalsh(np.array([[m["mu20"], m["mu11"]], [m["mu11"], m["mu02"]]]))
        roundness = float(np.sqrt(max(ev[0], 0.0) / ev[1])) if ev[1] > 0 else 0.0
        blobs.append(_Blob(float(cents[j][0] * s + (s - 1) / 2), float(cents[j][1] * s + (s - 1) / 2),
                           float(np.sqrt(area / np.pi) * s), bool(border), roundness))
    return blobs, ""


def _measure(frame: _Frame, blob: _Blob, radius_range_px: tuple[float, float]) -> Detection:
    """Refine one blob to sub-pixel centre and radius, or say why not."""
    if blob.touches_border:
        return Detection(CUT, detail=f"blob at ({blob.u:.0f}, {blob.v:.0f}) px touches the border")
    if blob.roundness < MIN_ROUNDNESS - 0.1:                   # coarse: only the plainly elongated
        return Detection(NOT_ROUND, detail=f"blob axis ratio {blob.roundness:.2f} below {MIN_ROUNDNESS}")
    H, W = frame.grey.shape
    u, v, r = blob.u, blob.v, blob.r
    room = min(u, v, W - 1 - u, H - 1 - v) - r - 2                 # beyond the rim, to the nearest border
    band = min(0.05 * r + 8.0, room)
    """Half-width of the rim band that is measured; blur up to σ ≈ band/4 fits inside it."""
    if band < MIN_BAND_PX:
        return Detection(CUT, detail=f"dot at ({u:.0f}, {v:.0f}) px: its rim is {max(room + 2, 0):.0f} px from the "
                         f"border, under the {MIN_BAND_PX + 2:g} px its measuring band needs")
    half = int(np.ceil(r + band + 0.1 * r + 10))
    u0, v0 = max(int(u) - half, 0), max(int(v) - half, 0)
    u1, v1 = min(int(u) + half + 1, W), min(int(v) + half + 1, H)
    roi = frame.linear(v0, v1, u0, u1)
    xs = (np.arange(u0, u1) - u).astype(np.float32)                # relative to the coarse centre
    ys = (np.arange(v0, v1) - v).astype(np.float32)
    uu, vv = np.meshgrid(xs, ys)
    d = np.hypot(uu, vv)
    fit = d > r + band + 2
    fit[1::2, :] = False                        # every other row is plenty (not every other column too: worse)
    if fit.sum() < 200:
        return Detection(CUT, detail=f"dot at ({u:.0f}, {v:.0f}) px: too little board around it in view")
    light = _light(uu[fit], vv[fit], roi[fit], xs, ys)
    q = (roi / np.maximum(light, 1e-6)).ravel()
    uu, vv = uu.ravel(), vv.ravel()
    d = d.ravel()
    inner = d < r - band
    if inner.sum() < 20:
        return Detection(RADIUS, detail=f"dot radius about {r:.1f} px is too small to measure")
    contrast = 1.0 - float(np.mean(q[inner]))  # the mean: a median of quantised levels is biased
    if contrast < MIN_CONTRAST:
        why = (f"contrast {contrast:.2f} below {MIN_CONTRAST}" if contrast >= 0.1 else
               "its middle is about as light as the board around it (a ring, a hole or a smudge, not a dot)")
        return Detection(LOW_CONTRAST, detail=why)
    # later passes only look at a ring around the rim; inside it everything counts as dark
    ring = (d >= r - band - RING_SLACK_PX) & (d <= r + band + RING_SLACK_PX)
    core = d < r - band - RING_SLACK_PX
    core_sums = (int(core.sum()), float(uu[core].sum(dtype=np.float64)), float(vv[core].sum(dtype=np.float64)))
    uu, vv, q = uu[ring], vv[ring], q[ring]
    moments = cu, cv, r, band = _moments(uu, vv, q, r, band, contrast, core_sums)
    for _ in range(3):           # with sectors left out, cut the rim again around the centre of the rest
        rim_fit = _rim(uu - np.float32(cu), vv - np.float32(cv), q, r, band, contrast)
        if rim_fit.kept.all() or np.hypot(*rim_fit.shift_px) > RING_SLACK_PX:
            break
        cu, cv, r = cu + rim_fit.shift_px[0], cv + rim_fit.shift_px[1], rim_fit.radius_px
        if np.hypot(*rim_fit.shift_px) < 0.005:
            break
    where = f"dot at ({u + cu:.0f}, {v + cv:.0f}) px"
    if rim_fit.polygon > MAX_POLYGON:
        return Detection(NOT_ROUND, detail=f"{where}: its rim has a {rim_fit.fold}-fold wave of "
                         f"{100 * rim_fit.polygon:.1f} % of the radius (a polygon or a cross, not a dot)")
    left_out = int((~rim_fit.kept).sum())
    if left_out > MAX_LEFT_OUT * len(rim_fit.kept):
        return Detection(RIM_DEFECT, detail=f"{where}: the rim is off its circle at {rim_fit.describe()} "
                         f"({left_out} of {len(rim_fit.kept)} sectors): glare, dust or a damaged print")
    if not left_out:             # a whole rim: the moments' centre and radius
        cu, cv, r, _ = moments
    dot = Dot(u + cu, v + cv, r, contrast, rim_fit.axis_ratio)
    note = f"{left_out} of {len(rim_fit.kept)} rim sectors left out (at {rim_fit.describe()})" if left_out else ""
    if rim_fit.axis_ratio < MIN_ROUNDNESS:
        return Detection(NOT_ROUND, dot, f"axis ratio {rim_fit.axis_ratio:.2f} below {MIN_ROUNDNESS}")
    if not radius_range_px[0] <= r <= radius_range_px[1]:
        return Detection(RADIUS, dot, f"radius {r:.1f} px outside {radius_range_px[0]:g}…{radius_range_px[1]:g} px")
    return Detection(OK, dot, note)


def _moments(uu, vv, q, r: float, band: float, contrast: float, core_sums) -> tuple[float, float, float, float]:
    """Centre (from the coarse one) and radius from the area and first moments of the darkness:
    the core counted whole, the rim band by its grey levels; the first pass's rim width (the
    blur) narrows the band for the later ones. Returns (du, dv, r, band)."""
    n_core, su_core, sv_core = core_sums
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
        if k == 0:
            cc = np.clip(c, 0.0, 1.0)
            blur = float(np.sqrt(np.pi) * np.sum(cc * (1.0 - cc)) / (2 * np.pi * r))
            band = min(band, max(3.0 * blur + 3.0, MIN_BAND_PX))
    return cu, cv, r, band


def _light(x: np.ndarray, y: np.ndarray, level: np.ndarray, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    """The light over the window: a cubic surface through the board around the dot, fitted twice,
    the second time without what stood out of the first (dust, glare, a neighbour's edge)."""
    A = _light_terms(x.astype(np.float64), y.astype(np.float64))
    b = level.astype(np.float64)
    keep = np.ones(len(b), dtype=bool)
    for _ in range(2):
        Ak = A[keep]
        coef = np.linalg.solve(Ak.T @ Ak, Ak.T @ b[keep])     # the normal equations: 10 terms, well scaled
        res = b - A @ coef
        spread = 1.4826 * float(np.median(np.abs(res[keep])))
        keep = np.abs(res) <= 4.0 * spread + 1e-6
    return _light_grid(coef, xs, ys)


class _RimFit(NamedTuple):
    kept: np.ndarray
    """Per sector (the first from 0° on), whether it is on the fitted ellipse."""
    shift_px: tuple[float, float]
    """The kept rim's centre from the centre the sectors were cut around."""
    radius_px: float
    axis_ratio: float
    polygon: float
    """The largest 3-, 4- or 6-fold wave in the rim, as a fraction of the radius."""
    fold: int

    def describe(self) -> str:
        """Where the left-out sectors are: angles from +u towards +v, runs joined."""
        out = np.flatnonzero(~self.kept)
        step = 360.0 / len(self.kept)
        runs: list[list[int]] = []
        for k in out:
            if runs and k == runs[-1][-1] + 1:
                runs[-1].append(int(k))
            else:
                runs.append([int(k)])
        if len(runs) > 1 and runs[0][0] == 0 and runs[-1][-1] == len(self.kept) - 1:
            runs[0] = runs.pop() + runs[0]
        return ", ".join(f"{(run[0] * step) % 360:.0f}–{((run[-1] + 1) * step) % 360:.0f}°" for run in runs)


def _rim(du: np.ndarray, dv: np.ndarray, q: np.ndarray, r: float, band: float, contrast: float) -> _RimFit:
    """Each sector's radius (from the dark area of its part of the rim band), a shifted ellipse
    through the sectors that agree (a consensus of samples, so a wide defect cannot bend the fit
    towards itself), and the rim's polygonal waves."""
    n = 2 * int(np.clip(round(np.pi * r / SECTOR_ARC_PX), 6, 18))            # even: sector n/2 starts at 0°
    d = np.hypot(du, dv)
    rho0, rho1 = max(r - band - 1.0, 1.0), r + band
    sel = (d >= rho0) & (d <= rho1)
    w = np.where(d[sel] < r - band, 1.0, (1.0 - q[sel]) / contrast)
    theta = np.arctan2(dv[sel], du[sel])
    k = (((theta + np.pi) / (2 * np.pi)) * n).astype(np.intp) % n
    counts = np.bincount(k, minlength=n)
    frac = np.bincount(k, weights=w, minlength=n) / np.maximum(counts, 1)
    radii = np.sqrt(np.maximum(rho0 ** 2 + frac * (rho1 ** 2 - rho0 ** 2), 0.0))
    angles = -np.pi + (np.arange(n) + 0.5) * 2 * np.pi / n
    M = np.column_stack([np.ones(n), np.cos(angles), np.sin(angles), np.cos(2 * angles), np.sin(2 * angles)])
    second = radii - 0.5 * (np.roll(radii, 1) + np.roll(radii, -1))          # the sectors' own scatter
    tol = max(SECTOR_OUTLIER_SIGMA * 1.4826 * float(np.median(np.abs(second))) / np.sqrt(1.5), SECTOR_OUTLIER_PX)
    usable = np.flatnonzero(counts > 0)
    rng = np.random.default_rng(0)                                # the same answer for the same frame
    kept = np.zeros(n, dtype=bool)
    for _ in range(CONSENSUS_TRIES):
        pick = rng.choice(usable, size=7, replace=False)
        coef, *_ = np.linalg.lstsq(M[pick], radii[pick], rcond=None)
        agree = (np.abs(radii - M @ coef) <= tol) & (counts > 0)
        if agree.sum() > kept.sum():
            kept = agree
            if kept.sum() == len(usable):
                break
    for _ in range(2):                                            # settle on the sectors that agree
        coef, *_ = np.linalg.lstsq(M[kept], radii[kept], rcond=None)
        err = radii - M @ coef
        kept = (np.abs(err) <= tol) & (counts > 0)
    R, a1, b1, a2, b2 = (float(c) for c in coef)
    wave = np.hypot(a2, b2)
    full, *_ = np.linalg.lstsq(M[usable], radii[usable], rcond=None)  # every sector: the shape as a whole
    rest = radii[usable] - M[usable] @ full
    polygon, fold = 0.0, 0
    for f in (3, 4, 6):
        H = np.column_stack([np.cos(f * angles), np.sin(f * angles)])[usable]
        amp = float(np.hypot(*np.linalg.lstsq(H, rest, rcond=None)[0])) / R
        if amp > polygon:
            polygon, fold = amp, f
    return _RimFit(np.roll(kept, -(n // 2)), (a1, b1), R, (R - wave) / (R + wave), polygon, fold)


def _light_grid(coef: np.ndarray, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    """`_light_terms(...) @ coef` on the whole xs × ys grid, by outer products of the 1-D powers."""
    x, y = (xs / 100.0).astype(np.float32), (ys / 100.0).astype(np.float32)[:, None]
    c = coef.astype(np.float32)
    return (c[0] + c[1] * x + c[2] * y + c[3] * x * x + c[4] * (y * x) + c[5] * y * y
            + c[6] * x ** 3 + c[7] * (y * x * x) + c[8] * (y * y * x) + c[9] * y ** 3)


def _light_terms(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Cubic surface terms: enough for a light gradient times a ring-light falloff over one dot."""
    x, y = x / 100.0, y / 100.0
    out = np.empty((len(x), 10))
    out[:, 0] = 1.0
    out[:, 1], out[:, 2] = x, y
    np.multiply(x, x, out=out[:, 3])
    np.multiply(x, y, out=out[:, 4])
    np.multiply(y, y, out=out[:, 5])
    np.multiply(out[:, 3], x, out=out[:, 6])
    np.multiply(out[:, 3], y, out=out[:, 7])
    np.multiply(out[:, 5], x, out=out[:, 8])
    np.multiply(out[:, 5], y, out=out[:, 9])
    return out


def detect_nearest(img: np.ndarray, radius_range_px: tuple[float, float], gamma: float = 1.0) -> Detection:
    """The dot nearest the image centre — refused when another is about as near. `img`: (H, W)
    or (H, W, 3), unsigned integers or floats in 0…1."""
    frame = _prepare(img, gamma)
    if isinstance(frame, Detection):
        return frame
    blobs, blank = _coarse(frame, radius_range_px[1])
    blobs = [b for b in blobs if b.r >= 0.5 * radius_range_px[0]]
    if not blobs:
        return Detection(NO_DOT, detail=blank or "no dark blob of dot size in the image")
    H, W = frame.grey.shape
    cu, cv = (W - 1) / 2, (H - 1) / 2
    blobs.sort(key=lambda b: np.hypot(b.u - cu, b.v - cv))
    if len(blobs) > 1:
        d1, d2 = (np.hypot(b.u - cu, b.v - cv) for b in blobs[:2])
        if d2 - d1 < 0.5 * blobs[0].r:
            return Detection(AMBIGUOUS, detail=f"two dots {d1:.0f} and {d2:.0f} px from the centre")
    return _measure(frame, blobs[0], radius_range_px)


def detect_all(img: np.ndarray, radius_range_px: tuple[float, float], gamma: float = 1.0) -> list[Detection]:
    """Every dot in view, each with its verdict."""
    frame = _prepare(img, gamma)
    if isinstance(frame, Detection):
        return []
    blobs, _ = _coarse(frame, radius_range_px[1])
    return [_measure(frame, b, radius_range_px) for b in blobs if b.r >= 0.5 * radius_range_px[0]]
