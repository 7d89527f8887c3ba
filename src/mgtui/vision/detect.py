"""Sub-pixel centre and radius of board dots, with a verdict instead of a wrong number.

Method (../shared/reference/dot-measurement.md, method d): grey-level area and first
moments of the dot's darkness, with the light modelled by a cubic surface fitted
around the dot. Blur conserves the integral, so neither radius nor centre is biased by
defocus; only the rim band is measured (inside it the dot is fully dark, outside fully
light), which keeps the noise down. Needs a linear response (or its gamma, to undo it).

A dot seen at a slant is an ellipse: after a first, wide pass the band follows the ellipse of
the second moments, so its centre (the image's centroid), radius (√(ab)) and axis ratio come out
as exactly as a round dot's.

What is not a clean dot is refused or measured without it: candidates are found against the
local background (a morphological closing), so gradients, vignetting and dark clutter do not
hide a dot; pixels nearer a neighbouring blob than this dot count as bare board; the rim is then
cut into sectors, each with its own radius (against its own light where the fitted light misses
the board beside it, in shade or not), and fitted by a shifted ellipse. Sectors off that fit
(glare, dust, a bite) are left out and the centre taken from the rest; too many of them is a
"rim defect", and a rim with a 3-, 4- or 6-fold shape (a square, a cross, a hexagon) is "not
round". A board overexposed to full scale by the rim is clipped evenly (see `_overexposed`).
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
SHADE_SPLIT = 0.5
"""A blob too long to be one dot is cut again at this fraction of its own darkness: a dot joined to
a shadow's edge or a smear is far darker than they are (dots run together stay one blob)."""
BLANK_RANGE = 0.02
"""A frame whose levels span less than this fraction of full scale shows nothing."""
REFINEMENTS = 2
"""Passes with the narrow band after the first, wide one (which gets within ~0.05 px)."""
RING_SLACK_PX = 4.0
MIN_BAND_PX = 3.0
"""The narrowest rim band measured (beyond the rim it must fit in the frame)."""
BAND_SIGMAS, BAND_PAD_PX = 1.5, 1.5
"""After the first pass the band reaches this many blur σ, plus the pad, either side of the rim:
the blurred edge is whole inside it, and little of the paper's texture and noise is taken in."""
NEIGHBOUR_GAP_SIGMAS = 1.0
"""Dots whose rims are closer than this many blur σ run together; they are refused."""
LIGHT_PLANE_PX = 80
LIGHT_CUBIC_PX = 160
"""Half-widths of the window below which the light is a plane, below which a quadratic (else a cubic)."""
MIN_ROUNDNESS = 0.8
"""Least axis ratio of the rim's ellipse (perspective makes dots ellipses: 0.8 is 37° off square)."""
SECTOR_ARC_PX = 12.0
"""Rim length per sector (12 to 36 sectors)."""
SECTOR_OUTLIER_PX = 0.25
SECTOR_OUTLIER_SIGMA = 4.0
"""A sector off the fitted ellipse by more than this many of the sectors' own scatter (and
SECTOR_OUTLIER_PX) is left out."""
LIGHT_CHECK_PX, LIGHT_TOLERANCE = 3.0, 0.1
"""Each sector's board just beyond the band (this wide) is compared with that ring's level where
the fitted light holds (its median over the sectors within this fraction of the fitted light: the
blurred edge's tail still reaches the ring), unless it is as dark as half the dot (then it is a
mark, judged by the rim's shape). Off by more than this fraction, the sector is in shade or glare
(25 % and more on the photographs), and the verdicts say so."""
OWN_LIGHT_SE, OWN_LIGHT_MIN = 4.0, 0.01
"""A sector whose board is off that level by more than this many of its own standard errors and
this fraction, with a neighbouring sector off the same way (a stretch of shade or of the light
surface's miss, not a speck of glare or dust, which the rim's fit leaves out), is measured against
its own light: the board just beyond it, and the ink just inside it as the lit sectors' ink is to
the dot's (a shadow dims both alike); the centre then comes from the rim's fit, not the moments
(which take the fitted light). On the large photographed dots the fitted light misses the board
along the rim by 1.3 % (median over sectors; 3.3 % p90), and 1 % moves a sector's rim by about
the band's half width × 1 % / contrast (0.07 px there)."""
MAX_LEFT_OUT = 1 / 6
"""Leaving out more of the rim than this (60°) is a rim defect, not a measurement."""
CONSENSUS_TRIES = 80
"""Samples of sectors (two more than the rim's terms) tried for the rim most sectors agree with."""
RIM_WAVES, RIM_WAVES_SECTORS, RIM_WAVE_MAX = 4, 30, 0.005
"""A rim cut into this many sectors or more is fitted with its 3- and 4-fold waves too, each up to
RIM_WAVE_MAX of the radius: a real dot of a hundred pixels or more is an ellipse only to a few
tenths of a pixel (the paper's bow, the print, the lens: waves of 0.2 % of the radius at most on
the photographs in data/real-dots), smoothly all round, while a defect departs from it over a
few sectors. The waves do not move the centre (only the 1-fold term does)."""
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
    label: int
    """Its number in the blobs' map."""
    step_px: int
    """The coarse copy's pixel: how far off the centre and radius may be."""


