"""Dot detection on synthetic 2592 × 1944 frames against the renderer's truth.

    python bench/vision.py --json [--frames 50]

Frames: the camera 100 mm ± 3 mm above the board, 0–3 mm off a dot, blur σ 1–2.5 px,
noise 1–3 %, a light gradient and ring-light falloff, linear 8-bit response, fixed seed.
z errors compare each frame against a reference frame taken centred at 100 mm, for three
ways to the distance (core/optics.py). Quality: frames with no dot, a half dot at the
border, and two dots equally near the centre must never yield a position. TCP: multi-pose
least squares on simulated robots 0–4 (means), on the same 5 dots at 3 orientations (the thesis's way)
and on the grid (5 flange places × 3 orientations, the dots tied by the board's pitch and the
angle of the board frame taught with the camera on two dots 375 mm apart). Tilt: the orientation check from the
pattern of four dots, against random mount tilts (procedures/orientation.py), and its scatter
run to run on an untouched camera at 1, 2 and 4 × binning against what each run reports.
Near the border: whole dots with their rim 8–30 px inside the frame. Real photographs: every
labelled dot of data/real-dots (real_dots.py). Conditions: shop-floor frames (glare, dust,
bites, gradients, vignetting, clutter, a dot by the border, JPEG, paper texture, a slanted
board, heavy defocus, an overexposed board, marks that are no dot, blank and broken frames),
each measured / refused / wrong with the centre and radius errors (`conditions`). Photographs:
crops of photograph-like circle-grid frames, as a hand label would cut them (`photographs`).
Both beside OpenCV's Otsu + fitEllipse. Gathering frames: what the camera-measured accuracy
bench's probe sees (the simulated flange camera at 2 × binning over random dots of a board, the
arm's own error in the pose): the nearest dot's centre against the renderer's truth and the height
as the probe takes it, against the true distance (`gathering_frames`).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import real_dots

from mgtui.core.camera import CameraModel, Mount
from mgtui.core.frames import rot2
from mgtui.core.kinematics import Pose, Tool
from mgtui.core.optics import distance_from_radius, distance_from_spacing, distance_thin_lens, px_per_mm_from_grid
from mgtui.devices.camera import SimCamera
from mgtui.devices.camera_probe import CameraProbe
from mgtui.devices.sim import SimCell
from mgtui.devices.sim.technician import SimTechnician
from mgtui.procedures.orientation import check_orientation, check_orientation_two_heights
from mgtui.procedures.tcp import board_tcp, multi_pose_tcp
from mgtui.storage.manifest import CentringSettings, GatherSettings, Manifest, RobotIdentity
from mgtui.storage.session import Session
from mgtui.vision.detect import detect_all, detect_nearest
from mgtui.vision.render import Dot, Look, Mark, render

PITCH_MM = 15.0
DOT_RADIUS_MM = 3.0
Z_REF_MM = 100.0
RADIUS_RANGE_PX = (100.0, 300.0)
NORMAL = np.array([0.0, 0.0, 1.0])


def board(offset_xy_mm, z_mm, span: int = 2, normal=NORMAL) -> list[Dot]:
    """The board's dots around (x, y, z); with another `normal` (in the y–z plane) it is slanted about x."""
    ox, oy = offset_xy_mm
    across = np.array([0.0, normal[2], -normal[1]]) / np.hypot(normal[1], normal[2])
    return [Dot(c, r, np.array([ox + c * PITCH_MM, oy, z_mm]) + r * PITCH_MM * across, DOT_RADIUS_MM)
            for c in range(-span, span + 1) for r in range(-span, span + 1)]


def look(rng) -> Look:
    return Look(blur_px=float(rng.uniform(1.0, 2.5)), noise=float(rng.uniform(0.01, 0.03)),
                gradient=float(rng.uniform(0.05, 0.15)), gradient_deg=float(rng.uniform(0, 360)),
                falloff=float(rng.uniform(0.05, 0.25)))


