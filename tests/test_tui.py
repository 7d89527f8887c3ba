"""The terminal app driven with Pilot at 80 × 24, keyboard only."""

from textual.widgets import DataTable, RichLog

from mgtui.devices.sim import SimFaults
from mgtui.procedures.sim_workflow import SimRun
from mgtui.tui.app import MgtuiApp
from mgtui.tui.dialogs import ErrorDialog


async def settle(app, pilot):
    await pilot.pause()
    await app.workers.wait_for_complete()
    await pilot.pause()


def small_app(tmp_path, **kw):
    return MgtuiApp(SimRun(tmp_path / "s", 0, **kw), profiles_dir=tmp_path / "profiles")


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
    assert len(app.gather.session.records("point")) == 286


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
        kept = len(app.gather.session.records("point"))
    assert kept > 0
    again = small_app(tmp_path)
    async with again.run_test(size=(80, 24)) as pilot:
        await settle(again, pilot)
        await pilot.press("g")
        await settle(again, pilot)
    assert len({tuple(p["dot"]) for p in again.gather.session.records("point")}) == 286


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
        assert not app.gather.busy and 0 < len(app.gather.session.records("point")) < 286
