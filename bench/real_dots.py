"""Dot measurement on real photographs with hand labels (data/real-dots/, see its README).

    python bench/real_dots.py --json [--repeats 3]

Every labelled dot is cut out as the README says: a square crop three dot diameters wide, centred
on the label (shifted by −0.5 px to pixel centres on whole numbers) with a random offset of up to
OFFSET_PX, in grey, and given to `detect_nearest` with the radius range 0.6–1.6 × the label's
radius √(ab); next to it the plain OpenCV baseline on the same crop (Otsu's threshold, fitEllipse
on the contour nearest the crop's middle). Per set: measured, refused by verdict, wrong dot (more
than half a radius from the label), the median and p90 disagreement with the labels, the radius
against the label's; the same for the near-round dots (axis ratio ≥ 0.85, r ≥ 20 px) that must
be measured. The labels are hand work (0.3–1 px): read the disagreement beside the baseline's.

Grid consistency (`grid_consistency`), which needs no labels: the dots of circle_regular_large lie
on a flat 4 × 3 grid of 4.0 cm dots at 6.0 cm pitch, so the centres each method measures must fit
one projection of that grid (a homography and one radial lens term; each dot's image centre is the
centre of its circle's projected conic, not the projected centre). Per photograph, the rms of the
fit over the dots all three measured (8 or more), for the detector, the baseline and the hand labels: the
smaller, the more consistent with the board's geometry (paper bow and the lens set a floor).
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
from pathlib import Path
from typing import NamedTuple

import cv2
import numpy as np

from mgtui.vision.detect import detect_nearest

DATA = Path(__file__).resolve().parent.parent / "data" / "real-dots"
SETS = ("circle_regular_large", "circle_regular_fisheye", "ellipse_cardboard", "ellipse_outdoors")
OFFSET_PX = 3.0
"""The crop's centre is this far (at most, each way) from the label's."""
NEAR_ROUND, LEAST_RADIUS_PX = 0.85, 20.0
"""Which dots must be measured: label axis ratio and radius."""
GRID_SET, GRID_COLS, GRID_ROWS, GRID_PITCH_MM, GRID_DOT_RADIUS_MM = "circle_regular_large", 4, 3, 60.0, 20.0
"""The board of that set (its README): the grid whose projection the centres must fit."""
GRID_LEAST_DOTS = 8
"""A photograph with fewer dots measured by all three leaves the fit (9 free terms) too little to judge."""


class Label(NamedTuple):
    image: Path
    u_px: float
    v_px: float
    """The centre with pixel centres on whole numbers (the label's less 0.5 px)."""
    a_px: float
    b_px: float
    phi_rad: float

    @property
    def radius_px(self) -> float:
        return float(np.sqrt(self.a_px * self.b_px))

    @property
    def axis_ratio(self) -> float:
        return min(self.a_px, self.b_px) / max(self.a_px, self.b_px)

    @property
    def must_measure(self) -> bool:
        return self.axis_ratio >= NEAR_ROUND and self.radius_px >= LEAST_RADIUS_PX


def labels(folder: Path) -> list[Label]:
    """Every hand-fitted ellipse in `folder`: NAME_ellipse.txt beside NAME.jpg, else NAME.txt (a
    photograph with neither has no labels)."""
    out = []
    for image in sorted(folder.glob("*.jpg")):
        text = image.with_name(image.stem + "_ellipse.txt")
        text = text if text.exists() else image.with_suffix(".txt")
        if not text.exists():
            continue
        for line in text.read_text().splitlines():
            if line.strip() and not line.lstrip().startswith("#"):
                x, y, a, b, phi = (float(v) for v in line.split()[:5])
                out.append(Label(image, x - 0.5, y - 0.5, a, b, phi))
    return out


class Crop(NamedTuple):
    grey: np.ndarray
    u_px: float
    v_px: float
    """The label's centre in the crop."""


def crop(grey: np.ndarray, label: Label, rng: np.random.Generator) -> Crop:
    """Three diameters wide around the label, offset at random by up to OFFSET_PX; cut by the photo's edges."""
    half = 3.0 * label.radius_px
    cu, cv = np.array([label.u_px, label.v_px]) + rng.uniform(-OFFSET_PX, OFFSET_PX, 2)
    u0, v0 = max(int(round(cu - half)), 0), max(int(round(cv - half)), 0)
    u1, v1 = min(int(round(cu + half)) + 1, grey.shape[1]), min(int(round(cv + half)) + 1, grey.shape[0])
    return Crop(np.ascontiguousarray(grey[v0:v1, u0:u1]), label.u_px - u0, label.v_px - v0)


def opencv_baseline(grey: np.ndarray) -> tuple[float, float, float] | None:
    """Otsu's threshold, fitEllipse on the contour nearest the crop's middle: centre and √(ab)."""
    _, mask = cv2.threshold(grey, 0, 255, cv2.THRESH_BINARY_INV + cv2.THRESH_OTSU)
    contours = [c for c in cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)[0] if len(c) >= 5]
    if not contours:
        return None
    middle = np.array([(grey.shape[1] - 1) / 2, (grey.shape[0] - 1) / 2])
    pick = min(contours, key=lambda c: float(np.hypot(*(c.reshape(-1, 2).mean(axis=0) - middle))))
    (u, v), (w, h), _ = cv2.fitEllipse(pick)
    return float(u), float(v), float(np.sqrt(w * h) / 2)