def spacing_of(dets) -> float:
    return px_per_mm_from_grid(np.array([[d.dot.u_px, d.dot.v_px] for d in dets]), PITCH_MM)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--frames", type=int, default=50)
    args = ap.parse_args()
    cam = CameraModel()
    rng = np.random.default_rng(7)
    ref_img, ref_truth = render(cam, board((0.0, 0.0), Z_REF_MM), NORMAL, Look(), rng)
    ref = detect_nearest(ref_img, RADIUS_RANGE_PX)
    ref_all = [d for d in detect_all(ref_img, RADIUS_RANGE_PX) if d.ok]
    ref_spacing = spacing_of(ref_all)
    ref_thin = distance_thin_lens(ref.dot.radius_px, DOT_RADIUS_MM, cam.pixel_um, cam.focal_mm)
    centre_err, radius_err, z_err = [], [], {"radius": [], "spacing": [], "thin_lens": []}
    ms_nearest, ms_all, failures = [], [], []
    for _ in range(args.frames):
        dz = float(rng.uniform(-3.0, 3.0))
        off = rng.uniform(-3.0, 3.0, 2)
        img, truth = render(cam, board(off, Z_REF_MM + dz), NORMAL, look(rng), rng)
        t0 = time.perf_counter()
        det = detect_nearest(img, RADIUS_RANGE_PX)
        t1 = time.perf_counter()
        dets = [d for d in detect_all(img, RADIUS_RANGE_PX) if d.ok]
        t2 = time.perf_counter()
        ms_nearest.append((t1 - t0) * 1000)
        ms_all.append((t2 - t1) * 1000)
        if not det.ok:
            failures.append(det.verdict)
            continue
        t = min(truth, key=lambda d: np.hypot(d.centre_px[0] - det.dot.u_px, d.centre_px[1] - det.dot.v_px))
        centre_err.append(float(np.hypot(det.dot.u_px - t.centre_px[0], det.dot.v_px - t.centre_px[1])))
        radius_err.append(abs(det.dot.radius_px - t.radius_px))
        true_z = Z_REF_MM + dz
        z_err["radius"].append(abs(distance_from_radius(det.dot.radius_px, ref.dot.radius_px, Z_REF_MM) - true_z))
        z_err["thin_lens"].append(abs(distance_thin_lens(det.dot.radius_px, DOT_RADIUS_MM, cam.pixel_um, cam.focal_mm)
                                      - ref_thin + Z_REF_MM - true_z))
        if len(dets) >= 2:
            z_err["spacing"].append(abs(distance_from_spacing(spacing_of(dets), ref_spacing, Z_REF_MM) - true_z))
    quality = quality_frames(cam, rng)
    printed = printed_board(cam, rng, ref, ref_spacing)
    z_means = {k: float(np.mean(v)) for k, v in z_err.items() if v}
    best = min(z_means, key=z_means.get)
    doc = {
        "frames": args.frames, "frame_px": [cam.width_px, cam.height_px], "failed_frames": failures,
        "centre_err_px_mean": round(float(np.mean(centre_err)), 5), "centre_err_px_max": round(float(np.max(centre_err)), 4),
        "radius_err_px_mean": round(float(np.mean(radius_err)), 5), "radius_err_px_max": round(float(np.max(radius_err)), 4),
        "z_err_mm_mean": round(z_means[best], 5), "z_method": best,
        "z_err_mm_mean_by_method": {k: round(v, 5) for k, v in z_means.items()},
        "ms_per_frame": round(float(np.median(ms_nearest)), 1),
        "ms_per_frame_all_dots": round(float(np.median(ms_all)), 1),
        "quality": quality,
        "conditions": conditions(cam, rng),
        "photographs": {"pitch 4 r": photographs(rng), "pitch 2.5 r (gaps of 0.5 r)": photographs(rng, 4, 2.5)},
        "near_the_border": near_the_border(cam, rng),
        "real_photographs": real_dots.figures(repeats=3),
        "printed_board_z_err_mm_mean": printed,
        **tcp_over_robots(),
        **tilt_figures(rng),
        "tilt_scatter_by_binning": tilt_scatter(),
        "gathering_frames": gathering_frames(),
    }
    print(json.dumps(doc, indent=None if args.json else 2))
    return 0


