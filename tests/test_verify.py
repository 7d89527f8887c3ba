"""mgtui verify: a few dots say whether a profile still holds."""

import threading

import pytest

from mgtui.cell import Simulator, open_cell
from mgtui.cli import main
from mgtui.errors import Cancelled
from mgtui.procedures import verify
from mgtui.procedures.job import Job
from mgtui.station import Station
from mgtui.storage.records import Point, Repeat


def test_spread_dots_cover_the_grid_corners_included():
    assert verify.spread_dots(26, 11) == [(c, r) for r in (0, 5, 10) for c in (0, 12, 25)]
    assert verify.spread_dots(26, 11, 1) == [(0, 0)] and len(verify.spread_dots(26, 11, 16)) == 16


def test_an_untouched_arm_holds_and_a_knocked_one_does_not(full_profile, tmp_path, capsys):
    _, profile_path, _, _ = full_profile
    assert main(["verify", str(profile_path), "--sim", "--session", str(tmp_path / "v")]) == 0
    out = capsys.readouterr().out
    assert "the profile still holds" in out and out.count("\n(") == 9
    assert main(["verify", str(profile_path), "--sim", "--session", str(tmp_path / "k"), "--disturb"]) == 3
    assert "the profile no longer holds" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        main(["verify", str(profile_path), "--sim", "--dots", "0"])
    assert main(["verify", str(profile_path), "--host", "127.0.0.1", "--disturb"]) == 1
    assert "--disturb is for the simulator" in capsys.readouterr().err
    assert main(["report", str(tmp_path / "k")]) == 0                  # a verification reports as one
    out = capsys.readouterr().out
    assert out.startswith("verification k: ") and "9 dots" in out and "give --profile" in out
    assert main(["report", str(tmp_path / "k"), "--profile", str(profile_path), "--html", str(tmp_path / "r")]) == 0
    out = capsys.readouterr().out
    assert out.count("\n(") == 9 and "the profile no longer holds" in out
    page = (tmp_path / "r" / "index.html").read_text()
    assert "<h2>Verification</h2>" in page and "✗ " in page and "<img" not in page


def test_a_stopped_verification_resumes_with_every_dot_kept(full_profile, tmp_path):
    _, _, profile, _ = full_profile
    settings = verify.settings_for(profile, Station().gather_settings())
    stop = threading.Event()
    seen = []

    def progress(p):
        if p.message.startswith("dot "):                       # the dots, after the origin's approaches
            seen.append(p.done)
            if p.done == 4:
                stop.set()

    with open_cell(Simulator(seed=0)) as cell, cell.session(tmp_path / "v", "verify", gather=settings) as s:
        with pytest.raises(Cancelled):
            verify.run(Job(cell, s, stop, progress), profile)
        assert len(s.records(Repeat, phase=verify.VERIFY)) == 4 and seen == [1, 2, 3, 4]
    with open_cell(Simulator()) as cell, cell.session(tmp_path / "v", "verify") as s:
        result = verify.run(Job(cell, s), profile)
        assert len(result.dots) == 9 and result.holds
        assert len(s.records(Point, phase=verify.VERIFY)) == 9 and len(s.records(Repeat, phase=verify.VERIFY)) == 9
