import math

import numpy as np
import pytest

from mgtui.core.stats import error_table, iso9283_pose


def test_error_table_uses_absolute_values_per_axis_and_the_norm():
    t = error_table([[3, -4, 0], [-3, 4, 12]])
    assert t.total.mean == pytest.approx((5 + 13) / 2)
    assert t.x.mean == 3 and t.y.max == 4 and t.z.mean == 6
    assert t.total.std == pytest.approx(4.0)       # population std, as the thesis tables
    assert "Average" in t.format() and t.n == 2


def test_iso9283_ap_and_rp_by_hand():
    cmd = [0, 0, 0]
    pts = np.array([[1, 0, 0], [3, 0, 0], [2, 1, 0], [2, -1, 0]], dtype=float)
    iso = iso9283_pose(cmd, pts)
    assert iso.ap_mm == pytest.approx(2.0)           # barycentre (2, 0, 0)
    assert iso.ap_xyz_mm == pytest.approx((2.0, 0.0, 0.0))
    assert iso.l_mean_mm == pytest.approx(1.0)       # every point 1 mm from the barycentre
    assert iso.rp_mm == pytest.approx(1.0)           # S_l = 0


def test_iso9283_uses_sample_std():
    pts = np.array([[0, 0, 0], [2, 0, 0], [0, 0, 0], [2, 0, 0], [1, 0, 3]], dtype=float)
    iso = iso9283_pose([0, 0, 0], pts)
    bary = pts.mean(0)
    l = np.linalg.norm(pts - bary, axis=1)
    assert iso.rp_mm == pytest.approx(l.mean() + 3 * l.std(ddof=1))
    with pytest.raises(ValueError):
        iso9283_pose([0, 0, 0], [[1, 1, 1]])
    assert math.isfinite(iso.ap_mm)
