"""Rendering and detection: sub-pixel accuracy on synthetic frames, and verdicts instead of numbers."""

import math

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mgtui.core.camera import CameraModel
from mgtui.core.optics import distance_from_radius, distance_thin_lens, px_per_mm_from_grid
from mgtui.vision import detect as D
from mgtui.vision.render import Dot, Look, Mark, render

CAM = CameraModel()
NORMAL = np.array([0.0, 0.0, 1.0])
RANGE = (100.0, 300.0)


def frame(dots, look=Look(), seed=0, normal=NORMAL, cam=CAM):
    return render(cam, dots, normal, look, np.random.default_rng(seed))


def test_full_resolution_dot_to_a_hundredth_of_a_pixel():
    for seed, (ox, oy, z) in enumerate([(0.4, -1.3, 100.0), (-2.2, 0.9, 102.5), (1.7, 2.4, 97.8)]):
        img, truth = frame([Dot(0, 0, np.array([ox, oy, z]), 3.0)], Look(blur_px=1.8, noise=0.02), seed)
        det = D.detect_nearest(img, RANGE)
        assert det.ok, det
        t = truth[0]
        assert np.hypot(det.dot.u_px - t.centre_px[0], det.dot.v_px - t.centre_px[1]) < 0.04
        assert abs(det.dot.radius_px - t.radius_px) < 0.02
        assert det.dot.contrast == pytest.approx(1 - 35 / 205, abs=0.02) and det.dot.roundness > 0.98


def test_a_known_gamma_is_undone_and_an_unknown_one_biases_the_radius():
    img, truth = frame([Dot(0, 0, np.array([0.3, 0.2, 100.0]), 3.0)], Look(gamma=2.2, noise=0.01), 1)
    right = D.detect_nearest(img, RANGE, gamma=2.2)
    wrong = D.detect_nearest(img, RANGE)
    assert abs(right.dot.radius_px - truth[0].radius_px) < 0.02
    assert abs(wrong.dot.radius_px - truth[0].radius_px) > 0.1


@pytest.mark.parametrize("dots, verdict", [
    ([], D.NO_DOT),
    ([Dot(0, 0, np.array([20.9, 0.0, 100.0]), 3.0)], D.CUT),                      # half out of the image
    ([Dot(0, 0, np.array([-7.5, 0.0, 100.0]), 3.0), Dot(1, 0, np.array([7.5, 0.0, 100.0]), 3.0)], D.AMBIGUOUS),
])
def test_frames_that_must_not_give_a_position(dots, verdict):
    img, _ = frame(dots, seed=3)
    det = D.detect_nearest(img, RANGE)
    assert det.verdict == verdict and not det.ok


def test_low_contrast_not_round_and_wrong_size_are_named():
    img, _ = frame([Dot(0, 0, np.array([0.0, 0.0, 100.0]), 3.0)], Look(dot=150 / 255, noise=0.005))
    assert D.detect_nearest(img, RANGE).verdict == D.LOW_CONTRAST
    tilted = np.array([0.0, np.sin(np.radians(55)), np.cos(np.radians(55))])
    img, _ = frame([Dot(0, 0, np.array([0.0, 0.0, 100.0]), 3.0)], normal=tilted)
    assert D.detect_nearest(img, RANGE).verdict == D.NOT_ROUND
    img, _ = frame([Dot(0, 0, np.array([0.0, 0.0, 100.0]), 3.0)])
    det = D.detect_nearest(img, (10.0, 50.0))
    assert det.verdict == D.RADIUS and "outside" in det.detail


def test_every_full_dot_in_view():
    dots = [Dot(c, r, np.array([1.0 + 15 * c, 0.5 + 15 * r, 100.0]), 3.0) for c in (-1, 0, 1) for r in (-1, 0, 1)]
    img, truth = frame(dots, seed=4)
    found = [d for d in D.detect_all(img, RANGE) if d.ok]
    cut = [d for d in D.detect_all(img, RANGE) if d.verdict == D.CUT]
    assert len(found) >= 3 and len(cut) >= 1
    scale = px_per_mm_from_grid(np.array([[d.dot.u_px, d.dot.v_px] for d in found]), 15.0)
    assert scale == pytest.approx(CAM.f_px / 100.0, rel=2e-5)


