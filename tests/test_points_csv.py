import re

import numpy as np
import pytest

from mgtui.core.dataset import GatheredPoints
from mgtui.correction.grid import infer_grid
from mgtui.correction.grid_fit import PlanarLayout
from mgtui.correction.outliers import refuse_outliers
from mgtui.errors import FileFormatError, MgtuiError
from mgtui.procedures.export import export_profile
from mgtui.storage.points_csv import read_points_csv, write_points_csv
from mgtui.storage.session import Session, gathered_points

HEADER = "desired_x,desired_y,desired_z,commanded_x,commanded_y,commanded_z"


def grid_csv(path, rows=3, cols=4, pitch=10.0, angle_deg=30.0, extra=""):
    a = np.radians(angle_deg)
    lines = [HEADER + extra]
    for j in range(rows):
        for i in range(cols):
            x = 250 + pitch * (i * np.cos(a) - j * np.sin(a))
            y = pitch * (i * np.sin(a) + j * np.cos(a))
            lines.append(f"{x},{y},-20,{x + 0.1 * i},{y - 0.05 * j},{-22 + 0.01 * i * j}")
    path.write_text("\n".join(lines) + "\n")
    return path


def test_round_trip_with_joints_and_planes(tmp_path):
    pts = GatheredPoints(np.arange(12.0).reshape(4, 3), np.arange(12.0).reshape(4, 3) + 0.5,
                         np.arange(16.0).reshape(4, 4), np.array([0, 0, 1, 1]))
    write_points_csv(tmp_path / "p.csv", pts)
    back = read_points_csv(tmp_path / "p.csv")
    assert np.array_equal(back.desired_mm, pts.desired_mm) and np.array_equal(back.commanded_mm, pts.commanded_mm)
    assert np.array_equal(back.joints_deg, pts.joints_deg) and np.array_equal(back.plane, pts.plane)
    assert list(back.source_lines) == [2, 3, 4, 5]


def test_session_export_and_csv_fit_give_the_same_profile(tmp_path, small_session):
    session, _ = small_session
    write_points_csv(tmp_path / "p.csv", gathered_points(session))
    a = export_profile(session.path, tmp_path / "a.toml")
    b = export_profile(tmp_path / "p.csv", tmp_path / "b.toml")
    probe = a.model.frame.to_base(np.array([[7.0, 3.0, 0.0], [40.0, 20.0, 1.0]]))
    assert np.allclose(a.correct_many(probe), b.correct_many(probe), atol=1e-9)


def test_a_rotated_grid_from_another_instrument_fits(tmp_path):
    prof = export_profile(grid_csv(tmp_path / "g.csv"), tmp_path / "g.toml")
    assert prof.model.shape == (3, 4)
    assert prof.model.pitch_mm == pytest.approx((10.0, 10.0))
    # a node is reproduced exactly
    assert prof.correct(250 + 10 * np.cos(np.radians(30)), 10 * np.sin(np.radians(30)), -20) == pytest.approx(
        (250 + 10 * np.cos(np.radians(30)) + 0.1, 10 * np.sin(np.radians(30)), -22.0))


def test_bad_rows_are_reported_with_line_numbers(tmp_path):
    p = tmp_path / "bad.csv"
    p.write_text(f"{HEADER}\n1,2,3,4,5,6\n1,2,x,4,5,6\n1,2,3\n1,2,3,4,5,inf\n")
    with pytest.raises(FileFormatError) as err:
        read_points_csv(p)
    msg = str(err.value)
    assert "line 3: desired_z: 'x' is not a number" in msg
    assert "line 4: 3 fields, expected 6" in msg and "line 5" in msg and str(p) in msg


@pytest.mark.parametrize("text, match", [
    ("", "empty"),
    ("desired_x,desired_y\n1,2\n", "missing column(s) desired_z"),
    (HEADER + ",speed\n", "unknown column(s) speed"),
    (HEADER + ",j1,j2\n", "all of j1, j2, j3, j4"),
    (HEADER + "\n", "no data rows"),
    (HEADER + ",plane\n1,2,3,4,5,6,a\n", "plane: 'a' is not a whole number"),
])
def test_bad_files_are_named(tmp_path, text, match):
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(FileFormatError, match=re.escape(match)):
        read_points_csv(p)


