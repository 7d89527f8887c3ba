"""Rendering and detection: sub-pixel accuracy on synthetic frames, and verdicts instead of numbers."""

import cv2
import numpy as np
import pytest

from mgtui.core.camera import CameraModel
from mgtui.core.optics import distance_from_radius, distance_thin_lens, px_per_mm_from_grid
from mgtui.vision import detect as D
from mgtui.vision.render import Dot, Look, render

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
