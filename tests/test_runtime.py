import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mgtui.runtime import OutsideMappedArea, load_profile


def test_runtime_imports_numpy_only():
    code = ("import sys, mgtui.runtime as r; "
            "print(','.join(m for m in ('torch', 'textual', 'cv2', 'serial', 'tomli_w') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


def test_correct_and_correct_many_agree(full_profile):
    _, path, profile, _ = full_profile
    p = load_profile(path)
    g = p.model
    rng = np.random.default_rng(1)
    wx, wy = g.extent_mm
    pts = g.frame.to_base(np.stack([rng.uniform(0, wx, 500), rng.uniform(0, wy, 500), rng.uniform(-3, 3, 500)], 1))
    many = p.correct_many(pts)
    one = np.array([p.correct(*q) for q in pts])
    assert np.allclose(many, one, atol=1e-12)
    assert np.all(np.abs(many - pts).max(axis=1) > 0.01)       # it really corrects


def test_points_outside_the_map_raise_a_value_error(full_profile):
    _, _, p, _ = full_profile
    corner = p.model.frame.to_base(np.array([-2.0, 0.0, 0.0]))
    with pytest.raises(OutsideMappedArea):
        p.correct(*corner)
    with pytest.raises(ValueError):
        p.correct_many([corner])
    assert np.all(np.isfinite(p.correct(*corner, extrapolate=True)))


@settings(max_examples=30, deadline=None)
@given(st.floats(20, 340), st.floats(10, 130))
def test_landing_inverts_correct(full_profile, u, v):
    _, _, p, _ = full_profile
    target = p.model.frame.to_base(np.array([u, v, 0.0]))
    back = p.landing(p.correct_many([target]))
    assert np.allclose(back[0], target, atol=1e-5)


def test_frames_keep_their_taught_origin(full_profile):
    _, _, p, _ = full_profile
    g = p.model.frame
    origin = np.array(p.correct(*g.to_base(np.array([20.0, 10.0, 0.0]))))
    x_point = np.array(p.correct(*g.to_base(np.array([200.0, 12.0, 0.0]))))
    for frame in (p.frame(origin, x_point), p.translated_frame(origin)):
        assert np.allclose(frame.correct(0.0, 0.0, 0.0), origin, atol=1e-5)
        assert np.allclose(frame.correct_many([[0, 0, 0], [15, 15, 0]])[0], origin, atol=1e-5)
    # the iterative frame turns back to where the board lies in the map's terms
    f = p.frame(origin, x_point)
    assert np.allclose(f.frame.origin_mm, g.to_base(np.array([20.0, 10.0, 0.0])), atol=1e-4)
    assert f.correct(100.0, 5.0, 0.0) == pytest.approx(tuple(f.correct_many([[100.0, 5.0, 0.0]])[0]))