class _BlobMap(NamedTuple):
    """Where the blobs are: each pixel of the downsampled copy labelled with its blob's number."""

    labels: np.ndarray
    scale: int
    """Full-frame pixels per pixel of `labels`, each way."""
    counted: np.ndarray
    """Per number, whether that blob is one (not a speck under 12 pixels of the copy)."""

    def others(self, own: int, v0: int, v1: int, u0: int, u1: int) -> np.ndarray:
        """In the full frame's window [v0:v1, u0:u1], the pixels on a blob other than `own`."""
        h, w = self.labels.shape
        rows = np.minimum(np.arange(v0, v1) // self.scale, h - 1)
        cols = np.minimum(np.arange(u0, u1) // self.scale, w - 1)
        lab = self.labels[np.ix_(rows, cols)]
        return self.counted[lab] & (lab != own)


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


def _coarse(frame: _Frame, r_max_px: float) -> tuple[list[_Blob], _BlobMap | None, str]:
    """Dark blobs against the local background on a downsampled copy (to within a few pixels) and
    their map, or why there can be none."""
    img = frame.grey
    H, W = img.shape
    s = max(1, min(H, W) // 400)
    src = img if img.dtype in (np.uint8, np.uint16, np.float32) else img.astype(np.float32)
    small = cv2.resize(src, (W // s, H // s), interpolation=cv2.INTER_AREA) if s > 1 else src
    small = small.astype(np.float32) / np.float32(frame.full)
    lo, hi = float(small.min()), float(small.max())
    if hi - lo < BLANK_RANGE:
        return [], None, f"the frame is blank (every level near {lo:.2f} of full scale)"
    # a closing wider than any dot (in range or not) takes the dots out and leaves the light on
    # the board (and anything larger than a dot, which is then no darker than its surroundings);
    # the light is smooth, so it is found on a copy four times coarser still
    h, w = small.shape
    coarse = cv2.resize(small, (max(w // 4, 1), max(h // 4, 1)), interpolation=cv2.INTER_AREA)
    k = 2 * int(np.ceil(max(1.15 * r_max_px, min(H, W) / 8) / (4 * s))) + 3
    closed = cv2.morphologyEx(coarse, cv2.MORPH_CLOSE, cv2.getStructuringElement(cv2.MORPH_RECT, (k, k)))
    background = cv2.resize(closed, (w, h), interpolation=cv2.INTER_LINEAR)
    darkness = 1.0 - small / np.maximum(background, np.float32(1e-3))
    labels, stats, cents, roundness = _components(darkness > BLOB_DARKNESS)
    shaded = [j for j in range(1, len(stats)) if roundness[j] < MIN_ROUNDNESS - 0.1]
    if shaded:                            # a dot in a shadow's edge, or one joined to a shadow: split them
        mask = labels > 0
        for j in shaded:
            x, y, w, h, _ = stats[j]
            own = labels[y:y + h, x:x + w] == j
            level = SHADE_SPLIT * float(np.percentile(darkness[y:y + h, x:x + w][own], 90))
            if level > BLOB_DARKNESS:
                mask[y:y + h, x:x + w][own] = darkness[y:y + h, x:x + w][own] > level
        labels, stats, cents, roundness = _components(mask)
    blobs = []
    counted = stats[:, cv2.CC_STAT_AREA] >= 12
    counted[0] = False
    for j in np.flatnonzero(counted):
        x, y, w, h, area = stats[j]
        border = x == 0 or y == 0 or x + w >= small.shape[1] or y + h >= small.shape[0]
        dark = darkness[y:y + h, x:x + w][labels[y:y + h, x:x + w] == j]
        half_dark = int((dark > 0.5 * float(np.percentile(dark, 90))).sum())   # its rim: where it is half dark
        blobs.append(_Blob(float(cents[j][0] * s + (s - 1) / 2), float(cents[j][1] * s + (s - 1) / 2),
                           float(np.sqrt(half_dark / np.pi) * s), bool(border), float(roundness[j]), int(j), s))
    return blobs, _BlobMap(labels, s, counted), ""


def _components(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The 8-connected parts of `mask`: labels, stats, centroids and each part's roundness (minor
    over major axis of its second moments; 0 for the background's label 0)."""
    n, labels, stats, cents = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=8)
    roundness = np.zeros(n)
    for j in range(1, n):
        x, y, w, h, _ = stats[j]
        m = cv2.moments((labels[y:y + h, x:x + w] == j).astype(np.uint8), binaryImage=True)
        ev = np.linalg.eigvalsh(np.array([[m["mu20"], m["mu11"]], [m["mu11"], m["mu02"]]]))
        roundness[j] = float(np.sqrt(max(ev[0], 0.0) / ev[1])) if ev[1] > 0 else 0.0
    return labels, stats, cents, roundness


def _measure(frame: _Frame, blob: _Blob, blob_map: _BlobMap, radius_range_px: tuple[float, float],
             beyond_px: float | None = None) -> Detection:
    """Refine one blob to sub-pixel centre and radius, or say why not. Pixels nearer another blob
    of the map (a neighbouring dot, a speck, the board's edge) than this one's rim count as bare
    board, and so do pixels at full scale. `beyond_px`: how far the band reaches either
    side of the rim (by default 0.05 r + 8 px, widened once for a blur that needs more)."""
    if blob.touches_border:
        return Detection(CUT, detail=f"blob at ({blob.u:.0f}, {blob.v:.0f}) px touches the border")
    if blob.roundness < MIN_ROUNDNESS - 0.1:                   # coarse: only the plainly elongated
        return Detection(NOT_ROUND, detail=f"blob at ({blob.u:.0f}, {blob.v:.0f}) px: axis ratio {blob.roundness:.2f} "
                         f"below {MIN_ROUNDNESS} (an elongated mark, or dots run together)")
    H, W = frame.grey.shape
    u, v, r = blob.u, blob.v, blob.r
    dev = r * (1.0 - blob.roundness) / (1.0 + blob.roundness) + blob.step_px
    """How far an elliptical rim may stray from the circle of the blob's half-dark area."""
    room = min(u, v, W - 1 - u, H - 1 - v) - r - dev - 1    # beyond the rim's furthest reach, to the nearest border
    beyond = min(0.05 * r + 8.0 if beyond_px is None else beyond_px, room)
    if beyond < (1.0 if beyond_px is None else MIN_BAND_PX):      # a first look may be narrower: see below
        return Detection(CUT, detail=f"dot at ({u:.0f}, {v:.0f}) px: its rim is {max(room + 1, 0):.0f} px from the "
                         f"border, under the {MIN_BAND_PX + 1:g} px its measuring band needs")
    band = beyond + dev
    half = int(np.ceil(r + band + 0.1 * r + 10))
    u0, v0 = max(int(u) - half, 0), max(int(v) - half, 0)
    u1, v1 = min(int(u) + half + 1, W), min(int(v) + half + 1, H)
    roi = frame.linear(v0, v1, u0, u1)
    xs = (np.arange(u0, u1) - u).astype(np.float32)                # relative to the coarse centre
    ys = (np.arange(v0, v1) - v).astype(np.float32)
    uu, vv = np.meshgrid(xs, ys)
    d = np.hypot(uu, vv)
    near = _neighbours(blob_map.others(blob.label, v0, v1, u0, u1), d - r, blob_map.scale)
    fit = d > r + band + 2
    if near is not None:
        fit &= ~near.covered
    clipped = roi >= 1.0 if roi.max() >= 1.0 else None
    if clipped is not None:
        fit &= ~clipped
    fit[1::2, :] = False                        # every other row is plenty (not every other column too: worse)
    overexposed = None
    if clipped is not None and clipped[d <= r + band + 2].any():
        overexposed = _overexposed(roi, d, r, band, fit, clipped, uu, vv, xs, ys)
        if isinstance(overexposed, Detection):
            return overexposed
    if overexposed is not None:
        q = overexposed
    elif fit.sum() < 200:
        return Detection(CUT, detail=f"dot at ({u:.0f}, {v:.0f}) px: too little board around it in view")
    else:
        q = roi / np.maximum(_light(uu[fit], vv[fit], roi[fit], xs, ys, half), 1e-6)
        if clipped is not None:
            q[clipped] = 1.0
    if near is not None:
        q[near.nearer] = 1.0
    q = q.ravel()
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
    cx, cy = uu[core].astype(np.float64), vv[core].astype(np.float64)
    core_sums = np.array([len(cx), cx.sum(), cy.sum(), (cx * cx).sum(), (cx * cy).sum(), (cy * cy).sum()])
    uu, vv, q = uu[ring], vv[ring], q[ring]
    # a first pass with the wide band finds the blur and the dot's ellipse; the band of the later
    # passes is narrowed to the blur and follows that ellipse
    cu, cv, r, blur, shape = _moments(uu, vv, q, (0.0, 0.0), r, band, contrast, core_sums, np.eye(2), passes=1)
    if beyond_px is None and (2.0 * blur + 1.0 > beyond or beyond < MIN_BAND_PX):   # wide enough, once more
        sv = np.linalg.svd(shape, compute_uv=False)              # from the ellipse now known, not the blob's guess
        known = blob._replace(u=u + cu, v=v + cv, r=r, roundness=float(sv[1] / sv[0]), step_px=0)
        return _measure(frame, known, blob_map, radius_range_px, 3.0 * blur + 3.0)
    if 2.0 * blur + 1.0 > beyond:
        return Detection(CUT, detail=f"dot at ({u + cu:.0f}, {v + cv:.0f}) px: its rim is {room + 1:.0f} px from "
                         f"the border, too close for its blur (σ {blur:.1f} px or more)")
    # from this rim as measured to the other's, whose blob reaches about one blur σ beyond its rim
    gap = np.inf if near is None else near.gap_px + (blob.r - r) + blur
    if gap < NEIGHBOUR_GAP_SIGMAS * blur + 1.0:
        return Detection(RIM_DEFECT, detail=f"dot at ({u + cu:.0f}, {v + cv:.0f}) px: its rim is {gap:.0f} px "
                         f"from another dark blob's, too close for its blur (σ {blur:.1f} px): the two run together")
    band = min(beyond, max(BAND_SIGMAS * blur + BAND_PAD_PX, MIN_BAND_PX))
    cu, cv, r, _, _ = _moments(uu, vv, q, (cu, cv), r, band, contrast, core_sums, shape, passes=REFINEMENTS)
    moments = cu, cv, r
    for _ in range(3):           # with sectors left out or shaded, cut the rim again around the rim's centre
        rim_fit = _rim(uu - np.float32(cu), vv - np.float32(cv), q, r, band, contrast, shape)
        if (~rim_fit.kept).sum() > MAX_LEFT_OUT * len(rim_fit.kept):
            break                # no rim to follow: reshaped around the few sectors left, a mark would pass for a dot
        shape = rim_fit.shape
        if (rim_fit.kept.all() and not rim_fit.own.any()) or np.hypot(*rim_fit.shift_px) > RING_SLACK_PX:
            break
        cu, cv, r = cu + rim_fit.shift_px[0], cv + rim_fit.shift_px[1], rim_fit.radius_px
        if np.hypot(*rim_fit.shift_px) < 0.005:
            break
    where = f"dot at ({u + cu:.0f}, {v + cv:.0f}) px"
    if rim_fit.polygon > MAX_POLYGON:
        shade = (f"; or a shadow bends it: the board beside the rim at {rim_fit.describe(rim_fit.unlit)} is more than "
                 f"{100 * LIGHT_TOLERANCE:g} % off the light around the dot" if rim_fit.unlit.any() else "")
        return Detection(NOT_ROUND, detail=f"{where}: its rim has a {rim_fit.fold}-fold wave of "
                         f"{100 * rim_fit.polygon:.1f} % of the radius (a polygon or a cross, not a dot){shade}")
    left_out = int((~rim_fit.kept).sum())
    n = len(rim_fit.kept)
    if left_out > MAX_LEFT_OUT * n:
        unlit, off = rim_fit.unlit & ~rim_fit.kept, ~rim_fit.kept & ~rim_fit.unlit
        shade = (f"the board beside the rim at {rim_fit.describe(unlit)} ({unlit.sum()} of {n} sectors) is more than "
                 f"{100 * LIGHT_TOLERANCE:g} % off the light around the dot (a shadow or a glare's edge across it)")
        shape = (f"the rim is off its ellipse at {rim_fit.describe(off)} ({off.sum()} of {n} sectors): glare, dust or "
                 "a damaged print")
        return Detection(RIM_DEFECT, detail=f"{where}: " + "; ".join(
            part for part, there in ((shade, unlit.any()), (shape, off.any())) if there))
    if not left_out and not rim_fit.own.any():     # a whole rim under the fitted light: the moments' centre and radius
        cu, cv, r = moments
    dot = Dot(u + cu, v + cv, r, contrast, rim_fit.axis_ratio)
    notes = [f"{left_out} of {n} rim sectors left out (at {rim_fit.describe()})" if left_out else "",
             f"{rim_fit.unlit.sum()} of {n} in shade or glare (at {rim_fit.describe(rim_fit.unlit)}), measured "
             "against their own light" if rim_fit.unlit.any() else ""]
    note = "; ".join(part for part in notes if part)
    if rim_fit.axis_ratio < MIN_ROUNDNESS:
        return Detection(NOT_ROUND, dot, f"axis ratio {rim_fit.axis_ratio:.2f} below {MIN_ROUNDNESS}")
    if not radius_range_px[0] <= r <= radius_range_px[1]:
        return Detection(RADIUS, dot, f"radius {r:.1f} px outside {radius_range_px[0]:g}…{radius_range_px[1]:g} px")
    return Detection(OK, dot, note)


class _Neighbours(NamedTuple):
    nearer: np.ndarray
    """The window's pixels nearer another blob's rim than to this one's: bare board for this dot."""
    covered: np.ndarray
    """The window's pixels on another blob or just around it: not board to fit the light to."""
    gap_px: float
    """From this rim (the coarse one) to the nearest pixel of another blob."""


def _overexposed(roi, d, r: float, band: float, fit, clipped, uu, vv, xs, ys) -> np.ndarray | Detection | None:
    """The window relative to the light when the board is at full scale by the rim (else None).

    The board's light is unknown there, but the dot's middle shows it too (as a plane). Clipping
    every pixel at the same fraction of that light cuts the same tail off the edge all round, so
    the centre stays true (the radius comes out a little small)."""
    middle = (d < r - band) & ~clipped
    middle[1::2, :] = False
    if middle.sum() < 20:
        return Detection(RADIUS, detail=f"dot radius about {r:.1f} px is too small to measure")
    light = np.maximum(_light(uu[middle], vv[middle], roi[middle], xs, ys, 0), 1e-6)  # the dot's own level, ∝ the light
    board = fit & ~clipped
    paper = float(np.median(roi[board] / light[board])) if board.sum() >= 20 else np.inf
    brightest = float(light[d <= r + band].max())
    if paper * brightest <= 1.0:                 # the board is below full scale all round (glare, not exposure)
        return None
    return np.minimum(roi * np.float32(brightest) / light, 1.0)


def _neighbours(others: np.ndarray, off_rim: np.ndarray, scale: int) -> _Neighbours | None:
    """What other blobs (neighbouring dots, specks, the board's edge) reach into the window:
    `others` their pixels there, `off_rim` each pixel's distance beyond this rim; None when none
    does. Distances are to the blobs' own pixels, whatever their shape."""
    if not others.any():
        return None
    to_other = cv2.distanceTransform((~others).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    return _Neighbours(to_other < off_rim, to_other < RING_SLACK_PX + scale, float(off_rim[others].min()))


def _to_circle(du: np.ndarray, dv: np.ndarray, shape: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Offsets from the centre after `shape` (area-keeping) has turned the dot's ellipse into a circle."""
    t = shape.astype(np.float32)
    return t[0, 0] * du + t[0, 1] * dv, t[1, 0] * du + t[1, 1] * dv


def _moments(uu, vv, q, centre: tuple[float, float], r: float, band: float, contrast: float,
             core_sums: np.ndarray, shape: np.ndarray, passes: int) -> tuple[float, float, float, float, np.ndarray]:
    """Centre and radius from the area and first moments of the darkness: the core counted
    whole (`core_sums`: its count and sums of u, v, u², uv, v²), the band of ±`band` around the
    rim (an ellipse of `shape`) by its grey levels. Returns (du, dv, r, blur σ, the shape of
    the second moments), the centre relative to the coarse one."""
    cu, cv = centre
    for _ in range(passes):
        d = np.hypot(*_to_circle(uu - np.float32(cu), vv - np.float32(cv), shape))
        inner = d < r - band
        rim = ~inner & (d <= r + band)
        c = ((1.0 - q[rim]) / contrast).astype(np.float64)
        x, y = uu[inner].astype(np.float64), vv[inner].astype(np.float64)
        total = core_sums[0] + len(x) + c.sum()
        cu = float((core_sums[1] + x.sum() + (c * uu[rim]).sum()) / total)
        cv = float((core_sums[2] + y.sum() + (c * vv[rim]).sum()) / total)
        r = float(np.sqrt(total / np.pi))
    cc = np.clip(c, 0.0, 1.0)
    blur = float(np.sqrt(np.pi) * np.sum(cc * (1.0 - cc)) / (2 * np.pi * r))
    # the second moments of an ellipse of axes a, b are a²/4, b²/4 (blur adds σ² to both)
    xr, yr = uu[rim].astype(np.float64), vv[rim].astype(np.float64)
    sxx = (core_sums[3] + (x * x).sum() + (c * xr * xr).sum()) / total - cu * cu - blur ** 2
    sxy = (core_sums[4] + (x * y).sum() + (c * xr * yr).sum()) / total - cu * cv
    syy = (core_sums[5] + (y * y).sum() + (c * yr * yr).sum()) / total - cv * cv - blur ** 2
    ev, vec = np.linalg.eigh(np.array([[sxx, sxy], [sxy, syy]]))
    if ev[0] <= 0:
        return cu, cv, r, blur, np.eye(2)
    return cu, cv, r, blur, vec @ np.diag((ev[0] * ev[1]) ** 0.25 / np.sqrt(ev)) @ vec.T


def _light(x: np.ndarray, y: np.ndarray, level: np.ndarray, xs: np.ndarray, ys: np.ndarray,
           half_px: int) -> np.ndarray:
    """The light over the window: a surface through the board around the dot (a plane, quadratic or
    cubic as the window is wider, see LIGHT_PLANE_PX), fitted twice, the second time without what
    stood out of the first (dust, glare, a neighbour's edge)."""
    terms = 3 if half_px < LIGHT_PLANE_PX else 6 if half_px < LIGHT_CUBIC_PX else 10
    A = _light_terms(x.astype(np.float64), y.astype(np.float64))[:, :terms]
    b = level.astype(np.float64)
    coef = np.linalg.solve(A.T @ A, A.T @ b)            # the normal equations: 10 terms at most, well scaled
    res = b - A @ coef
    spread = 1.4826 * float(np.median(np.abs(res[::4])))          # a quarter of the points tell the spread
    keep = np.abs(res) <= 4.0 * spread + 1e-6
    Ak = A[keep]
    coef = np.linalg.solve(Ak.T @ Ak, Ak.T @ b[keep])
    return _light_grid(np.pad(coef, (0, 10 - terms)), xs, ys)


class _RimFit(NamedTuple):
    kept: np.ndarray
    """Per sector (the first from 0° on), whether it is on the fitted ellipse (and lit)."""
    unlit: np.ndarray
    """Per sector, whether the board beside it is in shade or glare (LIGHT_TOLERANCE)."""
    own: np.ndarray
    """Per sector, whether it was measured against its own light (OWN_LIGHT_SE; every unlit one is)."""
    shift_px: tuple[float, float]
    """The kept rim's centre from the centre the sectors were cut around."""
    radius_px: float
    shape: np.ndarray
    """The area-keeping map that turns the fitted ellipse into a circle."""
    polygon: float
    """The largest 3-, 4- or 6-fold wave in the rim, as a fraction of the radius."""
    fold: int

    @property
    def axis_ratio(self) -> float:
        s = np.linalg.svd(self.shape, compute_uv=False)
        return float(s[1] / s[0])

    def describe(self, sectors: np.ndarray | None = None) -> str:
        """Where `sectors` (by default the left-out ones) are: angles from +u towards +v, runs joined."""
        out = np.flatnonzero(~self.kept if sectors is None else sectors)
        if len(out) == len(self.kept):
            return "all round"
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


def _rim(du: np.ndarray, dv: np.ndarray, q: np.ndarray, r: float, band: float, contrast: float,
         shape: np.ndarray) -> _RimFit:
    """Each sector's radius (from the dark area of its part of the rim band, once `shape` has made
    the dot's ellipse a circle), a shifted ellipse (with small 3- and 4-fold waves, on a large dot)
    through the sectors that agree (a consensus of samples, so a wide defect cannot bend the fit
    towards itself), and the rim's polygonal waves."""
    n = 2 * int(np.clip(round(np.pi * r / SECTOR_ARC_PX), 6, 18))            # even: sector n/2 starts at 0°
    x, y = _to_circle(du, dv, shape)
    d = np.hypot(x, y)
    sector = (((np.arctan2(y, x) + np.pi) / (2 * np.pi)) * n).astype(np.intp) % n
    rho0, rho1 = max(r - band - 1.0, 1.0), r + band

    def level(where: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per sector: the mean of q over `where`, its standard error, and how many pixels that is."""
        counts = np.bincount(sector[where], minlength=n)
        mean = np.bincount(sector[where], weights=q[where], minlength=n) / np.maximum(counts, 1)
        square = np.bincount(sector[where], weights=q[where] ** 2, minlength=n) / np.maximum(counts, 1)
        return mean, np.sqrt(np.maximum(square - mean ** 2, 0.0) / np.maximum(counts, 1)), counts

    board, board_se, n_board = level((d > rho1) & (d <= rho1 + LIGHT_CHECK_PX))
    ink, _, n_ink = level((d < rho0) & (d >= rho0 - LIGHT_CHECK_PX))
    bare = (n_board > 0) & (board > 1.0 - 0.5 * contrast)
    # each ring's level where the fitted light holds (the blurred edge's tail still reaches both rings)
    lit = bare & (np.abs(board - 1.0) <= LIGHT_TOLERANCE)
    board_lit = float(np.median(board[lit])) if lit.any() else 1.0
    ink_lit = float(np.median(ink[lit & (n_ink > 0)])) if (lit & (n_ink > 0)).any() else 1.0 - contrast
    own_light = board / board_lit
    unlit = bare & (np.abs(own_light - 1.0) > LIGHT_TOLERANCE)
    off = np.sign(board - board_lit) * (bare & (np.abs(board - board_lit)
                                                > np.maximum(OWN_LIGHT_SE * board_se, OWN_LIGHT_MIN * board_lit)))
    own = unlit | (off != 0) & ((np.roll(off, 1) == off) | (np.roll(off, -1) == off))    # a stretch, not a speck
    own_dark = (1.0 - contrast) * ink / max(ink_lit, 1e-3)                # a shadow dims the ink alike
    sel = (d >= rho0) & (d <= rho1)
    light = np.where(own, own_light, 1.0)[sector[sel]]
    dark = np.where(own & (n_ink > 0), own_dark, 1.0 - contrast)[sector[sel]]
    w = np.where(d[sel] < r - band, 1.0, np.clip((light - q[sel]) / np.maximum(light - dark, 1e-3), -0.5, 1.5))
    counts = np.bincount(sector[sel], minlength=n)
    frac = np.bincount(sector[sel], weights=w, minlength=n) / np.maximum(counts, 1)
    radii = np.sqrt(np.maximum(rho0 ** 2 + frac * (rho1 ** 2 - rho0 ** 2), 0.0))
    angles = -np.pi + (np.arange(n) + 0.5) * 2 * np.pi / n
    M = np.column_stack([np.ones(n), *(f(k * angles) for k in range(1, RIM_WAVES + 1) for f in (np.cos, np.sin))])
    second = radii - 0.5 * (np.roll(radii, 1) + np.roll(radii, -1))          # the sectors' own scatter
    tol = max(SECTOR_OUTLIER_SIGMA * 1.4826 * float(np.median(np.abs(second))) / np.sqrt(1.5), SECTOR_OUTLIER_PX)
    usable = np.flatnonzero(counts > 0)
    if len(usable) < 7:                                  # the band missed the rim, or the light is unknown
        return _RimFit(np.zeros(n, dtype=bool), np.roll(unlit, -(n // 2)), np.roll(own, -(n // 2)), (0.0, 0.0), r,
                       shape, 0.0, 0)
    fit = _consensus(M, radii, usable, tol) if n >= RIM_WAVES_SECTORS else None
    if fit is None:                                               # few sectors, or waves no rim has: an ellipse
        fit = _consensus(M[:, :5], radii, usable, tol, waves=False)
    coef, kept = fit
    R, a1, b1, a2, b2 = (float(c) for c in coef[:5])
    wave = min(np.hypot(a2, b2), 0.5 * R)
    M = M[:, :5]                                     # the shape as a whole (lit or not): an ellipse, then its waves
    measured = np.flatnonzero(counts > 0)
    full, *_ = np.linalg.lstsq(M[measured], radii[measured], rcond=None)
    rest = radii[measured] - M[measured] @ full
    polygon, fold = 0.0, 0
    for f in (3, 4, 6):
        H = np.column_stack([np.cos(f * angles), np.sin(f * angles)])[measured]
        amp = float(np.hypot(*np.linalg.lstsq(H, rest, rcond=None)[0])) / R
        if amp > polygon:
            polygon, fold = amp, f
    # the residual ellipse (major axis where the 2-fold wave peaks) joins the shape; the shift,
    # found in the circle's coordinates, is taken back to the image's
    ratio, major = (R - wave) / (R + wave), 0.5 * np.arctan2(b2, a2)
    c, s = np.cos(major), np.sin(major)
    turn = np.array([[c, -s], [s, c]])
    new_shape = turn @ np.diag([np.sqrt(ratio), 1.0 / np.sqrt(ratio)]) @ turn.T @ shape
    shift = np.linalg.solve(shape, [a1, b1])
    return _RimFit(np.roll(kept, -(n // 2)), np.roll(unlit, -(n // 2)), np.roll(own, -(n // 2)),
                   (float(shift[0]), float(shift[1])), R, new_shape, polygon, fold)


def _consensus(M: np.ndarray, radii: np.ndarray, usable: np.ndarray, tol: float,
               waves: bool = True) -> tuple[np.ndarray, np.ndarray] | None:
    """The rim's terms (the columns of `M`) through the sectors most of them agree with, and which
    sectors those are: samples of two more sectors than terms, then settled on the agreeing ones.
    With the 3- and 4-fold `waves`, a fit whose waves pass RIM_WAVE_MAX is none (None at the end)."""
    def plausible(coef: np.ndarray) -> bool:
        return not waves or max(np.hypot(coef[5], coef[6]), np.hypot(coef[7], coef[8])) <= RIM_WAVE_MAX * coef[0]

    n = len(radii)
    usable_mask = np.zeros(n, dtype=bool)
    usable_mask[usable] = True
    sample = M.shape[1] + 2
    rng = np.random.default_rng(0)                                # the same answer for the same frame
    kept = np.zeros(n, dtype=bool)
    for _ in range(CONSENSUS_TRIES):
        pick = rng.choice(usable, size=min(sample, len(usable)), replace=False)
        coef, *_ = np.linalg.lstsq(M[pick], radii[pick], rcond=None)
        agree = (np.abs(radii - M @ coef) <= tol) & usable_mask
        if agree.sum() > kept.sum() and plausible(coef):
            kept = agree
            if kept.sum() == len(usable):
                break
    if waves and kept.sum() < sample:
        return None
    for _ in range(2):                                            # settle on the sectors that agree
        coef, *_ = np.linalg.lstsq(M[kept], radii[kept], rcond=None)
        kept = (np.abs(radii - M @ coef) <= tol) & usable_mask
    return (coef, kept) if plausible(coef) else None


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
    blobs, blob_map, blank = _coarse(frame, radius_range_px[1])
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
    return _measure(frame, blobs[0], blob_map, radius_range_px)


def detect_all(img: np.ndarray, radius_range_px: tuple[float, float], gamma: float = 1.0) -> list[Detection]:
    """Every dot in view, each with its verdict."""
    frame = _prepare(img, gamma)
    if isinstance(frame, Detection):
        return []
    blobs, blob_map, _ = _coarse(frame, radius_range_px[1])
    return [_measure(frame, b, blob_map, radius_range_px) for b in blobs if b.r >= 0.5 * radius_range_px[0]]