def test_irregular_or_incomplete_grids_are_refused_with_the_line(tmp_path):
    p = grid_csv(tmp_path / "g.csv")
    lines = p.read_text().splitlines()
    x, y, *rest = lines[5].split(",")
    lines[5] = ",".join([str(float(x) + 1.5), y, *rest])           # line 6 is 1.5 mm off its node
    p.write_text("\n".join(lines) + "\n")
    with pytest.raises(MgtuiError, match=r"line 6: desired point is 1\.[0-9]+ mm off the regular grid"):
        export_profile(p, tmp_path / "g.toml")
    p = grid_csv(tmp_path / "g.csv")
    lines = p.read_text().splitlines()
    del lines[7]
    p.write_text("\n".join(lines) + "\n")
    with pytest.raises(MgtuiError, match="incomplete: 1 of 12 nodes missing"):
        export_profile(p, tmp_path / "g.toml")


def test_several_planes_need_a_choice(tmp_path):
    p = tmp_path / "planes.csv"
    body = grid_csv(tmp_path / "g.csv").read_text().splitlines()[1:]
    p.write_text(HEADER + ",plane\n" + "\n".join(f"{r},0" for r in body) + "\n"
                 + "\n".join(f"{r.replace(',-20,', ',-10,')},1" for r in body) + "\n")
    with pytest.raises(MgtuiError, match="span 2 planes"):
        export_profile(p, tmp_path / "x.toml")
    prof = export_profile(p, tmp_path / "x.toml", plane=1)
    assert prof.model.frame.origin_mm[2] == pytest.approx(-10.0)


def test_a_large_grid_is_inferred_without_comparing_every_pair():
    cols, rows = 200, 100                                       # 20,000 points: n² took 9.4 GB and 32 s
    c, r = np.meshgrid(np.arange(cols), np.arange(rows))
    t = np.radians(20.0)
    x, y = 10.0 * c.ravel(), 10.0 * r.ravel()
    p = np.stack([100 + np.cos(t) * x - np.sin(t) * y, -50 + np.sin(t) * x + np.cos(t) * y,
                  np.full(x.size, -20.0)], 1)
    layout = infer_grid(p, axis_hint_deg=20.0)
    assert layout.shape == (rows, cols) and np.allclose(layout.pitch_mm, (10.0, 10.0))
    assert abs(layout.frame.angle_deg - 20.0) < 1e-9 and (layout.index[123] == (123, 0)).all()


def turned_grid(cols, rows, pitch_mm, angle_deg, scatter_mm, seed=0):
    """Desired points of a cols × rows grid, row by row, turned about z, scattered by `scatter_mm` (standard deviation along x and y)."""
    c, r = np.meshgrid(np.arange(cols), np.arange(rows))
    t = np.radians(angle_deg)
    x, y = pitch_mm[0] * c.ravel(), pitch_mm[1] * r.ravel()
    xy = np.stack([np.cos(t) * x - np.sin(t) * y, np.sin(t) * x + np.cos(t) * y], 1) + (150.0, -80.0)
    xy += np.random.default_rng(seed).normal(0, scatter_mm, xy.shape)
    return np.column_stack([xy, np.full(len(xy), -20.0)])