class Outcome(NamedTuple):
    label: Label
    verdict: str
    detail: str
    err_px: float | None
    """The detector's centre from the label's (None unless measured)."""
    radius_err_px: float | None
    baseline_err_px: float | None
    to_baseline_px: float | None
    """The detector's centre from the baseline's (None unless both measured)."""
    centre_px: tuple[float, float] | None = None
    baseline_px: tuple[float, float] | None = None
    """The detector's and the baseline's centres in the photograph (None where not measured)."""

    @property
    def wrong(self) -> bool:
        return self.err_px is not None and self.err_px > 0.5 * self.label.radius_px


def measure(label: Label, grey: np.ndarray, rng: np.random.Generator) -> Outcome:
    c = crop(grey, label, rng)
    r = label.radius_px
    det = detect_nearest(c.grey, (0.6 * r, 1.6 * r))
    base = opencv_baseline(c.grey)
    base_err = None if base is None else float(np.hypot(base[0] - c.u_px, base[1] - c.v_px))
    u0, v0 = label.u_px - c.u_px, label.v_px - c.v_px                 # the crop's corner in the photograph
    base_px = None if base is None else (base[0] + u0, base[1] + v0)
    if not det.ok:
        return Outcome(label, det.verdict, det.detail, None, None, base_err, None, None, base_px)
    between = None if base is None else float(np.hypot(det.dot.u_px - base[0], det.dot.v_px - base[1]))
    return Outcome(label, det.verdict, det.detail, float(np.hypot(det.dot.u_px - c.u_px, det.dot.v_px - c.v_px)),
                   det.dot.radius_px - r, base_err, between, (det.dot.u_px + u0, det.dot.v_px + v0), base_px)


def run_set(name: str, repeats: int = 1, seed: int = 0) -> list[Outcome]:
    """Every label of one set, each cut `repeats` times with its own random offset."""
    rng = np.random.default_rng(seed)
    out = []
    greys: dict[Path, np.ndarray] = {}
    for label in labels(DATA / name):
        if label.image not in greys:
            greys[label.image] = cv2.imread(str(label.image), cv2.IMREAD_GRAYSCALE)
        out.extend(measure(label, greys[label.image], rng) for _ in range(repeats))
    return out


def _median_p90(values: list[float]) -> dict:
    if not values:
        return {"median": None, "p90": None}
    v = np.array(values)
    return {"median": round(float(np.median(v)), 3), "p90": round(float(np.percentile(v, 90)), 3)}


def _paired(both: list[Outcome], seed: int = 0) -> dict:
    """The detector's disagreement with the labels less the baseline's, per dot (its crops averaged):
    the median over dots and its 90 % interval (bootstrap over dots; below 0: the detector nearer)."""
    per_dot: dict[tuple, list[float]] = {}
    for o in both:
        per_dot.setdefault((o.label.image, o.label.u_px, o.label.v_px), []).append(o.err_px - o.baseline_err_px)
    d = np.array([np.mean(v) for v in per_dot.values()])
    if len(d) == 0:
        return {"dots": 0, "median": None, "interval_90": None}
    rng = np.random.default_rng(seed)
    boot = np.median(rng.choice(d, size=(2000, len(d))), axis=1)
    return {"dots": len(d), "median": round(float(np.median(d)), 3),
            "interval_90": [round(float(q), 3) for q in np.percentile(boot, [5, 95])]}