def tcp_figures(seed: int = 0) -> dict:
    """Multi-pose TCP on a simulated robot: 5 places × 3 orientations, camera 0.75 mm off its nominal tool."""
    cell = SimCell.create(seed)
    true = (60.2, 4.3)
    guess = Tool(59.45, 4.905)
    probe = CameraProbe(SimCamera(cell, CameraModel().binned(2), Mount((*true, 0.0))), PITCH_MM, DOT_RADIUS_MM)
    cell.robot.set_tool(guess)
    d = cell.board.dot_mm(5, 3)
    probe.calibrate_axes(cell.robot, Pose(d[0], d[1], -20.0, 0.0))
    dots = [tuple(cell.board.dot_mm(c, r)[:2]) for c, r in ((5, 3), (8, 3), (11, 3), (8, 6), (5, 6))]
    res = multi_pose_tcp(cell.robot, probe, dots, -20.0, (-30.0, 0.0, 30.0), guess, CentringSettings())
    t = res.fit.tool_xy_mm
    settings = GatherSettings()
    with tempfile.TemporaryDirectory() as tmp:
        manifest = Manifest(RobotIdentity("sim", cell.robot.name, seed=seed), settings)
        with Session.create(Path(tmp) / "s", manifest) as session:
            cell.robot.set_tool(settings.tool)
            poses = SimTechnician(cell).frame_poses(settings.frame_dots, settings.plane_z_mm, settings.r_deg)
            on_grid = board_tcp(cell.robot, probe, session, settings, poses, guess)
    g = on_grid.fit.tool_xy_mm
    # A J4 zero offset turns the camera about the flange axis exactly as a turned mount would:
    # nothing seen through the controller tells them apart, and the tool the controller needs
    # is the mount offset turned by it. That is the target; the raw mount offset is reported too.
    seen = rot2(cell.robot.model.joint_offsets_deg[3]) @ np.asarray(true)
    return {"tcp_err_mm": round(float(np.hypot(*(np.asarray(g) - seen))), 4), "tcp_method": "grid",
            "tcp_err_mm_vs_mount": round(float(np.hypot(g[0] - true[0], g[1] - true[1])), 4),
            "tcp_err_mm_same_dots": round(float(np.hypot(*(np.asarray(t) - seen))), 4),
            "tcp_two_pose_err_mm": round(float(np.hypot(*(np.asarray(res.two_pose_mm) - seen))), 4),
            "tcp_condition": round(on_grid.fit.condition, 1),
            "tcp_residual_mm_max": round(float(on_grid.fit.residual_mm.max()), 4)}


def gathering_frames(frames: int = 60, binning: int = 2, seed: int = 1) -> dict:
    """The frames a camera-measured gathering sees, rendered as SimCamera renders them: the nearest
    dot's centre against the truth (px) and the height as CameraProbe takes it (the spacing of the
    whole dots in view, the radius when one is alone) against the true distance (mm)."""
    from mgtui.core.camera import camera_pose

    cell = SimCell.create(0)
    model, mount = CameraModel().binned(binning), Mount((59.45, 4.905, 0.0))
    cell.robot.set_tool(Tool(59.45, 4.905))
    rng = np.random.default_rng(seed)
    nominal = model.f_px * DOT_RADIUS_MM / model.focus_distance_mm
    radius_range = (0.6 * nominal, 1.6 * nominal)
    board, spec = cell.board, cell.board.spec
    centre_err, height_err, methods = [], [], {"spacing": 0, "radius": 0}
    for _ in range(frames):
        c, r = int(rng.integers(0, spec.cols)), int(rng.integers(0, spec.rows))
        d = board.dot_mm(c, r)
        cell.robot.move_to(Pose(d[0] + rng.normal(0, 0.05), d[1] + rng.normal(0, 0.05), -20.0, 0.0))
        R, t = camera_pose(*cell.robot.true_flange(), mount)
        near = [(cc, rr) for cc in range(max(0, c - 2), min(spec.cols, c + 3))
                for rr in range(max(0, r - 2), min(spec.rows, r + 3))]
        dots = [Dot(cc, rr, R.T @ (board.dot_mm(cc, rr) - t), float(board.radii_mm[cc, rr])) for cc, rr in near]
        img, truth = render(model, dots, R.T @ board.T_base_board[:3, 2], Look(), rng)
        me = next(x for x in truth if (x.col, x.row) == (c, r))
        det = detect_nearest(img, radius_range)
        if not det.ok:
            continue
        centre_err.append(np.subtract((det.dot.u_px, det.dot.v_px), me.image_centre_px))
        whole = [x for x in detect_all(img, radius_range) if x.ok]
        if len(whole) >= 2:
            centres = np.array([[x.dot.u_px, x.dot.v_px] for x in whole])
            scale, method = px_per_mm_from_grid(centres, PITCH_MM), "spacing"
        else:
            scale, method = det.dot.radius_px / float(board.radii_mm[c, r]), "radius"
        methods[method] += 1
        height_err.append(model.f_px / scale - me.distance_mm)
    e = np.array(centre_err)
    return {"frames": frames, "measured": len(e), "binning": binning,
            "centre_err_px_mean": [round(float(v), 4) for v in e.mean(axis=0)],
            "centre_err_px_sd": [round(float(v), 4) for v in e.std(axis=0)],
            "height_err_mm_mean": round(float(np.mean(height_err)), 5),
            "height_err_mm_sd": round(float(np.std(height_err)), 5), "height_by": methods}


