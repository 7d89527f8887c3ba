import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import replace

import numpy as np
import pytest
from conftest import SMALL, gather_board, sim_session

from mgtui.core.stats import error_table
from mgtui.devices.sim import SimFaults
from mgtui.errors import Cancelled, LinkLost, ProcedureError, RobotAlarm
from mgtui.procedures import frame, repeatability
from mgtui.procedures.job import Job
from mgtui.storage.records import TRAIN, Frame, Iteration, Point, Repeat, Start
from mgtui.storage.session import Session


def dots(session):
    return [p.dot for p in session.records(Point, phase=TRAIN)]


def test_gathering_journals_every_point_and_every_iteration(small_session):
    session, _ = small_session
    pts = session.records(Point, phase=TRAIN)
    assert sorted(dots(session)) == [(c, r) for c in range(6) for r in range(4)]
    for p in pts:
        its = session.records(Iteration, phase=TRAIN, dot=p.dot)
        assert len(its) == p.moves >= 1
        assert p.converged and np.linalg.norm(p.residual_mm) < 0.02
        assert its[-1].commanded_mm == p.last_sent_mm
    f = session.records(Frame, phase=TRAIN)[0]
    assert f.dots == ((0, 0), (5, 0)) and f.height_ref_mm > 50
    assert np.mean([p.moves for p in pts]) <= 3


def test_the_map_holds_the_robot_error_the_thesis_describes(small_session):
    session, _ = small_session
    pts = session.records(Point, phase=TRAIN)
    t = error_table(np.array([p.commanded_mm for p in pts]) - np.array([p.desired_mm for p in pts]))
    assert t.total.max > 0.3 and t.z.mean > t.x.mean                    # z-dominated, mm-level


@pytest.mark.parametrize("fault, error", [(SimFaults(alarm_after_moves=40), RobotAlarm),
                                           (SimFaults(link_drop_after_moves=40), LinkLost)])
def test_a_fault_mid_gathering_resumes_with_nothing_lost_or_duplicated(tmp_path, fault, error):
    cell, session = sim_session(tmp_path / "s", faults=fault)
    with pytest.raises(error):
        gather_board(cell, session)
    before = session.records(Point, phase=TRAIN)
    assert 0 < len(before) < 24
    session.close()
    cell, again = sim_session(tmp_path / "s")
    summary = gather_board(cell, again)
    assert summary.gathered_now == 24 - len(before)
    assert sorted(dots(again)) == [(c, r) for c in range(6) for r in range(4)]
    assert again.records(Point, phase=TRAIN)[:len(before)] == before        # untouched
    assert len(again.records(Frame, phase=TRAIN)) == 1                       # not re-taught


def test_going_on_after_a_dropped_link_reconnects_in_the_same_cell(tmp_path):
    cell, session = sim_session(tmp_path / "s", faults=SimFaults(link_drop_after_moves=40))
    with pytest.raises(LinkLost):
        gather_board(cell, session)
    assert not cell.state().connected
    gather_board(cell, session)                                   # the technician asked to go on
    assert cell.state().connected and len(dots(session)) == 24


def test_cancel_keeps_what_was_measured(tmp_path):
    cell, session = sim_session(tmp_path / "s")
    cancel = threading.Event()

    def progress(p):
        if p.message.startswith("dot") and p.done >= 5:
            cancel.set()

    with pytest.raises(Cancelled, match="resume"):
        gather_board(cell, session, cancel, progress)
    assert len(dots(session)) == 5
    gather_board(cell, session)
    assert len(set(dots(session))) == len(dots(session)) == 24


