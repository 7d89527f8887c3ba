import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from mgtui.core.frames import apply, invert_rz, rz_transform, two_point_frame

coord = st.floats(-500, 500, allow_nan=False)
angle = st.floats(-360, 360, allow_nan=False)


@given(angle, coord, coord, coord)
def test_closed_form_inverse_matches_numeric(theta, x, y, z):
    T = rz_transform(theta, (x, y, z))
    assert np.allclose(invert_rz(T), np.linalg.inv(T), atol=1e-9)
    assert np.allclose(invert_rz(T) @ T, np.eye(4), atol=1e-9)


@given(angle, coord, coord, coord, coord, coord, coord)
def test_points_round_trip(theta, x, y, z, px, py, pz):
    T = rz_transform(theta, (x, y, z))
    p = np.array([px, py, pz])
    assert np.allclose(apply(invert_rz(T), apply(T, p)), p, atol=1e-8)


def test_thesis_inverse_translation_formula():
    # eq. 4.29: t0f = (−fx cosθ − fy sinθ, fx sinθ − fy cosθ, −fz)
    theta, f = 30.0, (10.0, -4.0, 2.5)
    c, s = math.cos(math.radians(theta)), math.sin(math.radians(theta))
    expected = [-f[0] * c - f[1] * s, f[0] * s - f[1] * c, -f[2]]
    assert np.allclose(invert_rz(rz_transform(theta, f))[:3, 3], expected)


@given(coord, coord, coord, st.floats(20, 400), angle, st.floats(-50, 50))
def test_two_point_frame_is_built_like_dobotstudio(ox, oy, oz, dist, heading, dz):
    o = np.array([ox, oy, oz])
    xp = o + [dist * math.cos(math.radians(heading)), dist * math.sin(math.radians(heading)), dz]
    f = two_point_frame(o, xp)
    assert np.allclose(f.from_base(o), 0, atol=1e-8)                    # origin at the first point
    local = f.from_base(xp)
    assert abs(local[1]) < 1e-8 and local[0] > 0                       # x toward the second
    assert math.isclose(local[2], dz, abs_tol=1e-8)                     # z parallel to base z
    assert np.allclose(f.T_base_frame[:3, 2], [0, 0, 1])


def test_two_point_frame_refuses_coincident_points():
    import pytest

    with pytest.raises(ValueError, match="apart"):
        two_point_frame((0, 0, 0), (1, 1, 5))
