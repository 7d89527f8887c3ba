"""The whole path on the simulator: gather, fit, slide the board, test — judged by ground truth."""

from mgtui.core.stats import error_table
from mgtui.devices.sim import SimCell
from mgtui.devices.sim.truth import TruthJournal
from mgtui.procedures.settings import GatherSettings
from mgtui.procedures.sim_workflow import frame_guesses
from mgtui.procedures.test_run import test_run as run_test
from mgtui.storage.session import Session


def truth_of(journal, method):
    return error_table([e for r, e in journal.truth if r["method"] == method])


def test_correction_removes_the_error_on_a_slid_and_on_a_rotated_frame(full_profile):
    sdir, _, profile, _ = full_profile
    settings = GatherSettings()
    for dots, shift in ((((0, 0), None), (7.3, 4.1)), (((0, 0), (0, 9)), (6.2, 5.4))):
        cell = SimCell.create(0, run=7)
        cell.move_board(shift)
        with Session.open(sdir) as session:
            journal = TruthJournal(session, cell)
            phase = f"test:e2e-{dots[1]}"
            run_test(cell.robot, cell.probe, journal, phase, profile, frame_guesses(cell, settings, dots), dots)
            repeat = error_table([r["displacement_mm"] for r in session.records("repeat")])
            measured = error_table([r["displacement_mm"] for r in session.records("test", phase=phase)
                                    if r["method"] == "corrected" and "displacement_mm" in r])
        before, after = truth_of(journal, "uncorrected"), truth_of(journal, "corrected")
        assert before.total.mean > 1.5 and before.z.mean > before.x.mean      # thesis-like: mm, mostly z
        assert after.total.mean < 0.05 * before.total.mean
        assert after.total.mean < 3 * repeat.total.mean
        assert abs(measured.total.mean - after.total.mean) < 0.01              # the camera agrees with truth
        assert after.n > 200
