"""The comparator test on the simulated cell: teaching, readings, resume, tables."""

import threading

import pytest

from mgtui.core.plate import PlateSpec, contact
from mgtui.errors import Cancelled, ProcedureError
from mgtui.procedures.comparator import (
    AS_DRAWN,
    TEACH,
    UNCORRECTED,
    ComparatorSettings,
    comparator_tables,
    method_frame,
    plan,
    run_comparator,
    spot_errors,
    teach_plate,
)
from mgtui.procedures.sim_workflow import open_sim_comparator

PLATE = PlateSpec()
SETTINGS = ComparatorSettings()


def test_faces_and_approach_directions_follow_the_plate():
    face, d = contact(PLATE, (0, 0), "x", "-")          # plate x runs along base +y
    assert face == pytest.approx([345.0, -70.0, -110.0]) and d == pytest.approx([0.0, 1.0, 0.0], abs=1e-12)
    face, d = contact(PLATE, (1, 1), "z", "top")
    assert face == pytest.approx([305.0, -20.0, -100.0]) and d == pytest.approx([0.0, 0.0, -1.0])
    steps = plan(PLATE, ["a", "b"])
    assert len(steps) == 8 * 5 * 2 and steps[0][0] == "z" and steps[-1][0] == "y"   # the gauge stays raised after teaching


def test_corrected_readings_beat_the_taught_frame_alone_and_resume_after_a_stop(tmp_path, full_profile):
    _, _, profile, _ = full_profile
    session, cell, gauge = open_sim_comparator(tmp_path / "c", 0, PLATE, SETTINGS, "comparator")
    stop = threading.Event()
    seen = []

    def progress(p):
        seen.append(p)
        if p.done == 30:
            stop.set()

    with session, pytest.raises(Cancelled):
        run_comparator(cell.robot, gauge, session, PLATE, SETTINGS, {"bilinear": profile}, stop, progress)
    session, cell, gauge = open_sim_comparator(tmp_path / "c", None, PLATE, SETTINGS, "comparator")
    with session:
        kept = len(session.records("reading"))
        assert kept == 30
        run_comparator(cell.robot, gauge, session, PLATE, SETTINGS, {"bilinear": profile})
        readings = session.records("reading")
        keys = [(r["axis"], r["method"], tuple(r["spot"]), r["side"]) for r in readings]
        assert len(keys) == len(set(keys)) == 10 + 80                 # teaching + plan, nothing twice
        assert {r["method"] for r in readings} == {TEACH, UNCORRECTED, "bilinear"}
        assert len(session.records("dial_zero")) >= 3
        tables = comparator_tables(session)
        assert set(tables) == {AS_DRAWN, UNCORRECTED, "bilinear"} and tables["bilinear"].n == 8
        assert tables[AS_DRAWN].n == 2 and tables[AS_DRAWN].total.mean > tables[UNCORRECTED].total.mean
        assert tables["bilinear"].total.mean < 0.5 * tables[UNCORRECTED].total.mean
        e, left = spot_errors(session, "bilinear")
        assert e.shape == (8, 3) and left == {"skipped": 0, "no_contact": 0}


def test_an_off_scale_gauge_is_recorded_as_skipped_not_as_a_number(tmp_path):
    tight = ComparatorSettings(preload_mm={"x": 2.0, "y": 2.0, "z": 12.0})     # z presses past the stop
    session, cell, gauge = open_sim_comparator(tmp_path / "c", 0, PLATE, tight, "comparator")
    with session:
        teach_plate(cell.robot, gauge, session, PLATE, tight)
        with pytest.raises(ProcedureError, match="did not read on every face"):
            method_frame(session, PLATE, tight)
        skipped = [r for r in session.records("reading") if "skipped" in r]
        assert skipped and all("outside the gauge's range" in r["skipped"] for r in skipped)
        assert all(r["axis"] == "z" for r in skipped)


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
    far = PlateSpec(cols=2, rows=1, origin_mm=(240.0, -20.0, -120.0))       # nearer the robot than the board
    session, cell, gauge = open_sim_comparator(tmp_path / "c", 0, far, SETTINGS, "comparator")
    with session:
        run_comparator(cell.robot, gauge, session, far, SETTINGS, {"bilinear": profile})
        assert set(comparator_tables(session)) == {AS_DRAWN, UNCORRECTED}
        assert "bilinear: not tested — the profile cannot place the plate" in comparator_report(session)
        assert all("skipped" in r for r in session.records("reading") if r["method"] == "bilinear")
