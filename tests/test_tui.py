"""The terminal app driven with Pilot at 80 × 24, keyboard only."""

import re
import time

import pytest
from conftest import settle
from textual.widgets import Input, Label, RichLog

from mgtui.cell import FakeCell, Simulator
from mgtui.devices.mg400.fake import FakeFaults
from mgtui.devices.sim import SimFaults
from mgtui.errors import MgtuiError
from mgtui.procedures import gather
from mgtui.runtime import load_profile
from mgtui.station import BoardConfig, ComparatorConfig, PlateConfig, Station
from mgtui.storage.manifest import GatherSettings
from mgtui.storage.records import Point, Reading
from mgtui.tui.app import MgtuiApp
from mgtui.tui.dialogs import ConfirmDialog, ErrorDialog, HelpDialog
from mgtui.tui.steps import NAMES, STEPS

SMALL = GatherSettings(cols=6, rows=4, frame_approaches=2)


def app_on(tmp_path, target=None, settings=SMALL, station=Station(), step="station"):
    return MgtuiApp(target or Simulator(seed=0), station, tmp_path / "sessions" / "s", settings,
                    profiles_dir=tmp_path / "profiles", step=step)


def gathered_app(tmp_path, step: str):
    """The app on `step` over a 6 × 4 session gathered (and closed) before it opens."""
    from conftest import gather_board, sim_session

    cell, session = sim_session(tmp_path / "sessions" / "s", SMALL)
    gather_board(cell, session)
    session.close()
    cell.close()
    return app_on(tmp_path, step=step)


async def refused_in_field(app, pilot, field, cases) -> None:
    """Each (typed, said): typed into `field` and Enter gives an error dialog saying `said`; Esc closes it."""
    for typed, said in cases:
        field.focus()
        field.value = typed
        await pilot.press("enter")
        await pilot.pause()
        assert isinstance(app.screen, ErrorDialog) and said in str(app.screen.query_one("#text").render())
        await pilot.press("escape")


def log_text(app) -> str:
    return "\n".join(str(line.text) for line in app.screen.query_one("#log", RichLog).lines)


async def go(app, pilot, step: str) -> None:
    while app.current_step != step:
        await pilot.press("right_square_bracket")
        await pilot.pause()


async def answer_questions(app, pilot, answers, typed: bool = True) -> int:
    """Answer what the screen asks (the job waits for it) until the job ends, each answer
    `answers(prompt)`: typed key by key, or (`typed=False`, quicker) put in the field; how many."""
    answered = 0
    while app.screen.busy:
        if app.screen.has_class("asking"):
            prompt = str(app.screen.query_one("#question-text", Label).render())
            text = answers(prompt)
            if typed:
                await pilot.press(*text)
            else:
                app.screen.query_one("#answer", Input).value = text
            await pilot.press("enter")
            answered += 1
        await pilot.pause(0.01)
    return answered


async def test_every_step_opens_at_80_by_24_and_from_every_other_and_the_app_quits_cleanly(tmp_path):
    """Started on each step, then `]` through every other and `[` back one: a screen shown for the
    first time once the bench has listed the sessions (here one more on disk) must not fail (a
    failure ends the app, and run_test raises it)."""
    (tmp_path / "sessions" / "older").mkdir(parents=True)
    for step in NAMES:
        app = app_on(tmp_path, step=step)
        async with app.run_test(size=(80, 24)) as pilot:
            await settle(app, pilot)
            assert app.current_step == step and not isinstance(app.screen, ErrorDialog)
            bar = str(app.screen.query_one("#steps").render())
            assert all(label in bar for label in ("station", "gather", "export")) and "station✓" in bar
            await pilot.press("f1")
            await pilot.pause()
            assert isinstance(app.screen, HelpDialog)
            await pilot.press("escape", *["right_square_bracket"] * (len(NAMES) - 1), "left_square_bracket")
            await pilot.pause()
            assert app.current_step == NAMES[(NAMES.index(step) - 2) % len(NAMES)], step
            await pilot.press("ctrl+q")
        app.bench.close()


