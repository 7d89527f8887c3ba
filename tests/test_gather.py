import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
from conftest import SMALL

from mgtui.core.stats import error_table
from mgtui.devices.sim import SimCell, SimFaults
from mgtui.errors import Cancelled, LinkLost, RobotAlarm
from mgtui.procedures.repeatability import repeatability_pass
from mgtui.procedures.sim_workflow import sim_gather, sim_manifest
from mgtui.storage.session import Session


def dots(session):
    return [tuple(p["dot"]) for p in session.records("point", phase="train")]


def test_gathering_journals_every_point_and_every_iteration(small_session):
    session, _ = small_session
    pts = session.records("point", phase="train")
    assert sorted(dots(session)) == [(c, r) for c in range(6) for r in range(4)]
    for p in pts:
        its = [i for i in session.records("iteration", phase="train") if i["dot"] == p["dot"]]
        assert len(its) == p["moves"] >= 1
        assert p["converged"] and np.linalg.norm(p["residual_mm"]) < 0.02
        assert its[-1]["commanded_mm"] == p["last_sent_mm"]
    frame = session.records("frame", phase="train")[0]
    assert frame["dots"] == [[0, 0], [5, 0]] and frame["height_ref_mm"] > 50
    assert np.mean([p["moves"] for p in pts]) <= 3


def test_the_map_holds_the_robot_error_the_thesis_describes(small_session):
    session, _ = small_session
    pts = session.records("point", phase="train")
    t = error_table(np.array([p["commanded_mm"] for p in pts]) - np.array([p["desired_mm"] for p in pts]))
    assert t.total.max > 0.3 and t.z.mean > t.x.mean                    # z-dominated, mm-level


@pytest.mark.parametrize("fault, error", [(SimFaults(alarm_after_moves=40), RobotAlarm),
                                           (SimFaults(link_drop_after_moves=40), LinkLost)])
def test_a_fault_mid_gathering_resumes_with_nothing_lost_or_duplicated(tmp_path, fault, error):
    session = Session.create(tmp_path / "s", sim_manifest(0, SMALL))
    with pytest.raises(error):
        sim_gather(SimCell.create(0, faults=fault), session)
    before = session.records("point", phase="train")
    assert 0 < len(before) < 24
    session.close()
    again = Session.open(tmp_path / "s")
    summary = sim_gather(SimCell.create(0, run=1), again)
    assert summary.gathered_now == 24 - len(before)
    assert sorted(dots(again)) == [(c, r) for c in range(6) for r in range(4)]
    assert again.records("point", phase="train")[:len(before)] == before        # untouched
    assert len(again.records("frame", phase="train")) == 1                       # not re-taught


def test_cancel_keeps_what_was_measured(tmp_path):
    session = Session.create(tmp_path / "s", sim_manifest(0, SMALL))
    cancel = threading.Event()

    def progress(p):
        if p.message.startswith("dot") and p.done >= 5:
            cancel.set()

    with pytest.raises(Cancelled, match="resume"):
        sim_gather(SimCell.create(0), session, cancel, progress)
    assert len(dots(session)) == 5
    sim_gather(SimCell.create(0, run=1), session)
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
        before = s.records("point", phase="train")
    assert 6 <= len(before) < 32
    done = subprocess.run(cmd[:-2], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    with Session.open(sdir) as s:
        after = s.records("point", phase="train")
        assert len(after) == 32 and len({tuple(p["dot"]) for p in after}) == 32
        assert after[:len(before)] == before
        assert [r["command"] for r in s.records("start")] == ["gather", "gather"]


def test_repeatability_pass_measures_a_few_hundredths(small_session):
    session, cell = small_session
    n = repeatability_pass(cell.robot, cell.probe, session)
    assert n == 24
    t = error_table([r["displacement_mm"] for r in session.records("repeat")])
    assert 0.01 < t.total.mean < 0.12
    assert repeatability_pass(cell.robot, cell.probe, session) == 24              # done: nothing re-measured
    assert len(session.records("repeat")) == 24


def test_a_frame_taught_on_the_wrong_dot_is_refused(tmp_path):
    from mgtui.errors import ProcedureError
    from mgtui.procedures.cell_workflow import gather_session
    from mgtui.procedures.sim_workflow import frame_guesses

    cell = SimCell.create(0)
    session = Session.create(tmp_path / "s", sim_manifest(0, SMALL))
    origin, wrong = frame_guesses(cell, SMALL, ((0, 0), (3, 0)))          # the x axis needs dot (5, 0)
    with session, pytest.raises(ProcedureError, match=r"found 45.\d mm apart, the board puts them 75.0 mm apart"):
        gather_session(cell.robot, lambda pose: cell.probe, session, (origin, wrong))
    assert not Session.open(tmp_path / "s").records("frame")
