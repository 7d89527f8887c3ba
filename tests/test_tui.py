"""The terminal app driven with Pilot at 80 × 24, keyboard only."""

from conftest import settle
from textual.widgets import DataTable, RichLog

from mgtui.cell import Simulator
from mgtui.devices.sim import SimFaults
from mgtui.station import Station
from mgtui.storage.records import Point
from mgtui.tui.app import MgtuiApp
from mgtui.tui.dialogs import ErrorDialog


def small_app(tmp_path, **kw):
    return MgtuiApp(Simulator(seed=0, **kw), Station(), tmp_path / "s", profiles_dir=tmp_path / "profiles")


async def test_gather_then_fit_and_export(tmp_path):
    app = small_app(tmp_path)
    async with app.run_test(size=(80, 24)) as pilot:
        await settle(app, pilot)
        assert "g gathers the board" in str(app.gather.query_one("#status").render())
        await pilot.press("g")
        await settle(app, pilot)
        table = app.gather.query_one("#results", DataTable)
        assert table.row_count == 3 and table.has_class("shown")
        log = app.gather.query_one("#log", RichLog)
        assert any("dot (25, 10)" in str(line.text) for line in log.lines)
        await pilot.press("r")
        await settle(app, pilot)
        assert table.row_count == 6
        await pilot.press("f")
        await settle(app, pilot)
        assert app.gather.exported == tmp_path / "profiles" / "s.toml" and app.gather.exported.exists()
    assert len(app.gather.session.records(Point)) == 286


async def test_a_robot_fault_opens_a_dialog_and_resuming_keeps_the_points(tmp_path):
    app = small_app(tmp_path, faults=SimFaults(link_drop_after_moves=400))
    async with app.run_test(size=(80, 24)) as pilot:
        await settle(app, pilot)
        await pilot.press("g")
        await settle(app, pilot)
        assert isinstance(app.screen, ErrorDialog)
        assert "link dropped" in str(app.screen.query_one("#text").render())
        await pilot.press("g")                       # keys go to the dialog, not to the robot
        assert isinstance(app.screen, ErrorDialog)
        await pilot.press("enter")
        await pilot.pause()
        assert not isinstance(app.screen, ErrorDialog)
        kept = len(app.gather.session.records(Point))
        await pilot.press("g")                       # going on reconnects the dropped link
        await settle(app, pilot)
        assert not isinstance(app.screen, ErrorDialog)
    assert 0 < kept < 286 and len({p.dot for p in app.gather.session.records(Point)}) == 286


async def test_escape_cancels_a_running_gathering(tmp_path):
    app = small_app(tmp_path, seconds_per_move=0.002)
    async with app.run_test(size=(80, 24)) as pilot:
        await settle(app, pilot)
        await pilot.press("g")
        await pilot.pause(0.5)
        await pilot.press("escape")
        await settle(app, pilot)
        log = app.gather.query_one("#log", RichLog)
        assert any("cancelled" in str(line.text) for line in log.lines)
        assert not app.gather.busy and 0 < len(app.gather.session.records(Point)) < 286


async def test_after_a_dropped_link_the_app_reconnects_when_asked_to_go_on(tmp_path):
    from mgtui.cell import FakeCell
    from mgtui.devices.mg400.fake import FakeFaults
    from mgtui.storage.manifest import GatherSettings

    target = FakeCell(fake_faults=FakeFaults(drop_dashboard_after=100))       # after the frame, mid-grid
    app = MgtuiApp(target, Station(), tmp_path / "s", GatherSettings(cols=6, rows=4), profiles_dir=tmp_path)
    async with app.run_test(size=(80, 24)) as pilot:
        await settle(app, pilot)
        await pilot.press("g")
        await settle(app, pilot)
        assert isinstance(app.screen, ErrorDialog) and "dashboard" in str(app.screen.query_one("#text").render())
        kept = len(app.gather.session.records(Point))
        await pilot.press("enter")
        await pilot.press("g")
        await settle(app, pilot)
        assert not isinstance(app.screen, ErrorDialog) and "fake cell" in app.gather.sub_title
        assert 0 < kept < 24 and len(app.gather.session.records(Point)) == 24