def printed_board(cam: CameraModel, rng, ref, ref_spacing: float, frames: int = 12) -> dict:
    """A printed paper board: dot radii scattered by σ 0.03 mm (1 %). z error by method."""
    errs = {"radius": [], "spacing": []}
    for _ in range(frames):
        dz = float(rng.uniform(-3.0, 3.0))
        off = rng.uniform(-3.0, 3.0, 2)
        dots = [d._replace(radius_mm=DOT_RADIUS_MM + 0.03 * float(rng.standard_normal()))
                for d in board(off, Z_REF_MM + dz)]
        img, _ = render(cam, dots, NORMAL, look(rng), rng)
        det = detect_nearest(img, RADIUS_RANGE_PX)
        dets = [d for d in detect_all(img, RADIUS_RANGE_PX) if d.ok]
        if not det.ok or len(dets) < 2:
            continue
        errs["radius"].append(abs(distance_from_radius(det.dot.radius_px, ref.dot.radius_px, Z_REF_MM) - Z_REF_MM - dz))
        errs["spacing"].append(abs(distance_from_spacing(spacing_of(dets), ref_spacing, Z_REF_MM) - Z_REF_MM - dz))
    return {k: round(float(np.mean(v)), 4) for k, v in errs.items()}


def tcp_over_robots(seeds=range(5)) -> dict:
    runs = [tcp_figures(s) for s in seeds]
    out = {k: round(float(np.mean([r[k] for r in runs])), 4) for k in runs[0] if isinstance(runs[0][k], float)}
    out["tcp_method"] = runs[0]["tcp_method"]
    out["tcp_err_mm_per_robot"] = [r["tcp_err_mm"] for r in runs]
    return out


def tilt_figures(rng, trials: int = 8) -> dict:
    """Orientation check from the dot pattern with random mount tilts up to ±0.5° about each axis."""
    errs, two = [], []
    for _ in range(trials):
        tx, ty = (float(v) for v in rng.uniform(-0.5, 0.5, 2))
        cell = SimCell.create(0)
        cell.robot.set_tool(Tool(59.45, 4.905))
        probe = CameraProbe(SimCamera(cell, CameraModel(), Mount(tilt_x_deg=tx, tilt_y_deg=ty)), PITCH_MM, DOT_RADIUS_MM)
        centre = (cell.board.dot_mm(5, 3) + cell.board.dot_mm(6, 4)) / 2
        o = check_orientation(cell.robot, probe, Pose(centre[0], centre[1], -20.0, 0.0))
        errs.append(max(abs(o.tilt_x_deg - tx), abs(o.tilt_y_deg - ty)))
        d = cell.board.dot_mm(5, 3)
        over = Pose(d[0], d[1], -20.0, 0.0)
        probe.calibrate_axes(cell.robot, over)
        h = check_orientation_two_heights(cell.robot, probe, over)
        two.append(max(abs(h.tilt_x_deg - tx), abs(h.tilt_y_deg - ty)))
    return {"tilt_err_deg": round(float(np.mean(errs)), 4), "tilt_err_deg_max": round(float(np.max(errs)), 4),
            "tilt_method": "dot pattern", "tilt_err_deg_two_heights": round(float(np.mean(two)), 4),
            "tilt_trials": trials}