async def test_a_crash_ends_the_app_with_status_1_and_names_the_report_to_attach(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    app = app_on(tmp_path)
    with pytest.raises(ZeroDivisionError):
        async with app.run_test(size=(80, 24)) as pilot:
            await settle(app, pilot)
            app.call_later(lambda: 1 / 0)                   # a bug in any handler
            await pilot.pause()
    app.bench.close()
    assert app.return_code == 1
    [report] = tmp_path.glob("mgtui-crash-*.txt")
    assert "ZeroDivisionError" in report.read_text() and "Traceback" in report.read_text()
    said = " ".join(capsys.readouterr().err.split())             # as printed on leaving, wrapped
    assert said.startswith("mgtui: internal error (please report it): ZeroDivisionError: division by zero.")
    assert "The full report is in" in said and "attach it" in said and "Traceback" not in said
    assert report.name in said.replace(" ", "")


def test_the_cli_offers_the_apps_steps_and_every_help_fits_its_dialog():
    from mgtui.cli import STEP_NAMES

    assert STEP_NAMES == NAMES
    for step in STEPS:
        kept = [line for line in step.screen.HELP.splitlines() if line.startswith(" ")]   # not reflowed
        assert all(len(line) <= 70 for line in kept), step.name


async def test_the_arrows_jog_and_the_footer_shows_them(tmp_path):
    app = app_on(tmp_path, step="jog")
    async with app.run_test(size=(80, 24)) as pilot:
        await settle(app, pilot)
        x0_mm = app.screen.pose.x_mm
        for n in range(30):                              # a full log must not take the arrows for scrolling
            app.screen.query_one("#log", RichLog).write(f"line {n}")
        await pilot.press("right")
        await settle(app, pilot)
        await pilot.press("minus", "left", "pageup")
        await settle(app, pilot)
        pose = app.screen.pose
        assert pose.x_mm == pytest.approx(x0_mm + 1.0 - 0.1, abs=1e-3) and "0.1 mm" in \
            str(app.screen.query_one("#facts").render())
        footer = " ".join(str(w.render()) for w in app.screen.query_one("Footer").query("FooterKey, FooterLabel"))
        assert all(key in footer for key in ("←", "→", "↑", "↓", "PgUp", "PgDn", "Jog", "Origin"))
    app.bench.close()


async def test_a_robot_fault_opens_a_dialog_and_going_on_keeps_the_points(tmp_path):
    app = app_on(tmp_path, Simulator(seed=0, faults=SimFaults(link_drop_after_moves=60)), step="gather")
    async with app.run_test(size=(80, 24)) as pilot:
        await settle(app, pilot)
        await pilot.press("g")
        await settle(app, pilot)
        assert isinstance(app.screen, ErrorDialog) and "link dropped" in str(app.screen.query_one("#text").render())
        await pilot.press("g")                       # keys go to the dialog, not to the robot
        assert isinstance(app.screen, ErrorDialog)
        await pilot.press("enter")
        await pilot.pause()
        kept = len(app.bench.session.records(Point))
        await pilot.press("g")                       # going on reconnects the dropped link
        await settle(app, pilot)
        assert not isinstance(app.screen, ErrorDialog)
        assert 0 < kept < 24 and len({p.dot for p in app.bench.session.records(Point)}) == 24
    app.bench.close()


async def test_an_error_while_opening_leaves_the_station_usable(tmp_path):
    from mgtui.cell import Mg400

    app = app_on(tmp_path, Mg400("127.0.0.1", {"dashboard": 9}))
    async with app.run_test(size=(80, 24)) as pilot:
        await settle(app, pilot)
        assert isinstance(app.screen, ErrorDialog) and "cannot connect" in str(app.screen.query_one("#text").render())
        await pilot.press("enter")
        await pilot.pause()
        assert app.current_step == "station" and "not connected" in str(app.screen.query_one("#facts").render())
        await pilot.press("c")                       # the keys still work: it tries again
        await settle(app, pilot)
        assert isinstance(app.screen, ErrorDialog)
    app.bench.close()


async def test_escape_stops_a_gathering_and_g_goes_on(tmp_path):
    app = app_on(tmp_path, Simulator(seed=0, seconds_per_move=0.01), GatherSettings(), step="gather")
    async with app.run_test(size=(80, 24)) as pilot:
        await settle(app, pilot)
        async def points_beyond(n: int) -> None:           # the gathering is under way, whatever the machine's pace
            for _ in range(400):
                if len(app.bench.session.records(Point)) > n:
                    return
                await pilot.pause(0.025)

        await pilot.press("g")
        await points_beyond(0)
        await pilot.press("ctrl+q")                         # quitting mid-job asks first
        await pilot.pause()
        assert isinstance(app.screen, ConfirmDialog) and "gather job is running" in str(
            app.screen.query_one("PlainText").render())
        await pilot.press("n")
        await pilot.pause()
        assert app.screen.STEP == "gather" and app.is_running
        await pilot.press("escape")
        await settle(app, pilot)
        assert "stopped: everything measured so far is kept — g gather or go on" in log_text(app)
        assert not app.screen.busy
        kept = len(app.bench.session.records(Point))
        assert 0 < kept < 286
        await pilot.press("g")
        await points_beyond(kept)
        await pilot.press("escape")
        await settle(app, pilot)
        assert kept < len(app.bench.session.records(Point)) < 286
    app.bench.close()


async def test_the_event_loop_never_waits_long_while_a_gathering_runs(tmp_path):
    app = app_on(tmp_path, Simulator(seed=0, seconds_per_move=0.005), GatherSettings(cols=12, rows=6),
                 step="gather")
    gaps = []
    async with app.run_test(size=(80, 24)) as pilot:
        await settle(app, pilot)
        last = [time.perf_counter()]

        def tick():
            now = time.perf_counter()
            gaps.append(now - last[0])
            last[0] = now

        timer = app.set_interval(0.01, tick)                 # ticking from before the key that starts it
        last[0] = time.perf_counter()
        await pilot.press("g")
        await settle(app, pilot)
        timer.stop()
        assert len(app.bench.session.records(Point)) == 72
    app.bench.close()
    assert len(gaps) > 20 and max(gaps) < 0.1, max(gaps)


async def test_after_a_dropped_link_the_app_reconnects_when_asked_to_go_on(tmp_path):
    target = FakeCell(fake_faults=FakeFaults(drop_dashboard_after=100))       # after the frame, mid-grid
    app = app_on(tmp_path, target, step="gather")
    async with app.run_test(size=(80, 24)) as pilot:
        await settle(app, pilot)
        await pilot.press("g")
        await settle(app, pilot)
        assert isinstance(app.screen, ErrorDialog) and "dashboard" in str(app.screen.query_one("#text").render())
        kept = len(app.bench.session.records(Point))
        await pilot.press("enter")
        await pilot.press("g")
        await settle(app, pilot)
        assert not isinstance(app.screen, ErrorDialog)
        assert 0 < kept < 24 and len(app.bench.session.records(Point)) == 24
    app.bench.close()


def simulated_value(prompt: str) -> str:
    """What the practice prompt says the simulated gauge shows (nothing: a skip)."""
    shown = re.search(r"gauge shows (-?[0-9.]+) mm", prompt)
    return shown.group(1) if shown else ""


async def test_the_whole_workflow_on_the_simulator_with_typed_readings(tmp_path):
    """station → orient → tcp → frame → gather → repeatability → fit → test → comparator → export,
    from the screens' own keys; the profile it writes loads and corrects."""
    settings = GatherSettings(cols=8, rows=6, frame_approaches=2, camera_binning=4)
    # the gauge's flange positions inside the small map, for every approach: a short side tool
    plate = PlateConfig(cols=2, rows=1, origin_mm=(322.3, -161.9, -120.0))
    app = app_on(tmp_path, Simulator(seed=1), settings,
                 Station(plate=plate, comparator=ComparatorConfig(side_tool_mm=(15.0, 0.0, -95.0))))
    async with app.run_test(size=(80, 24)) as pilot:
        await settle(app, pilot)
        assert "connected" in str(app.screen.query_one("#facts").render())
        for step, key in (("orient", "o"), ("tcp", "t"), ("frame", "f"), ("gather", "g"), ("repeatability", "r")):
            await go(app, pilot, step)
            await pilot.press(key)
            await settle(app, pilot)
            assert not isinstance(app.screen, ErrorDialog), step
            assert app.bench.status()[step].done, step
            if step == "gather":
                assert "points 48 of 48" in str(app.screen.query_one("#facts").render())
                assert "total 0 ░▒▓█" in str(app.screen.query_one("#heatmap").render())
            if step == "repeatability":
                assert "over 48 of 48 points" in str(app.screen.query_one("#facts").render())
        await go(app, pilot, "fit")
        await pilot.press("c")                                   # compare every method, side by side
        await settle(app, pilot)
        scores = str(app.screen.query_one("#scores").render())
        assert "Total Average" in scores and "uncorrected" in scores and "trilinear" not in scores
        assert re.search(r"fitting bilinear on \d+ points \(1 of \d\)", log_text(app)), log_text(app)
        assert "trilinear" not in app.screen.models                    # one plane: not offered
        await pilot.press("w")                                   # the auto pick, written
        await settle(app, pilot)
        assert "auto picked " in str(app.screen.query_one("#facts").render())
        written = tmp_path / "profiles" / "s.toml"
        assert app.bench.profile_path == written and written.exists()
        kept = written.read_text()
        await pilot.press("w")                                   # never replaced without asking
        await settle(app, pilot)
        await pilot.press("n")
        await settle(app, pilot)
        assert written.read_text() == kept
        await go(app, pilot, "test")
        await pilot.press("t")
        await settle(app, pilot)
        assert "Corrected" in str(app.screen.query_one("#result").render())
        assert app.bench.verdict("test").text().startswith("✓ corrected ")          # the test's own verdict
        await go(app, pilot, "comparator")
        await pilot.press("m", "k")                              # typed readings, then run
        answered = await answer_questions(app, pilot, simulated_value, typed=False)
        await settle(app, pilot)
        assert not isinstance(app.screen, ErrorDialog)
        readings = app.bench.comparator_session.records(Reading)
        assert answered == len(readings) + 3 == 30 + 3               # each reading, and the gauge zeroed 3 times
        assert not any(r.skipped for r in readings) and app.bench.status()["comparator"].done
        assert "0.275 warns" in str(app.screen.query_one("#verdict").render())           # the dial's verdict
        report = str(app.screen.query_one("#report").render())
        assert "tot avg" in report and all(re.search(rf"^{m} +\d", report, re.M) for m in ("uncorrected", "s")), report
        await go(app, pilot, "export")
        assert str(written.absolute()) in str(app.screen.query_one("#facts").render())
        await pilot.press("l")                                   # the DobotStudio Pro project
        await settle(app, pilot)
        assert str(app.screen.query_one("#verdict").render()).startswith("⚠ project written, no first-contact")
        await pilot.press("k")                                   # its first-contact check
        await settle(app, pilot)
        assert str(app.screen.query_one("#verdict").render()).startswith("✓ project and its first-contact check")
        await pilot.press("r")                                   # the report with pictures
        await settle(app, pilot)
        facts = str(app.screen.query_one("#facts").render())
        assert (tmp_path / "profiles" / "s-dobot" / "global.lua").exists() and "s-dobot" in facts
        assert (tmp_path / "sessions" / "s-report" / "index.html").exists() and "s-report" in facts
        await pilot.press("l")                                   # never written over without asking
        await settle(app, pilot)
        assert isinstance(app.screen, ConfirmDialog)
        await pilot.press("n")
        await settle(app, pilot)
        await go(app, pilot, "verify")                           # still good? (the board put back first)
        await pilot.press("v")
        await settle(app, pilot)
        verdict = str(app.screen.query_one("#verdict").render())
        assert verdict.startswith("✓ ") and "The profile still holds (r on the export step" in verdict, verdict
        assert app.screen.query_one("#dots").row_count == 9
        bar = str(app.screen.query_one("#steps").render())
        assert "export✓" in bar and "verify✓" in bar and "dial" in bar, bar
    app.bench.close()
    profile = load_profile(written)
    inside = profile.model.area.frame.to_base([[40.0, 20.0, 0.0]])[0]
    assert abs(sum(a - b for a, b in zip(profile.correct(*inside), inside))) > 0.01


async def test_the_comparator_asks_again_for_a_skipped_reading_and_b_retypes_the_last(tmp_path):
    app = app_on(tmp_path, Simulator(seed=0), station=Station(plate=PlateConfig(cols=2, rows=1)), step="comparator")
    typed = ["0", "1.5", "b", "1.6", "s glare", "b", ""]  # the zero, a reading, back, its fix, a skip, back, a skip
    prompts = []

    async with app.run_test(size=(80, 24)) as pilot:
        await settle(app, pilot)
        await pilot.press("m", "k")
        while typed:
            await pilot.pause(0.01)
            if app.screen.has_class("asking"):
                prompts.append(str(app.screen.query_one("#question-text", Label).render()))
                app.screen.query_one("#answer", Input).value = typed.pop(0)
                await pilot.press("enter")
        assert "again" in prompts[3] and "(was 1.5)" in prompts[3], prompts
        assert "was skipped: it is asked again when the test resumes" in prompts[6], prompts
        await pilot.pause(0.3)
        await pilot.press("escape")
        await settle(app, pilot)
        readings = app.bench.comparator_session.records(Reading)
        assert [r.raw_mm for r in readings[:2]] == [1.5, 1.6] and readings[0].key == readings[1].key
        skipped = [r for r in readings if r.skipped]
        assert len(skipped) == 2 and "glare" in skipped[0].skipped and "no reading" in skipped[1].skipped
        await pilot.press("k")                                   # going on asks the skipped ones first
        while not app.screen.has_class("asking"):
            await pilot.pause(0.05)
        prompt = str(app.screen.query_one("#question-text", Label).render())
        assert "zero" in prompt
        await pilot.press("0", "enter")
        while not app.screen.has_class("asking"):
            await pilot.pause(0.05)
        prompt = str(app.screen.query_one("#question-text", Label).render())
        assert f"spot {skipped[0].spot}" in prompt and f"{skipped[0].axis}{skipped[0].side}" in prompt, prompt
        await pilot.press("escape")
        await settle(app, pilot)
    app.bench.close()


@pytest.mark.parametrize("text", ["", "s", "s no contact"])
def test_a_typed_skip_is_a_device_error_that_says_why(text):
    from mgtui.devices.dial import ManualDial
    from mgtui.errors import DeviceError

    with pytest.raises(DeviceError, match="skipped|no reading entered") as err:
        ManualDial(lambda p: text).read_mm("spot (0, 0) x-")
    assert ("no contact" in str(err.value)) == (text == "s no contact")


async def test_o_gathers_the_outliers_again_and_the_fit_takes_the_new_points(tmp_path):
    from dataclasses import replace

    from mgtui.procedures.gather import outlier_dots
    from mgtui.storage.records import TRAIN, Discard
    from mgtui.storage.session import current_points

    app = app_on(tmp_path, step="gather")
    async with app.run_test(size=(80, 24)) as pilot:
        await settle(app, pilot)
        await pilot.press("o")                                           # nothing gathered yet: a dialog says so
        await settle(app, pilot)
        assert isinstance(app.screen, ErrorDialog)
        await pilot.press("escape")
        await pilot.press("g")
        await settle(app, pilot)
        session = app.bench.session
        good = next(p for p in current_points(session, TRAIN) if p.dot == (2, 1))
        session.append(Discard(phase=TRAIN, plane=0, dot=(2, 1), reason="test: a misread dot follows"))
        session.append(replace(good, commanded_mm=(good.commanded_mm[0], good.commanded_mm[1] + 1.2,
                                                   good.commanded_mm[2])))
        assert outlier_dots(session) == [(2, 1)]
        await pilot.press("o")
        await settle(app, pilot)
        assert "gathered (2, 1) again (1 point)" in log_text(app)
        assert outlier_dots(session) == [] and len(current_points(session, TRAIN)) == 24
        await pilot.press("o")
        await settle(app, pilot)
        assert "no outliers" in log_text(app)
    app.bench.close()


async def test_odd_session_names_and_an_unwritable_session_never_reach_the_terminal_or_crash(tmp_path, monkeypatch):
    """A session that cannot be opened to write (here its .lock is a folder: as root no permission
    is refused) still fits and reports; the jobs that write say why; sessions with markup, escape
    codes or a damaged manifest beside it are listed as they are."""
    from conftest import gather_board, sim_session
    from rich.text import Text
    from textual.widgets import DataTable

    from mgtui.escaping import terminal

    cell, session = sim_session(tmp_path / "sessions" / "s", SMALL)
    gather_board(cell, session)
    session.close()
    cell.close()
    sessions = tmp_path / "sessions"
    for name in ("[bold red]BOLD", "esc\x1b[2J\x1b]0;TITLE\x07", "x" * 200):
        (sessions / name).mkdir()
        (sessions / name / "manifest.toml").write_text("[broken\n")
    (sessions / "s" / ".lock").unlink()
    (sessions / "s" / ".lock").mkdir()
    app = app_on(tmp_path)
    async with app.run_test(size=(80, 24)) as pilot:
        await settle(app, pilot)
        assert isinstance(app.screen, ErrorDialog) and "cannot take the session's lock" in \
            str(app.screen.query_one("#text").render())
        await pilot.press("enter")
        await pilot.pause()
        table = app.screen.query_one("#sessions", DataTable)
        cells = [table.get_row_at(k) for k in range(table.row_count)]
        assert all(isinstance(c, Text) and not any(ch in c.plain for ch in "\x1b\x07") for row in cells for c in row)
        shown = {row[0].plain for row in cells}
        assert terminal("[bold red]BOLD") in shown and "s" in shown
        assert any("unreadable" in row[2].plain for row in cells)
        await go(app, pilot, "gather")
        await pilot.press("g")                                    # a job that writes: a named error
        await settle(app, pilot)
        assert isinstance(app.screen, ErrorDialog) and "lock" in str(app.screen.query_one("#text").render())
        await pilot.press("enter")
        await go(app, pilot, "fit")
        for typed in ("../../x", "a/b", ".hidden"):              # a typed name is one plain file name
            app.screen.query_one("#name", Input).value = typed
            await pilot.press("w")
            await settle(app, pilot)
            assert isinstance(app.screen, ErrorDialog) and "cannot name a file" in \
                str(app.screen.query_one("#text").render())
            await pilot.press("enter")
            await pilot.pause()
            assert app.screen.query_one("#name", Input).has_focus           # back in the field to fix the name
            app.screen.query_one("#table").focus()                          # (tab back, as the field says)
        app.screen.query_one("#name", Input).value = ""
        await pilot.press("w")                                    # fitting only reads the session
        await settle(app, pilot)
        assert (tmp_path / "profiles" / "s.toml").exists() and not isinstance(app.screen, ErrorDialog)
        assert sorted(p.name for p in tmp_path.rglob("*.toml") if "sessions" not in p.parts) == ["s.toml"]
    app.bench.close()


async def test_after_naming_a_session_the_keys_work_again_and_connect_says_so(tmp_path):
    app = app_on(tmp_path)
    async with app.run_test(size=(80, 24)) as pilot:
        await settle(app, pilot)
        field = app.screen.query_one("#new-session", Input)
        field.focus()
        await pilot.press(*"day2", "enter")
        await settle(app, pilot)
        assert app.bench.session_dir.name == "day2" and field.value == "" and not field.has_focus
        await pilot.press("c")
        await settle(app, pilot)
        assert "connected: simulated MG400 (seed 0)" in log_text(app)
        await pilot.press("right_square_bracket")                     # not typed into the field
        await pilot.pause()
        assert app.current_step == "jog"
        await pilot.press("ctrl+q")
    app.bench.close()


async def test_opening_the_app_makes_no_session_until_a_step_writes_and_the_last_one_is_reopened(tmp_path,
                                                                                                monkeypatch):
    from mgtui.cli.app import SESSIONS
    from mgtui.storage.session import latest_gathering

    app = app_on(tmp_path)
    async with app.run_test(size=(80, 24)) as pilot:
        await settle(app, pilot)
        await pilot.press("c")                                        # connecting writes nothing either
        await settle(app, pilot)
        assert not (tmp_path / "sessions" / "s").exists() and app.bench.status()["station"].done
        assert "new — made when a step first writes" in str(app.screen.query_one("#facts").render())
        await go(app, pilot, "frame")
        await pilot.press("f")
        await settle(app, pilot)
        await pilot.press("ctrl+q")
    app.bench.close()
    assert (tmp_path / "sessions" / "s" / "journal.jsonl").exists()
    monkeypatch.chdir(tmp_path)
    assert latest_gathering(SESSIONS) == SESSIONS / "s"


async def test_the_gather_step_takes_several_planes_and_the_fit_step_then_offers_trilinear(tmp_path):
    app = app_on(tmp_path, settings=GatherSettings(cols=5, rows=4, frame_approaches=1), step="gather")
    async with app.run_test(size=(80, 24)) as pilot:
        await settle(app, pilot)
        field = app.screen.query_one("#planes", Input)
        await refused_in_field(app, pilot, field, (("10,0", "from the lowest up"), ("0,1e308", "out of range")))
        field.focus()
        field.value = "0,10"
        await pilot.press("enter")
        await settle(app, pilot)
        assert "planes +0, +10 mm" in str(app.screen.query_one("#facts").render())
        await go(app, pilot, "frame")
        await pilot.press("f")                                      # the session is made here, on two planes
        await settle(app, pilot)
        assert app.bench.session.manifest.gather.planes_dz_mm == (0.0, 10.0)
        await go(app, pilot, "gather")
        field = app.screen.query_one("#planes", Input)
        field.focus()
        field.value = "0,5,10"                                      # still no point: may change
        await pilot.press("enter")
        await settle(app, pilot)
        assert app.bench.session.manifest.gather.planes_dz_mm == (0.0, 5.0, 10.0)
        await pilot.press("g")
        await settle(app, pilot)
        assert len(app.bench.session.records(Point)) == 60
        assert not field.display                                    # now fixed: the field is gone
        with pytest.raises(MgtuiError, match="fixed now"):
            gather.set_plan(app.bench.session, planes_dz_mm=(0.0,))
        await go(app, pilot, "fit")
        assert "trilinear" in app.screen.models and "bilinear" not in app.screen.models
        await pilot.press("ctrl+q")
    app.bench.close()


async def test_the_station_step_renames_and_deletes_sessions_and_nothing_is_destroyed(tmp_path):
    from conftest import sim_session

    for name in ("old", "s", "s-2", "s-verify-20261224-010203"):        # s-2: another session, not s's own
        cell, session = sim_session(tmp_path / "sessions" / name)
        session.close()
        cell.close()
    (tmp_path / "sessions" / "s-report").mkdir()
    (tmp_path / "sessions" / "s-report" / "index.html").write_text("the record")
    app = app_on(tmp_path)                                            # works on sessions/s
    async with app.run_test(size=(80, 24)) as pilot:
        await settle(app, pilot)
        rows = [i.path.name for i in app.bench.known_sessions]
        table = app.screen.query_one("#sessions")
        table.move_cursor(row=rows.index("s"))
        await pilot.press("n")
        field = app.screen.query_one("#new-session", Input)
        assert field.has_focus and "rename s to" in field.placeholder
        await pilot.press(*"old", "enter")                            # taken: refused, nothing changed
        await settle(app, pilot)
        assert isinstance(app.screen, ErrorDialog) and "already exists" in str(app.screen.query_one("#text").render())
        await pilot.press("escape")
        table.move_cursor(row=[i.path.name for i in app.bench.known_sessions].index("s"))
        await pilot.press("n", *"day1", "enter")
        await settle(app, pilot)
        assert app.bench.session_dir.name == "day1" and (tmp_path / "sessions" / "day1" / "manifest.toml").exists()
        assert not (tmp_path / "sessions" / "s").exists() and "renamed s to day1" in log_text(app)
        assert sorted(p.name for p in (tmp_path / "sessions").iterdir()) == [      # its record went with it
            "day1", "day1-report", "day1-verify-20261224-010203", "old", "s-2"]
        table.move_cursor(row=[i.path.name for i in app.bench.known_sessions].index("old"))
        await pilot.press("d")
        await pilot.pause()
        assert isinstance(app.screen, ConfirmDialog)
        await pilot.press("y")
        await settle(app, pilot)
        assert sorted(i.path.name for i in app.bench.known_sessions) == ["day1", "day1-verify-20261224-010203", "s-2"]
        [aside] = (tmp_path / "sessions" / ".deleted").iterdir()
        assert aside.name.startswith("old-") and (aside / "journal.jsonl").exists()
        await pilot.press("ctrl+q")
    app.bench.close()


async def test_the_overview_lists_every_step_with_its_verdict_or_what_is_left(tmp_path):
    app = gathered_app(tmp_path, "fit")
    async with app.run_test(size=(80, 24)) as pilot:
        await settle(app, pilot)
        await pilot.press("f2")
        await pilot.pause()
        assert isinstance(app.screen, HelpDialog)
        shown = str(app.screen.query_one("VerticalScroll Static").render())
        lines = [line for line in shown.splitlines() if line.strip()]
        text = " ".join(shown.split())
        assert lines[0].startswith("✓ station simulated MG400") and "✓ gather all 24 points gathered" in text
        assert "· repeat 24 returns left (r)," in text                # with the robot time, if the journal tells it
        assert "· tcp not run yet — 19 landings" in text and "· verify not run yet — 13 landings" in text
        assert "· test not run yet — 50 landings" in text                # its origin, then every dot twice
        assert all(any(label in line for line in lines) for _, label in app.step_labels())
        await pilot.press("escape")
        await pilot.press("equals_sign")                                  # = too, for terminals without F2
        await pilot.pause()
        assert isinstance(app.screen, HelpDialog)
        await pilot.press("escape", "ctrl+q")
    app.bench.close()


async def test_a_dial_session_opened_from_the_list_is_refused_by_name_and_a_profiled_session_keeps_its_name(
        tmp_path):
    from conftest import sim_session
    from test_comparator import comparator_cell

    cell, session = comparator_cell(tmp_path / "sessions" / "s-comparator")
    session.close()
    cell.close()
    cell, session = sim_session(tmp_path / "sessions" / "s")
    session.close()
    cell.close()
    (tmp_path / "profiles").mkdir()
    (tmp_path / "profiles" / "s.toml").write_text("a profile")
    app = app_on(tmp_path)
    async with app.run_test(size=(80, 24)) as pilot:
        await settle(app, pilot)
        names = [i.path.name for i in app.bench.known_sessions]
        table = app.screen.query_one("#sessions")
        table.focus()
        table.move_cursor(row=names.index("s-comparator"))
        await pilot.press("enter")
        await settle(app, pilot)
        assert isinstance(app.screen, ErrorDialog) and "a dial-test session, not a gathering" in str(
            app.screen.query_one("#text").render())
        await pilot.press("enter")
        for _ in range(len(NAMES)):                                  # every step shows it, none crashes
            await pilot.press("right_square_bracket")
            await pilot.pause()
        assert not isinstance(app.screen, ErrorDialog)
        await go(app, pilot, "station")
        table = app.screen.query_one("#sessions")
        table.move_cursor(row=[i.path.name for i in app.bench.known_sessions].index("s"))
        await pilot.press("n", *"day1", "enter")
        await settle(app, pilot)
        assert isinstance(app.screen, ErrorDialog) and "its profile" in str(app.screen.query_one("#text").render())
        assert (tmp_path / "sessions" / "s").is_dir()
        await pilot.press("enter", "ctrl+q")
    app.bench.close()


def test_the_heat_map_reads_in_sixteen_colours_or_none():
    """Each cell's glyph is its size in quarters of the scale and its colour its sign, with a legend
    saying so: a 16-colour terminal (or none) shows eight levels, not four shades of a gradient."""
    from rich.console import Console

    from mgtui.tui.widgets import heat_text

    values = [-1.0, -0.7, -0.45, -0.2, 0.2, 0.45, 0.7, 1.0]
    points = [(0, (col, 0), (0.5 * v, 0.0, 0.0)) for col, v in enumerate(values)]
    console = Console(color_system="standard", width=80, record=True, force_terminal=True)
    console.print(heat_text(len(values), 1, points, "x"))
    ansi = console.export_text(styles=True, clear=False)
    shown = console.export_text()
    assert shown.splitlines()[0] == "".join(2 * g for g in "█▓▒░░▒▓█") + " x -0.50 █▓▒░░▒▓█ +0.50 mm"
    assert "\x1b[94m" in ansi and "\x1b[31m" in ansi              # bright blue and red: 16-colour codes
    console.print(heat_text(2, 1, [(0, (0, 0), (0.1, 0.0, 0.0)), (0, (1, 0), (0.0, 0.0, -0.4))], "total"))
    assert console.export_text() == "░░██ total 0 ░▒▓█ 0.40 mm\n"       # the total: size only, 0 to its largest


async def test_esc_in_an_export_field_says_and_does_back_to_the_keys(tmp_path):
    from textual.widgets import Footer, Input

    app = app_on(tmp_path, step="export")
    async with app.run_test(size=(80, 24)) as pilot:
        await settle(app, pilot)
        app.screen.query_one(Footer)
        shown = {b.binding.description for b in app.screen.active_bindings.values() if b.enabled}
        assert "Back to keys" not in shown and "Stop" not in shown                # nothing to stop or leave
        await pilot.press("tab")
        await pilot.pause()
        assert isinstance(app.focused, Input)
        shown = {b.binding.description for b in app.screen.active_bindings.values() if b.enabled}
        assert "Back to keys" in shown and "Stop" not in shown
        await pilot.press("escape")
        await pilot.pause()
        assert not isinstance(app.focused, Input)
        await pilot.press("ctrl+q")
    app.bench.close()


async def test_the_export_step_says_when_the_report_is_older_than_what_it_records(tmp_path):
    import os

    app = gathered_app(tmp_path, "export")
    async with app.run_test(size=(80, 24)) as pilot:
        await settle(app, pilot)
        await pilot.press("r")
        await settle(app, pilot)
        facts = " ".join(str(app.screen.query_one("#facts").render()).split())
        assert "s-report/index.html" in facts and "older" not in facts
        journal = tmp_path / "sessions" / "s" / "journal.jsonl"
        later = (tmp_path / "sessions" / "s-report" / "index.html").stat().st_mtime + 5
        os.utime(journal, (later, later))                              # e.g. a verify or a test since
        await go(app, pilot, "verify")
        await go(app, pilot, "export")
        await settle(app, pilot)
        facts = " ".join(str(app.screen.query_one("#facts").render()).split())
        assert "older than what it records — r writes it again" in facts
        await pilot.press("ctrl+q")
    app.bench.close()


async def test_the_session_not_yet_written_is_listed_and_renamed_without_a_folder(tmp_path):
    app = app_on(tmp_path)
    async with app.run_test(size=(80, 24)) as pilot:
        await settle(app, pilot)
        [first] = app.bench.known_sessions
        assert first.path.name == "s" and first.holds.startswith("new")
        await pilot.press("d")                                              # nothing to delete: said, not asked
        await pilot.pause()
        assert not isinstance(app.screen, ConfirmDialog)
        await pilot.press("n", *"day2", "enter")
        await settle(app, pilot)
        assert app.bench.session_dir.name == "day2" and not (tmp_path / "sessions").exists()
        assert [i.path.name for i in app.bench.known_sessions] == ["day2"]
        await pilot.press("ctrl+q")
    app.bench.close()


async def test_b_at_the_first_reading_after_the_zero_types_the_zero_again(tmp_path):
    from mgtui.storage.records import DialZero

    app = app_on(tmp_path, Simulator(seed=0), station=Station(plate=PlateConfig(cols=2, rows=1)), step="comparator")
    typed = ["0.2", "b", "0", "1.5"]                    # a wrong zero, back, the zero again, the first reading
    prompts = []
    async with app.run_test(size=(80, 24)) as pilot:
        await settle(app, pilot)
        await pilot.press("m", "k")
        while typed:
            await pilot.pause(0.01)
            if app.screen.has_class("asking"):
                prompts.append(str(app.screen.query_one("#question-text", Label).render()))
                app.screen.query_one("#answer", Input).value = typed.pop(0)
                await pilot.press("enter")
        while not app.screen.has_class("asking"):
            await pilot.pause(0.05)
        await pilot.press("escape")
        await settle(app, pilot)
        assert "again, the zero" in prompts[2] and "was 0.2" in prompts[2], prompts
        assert "the zero now 0" in prompts[3], prompts
        s = app.bench.comparator_session
        assert [z.raw_mm for z in s.records(DialZero)] == [0.2, 0.0]
        first = s.records(Reading)[0]
        assert first.zero_mm == 0.0 and first.pressed_mm == pytest.approx(1.5)
    app.bench.close()


async def test_the_gather_step_takes_a_subset_of_the_dots(tmp_path):
    app = app_on(tmp_path, settings=GatherSettings(cols=7, rows=5, frame_approaches=1), step="gather")
    async with app.run_test(size=(80, 24)) as pilot:
        await settle(app, pilot)
        field = app.screen.query_one("#dots", Input)
        await refused_in_field(app, pilot, field, (("every x", "not a plan"),
                                                   ("every 9", "each step must be 1 to the board's")))
        field.focus()
        field.value = "about 12"                                     # every 2nd dot, 4 × 3
        await pilot.press("enter")
        await settle(app, pilot)
        assert "every 2nd dot: 4 × 3 = 12 dots at 30 × 30 mm" in str(app.screen.query_one("#facts").render())
        await pilot.press("g")
        await settle(app, pilot)
        assert sorted(p.dot for p in app.bench.session.records(Point)) == [(c, r) for c in (0, 2, 4, 6)
                                                                          for r in (0, 2, 4)]
        assert "all 12 points gathered" in str(app.screen.query_one("#verdict").render())
        await pilot.press("ctrl+q")
    app.bench.close()


async def test_the_gather_step_gathers_to_a_target(tmp_path):
    station = Station(board=BoardConfig(cols=9, rows=5, target_mm=1.0))      # the station file's target
    app = app_on(tmp_path, settings=GatherSettings(cols=9, rows=5, frame_approaches=1), station=station, step="gather")
    async with app.run_test(size=(80, 24)) as pilot:
        await settle(app, pilot)
        assert "target 1 mm mean error" in str(app.screen.query_one("#facts").render())
        field = app.screen.query_one("#dots", Input)
        await refused_in_field(app, pilot, field, (("to -1", "above 0"),))
        field.value = "to 1"                                          # typed again, as the station file has it
        await pilot.press("enter")
        await pilot.press("g")
        await settle(app, pilot)
        assert app.bench.session.manifest.gather.every == (4, 4) and len(app.bench.session.records(Point)) == 6 + 6
        assert re.search(r"gathered to 1 mm: every 4, 6 dots; [a-z-]+ checked on dots between", log_text(app))
        verdict = str(app.screen.query_one("#verdict").render())       # why it stopped, after the log has scrolled
        assert re.search(r"gathered to 1 mm: every 4th dot, 6 points; [a-z-]+ checked 0\.\d{3} mm on \d dots between",
                         verdict), verdict
        await pilot.press("ctrl+q")
    app.bench.close()