def summary(outcomes: list[Outcome]) -> dict:
    """The figures for one set of crops."""
    ok = [o for o in outcomes if o.err_px is not None and not o.wrong]
    refused: dict[str, int] = {}
    for o in outcomes:
        if o.err_px is None:
            refused[o.verdict] = refused.get(o.verdict, 0) + 1
    both = [o for o in ok if o.baseline_err_px is not None]
    return {"crops": len(outcomes), "measured": len(ok), "refused": dict(sorted(refused.items())),
            "wrong_dot": sum(o.wrong for o in outcomes),
            "centre_vs_label_px": _median_p90([o.err_px for o in ok]),
            "radius_vs_label_px": _median_p90([o.radius_err_px for o in ok]),
            "baseline_found": sum(o.baseline_err_px is not None for o in outcomes),
            "baseline_centre_vs_label_px": _median_p90([o.baseline_err_px for o in outcomes
                                                        if o.baseline_err_px is not None]),
            "same_crops_px": {"detector": _median_p90([o.err_px for o in both]),
                              "baseline": _median_p90([o.baseline_err_px for o in both]),
                              "detector_less_baseline": _paired(both),
                              "detector_to_baseline": _median_p90([o.to_baseline_px for o in both])}}


def grid_nodes(centres_px: np.ndarray) -> np.ndarray:
    """Each centre's node on the board (mm), from where the centres lie: the four that span the
    largest quadrilateral are the grid's corners, taken round in the order (of the 8) that puts
    every centre nearest a node of its own."""
    nodes = GRID_PITCH_MM * np.array([(i, j) for j in range(GRID_ROWS) for i in range(GRID_COLS)], float)
    corners = GRID_PITCH_MM * np.array([(0, 0), (GRID_COLS - 1, 0), (GRID_COLS - 1, GRID_ROWS - 1),
                                        (0, GRID_ROWS - 1)], np.float32)
    quads = (cv2.convexHull(centres_px[list(q)].astype(np.float32)).reshape(-1, 2)
             for q in itertools.combinations(range(len(centres_px)), 4))
    hull = max((h for h in quads if len(h) == 4), key=cv2.contourArea)
    best = None
    for turn in range(4):
        for order in (hull, hull[::-1]):
            H = cv2.getPerspectiveTransform(np.roll(order, turn, axis=0), corners)
            board = cv2.perspectiveTransform(centres_px.reshape(-1, 1, 2).astype(np.float64), H).reshape(-1, 2)
            dist = np.linalg.norm(board[:, None] - nodes[None], axis=2)
            if len(set(dist.argmin(axis=1))) == len(centres_px) and (best is None or dist.min(axis=1).sum() < best[0]):
                best = dist.min(axis=1).sum(), nodes[dist.argmin(axis=1)]
    if best is None:
        raise ValueError("the centres do not fall on the grid's nodes one each")
    return best[1]


def _projected_centres(p: np.ndarray, nodes_mm: np.ndarray, middle_px: np.ndarray, size_px: float) -> np.ndarray:
    """Image centres of the grid's dots under homography p[:8] (h33 = 1), then a radial term p[8]
    about `middle_px` (radius in units of `size_px`, the photo's longer side)."""
    Hinv = np.linalg.inv(np.append(p[:8], 1.0).reshape(3, 3))
    out = np.empty((len(nodes_mm), 2))
    for k, (x, y) in enumerate(nodes_mm):
        circle = np.array([[1.0, 0.0, -x], [0.0, 1.0, -y], [-x, -y, x * x + y * y - GRID_DOT_RADIUS_MM ** 2]])
        conic = Hinv.T @ circle @ Hinv
        out[k] = np.linalg.solve(conic[:2, :2], -conic[:2, 2])
    off = (out - middle_px) / size_px
    return middle_px + off * (1.0 + p[8] * (off ** 2).sum(axis=1))[:, None] * size_px