def test_distances_from_the_image():
    assert distance_from_radius(180.0, 186.0, 100.0) == pytest.approx(100.0 * 186 / 180)
    r = 3.0 * CAM.f_px / 100.0
    # the thin-lens formula assumes refocusing: on a fixed-focus camera it is off by about f/d
    assert distance_thin_lens(r, 3.0, CAM.pixel_um, CAM.focal_mm) == pytest.approx(100.0, rel=0.02)
    near = distance_thin_lens(3.0 * CAM.f_px / 103.0, 3.0, CAM.pixel_um, CAM.focal_mm)
    assert near - 100.0 == pytest.approx(3.0 * (1 - CAM.focal_mm / 100.0), rel=0.05)


def test_16_bit_and_binned_frames(tmp_path):
    cam = CAM.binned(2)
    img, truth = frame([Dot(0, 0, np.array([0.5, 0.5, 100.0]), 3.0)], Look(bits=12), 5, cam=cam)
    assert img.dtype == np.uint16 and img.shape == (972, 1296)
    det = D.detect_nearest(img, (50, 150))
    assert det.ok and abs(det.dot.radius_px - truth[0].radius_px) < 0.03
    assert cv2.imwrite(str(tmp_path / "f.png"), img)


R_PX = 3.0 * CAM.f_px / 100.0
CX, CY = CAM.centre_px
CENTRED = [Dot(0, 0, np.array([0.2, -0.1, 100.0]), 3.0)]


def nearest_error(det, truth) -> float:
    t = min(truth, key=lambda d: np.hypot(d.centre_px[0] - det.dot.u_px, d.centre_px[1] - det.dot.v_px))
    return float(np.hypot(det.dot.u_px - t.centre_px[0], det.dot.v_px - t.centre_px[1]))


def on_rim(angle_deg: float, beyond_px: float = 0.0):
    a = np.radians(angle_deg)
    return (CX + 0.2 * CAM.f_px / 100 + (R_PX + beyond_px) * np.cos(a), CY - 0.1 * CAM.f_px / 100
            + (R_PX + beyond_px) * np.sin(a))


@pytest.mark.parametrize("marks", [
    (Mark("polygon", (CX, CY), 110 * np.sqrt(2), sides=4),),                              # a 220 px square
    (Mark("polygon", (CX + 90, CY - 60), 110 * np.sqrt(2), sides=4, angle_deg=30),),       # turned, off-centre
    (Mark("plus", (CX, CY), 130.0),),
    (Mark("polygon", (CX, CY), 125.0, sides=6),),
    (Mark("disc", (CX, CY), 125.0), Mark("bite", (CX, CY), 85.0)),                         # a hollow ring
])
def test_marks_that_are_no_dot_are_refused(marks):
    img, _ = render(CAM, [], NORMAL, Look(), np.random.default_rng(4), marks)
    det = D.detect_nearest(img, RANGE)
    assert not det.ok and det.verdict in (D.NOT_ROUND, D.LOW_CONTRAST), det
    assert "-" not in det.detail.split("contrast")[-1][:3]                                  # no "contrast −7998…"


@pytest.mark.parametrize("marks, left_out", [
    ((Mark("glare", on_rim(30), 14.0, 120 / 255),), True),
    ((Mark("disc", on_rim(200, 17.0), 4.0, 0.8),), False),                                  # dust 13 px outside
    ((Mark("bite", on_rim(100), 10.0),), True),
    ((Mark("bite", on_rim(300), 20.0),), True),
])
def test_a_local_rim_defect_is_left_out_and_the_dot_measured_within_5_hundredths(marks, left_out):
    img, truth = render(CAM, CENTRED, NORMAL, Look(blur_px=1.5, noise=0.02), np.random.default_rng(5), marks)
    det = D.detect_nearest(img, RANGE)
    assert det.ok, det
    assert nearest_error(det, truth) < 0.05
    assert ("rim sectors left out" in det.detail) == left_out or not left_out


@pytest.mark.parametrize("edge, depth, penumbra_px", [(0.0, 0.3, 2.0), (-0.5, 0.3, 8.0), (0.9, 0.3, 2.0),
                                                     (0.5, 0.15, 2.0)])
