"""The whole path on the simulator: gather, fit, slide the board, test — judged by ground truth."""

from mgtui.cell import Simulator, open_cell
from mgtui.cell.truth import TruthJournal
from mgtui.core.stats import error_table
from mgtui.procedures import moved_board
from mgtui.procedures.job import Job
from mgtui.storage.records import BoardLanding, Repeat, moved_board_phase


def truth_of(journal, method):
    return error_table([e for r, e in journal.truth if r.method == method])


def test_correction_removes_the_error_on_a_slid_and_on_a_rotated_frame(full_profile):
    sdir, _, profile, _ = full_profile
    for x_dot, shift in ((None, (7.3, 4.1)), ((0, 9), (6.2, 5.4))):
        with open_cell(Simulator(board_shift_mm=shift)) as cell, cell.session(sdir, "test") as session:
            journal = TruthJournal(session, cell.sim)
            name = f"e2e-{x_dot}"
            moved_board.run(Job(cell, journal), name, profile, x_dot)
            repeat = error_table([r.displacement_mm for r in session.records(Repeat)])
            measured = error_table([r.displacement_mm for r in session.records(BoardLanding, phase=moved_board_phase(name))
                                    if r.method == "corrected" and r.displacement_mm is not None])
        before, after = truth_of(journal, "uncorrected"), truth_of(journal, "corrected")
        assert before.total.mean > 1.5 and before.z.mean > before.x.mean      # thesis-like: mm, mostly z
        assert after.total.mean < 0.05 * before.total.mean
        assert after.total.mean < 3 * repeat.total.mean
        assert abs(measured.total.mean - after.total.mean) < 0.01              # the camera agrees with truth
        assert after.n > 200


def test_a_test_resumed_with_other_frame_dots_is_refused_not_reused(small_session, tmp_path):
    import pytest

    from mgtui.errors import ProcedureError
    from mgtui.procedures.export import export_profile

    session, cell = small_session
    profile = export_profile(session.path, tmp_path / "p.toml")
    job = Job(cell, session)
    assert moved_board.run(job, "slid", profile, (3, 0)) == 48
    with pytest.raises(ProcedureError, match=r"test 'slid' was taught on dots origin \(0, 0\), x axis \(3, 0\); this "
                                             r"run asks for origin \(0, 0\) \(origin only\)"):
        moved_board.run(job, "slid", profile, None)
    assert moved_board.run(job, "slid", profile, (3, 0)) == 48           # the same dots resume it (nothing left)


def test_a_test_frame_taught_off_the_map_says_what_to_do(small_session, tmp_path):
    import pytest

    from mgtui.errors import ProcedureError
    from mgtui.procedures.export import export_profile

    session, cell = small_session
    profile = export_profile(session.path, tmp_path / "p.toml")
    session.close()
    with open_cell(Simulator(board_shift_mm=(90.0, 0.0))) as moved, moved.session(session.path, "test") as again:
        with pytest.raises(ProcedureError, match=r"the test frame as taught: .* beyond the edge of the mapped area.*"
                                                 r"move the board so its frame dots lie on the area") as err:
            moved_board.run(Job(moved, again), "far", profile, (3, 0))
    assert "extrapolate" not in str(err.value)
