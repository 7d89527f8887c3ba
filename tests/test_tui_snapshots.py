"""Every screen at 80 × 24 against its accepted picture (`pytest --snapshot-update` accepts a
change after looking at it: the pictures are in __snapshots__/, open them in a browser)."""

import shutil
from pathlib import Path

import pytest
from textual.worker import WorkerFailed

from mgtui.cell import Simulator
from mgtui.devices.sim import SimFaults
from mgtui.station import PlateConfig, Station
from mgtui.storage.manifest import GatherSettings
from mgtui.tui.app import MgtuiApp
from mgtui.tui.steps import NAMES

SMALL = GatherSettings(cols=6, rows=4, frame_approaches=2)


@pytest.fixture
def app_here(monkeypatch):
    """An app on simulated robot 0 working in a fresh directory with the same path on every run and
    machine, whatever TMPDIR says (the export step shows absolute paths)."""
    here = Path("/tmp/mgtui-snapshots")
    shutil.rmtree(here, ignore_errors=True)
    here.mkdir()
    monkeypatch.chdir(here)
    apps = []

    def make(step: str, target=None) -> MgtuiApp:
        apps.append(MgtuiApp(target or Simulator(seed=0), Station(plate=PlateConfig(cols=2, rows=1)), "sessions/s", SMALL,
                             profiles_dir="profiles", step=step))
        return apps[-1]

    yield make
    for app in apps:
        app.bench.close()
    shutil.rmtree(here, ignore_errors=True)


async def finish(pilot) -> None:
    """Wait for the screen's job; a failing one shows its dialog."""
    await pilot.pause()
    try:
        await pilot.app.workers.wait_for_complete()
    except WorkerFailed:
        pass
    for _ in range(3):                  # the job's last message, then what it writes, then the redraw
        await pilot.pause()


async def press_and_finish(pilot, *keys: str) -> None:
    await finish(pilot)
    for key in keys:
        await pilot.press(key)
        await finish(pilot)


@pytest.mark.parametrize("step", NAMES)
def test_each_step_as_it_opens(snap_compare, app_here, step):
    assert snap_compare(app_here(step), run_before=finish)


def test_gather_after_a_small_grid(snap_compare, app_here):
    assert snap_compare(app_here("gather"), run_before=lambda pilot: press_and_finish(pilot, "g"))


def test_help(snap_compare, app_here):
    assert snap_compare(app_here("jog"), run_before=lambda pilot: press_and_finish(pilot, "f1"))


def test_a_fault_dialog(snap_compare, app_here):
    """The link drops while the frame is taught (before any point: the heat map, redrawn a few
    times a second, stays out of the picture)."""
    app = app_here("gather", Simulator(seed=0, faults=SimFaults(link_drop_after_moves=3)))
    assert snap_compare(app, run_before=lambda pilot: press_and_finish(pilot, "g"))


def test_the_comparator_asking_for_a_typed_reading(snap_compare, app_here):
    async def to_first_question(pilot):
        await press_and_finish(pilot, "m")
        await pilot.press("k")
        while not pilot.app.screen.has_class("asking"):
            await pilot.pause(0.05)

    assert snap_compare(app_here("comparator"), run_before=to_first_question)
