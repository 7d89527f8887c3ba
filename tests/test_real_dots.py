"""The detector on real photographs (data/real-dots): the suite's quick share of bench/real_dots.py."""

import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
import real_dots as R  # noqa: E402

from mgtui.vision.detect import detect_nearest  # noqa: E402


@pytest.mark.parametrize("name", ["circle_regular_large", "ellipse_cardboard"])
def test_every_near_round_real_dot_is_measured_near_its_label(name):
    outcomes = [o for o in R.run_set(name) if o.label.must_measure]
    assert len(outcomes) >= 17
    refused = [(o.label.image.name, round(o.label.u_px), o.verdict, o.detail) for o in outcomes if o.err_px is None]
    assert not refused and not any(o.wrong for o in outcomes)
    mine = np.median([o.err_px for o in outcomes])
    baseline = np.median([o.baseline_err_px for o in outcomes])
    assert mine < baseline + 0.05, (mine, baseline)            # the labels are hand work, good to 0.3–1 px


def _crop_at(name: str, image: str, u_px: float, v_px: float) -> tuple[R.Crop, R.Label]:
    label = min((lab for lab in R.labels(R.DATA / name) if lab.image.name == image),
                key=lambda lab: abs(lab.u_px - u_px) + abs(lab.v_px - v_px))
    grey = cv2.imread(str(label.image), cv2.IMREAD_GRAYSCALE)
    return R.crop(grey, label, np.random.default_rng(0)), label


def test_a_dot_half_in_a_shadow_is_measured_against_the_light_of_each_sector():
    """A fisheye dot half in a shadow (30 % darker): refused until each rim sector was measured
    against its own light; measured against the fitted light alone, it came out 1.8 px off."""
    crop, label = _crop_at("circle_regular_fisheye", "image01.jpg", 168, 197)
    det = detect_nearest(crop.grey, (0.6 * label.radius_px, 1.6 * label.radius_px))
    assert det.ok and "in shade or glare" in det.detail, det
    assert np.hypot(det.dot.u_px - crop.u_px, det.dot.v_px - crop.v_px) < 1.0      # OpenCV: 0.37 px


def test_a_small_dot_whose_rim_a_shadow_bends_is_refused_naming_the_shadow():
    crop, label = _crop_at("circle_regular_fisheye", "image00.jpg", 164, 157)
    det = detect_nearest(crop.grey, (0.6 * label.radius_px, 1.6 * label.radius_px))
    assert not det.ok and "light around the dot" in det.detail, det


def test_a_clipboard_edge_in_the_crop_is_not_taken_for_a_blob_over_the_dot():
    """The clipboard's L-shaped edge: a circle of its area at its centroid lay over the dot."""
    crop, label = _crop_at("circle_regular_large", "image01.jpg", 828, 1197)
    det = detect_nearest(crop.grey, (0.6 * label.radius_px, 1.6 * label.radius_px))
    assert det.ok and np.hypot(det.dot.u_px - crop.u_px, det.dot.v_px - crop.v_px) < 2.0, det


def test_the_centres_fit_the_boards_grid_as_well_as_opencvs_and_better_than_the_labels():
    """No labels needed: the 12 dots of one photograph lie on a flat 4 × 3 grid, so their centres
    must fit one projection of it. The detector's fit no worse than OpenCV's (0.869 against 0.867 px;
    0.881 before each stretch of rim the fitted light missed was measured against its own light),
    the hand labels' far worse (1.28 px)."""
    labels = [lab for lab in R.labels(R.DATA / R.GRID_SET) if lab.image.name == "image01.jpg"]
    grey = cv2.imread(str(labels[0].image), cv2.IMREAD_GRAYSCALE)
    rng = np.random.default_rng(0)
    outcomes = [R.measure(lab, grey, rng) for lab in labels]
    assert all(o.centre_px is not None for o in outcomes), [o.detail for o in outcomes if o.centre_px is None]
    nodes = R.grid_nodes(np.array([(lab.u_px, lab.v_px) for lab in labels]))
    assert len({tuple(n) for n in nodes}) == 12
    mine, opencv, hand = (R.grid_fit_rms(np.array(c), nodes, grey.shape) for c in (
        [o.centre_px for o in outcomes], [o.baseline_px for o in outcomes], [(lab.u_px, lab.v_px) for lab in labels]))
    assert mine <= 1.01 * opencv and mine < 0.8 * hand, (mine, opencv, hand)