def tilt_scatter(binnings=(1, 2, 4), runs: int = 5, tilt_deg: float = 0.2) -> dict:
    """The orientation check run again and again on a camera nobody touches (mount tilted
    `tilt_deg` about x): how far the runs scatter, against the scatter each run reports (σ/√n)
    and the 0.05° threshold the app uses."""
    out = {}
    for b in binnings:
        cell = SimCell.create(0)
        cell.robot.set_tool(Tool(59.45, 4.905))
        probe = CameraProbe(SimCamera(cell, CameraModel().binned(b), Mount(tilt_x_deg=tilt_deg)), PITCH_MM,
                            DOT_RADIUS_MM)
        centre = (cell.board.dot_mm(5, 3) + cell.board.dot_mm(6, 4)) / 2
        checks = [check_orientation(cell.robot, probe, Pose(centre[0], centre[1], -20.0, 0.0)) for _ in range(runs)]
        tilts = np.array([(o.tilt_x_deg, o.tilt_y_deg) for o in checks])
        out[str(b)] = {"run_to_run_sd_deg": round(float(tilts.std(axis=0, ddof=1).max()), 4),
                       "reported_scatter_deg_mean": round(float(np.mean([o.scatter_deg for o in checks])), 4),
                       "tilt_x_err_deg_mean": round(float(np.mean(np.abs(tilts[:, 0] - tilt_deg))), 4),
                       "verdicts_square": sum(o.ok for o in checks), "runs": runs}
    return out


WRONG_PX = 0.05
"""A dot measured further than this from the truth counts as measured wrong."""


def fit_ellipse_error(img: np.ndarray, truth) -> float | None:
    """The common alternative on the same frame: Otsu's threshold on a crop around the true dot and
    OpenCV's fitEllipse; its centre's error in px (None if it finds nothing)."""
    t = min(truth, key=lambda d: np.hypot(d.centre_px[0] - img.shape[1] / 2, d.centre_px[1] - img.shape[0] / 2))
    half = int(1.4 * t.radius_px)
    (tu, tv) = t.image_centre_px
    u0, v0 = max(int(tu) - half, 0), max(int(tv) - half, 0)
    return fit_ellipse_crop_error(np.ascontiguousarray(img[v0:int(tv) + half, u0:int(tu) + half]), (tu - u0, tv - v0))


def fit_ellipse_crop_error(crop: np.ndarray, centre_px) -> float | None:
    """The OpenCV baseline (real_dots.opencv_baseline) on `crop`: its error in px."""
    found = real_dots.opencv_baseline(crop)
    return None if found is None else float(np.hypot(found[0] - centre_px[0], found[1] - centre_px[1]))