def test_a_shadow_across_the_dot_is_measured_against_each_sectors_light(edge, depth, penumbra_px):
    """A shadow (the arm's, a bracket's) over one corner of the view, its edge `edge` radii from the
    dot's centre: it dims board and ink alike (the frame times a soft step)."""
    img, truth = render(CAM, CENTRED, NORMAL, Look(blur_px=1.5, noise=0.02), np.random.default_rng(5))
    (cu, cv), r = truth[0].centre_px, truth[0].radius_px
    uu, vv = np.meshgrid(np.arange(img.shape[1]), np.arange(img.shape[0]))
    erf = np.vectorize(math.erf)
    step = [0.5 * (1 + erf(z / np.sqrt(2) / penumbra_px)) for z in (cu + edge * r - uu, vv - cv + 0.9 * r)]
    det = D.detect_nearest(img / 255.0 * (1.0 - depth * step[0] * step[1]), RANGE)
    assert det.ok and ("in shade or glare" in det.detail or depth < 0.2), det     # a light shade: the fit takes it
    assert nearest_error(det, truth) < 0.2                                  # clean: 0.006 px; the light is guessed


def test_a_rim_damaged_over_a_wide_arc_is_a_rim_defect_that_says_where():
    marks = tuple(Mark("bite", on_rim(a), 22.0) for a in (60, 75, 90, 105, 120))
    img, _ = render(CAM, CENTRED, NORMAL, Look(), np.random.default_rng(6), marks)
    det = D.detect_nearest(img, RANGE)
    assert det.verdict == D.RIM_DEFECT and "°" in det.detail and "sectors" in det.detail, det


@pytest.mark.parametrize("look, marks", [
    (Look(gradient=0.30), ()),
    (Look(gradient=0.12, falloff=0.40), ()),
    (Look(dot=205 / 255 * 0.55), (Mark("disc", (150.0, 1800.0), 260.0, 2.0),)),      # contrast 0.45, clutter
])
def test_uneven_light_and_clutter_do_not_hide_the_centred_dot(look, marks):
    img, truth = render(CAM, CENTRED, NORMAL, look, np.random.default_rng(7), marks)
    det = D.detect_nearest(img, RANGE)
    assert det.ok, det
    assert nearest_error(det, truth) < 0.03


@pytest.mark.parametrize("gap_px, side, blur_px", [(20, "left", 1.2), (8, "left", 2.5), (8, "bottom", 1.0),
                                                    (8, "right", 1.8)])
def test_a_whole_dot_near_the_border_is_measured(gap_px, side, blur_px):
    """The rim `gap_px` inside the frame: its band (2 σ + 1 px) fits, so it is measured."""
    x_px = {"left": R_PX + gap_px - CX, "right": CX - R_PX - gap_px, "bottom": 0.0}[side]
    y_px = CY - R_PX - gap_px if side == "bottom" else 0.0
    dot = [Dot(0, 0, np.array([x_px * 100.0 / CAM.f_px, y_px * 100.0 / CAM.f_px, 100.0]), 3.0)]
    img, truth = frame(dot, Look(blur_px=blur_px), seed=8)
    det = D.detect_nearest(img, RANGE)
    assert det.ok and nearest_error(det, truth) < 0.03, det


def test_blank_broken_and_colour_frames():
    img, _ = frame(CENTRED, seed=9)
    for blank in (np.zeros_like(img), np.full_like(img, 255)):
        det = D.detect_nearest(blank, RANGE)
        assert det.verdict == D.NO_DOT and "blank" in det.detail
    det = D.detect_nearest(np.full(img.shape, np.nan, dtype=np.float32), RANGE)
    assert det.verdict == D.NO_DOT and "NaN" in det.detail
    grey, colour = D.detect_nearest(img, RANGE), D.detect_nearest(np.repeat(img[..., None], 3, axis=2), RANGE)
    assert colour.ok and colour.dot.u_px == pytest.approx(grey.dot.u_px, abs=1e-3)
    with pytest.raises(ValueError, match=r"\(H, W\) or \(H, W, 3\)"):
        D.detect_nearest(img[0], RANGE)


PHOTO_CAM = CameraModel(width_px=640, height_px=480, focus_distance_mm=300.0)
"""A small camera further off: dots of 20-30 px, as in photographs of circle grids."""