def test_a_killed_gathering_resumes_where_it_stopped(tmp_path):
    """SIGKILL the CLI mid-run at an arbitrary instant, then resume it."""
    sdir = tmp_path / "killed"
    cmd = [sys.executable, "-m", "mgtui", "gather", "--sim", "--session", str(sdir), "--cols", "8", "--rows", "4",
           "--seconds-per-move", "0.004"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    journal = sdir / "journal.jsonl"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if journal.exists() and journal.read_text().count('"type":"point"') >= 6:
            break
        time.sleep(0.01)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    with Session.open(sdir) as s:
        before = s.records(Point, phase=TRAIN)
    assert 6 <= len(before) < 32
    done = subprocess.run(cmd[:-2], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    with Session.open(sdir) as s:
        after = s.records(Point, phase=TRAIN)
        assert len(after) == 32 and len({p.dot for p in after}) == 32
        assert after[:len(before)] == before
        assert [r.command for r in s.records(Start)] == ["gather", "gather"]


def test_repeatability_pass_measures_a_few_hundredths(small_session):
    session, cell = small_session
    job = Job(cell, session)
    assert repeatability.run(job) == 24
    t = error_table([r.displacement_mm for r in session.records(Repeat)])
    assert 0.01 < t.total.mean < 0.12
    assert repeatability.run(job) == 24                                      # done: nothing re-measured
    assert len(session.records(Repeat)) == 24


class WrongDot:
    """A technician who jogs over the wrong dot for the frame's x axis."""

    def __init__(self, cell):
        self.sim = cell.sim

    def frame_poses(self, dots, z_mm, r_deg):
        return self.sim.jog_over(0, 0, z_mm, r_deg), self.sim.jog_over(3, 0, z_mm, r_deg)   # needs (5, 0)


def test_a_frame_taught_on_the_wrong_dot_is_refused(tmp_path):
    cell, session = sim_session(tmp_path / "s")
    with session, pytest.raises(ProcedureError, match=r"found 45.\d mm apart, the board puts them 75.0 mm apart"):
        frame.run(Job(cell, session, technician=WrongDot(cell)))
    assert not Session.open(tmp_path / "s").records(Frame)
    assert SMALL.frame_dots == ((0, 0), (5, 0))


def test_a_subset_gathering_keeps_its_plan_resumes_and_regathers(tmp_path):
    """Every 2nd dot of a 7 × 5 board: the manifest keeps the plan, a cancelled run resumes with the
    planned dots only, --redo takes a planned dot again and refuses one the plan leaves out, and the
    profile is fitted from the 4 × 3 lattice at twice the pitch."""
    from mgtui.procedures import gather
    from mgtui.procedures.export import export_profile

    settings = replace(SMALL, cols=7, rows=5, every=gather.steps_for(7, 5, 12))
    assert settings.every == (2, 2) and settings.total_points == 12
    cell, session = sim_session(tmp_path / "s", settings)
    stop = threading.Event()

    def after_five(p):
        if p.done >= 5:
            stop.set()
    with cell, session:
        frame.run(Job(cell, session))
        with pytest.raises(Cancelled):
            gather.run(Job(cell, session, stop, after_five))
        assert 5 <= len(dots(session)) < 12
    cell, session = sim_session(tmp_path / "s")
    with cell, session:
        assert session.manifest.gather.every == (2, 2)
        gather.run(Job(cell, session))
        assert sorted(dots(session)) == [(c, r) for c in (0, 2, 4, 6) for r in (0, 2, 4)]
        assert all(p.robot_s > 0 for p in session.records(Point, phase=TRAIN))        # the arm's clock kept
        assert gather.redo(session, [(4, 2)], "test") == 1
        with pytest.raises(ProcedureError, match=r"not one this gathering takes \(every 2nd dot: 4 × 3"):
            gather.redo(session, [(3, 2)], "test")
        assert gather.run(Job(cell, session)).gathered_now == 1
    profile = export_profile(tmp_path / "s", tmp_path / "p.toml")
    assert profile.meta["gathered"]["points"] == 12 and profile.model.area.extent_mm == pytest.approx((90.0, 60.0))


def test_gathering_to_a_target_judges_its_check_on_every_plane_it_landed(tmp_path):
    from mgtui.procedures import gather_target
    from mgtui.procedures.export import AUTO, export_profile

    cell, session = sim_session(tmp_path / "s", replace(SMALL, cols=9, rows=5, planes_dz_mm=(0.0, 10.0)))
    with cell, session:
        job = Job(cell, session)
        frame.run(job)
        done = gather_target.run(job, 1.0)
        checks = session.records(Point, phase=gather_target.CHECK)
    profile = export_profile(tmp_path / "s", tmp_path / "p.toml", AUTO)          # what the check judged
    off = [np.linalg.norm(np.subtract(c.commanded_mm, profile.correct(*c.desired_mm))) for c in checks]
    assert {c.plane for c in checks} == {0, 1} and len(done) == 1
    assert done[0].checked_mean_mm == pytest.approx(np.mean(off), abs=1e-9)


@pytest.mark.parametrize("target_mm, rounds", [(1.0, 1), (1e-4, 3)])
def test_gathering_to_a_target_stops_when_the_check_is_within_it_and_reuses_its_landings(tmp_path, target_mm, rounds):
    """A 9 × 5 board: every 4th dot (3 × 2), then every 2nd, then all; each sparse round is checked on
    dots of the next lattice, and those landings join it when it is gathered (no dot landed twice)."""
    from mgtui.procedures import gather_target

    assert gather_target.ladder(9, 5) == [4, 2, 1]
    cell, session = sim_session(tmp_path / "s", replace(SMALL, cols=9, rows=5))
    with cell, session:
        job = Job(cell, session)
        frame.run(job)
        done = gather_target.run(job, target_mm)
        assert len(done) == rounds and done[0].every == (4, 4) and done[0].dots == 6
        assert (done[-1].checked_mean_mm is None) == (rounds == 3)                     # the full lattice: no check
        train = {p.dot: p for p in session.records(Point, phase=TRAIN)}
        checks = session.records(Point, phase=gather_target.CHECK)
        assert len(train) == len(session.records(Point, phase=TRAIN)) == session.manifest.gather.total_points
        if rounds == 3:
            assert all(train[c.dot].commanded_mm == c.commanded_mm for c in checks)      # taken over, not again
        else:
            assert checks and session.manifest.gather.every == (4, 4)