def conditions(cam: CameraModel, rng, frames: int = 6) -> dict:
    """Shop-floor conditions, each on `frames` frames: how often the dot nearest the centre is
    measured, refused (with which verdicts) or measured wrong (off by more than WRONG_PX, or any
    position at all where there is no dot), and the centre and radius errors where measured;
    beside them OpenCV's fitEllipse on the same frames (`fit_ellipse_error`)."""
    r_px = DOT_RADIUS_MM * cam.f_px / Z_REF_MM
    cx, cy = cam.centre_px
    background = Look().background

    def rim(k: float = 0.0, angle: float | None = None):
        a = rng.uniform(0, 2 * np.pi) if angle is None else angle
        return (cx + (r_px + k) * np.cos(a), cy + (r_px + k) * np.sin(a))

    dot = ("dot", lambda: (board(rng.uniform(-0.3, 0.3, 2), Z_REF_MM), NORMAL))
    alone_at_border = ("dot", lambda: ([Dot(0, 0, np.array([(r_px + 20 - cx) * Z_REF_MM / cam.f_px,
                                                           rng.uniform(-2, 2), Z_REF_MM]), DOT_RADIUS_MM)], NORMAL))
    none = ("no dot", lambda: ([], NORMAL))
    tilt = np.radians(30.0)
    tilted = np.array([0.0, np.sin(tilt), np.cos(tilt)])
    slanted = ("dot", lambda: (board(rng.uniform(-0.3, 0.3, 2), Z_REF_MM, normal=tilted), tilted))
    cases = {
        "clean": (dot, {}, lambda: ()),
        "glare +60 grey on the rim": (dot, {}, lambda: (Mark("glare", rim(), 14.0, 60 / 255),)),
        "glare +120 grey on the rim": (dot, {}, lambda: (Mark("glare", rim(), 14.0, 120 / 255),)),
        "dust speck 13 px outside the rim": (dot, {}, lambda: (Mark("disc", rim(13.0 + 4.0), 4.0, 0.8),)),
        "bite r=10 px out of the rim": (dot, {}, lambda: (Mark("bite", rim(), 10.0),)),
        "bite r=20 px out of the rim": (dot, {}, lambda: (Mark("bite", rim(), 20.0),)),
        "light gradient 30 %": (dot, {"gradient": 0.30}, lambda: ()),
        "gradient 12 % + vignetting 40 %": (dot, {"gradient": 0.12, "falloff": 0.40}, lambda: ()),
        "dark object in a corner, dot contrast 0.45": (
            dot, {"dot": background * 0.55}, lambda: (Mark("disc", (150.0, 1800.0), 260.0, 2.0),)),
        "whole dot, rim 20 px from the border": (alone_at_border, {}, lambda: ()),
        "JPEG quality 70": (dot, {"jpeg_quality": 70}, lambda: ()),
        "board slanted 30° (ellipses, axis ratio 0.87)": (slanted, {"defocus_px_per_mm": 0.05}, lambda: ()),
        "defocus blur σ 7 px": (dot, {"blur_px": 7.0}, lambda: ()),
        "board overexposed to full scale, gradient 10 %": (dot, {"background": 1.15, "gradient": 0.10}, lambda: ()),
        "printed texture 1 %": (dot, {"texture": 0.01}, lambda: ()),
        "printed texture 3 %": (dot, {"texture": 0.03}, lambda: ()),
        "no dot: square 220 px": (none, {}, lambda: (Mark("polygon", (cx, cy), 110 * np.sqrt(2), sides=4),)),
        "no dot: square turned 30°, off-centre": (
            none, {}, lambda: (Mark("polygon", (cx + 90, cy - 60), 110 * np.sqrt(2), sides=4, angle_deg=30),)),
        "no dot: plus sign": (none, {}, lambda: (Mark("plus", (cx, cy), 130.0),)),
        "no dot: hexagon": (none, {}, lambda: (Mark("polygon", (cx, cy), 125.0, sides=6),)),
        "no dot: hollow ring": (none, {}, lambda: (Mark("disc", (cx, cy), 125.0), Mark("bite", (cx, cy), 85.0))),
    }
    out = {}
    for name, ((expect, make_dots), changes, make_marks) in cases.items():
        errs, radii, verdicts, wrong, other = [], [], [], 0, []
        for _ in range(frames):
            dots, normal = make_dots()
            img, truth = render(cam, dots, normal, look(rng)._replace(**changes), rng, make_marks())
            if expect == "dot":
                other.append(fit_ellipse_error(img, truth))
            det = detect_nearest(img, RADIUS_RANGE_PX)
            verdicts.append(det.verdict)
            if not det.ok:
                continue
            if expect == "no dot":
                wrong += 1
                continue
            t = min(truth, key=lambda d: np.hypot(d.centre_px[0] - det.dot.u_px, d.centre_px[1] - det.dot.v_px))
            e = float(np.hypot(det.dot.u_px - t.image_centre_px[0], det.dot.v_px - t.image_centre_px[1]))
            errs.append(e)
            radii.append(abs(det.dot.radius_px - t.image_radius_px))
            wrong += e > WRONG_PX
        out[name] = _tally(frames, verdicts, wrong, errs, radii)
        found = [e for e in other if e is not None]
        if found:
            out[name]["fit_ellipse_centre_err_px_mean"] = round(float(np.mean(found)), 4)
    clean, _ = render(cam, board((0.0, 0.0), Z_REF_MM), NORMAL, Look(), rng)
    special = {
        "no dot: blank frame, all 0": np.zeros_like(clean),
        "no dot: blank frame, all 255": np.full_like(clean, 255),
        "no dot: NaN frame": np.full(clean.shape, np.nan, dtype=np.float32),
        "colour frame (H, W, 3)": np.repeat(clean[..., None], 3, axis=2),
    }
    for name, img in special.items():
        det = detect_nearest(img, RADIUS_RANGE_PX)
        wrong = int(det.ok) if name.startswith("no dot") else int(not det.ok)
        out[name] = {"frames": 1, "verdict": det.verdict, "detail": det.detail, "wrong": wrong}
    return out


