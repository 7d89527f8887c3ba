"""The comparator test on the simulated cell: teaching, readings, resume, tables."""

import base64
import re
import threading

import pytest

from mgtui.cell import PLATE as ON_PLATE
from mgtui.cell import Simulator, open_cell
from mgtui.core.plate import PlateSpec, contact
from mgtui.errors import Cancelled, MgtuiError, ProcedureError
from mgtui.procedures import comparator
from mgtui.procedures.comparator import (
    AS_DRAWN,
    TEACH,
    UNCORRECTED,
    comparator_tables,
    method_frame,
    plan,
    spot_errors,
    teach_plate,
)
from mgtui.procedures.job import Job
from mgtui.station import PlateConfig, Station
from mgtui.storage.manifest import ComparatorSettings
from mgtui.storage.records import DialZero, Reading

PLATE = PlateSpec()
SETTINGS = ComparatorSettings()


def comparator_cell(path, station=Station(), settings=SETTINGS, seed=None):
    cell = open_cell(Simulator(seed=seed), station, fixture=ON_PLATE)
    return cell, cell.session(path, "comparator", comparator=settings)


def test_faces_and_approach_directions_follow_the_plate():
    face, d = contact(PLATE, (0, 0), "x", "-")          # plate x runs along base +y
    assert face == pytest.approx([300.0, -70.0, -110.0]) and d == pytest.approx([0.0, 1.0, 0.0], abs=1e-12)
    face, d = contact(PLATE, (1, 1), "z", "top")
    assert face == pytest.approx([260.0, -20.0, -100.0]) and d == pytest.approx([0.0, 0.0, -1.0])
    steps = plan(PLATE, ["a", "b"])
    assert len(steps) == 8 * 5 * 2 and steps[0][0] == "z" and steps[-1][0] == "y"   # the gauge stays raised after teaching


def test_corrected_readings_beat_the_taught_frame_alone_and_resume_after_a_stop(tmp_path, full_profile):
    _, _, profile, _ = full_profile
    cell, session = comparator_cell(tmp_path / "c", seed=0)
    stop = threading.Event()
    seen = []

    def progress(p):
        seen.append(p)
        if p.done == 30:
            stop.set()

    with cell, session, pytest.raises(Cancelled):
        comparator.run(Job(cell, session, stop, progress), {"bilinear": profile})
    cell, session = comparator_cell(tmp_path / "c")
    with cell, session:
        kept = len(session.records(Reading))
        assert kept == 30
        comparator.run(Job(cell, session), {"bilinear": profile})
        readings = session.records(Reading)
        keys = [r.key for r in readings]
        assert len(keys) == len(set(keys)) == 10 + 80                 # teaching + plan, nothing twice
        assert {r.method for r in readings} == {TEACH, UNCORRECTED, "bilinear"}
        assert len(session.records(DialZero)) >= 3
        tables = comparator_tables(session)
        assert set(tables) == {AS_DRAWN, UNCORRECTED, "bilinear"} and tables["bilinear"].n == 8
        assert tables[AS_DRAWN].n == 2 and tables[AS_DRAWN].total.mean > tables[UNCORRECTED].total.mean
        assert tables["bilinear"].total.mean < 0.5 * tables[UNCORRECTED].total.mean
        e, left = spot_errors(session, "bilinear")
        assert e.shape == (8, 3) and left == {"skipped": 0, "no_contact": 0}


def test_an_off_scale_gauge_is_recorded_as_skipped_not_as_a_number(tmp_path):
    tight = ComparatorSettings(preload_mm={"x": 2.0, "y": 2.0, "z": 12.0})     # z presses past the stop
    cell, session = comparator_cell(tmp_path / "c", settings=tight)
    with cell, session:
        teach_plate(cell.robot, cell.dial, session, PLATE, tight)
        with pytest.raises(ProcedureError, match="did not read on every face"):
            method_frame(session, PLATE, tight)
        skipped = [r for r in session.records(Reading) if r.skipped is not None]
        assert skipped and all("outside the gauge's range" in r.skipped for r in skipped)
        assert all(r.axis == "z" for r in skipped)