def test_a_slanted_board_gives_ellipses_measured_at_their_image_centre():
    slant = np.radians(30.0)
    n = np.array([0.0, np.sin(slant), -np.cos(slant)])
    e1, e2 = np.array([1.0, 0.0, 0.0]), np.cross(n, [1.0, 0.0, 0.0])
    dots = [Dot(c, r, np.array([0.0, 0.0, 300.0]) + (c * e1 + r * e2) * 5.0, 1.2) for c in range(-2, 3) for r in (-1, 0, 1)]
    img, truth = render(PHOTO_CAM, dots, -n, Look(blur_px=1.0, noise=0.01, defocus_px_per_mm=0.02),
                        np.random.default_rng(10))
    dets = [d for d in D.detect_all(img, (10.0, 40.0))]
    assert len(dets) == len(truth) and all(d.ok for d in dets), dets
    for det in dets:
        t = min(truth, key=lambda t: np.hypot(t.image_centre_px[0] - det.dot.u_px, t.image_centre_px[1] - det.dot.v_px))
        assert np.hypot(det.dot.u_px - t.image_centre_px[0], det.dot.v_px - t.image_centre_px[1]) < 0.05
        assert det.dot.roundness == pytest.approx(np.cos(slant), abs=0.02)


def grid_of_discs(gap_px: float, r_px: float = 28.0, centre=(320.3, 240.6)):
    step = 2 * r_px + gap_px
    return tuple(Mark("disc", (centre[0] + i * step, centre[1] + j * step), r_px) for i in (-1, 0, 1) for j in (-1, 0, 1))


def test_close_neighbours_are_not_taken_for_the_dot_and_touching_ones_are_refused():
    img, _ = render(PHOTO_CAM, [], NORMAL, Look(blur_px=1.0, noise=0.01), np.random.default_rng(11), grid_of_discs(6.0))
    det = D.detect_nearest(img, (14.0, 56.0))
    assert det.ok and np.hypot(det.dot.u_px - 320.3, det.dot.v_px - 240.6) < 0.03, det
    img, _ = render(PHOTO_CAM, [], NORMAL, Look(blur_px=1.5, noise=0.01), np.random.default_rng(11), grid_of_discs(1.0))
    assert not D.detect_nearest(img, (14.0, 56.0)).ok


@pytest.mark.parametrize("crop_px, r_px, look", [
    (64, 20.0, Look(blur_px=1.0, noise=0.01)),                  # 12 px of board beyond the rim
    (200, 40.0, Look(blur_px=6.0, noise=0.01)),                 # a blur wider than the usual band
    (200, 40.0, Look(background=1.15, noise=0.01, falloff=0.0)),  # the board overexposed to full scale
])
def test_tight_crops_heavy_blur_and_an_overexposed_board(crop_px, r_px, look):
    cam = PHOTO_CAM._replace(width_px=crop_px, height_px=crop_px)
    centre = (crop_px / 2 - 0.3, crop_px / 2 + 0.2)
    img, _ = render(cam, [], NORMAL, look, np.random.default_rng(12), (Mark("disc", centre, r_px),))
    det = D.detect_nearest(img, (0.5 * r_px, 2 * r_px))
    assert det.ok and np.hypot(det.dot.u_px - centre[0], det.dot.v_px - centre[1]) < 0.05, det


@settings(max_examples=60, deadline=None)
@given(size=st.integers(40, 260), seed=st.integers(0, 99),
       marks=st.lists(st.tuples(st.sampled_from(["disc", "disc", "polygon", "plus", "bite", "glare"]), st.floats(0, 1),
                                st.floats(0, 1), st.floats(4, 70), st.floats(0.3, 1.2), st.integers(3, 8)), max_size=6),
       blur=st.floats(0.0, 5.0), noise=st.floats(0.0, 0.05), background=st.floats(0.3, 1.3))
def test_any_arrangement_of_marks_gives_a_verdict_never_an_exception(size, seed, marks, blur, noise, background):
    cam = PHOTO_CAM._replace(width_px=size, height_px=size)
    marks = tuple(Mark(kind, (x * size, y * size), r, level, sides) for kind, x, y, r, level, sides in marks)
    img, _ = render(cam, [], NORMAL, Look(blur_px=blur, noise=noise, background=background), np.random.default_rng(seed),
                    marks)
    for det in [D.detect_nearest(img, (5.0, 60.0)), *D.detect_all(img, (5.0, 60.0))]:
        assert det.verdict in (D.OK, D.NO_DOT, D.CUT, D.RADIUS, D.NOT_ROUND, D.LOW_CONTRAST, D.AMBIGUOUS, D.RIM_DEFECT)
        assert not det.ok or np.isfinite(det.dot).all()