def grid_fit_rms(centres_px: np.ndarray, nodes_mm: np.ndarray, shape: tuple[int, int]) -> float:
    """The rms (px) of the best projection of the grid through `centres_px` (Levenberg–Marquardt
    from the plain homography, the radial term about the photo's middle)."""
    H = cv2.findHomography(nodes_mm.astype(np.float64), centres_px.astype(np.float64), 0)[0]
    p = np.append((H / H[2, 2]).ravel()[:8], 0.0)
    middle, size = np.array([shape[1], shape[0]]) / 2.0, float(max(shape))
    scale = np.abs(p) + 1e-6

    def residual(q: np.ndarray) -> np.ndarray:
        return (_projected_centres(q, nodes_mm, middle, size) - centres_px).ravel()

    lam, e = 1e-3, residual(p)
    for _ in range(100):
        J = np.empty((len(e), len(p)))
        for k in range(len(p)):
            step = np.zeros_like(p)
            step[k] = 1e-6 * scale[k]
            J[:, k] = (residual(p + step) - e) / 1e-6           # per unit of scale[k]
        A, g = J.T @ J, J.T @ e
        trial = p - np.linalg.solve(A + lam * np.diag(np.diag(A)), g) * scale
        e_trial = residual(trial)
        if e_trial @ e_trial < e @ e:
            done = np.abs((trial - p) / scale).max() < 1e-10
            p, e, lam = trial, e_trial, lam * 0.3
            if done:
                break
        else:
            lam *= 10.0
            if lam > 1e10:
                break
    return float(np.sqrt((e.reshape(-1, 2) ** 2).sum(axis=1).mean()))


def grid_consistency(seed: int = 0) -> dict:
    """Per photograph of GRID_SET: how well the detector's, the baseline's and the labels' centres
    fit one projection of the board's grid (rms px, over the dots all three have), and the means
    over the photographs with GRID_LEAST_DOTS or more of them."""
    per_photo = {}
    for image, outcomes in itertools.groupby(run_set(GRID_SET, 1, seed), key=lambda o: o.label.image):
        outcomes = list(outcomes)
        labelled = np.array([(o.label.u_px, o.label.v_px) for o in outcomes])
        nodes = grid_nodes(labelled)
        both = np.array([o.centre_px is not None and o.baseline_px is not None for o in outcomes])
        grey_shape = cv2.imread(str(image), cv2.IMREAD_GRAYSCALE).shape
        fits = {"detector": np.array([o.centre_px for o, b in zip(outcomes, both) if b]),
                "baseline": np.array([o.baseline_px for o, b in zip(outcomes, both) if b]),
                "labels": labelled[both]}
        if both.sum() < GRID_LEAST_DOTS:
            per_photo[image.name] = {"dots": int(both.sum()), "judged": False}
            continue
        rms = {f"{name}_rms_px": round(grid_fit_rms(centres, nodes[both], grey_shape), 3)
               for name, centres in fits.items()}
        per_photo[image.name] = {"dots": int(both.sum()), "judged": True, **rms}
    judged = [p for p in per_photo.values() if p["judged"]]
    means = {key: round(float(np.mean([p[key] for p in judged])), 3) if judged else None
             for key in ("detector_rms_px", "baseline_rms_px", "labels_rms_px")}
    return {"set": GRID_SET, "per_photo": per_photo, "mean": means}


def figures(repeats: int = 1, seed: int = 0) -> dict:
    """Per set: every dot, and the near-round ones that must be measured; and the grid consistency."""
    out = {}
    for name in SETS:
        outcomes = run_set(name, repeats, seed)
        must = [o for o in outcomes if o.label.must_measure]
        out[name] = {"all": summary(outcomes), "near_round": summary(must) if must else None}
    out["grid_consistency"] = grid_consistency(seed)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--repeats", type=int, default=3, help="crops per label, each with its own offset")
    ap.add_argument("--refusals", action="store_true", help="list every refused near-round dot with its detail")
    args = ap.parse_args()
    result = figures(args.repeats)
    if args.refusals:
        for name in SETS:
            for o in run_set(name, args.repeats):
                if o.label.must_measure and (o.err_px is None or o.wrong):
                    print(f"{name} {o.label.image.name} ({o.label.u_px:.0f}, {o.label.v_px:.0f}) r "
                          f"{o.label.radius_px:.0f}: {o.verdict} {'(wrong dot)' if o.wrong else ''} {o.detail}",
                          file=sys.stderr)
    print(json.dumps(result, indent=None if args.json else 2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