def test_the_cli_prints_the_tables_side_by_side(tmp_path, capsys, full_profile):
    from mgtui.cli import main

    _, profile_path, _, _ = full_profile
    assert main(["comparator", "--sim", "--session", str(tmp_path / "c"), "--profile", f"bil={profile_path}"]) == 0
    out = capsys.readouterr().out
    assert "uncorrected" in out and "bil" in out and "Error z (mm)" in out
    assert main(["report", str(tmp_path / "c")]) == 0
    assert "Error tot (mm)" in capsys.readouterr().out


def test_a_profile_that_cannot_reach_the_plate_is_reported_not_tested(tmp_path, full_profile):
    from mgtui.report import comparator_report

    _, _, profile, _ = full_profile
    far = Station(plate=PlateConfig(cols=2, rows=1, origin_mm=(240.0, -20.0, -120.0)))   # nearer than the board
    cell, session = comparator_cell(tmp_path / "c", far)
    with cell, session:
        comparator.run(Job(cell, session), {"bilinear": profile})
        assert set(comparator_tables(session)) == {AS_DRAWN, UNCORRECTED}
        assert "bilinear: not tested — the profile cannot place the plate" in comparator_report(session)
        assert all(r.skipped is not None for r in session.records(Reading, method="bilinear"))


def test_the_comparator_needs_a_comparator_session_on_the_plate(tmp_path, full_profile):
    from conftest import sim_session

    cell, session = sim_session(tmp_path / "g")
    with cell, session, pytest.raises(MgtuiError, match="is a gathering, not a comparator test"):
        comparator.run(Job(cell, session), {})
    cell = open_cell(Simulator())
    session = cell.session(tmp_path / "c", "comparator", comparator=SETTINGS)
    with cell, session, pytest.raises(MgtuiError, match="needs the cell opened with the plate"):
        comparator.run(Job(cell, session), {})


def test_the_commissioning_record_holds_every_section_and_a_dial_test_reports_on_its_own(tmp_path, capsys,
                                                                                         full_profile):
    import shutil

    from mgtui.cli import main

    session_dir, profile_path, profile, _ = full_profile
    gathering = tmp_path / "day1"
    shutil.copytree(session_dir, gathering)
    assert main(["comparator", "--sim", "--session", str(tmp_path / "day1-comparator"), "--profile",
                 f"bil={profile_path}"]) == 0
    assert main(["verify", str(profile_path), "--sim", "--session", str(tmp_path / "day1-verify-1")]) in (0, 3)
    assert main(["test", "--sim", "--session", str(gathering), "--profile", str(profile_path), "--name", "slid"]) == 0
    assert main(["report", str(gathering), "--html", str(tmp_path / "rec"), "--profile", str(profile_path)]) == 0
    page = (tmp_path / "rec" / "index.html").read_text()
    for section in ("mgtui commissioning record", "<h2>Profile</h2>", profile.meta["profile"]["checksum"],
                    "<h2>Verdicts</h2>", "<b>repeatability</b>: ", "<b>fit</b>: ⚠", "<b>moved-board test</b>: ",
                    "<h2>Dial-gauge test</h2>", "Error tot (mm)", "<h2>Verifications</h2>", "day1-verify-1: ",
                    "<h2>Sign-off</h2>", "<h2>ISO 9283</h2>", "AP, test slid, corrected", "<h2>Tables</h2>"):
        assert section in page, section
    pictures = ["gathered.png", "moved-1.png", "moved-1-after.png", "moved-1-histogram.png"]
    embedded = re.findall(r'<img alt="[^"]+" src="data:image/png;base64,([^"]+)"><figcaption>[^<]+\(([^)]+)\)', page)
    assert [name for _, name in embedded] == pictures                   # every picture, in the page and beside it
    for data, name in embedded:
        png = base64.b64decode(data)
        assert png.startswith(b"\x89PNG") and (tmp_path / "rec" / name).read_bytes() == png, name
    assert "<b>frame</b>: ✓" in page and "the profile" in page.split("<h2>Verifications</h2>")[1]
    capsys.readouterr()
    assert main(["report", str(tmp_path / "day1-comparator"), "--html", str(tmp_path / "dial")]) == 0   # was exit 1
    dial = (tmp_path / "dial" / "index.html").read_text()
    assert "<h2>Dial-gauge test</h2>" in dial and "Error tot (mm)" in dial and "<h2>Verdicts</h2>" not in dial
