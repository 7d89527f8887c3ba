import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from mgtui.core import kinematics as kin

j1 = st.floats(-160, 160)
j2 = st.floats(-25, 85)
j3 = st.floats(-25, 105)
j4 = st.floats(-170, 170)
tools = st.builds(kin.Tool, st.floats(-80, 80), st.floats(-80, 80), st.floats(-60, 60))


def test_home_pose_with_thesis_constants():
    x, y, z, r = kin.forward([0, 0, 0, 0])
    assert (x, y, z, r) == pytest.approx((109.5 + 175.0707, 0.0, -53.0 + 174.2076, 0.0))


def test_thesis_camera_tool_offset_matches_eq_4_39():
    q = np.array([30.0, 20.0, 10.0, -15.0])
    r = np.radians(q)
    reach = 174.2076 * np.sin(r[1]) + 175.0707 * np.cos(r[2]) + 109.5
    x = np.cos(r[0]) * reach + np.cos(r[0] + r[3]) * 59.45 - np.sin(r[0] + r[3]) * 4.905
    assert kin.forward(q, tool=kin.Tool(59.45, 4.905))[0] == pytest.approx(x)


@given(j1, j2, j3, j4, tools)
def test_inverse_of_forward_is_identity(a, b, c, d, tool):
    q = np.array([a, b, c, d])
    assume(kin.LIMITS.ok(q))
    back = kin.inverse(kin.forward(q, tool=tool), tool=tool)
    assert np.allclose(back, q, atol=1e-7)


def test_vectorised_forward_and_inverse():
    q = np.array([[0, 10, 20, 0], [45, 30, 40, 10], [-90, 60, 30, -20]], dtype=float)
    assert np.allclose(kin.inverse(kin.forward(q)), q, atol=1e-8)


def test_limits_name_the_broken_joint():
    assert kin.LIMITS.violations([0, 0, 0, 0]) == []
    assert kin.LIMITS.violations([170, 0, 0, 0]) == ["J1 = 170.00° outside -160…160°"]
    assert "J3−J2" in kin.LIMITS.violations([0, 10, 80, 0])[0]


def test_unreachable_pose_is_refused_with_reason():
    with pytest.raises(kin.Unreachable, match="out of the arm's reach"):
        kin.inverse([900.0, 0.0, 0.0, 0.0])
    with pytest.raises(kin.Unreachable, match="J3−J2"):
        kin.inverse(kin.forward([0, 0, 70, 0]))   # elbow beyond the parallelogram limit
    assert kin.inverse(kin.forward([0, 0, 70, 0]), limits=None)[2] == pytest.approx(70)