PHOTO_CAM = CameraModel(width_px=1600, height_px=1200, focus_distance_mm=300.0)
"""A camera further from a finer grid, as in photographs of circle-grid targets (dots r ≈ 28 px)."""


def photographs(rng, frames: int = 6, pitch_over_radius: float = 4.0) -> dict:
    """Photograph-like frames of a circle grid and crops around each dot as a hand label puts it.

    Each frame: the grid slanted 0–30° in a random direction, lens distortion, an sRGB-like
    response the detector is not told of (γ 2.2), blur σ 0.7–2 px, noise, texture, uneven light
    and JPEG 75–95. Each dot wholly inside the frame is cropped one pitch either side of a label
    0.4 px (σ) off its image centre; the crop goes to `detect_nearest` and to Otsu + fitEllipse.
    Errors are from the true image centre. A dot is wrong when it is more than WRONG_PX off."""
    radius_mm = 1.5
    pitch_mm = pitch_over_radius * radius_mm
    measured, refusals, errs, other = 0, {}, [], []
    crops = 0
    for _ in range(frames):
        cam = PHOTO_CAM._replace(k1=float(rng.uniform(-0.15, 0.1)))
        slant, towards = np.radians(rng.uniform(0, 30)), rng.uniform(0, 2 * np.pi)
        n = np.array([np.sin(slant) * np.cos(towards), np.sin(slant) * np.sin(towards), -np.cos(slant)])
        e1 = np.cross(n, [0.0, 1.0, 0.0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(n, e1)
        c0 = np.array([rng.uniform(-5, 5), rng.uniform(-5, 5), 300.0 + rng.uniform(-10, 10)])
        span = int(round(24 / pitch_over_radius))
        dots = [Dot(c, r, c0 + (c * e1 + r * e2) * pitch_mm, radius_mm)
                for c in range(-span - 2, span + 3) for r in range(-span, span + 1)]
        photo = Look(blur_px=float(rng.uniform(0.7, 2.0)), defocus_px_per_mm=0.02, noise=float(rng.uniform(0.005, 0.02)),
                     gradient=float(rng.uniform(0.0, 0.2)), gradient_deg=float(rng.uniform(0, 360)),
                     falloff=float(rng.uniform(0.0, 0.3)), gamma=2.2, texture=float(rng.uniform(0.0, 0.015)),
                     jpeg_quality=int(rng.uniform(75, 96)))
        img, truth = render(cam, dots, -n, photo, rng)
        for t in truth:
            half = int(pitch_mm * cam.f_px / t.distance_mm)
            label = np.array(t.image_centre_px) + rng.normal(0.0, 0.4, 2)
            u0, v0 = (np.round(label) - half).astype(int)
            if u0 < 0 or v0 < 0 or u0 + 2 * half + 1 > img.shape[1] or v0 + 2 * half + 1 > img.shape[0]:
                continue
            crop = np.ascontiguousarray(img[v0:v0 + 2 * half + 1, u0:u0 + 2 * half + 1])
            crops += 1
            centre = (t.image_centre_px[0] - u0, t.image_centre_px[1] - v0)
            det = detect_nearest(crop, (0.5 * t.radius_px, 2.0 * t.radius_px))
            other.append(fit_ellipse_crop_error(crop, centre))
            if not det.ok:
                refusals[det.verdict] = refusals.get(det.verdict, 0) + 1
                continue
            measured += 1
            errs.append(float(np.hypot(det.dot.u_px - centre[0], det.dot.v_px - centre[1])))
    e, f = np.array(errs), np.array([x for x in other if x is not None])
    return {"dots": crops, "measured": measured, "measured_share": round(measured / crops, 4), "refusals": refusals,
            "wrong": int((e > WRONG_PX).sum()), "centre_err_px_median": round(float(np.median(e)), 4),
            "centre_err_px_p95": round(float(np.percentile(e, 95)), 4), "centre_err_px_max": round(float(e.max()), 4),
            "fit_ellipse_centre_err_px_median": round(float(np.median(f)), 4),
            "fit_ellipse_centre_err_px_p95": round(float(np.percentile(f, 95)), 4),
            "fit_ellipse_found": len(f)}


def near_the_border(cam: CameraModel, rng, dots: int = 40) -> dict:
    """Whole dots with their rim 8–30 px inside a random side of the frame (blur σ 1–2.5 px at
    focus, the camera 97–103 mm up): how many are measured, and how well."""
    cx, cy = (cam.width_px - 1) / 2, (cam.height_px - 1) / 2
    errs, refused = [], {}
    for _ in range(dots):
        z = float(rng.uniform(97.0, 103.0))
        r_px, gap = DOT_RADIUS_MM * cam.f_px / z, float(rng.uniform(8.0, 30.0))
        along = float(rng.uniform(-0.3, 0.3))
        u, v = [(r_px + gap, cy * (1 + along)), (cam.width_px - 1 - r_px - gap, cy * (1 + along)),
                (cx * (1 + along), r_px + gap), (cx * (1 + along), cam.height_px - 1 - r_px - gap)][rng.integers(4)]
        centre = np.array([(u - cx) * z / cam.f_px, (v - cy) * z / cam.f_px, z])
        img, truth = render(cam, [Dot(0, 0, centre, DOT_RADIUS_MM)], NORMAL,
                            Look(blur_px=float(rng.uniform(1.0, 2.5)), noise=float(rng.uniform(0.01, 0.03))), rng)
        det = detect_nearest(img, RADIUS_RANGE_PX)
        if det.ok:
            errs.append(float(np.hypot(det.dot.u_px - truth[0].centre_px[0], det.dot.v_px - truth[0].centre_px[1])))
        else:
            refused[det.verdict] = refused.get(det.verdict, 0) + 1
    return {"dots": dots, "measured": len(errs), "refused": refused,
            "centre_err_px_mean": round(float(np.mean(errs)), 4) if errs else None,
            "centre_err_px_max": round(float(np.max(errs)), 4) if errs else None}


def _tally(frames: int, verdicts: list[str], wrong: int, errs: list[float], radii: list[float]) -> dict:
    row = {"frames": frames, "measured": verdicts.count("ok"), "refused": frames - verdicts.count("ok"),
           "wrong": wrong, "refusals": sorted({v for v in verdicts if v != "ok"})}
    if errs:
        row |= {"centre_err_px_mean": round(float(np.mean(errs)), 4), "centre_err_px_max": round(float(max(errs)), 4),
                "radius_err_px_mean": round(float(np.mean(radii)), 4)}
    return row


def quality_frames(cam: CameraModel, rng) -> dict:
    """Frames that must not give a position, and how many did."""
    cases = {
        "no dot": lambda: [],
        "half dot at the border": lambda: [Dot(0, 0, np.array([cam.width_px / 2 * 0.0161 + rng.uniform(-0.5, 0.5),
                                                                rng.uniform(-5, 5), Z_REF_MM]), DOT_RADIUS_MM)],
        "two dots near the centre": lambda: [Dot(0, 0, np.array([-7.5 + rng.uniform(-0.2, 0.2), 0.0, Z_REF_MM]),
                                                 DOT_RADIUS_MM),
                                             Dot(1, 0, np.array([7.5 + rng.uniform(-0.2, 0.2), 0.0, Z_REF_MM]),
                                                 DOT_RADIUS_MM)],
    }
    out = {}
    for name, make in cases.items():
        verdicts = []
        for _ in range(5):
            img, _ = render(cam, make(), NORMAL, look(rng), rng)
            verdicts.append(detect_nearest(img, RADIUS_RANGE_PX).verdict)
        out[name] = {"frames": len(verdicts), "positions_returned": verdicts.count("ok"),
                     "verdicts": sorted(set(verdicts))}
    return out


if __name__ == "__main__":
    sys.exit(main())
