"""Each step's verdict comes from the session alone: mark, figure, threshold and its source, what next."""

import pytest
from conftest import settle
from test_tui import app_on

from mgtui.procedures import verdicts
from mgtui.procedures.verdicts import FAIL, PASS, WARN
from mgtui.storage.records import TRAIN, Frame, Orientation, Repeat
from mgtui.storage.session import Session, current_points


def _repeat_all(session, miss_mm: float) -> None:
    for p in current_points(session, TRAIN):
        session.append(Repeat(phase=TRAIN, pass_no=1, plane=p.plane, dot=p.dot, commanded_mm=p.commanded_mm,
                              displacement_mm=(miss_mm, 0.0, 0.0)))


@pytest.mark.parametrize("miss_mm, mark", [(0.02, PASS), (0.1, WARN), (0.3, FAIL)])
def test_repeatability_is_held_against_the_datasheet_once_every_point_is_returned_to(small_session, miss_mm, mark):
    session, _ = small_session
    assert verdicts.repeatability(session) is None                        # not run: no verdict
    _repeat_all(session, miss_mm)
    v = verdicts.repeatability(session)
    assert v.mark == mark and f"RP {miss_mm / 2 ** 0.5:.3f} mm over 24 points" in v.figure     # misses over √2
    assert "at most 0.05 mm" in v.threshold and v.source.startswith("MG400 datasheet") and v.todo


@pytest.mark.parametrize("held_mm, mark", [(0.05, PASS), (0.08, WARN), (0.2, FAIL)])
def test_a_written_profile_is_held_against_the_gatherings_repeatability(small_session, held_mm, mark):
    from types import SimpleNamespace

    session, _ = small_session
    _repeat_all(session, 0.03)                                         # mean miss 0.03 mm: 2× is 0.06
    auto = SimpleNamespace(method="hybrid", meta={"selection": {"held_out_mean_mm": {"hybrid": held_mm,
                                                                                     "bilinear": 0.3}}})
    v = verdicts.fit(auto, session)
    assert v.mark == mark and f"held-out mean {held_mm:.3f} mm, {held_mm / 0.03:.2f}×" in v.figure
    assert "0.030 mm" in v.threshold and "thesis" in v.source
    by_hand = verdicts.fit(SimpleNamespace(method="bilinear", meta={}), None)
    assert by_hand.mark == WARN and "not judged" in by_hand.figure and "±0.05 mm" in by_hand.threshold


def test_gather_and_frame_verdicts_and_a_frame_off_by_more_than_a_quarter_pitch(small_session):
    session, _ = small_session
    assert verdicts.gather(session).mark == PASS and "all 24 points" in verdicts.gather(session).figure
    v = verdicts.frame(session)
    assert v.mark == PASS and "within a quarter pitch, 3.75 mm" in v.text()
    f = session.records(Frame, phase=TRAIN)[-1]
    o, x = f.origin_mm, f.x_point_mm
    stretch = 1.0 + 5.0 / ((x[0] - o[0]) ** 2 + (x[1] - o[1]) ** 2) ** 0.5           # 5 mm further apart
    x = (o[0] + (x[0] - o[0]) * stretch, o[1] + (x[1] - o[1]) * stretch, x[2])
    session.append(Frame(phase=TRAIN, dots=f.dots, origin_mm=f.origin_mm, x_point_mm=x, angle_deg=f.angle_deg,
                         r_deg=f.r_deg, height_ref_mm=f.height_ref_mm))
    assert verdicts.frame(session).mark == WARN and "f again" in verdicts.frame(session).todo


@pytest.mark.parametrize("tilt, scatter, ok, mark", [(0.03, 0.01, True, PASS), (0.087, 0.034, True, WARN),
                                                     (0.2, 0.01, False, FAIL)])
def test_an_orientation_over_its_threshold_is_never_a_pass(small_session, tilt, scatter, ok, mark):
    """The issue's case: 0.087° against 0.05° passed as "square as far as the check tells"."""
    session, _ = small_session
    session.append(Orientation(camera="c", method="dot pattern", tilt_x_deg=0.0, tilt_y_deg=tilt,
                               threshold_deg=0.05, ok=ok, scatter_deg=scatter))
    v = verdicts.orient(session)
    assert v.mark == mark and f"tilt {tilt:.3f}°" in v.figure and "at most 0.05°" in v.threshold


async def test_the_step_bar_marks_come_from_the_session_and_survive_a_restart(small_session, tmp_path):
    session, _ = small_session
    _repeat_all(session, 0.1)
    folder = session.path
    session.close()
    marks = []
    for _ in range(2):                                                   # the second run is the restart
        app = app_on(tmp_path, step="repeatability")
        app.bench.session_dir = folder
        async with app.run_test(size=(80, 24)) as pilot:
            await settle(app, pilot)
            bar = str(app.screen.query_one("#steps").render())
            shown = str(app.screen.query_one("#verdict").render())
            marks.append((bar, {k: s.mark for k, s in app.bench.status().items()}))
            await pilot.press("ctrl+q")
        app.bench.close()
    assert marks[0] == marks[1]
    assert "frame✓" in marks[0][0] and "gather✓" in marks[0][0] and "repeat⚠" in marks[0][0]
    assert shown.startswith("⚠ RP 0.071 mm over 24 points") and "MG400 datasheet" in shown
    with Session.read(folder) as again:
        assert verdicts.repeatability(again).mark == WARN