@pytest.mark.parametrize("cols, rows, angle_deg", [(1000, 50, 3.0), (2000, 20, -4.0)])
def test_a_long_noisy_grid_is_inferred_over_its_whole_length(cols, rows, angle_deg):
    p = turned_grid(cols, rows, (15.0, 15.0), angle_deg, 0.01)
    layout = infer_grid(p, axis_hint_deg=angle_deg)     # from neighbours alone: one node off by column ~700
    assert layout.shape == (rows, cols) and np.allclose(layout.pitch_mm, (15.0, 15.0), atol=1e-4)
    assert abs(layout.frame.angle_deg - angle_deg) < 1e-4
    k = np.arange(len(p))
    assert (layout.index == np.column_stack([k % cols, k // cols])).all()


@pytest.mark.parametrize("angle_deg", [0.0, 20.0])
def test_a_grid_with_a_different_pitch_along_each_axis_is_inferred(angle_deg):
    layout = infer_grid(turned_grid(4, 4, (50.0, 125.0), angle_deg, 0.01), axis_hint_deg=angle_deg)
    assert layout.shape == (4, 4) and np.allclose(layout.pitch_mm, (50.0, 125.0), atol=0.05)
    assert layout.index[5].tolist() == [1, 1] and abs(layout.frame.angle_deg - angle_deg) < 0.05


@pytest.mark.parametrize("cols, rows, pitch_mm, k", [(1000, 50, (15.0, 15.0), 31_234), (4, 4, (50.0, 125.0), 9)])
def test_one_point_moved_2_mm_is_refused_by_name(cols, rows, pitch_mm, k):
    p = turned_grid(cols, rows, pitch_mm, 3.0, 0.01)
    p[k, :2] += (1.2, -1.6)
    with pytest.raises(MgtuiError, match=rf"^point {k + 1}: desired point is (1\.9|2\.0)\d\d mm off the regular grid"):
        infer_grid(p, axis_hint_deg=3.0)


def test_one_point_or_a_duplicate_is_named_not_a_traceback(tmp_path):
    from mgtui.procedures.export import export_profile

    one = tmp_path / "one.csv"
    one.write_text("desired_x,desired_y,desired_z,commanded_x,commanded_y,commanded_z\n1,2,3,1,2,3\n")
    with pytest.raises(MgtuiError, match="1 point\\(s\\), a grid needs at least 2 × 2"):
        export_profile(one, tmp_path / "p.toml")
    dup = tmp_path / "dup.csv"
    dup.write_text("desired_x,desired_y,desired_z,commanded_x,commanded_y,commanded_z\n"
                   "0,0,0,0,0,0\n15,0,0,15,0,0\n0,15,0,0,15,0\n15,15,0,15,15,0\n15,0,0,15,0,0\n")
    with pytest.raises(MgtuiError, match="line 3 and line 6 have the same desired point"):
        export_profile(dup, tmp_path / "p.toml")


@pytest.mark.parametrize("dz, match", [
    (500.0, r"line 59: commanded z is \+49\d\.\d+ mm from desired z; no arm misses by over 50 mm"),
    (1.0, r"1 point\(s\) do not fit the smooth error around them .*line 59: correction \(.*\) mm, 0\.9\d\d mm from what its neighbours give"),
])
def test_a_point_far_from_its_neighbours_is_refused_naming_its_line(tmp_path, full_profile, dz, match):
    session_dir, profile_path, _, _ = full_profile
    with Session.read(session_dir) as session:
        pts = gathered_points(session)
    commanded = pts.commanded_mm.copy()
    commanded[57, 2] += dz                                          # CSV line 59: the 58th point
    write_points_csv(tmp_path / "p.csv", pts._replace(commanded_mm=commanded))
    good = profile_path.read_bytes()
    with pytest.raises(MgtuiError, match=match):
        export_profile(tmp_path / "p.csv", profile_path, replace=True)
    assert profile_path.read_bytes() == good                       # the profile there is untouched


def test_a_position_beyond_any_arm_is_refused_by_the_writer_and_the_reader(tmp_path, full_profile):
    session_dir, profile_path, _, _ = full_profile
    with Session.read(session_dir) as session:
        pts = gathered_points(session)
    commanded = pts.commanded_mm.copy()
    commanded[57, 2] = 1e308
    with pytest.raises(FileFormatError, match=r"p\.csv: rows: as written, it would not read back: line 59: "
                                              r"commanded_z: 1e\+308 is out of range"):
        write_points_csv(tmp_path / "p.csv", pts._replace(commanded_mm=commanded))
    assert list(tmp_path.iterdir()) == []
    write_points_csv(tmp_path / "p.csv", pts)
    lines = (tmp_path / "p.csv").read_text().splitlines()
    header = lines[0].split(",")
    row = lines[58].split(",")
    row[header.index("commanded_z")] = "-1e12"
    lines[58] = ",".join(row)
    (tmp_path / "p.csv").write_text("\n".join(lines) + "\n")
    with pytest.raises(FileFormatError, match=r"line 59: commanded_z: -1e12 is out of range: a position or angle"):
        export_profile(tmp_path / "p.csv", tmp_path / "q.toml")


def test_a_gathering_with_a_misread_dot_names_the_dot(small_session):
    session, _ = small_session
    pts = gathered_points(session)
    refuse_outliers(pts, PlanarLayout(pts))                         # the smooth field as gathered passes
    commanded = pts.commanded_mm.copy()
    commanded[7] += (0.8, -0.6, 0.0)                                # a neighbouring dot's edge taken for it
    bad = pts._replace(commanded_mm=commanded)
    _, row, col = PlanarLayout(bad).index[7]
    with pytest.raises(MgtuiError, match=rf"^1 point\(s\) .*: dot \({col}, {row}\): correction"):
        refuse_outliers(bad, PlanarLayout(bad))
