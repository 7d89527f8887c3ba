"""The station file: defaults, every kind of bad value named by file and key."""

import pytest

from mgtui.errors import FileFormatError
from mgtui.station import Station, load_station


def test_no_file_means_the_defaults(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert load_station() == Station()
    env = Station().envelope()
    assert env.floor_z_mm == pytest.approx(-90.0) and env.default_speed_percent == 10


def test_a_full_file_reads_back(tmp_path):
    f = tmp_path / "mgtui.toml"
    f.write_text('[robot]\nhost = "10.0.0.5"\nmotion_port = 30013\n[camera]\nbackend = "dvs"\nport = 5002\n'
                 'fields = ["x", "y", "radius"]\n[dial]\nformat = "sylvac"\nrange_mm = [0, 10]\n'
                 '[safety]\nfloor_clearance_mm = 5\nmax_speed_percent = 50\n[plate]\norigin_mm = [300, 0, -110]\n')
    s = load_station(f)
    assert s.robot.host == "10.0.0.5" and s.robot.motion_port == 30013 and s.camera.fields == ("x", "y", "radius")
    assert s.dial.range_mm == (0.0, 10.0) and s.envelope().floor_z_mm == pytest.approx(-115.0)
    assert s.plate_spec().origin_mm == (300.0, 0.0, -110.0) and s.path == str(f)


@pytest.mark.parametrize("text, key, why", [
    ("[robot]\ntimeout_s = -1\n", "robot.timeout_s", "above 0"),
    ("[robot]\nmotion_port = 'x'\n", "robot.motion_port", "whole number"),
    ("[camera]\nbackend = 'webcam'\n", "camera.backend", "one of sim, opencv"),
    ("[dial]\nrange_mm = [5, 1]\n", "dial.range_mm", "low < high"),
    ("[safety]\nz_mm = [1]\n", "safety.z_mm", "list of 2"),
    ("[safety]\ndefault_speed_percent = 50\n", "safety.default_speed_percent", "must not exceed"),
    ("[robots]\n", "robots", "unknown section"),
    ("robot = 3\n", "robot", "must be a table"),
    ("[robot\n", "(file)", "not valid TOML"),
    ("[robot]\ntimeout_s = 1e300\n", "robot.timeout_s", "beyond ±3600 s"),
    ("[dial]\ntimeout_s = nan\n", "dial.timeout_s", "finite number"),
    ("[safety]\nx_mm = [-inf, inf]\n", "safety.x_mm", "2 finite numbers"),
    ("[safety]\nreach_mm = [0, 1e9]\n", "safety.reach_mm", "beyond ±2000 mm"),
    ("[board]\nsurface_z_mm = -1e9\n", "board.surface_z_mm", "beyond ±2000 mm"),
    ("[board]\ncols = 0\n", "board.cols", "a count 1–1000"),
    ("[board]\nrows = 100000000\n", "board.rows", "a count 1–1000"),
    ("[plate]\nangle_deg = 7200\n", "plate.angle_deg", "beyond ±360 deg"),
    ("[camera]\ntcp_mm = [0, 0, nan]\n", "camera.tcp_mm", "3 finite numbers"),
    ("[dial]\nbaud = 10\n", "dial.baud", "50–4000000"),
])
def test_bad_values_name_the_file_and_the_key(tmp_path, text, key, why):
    f = tmp_path / "mgtui.toml"
    f.write_text(text)
    with pytest.raises(FileFormatError) as err:
        load_station(f)
    assert err.value.path == str(f) and err.value.field == key and why in str(err.value)


def test_a_missing_file_given_explicitly_is_an_error(tmp_path):
    with pytest.raises(FileFormatError, match="not found"):
        load_station(tmp_path / "nope.toml")


def test_an_unreadable_or_binary_file_is_named(tmp_path):
    f = tmp_path / "mgtui.toml"
    f.write_bytes(b"[robot]\nhost = '\xff\xfe'\n")
    with pytest.raises(FileFormatError, match="not UTF-8"):
        load_station(f)
    with pytest.raises(FileFormatError, match="is a folder"):
        load_station(tmp_path)
    f.write_text("x = " + "[" * 3000 + "]" * 3000)
    with pytest.raises(FileFormatError, match="nested"):
        load_station(f)
