"""Each step's verdict at 80 × 24, passed and failed, and the overview of a commissioned cell, against
their accepted pictures (`pytest --snapshot-update` accepts a change after looking at it).

One commissioning is made once on the simulator through the CLI (gathering with repeatability, a
profile, a moved-board test, the dial test, a verification); each case copies it, changes the records
its step is judged on, and opens the app on that step."""

import shutil
from pathlib import Path

import numpy as np
import pytest
from test_tui_snapshots import finish

from mgtui.cell import Simulator
from mgtui.cli import main
from mgtui.core.mount_screws import MountScrews
from mgtui.procedures.orientation import verdict
from mgtui.station import Station
from mgtui.storage.records import TRAIN, BoardLanding, Frame, Orientation, Repeat, TcpMeasured, moved_board_phase
from mgtui.storage.session import Session, current_points
from mgtui.tui.app import MgtuiApp

HERE = Path("/tmp/mgtui-verdicts")
"""Where every case runs: the same absolute path on every machine (the screens show paths)."""
VERIFIED = "s-verify-20261224-120000"


@pytest.fixture(scope="module")
def commissioned(tmp_path_factory):
    """sessions/s gathered with repeatability and tested on a moved board, profiles/s.toml, its dial
    test and a verification (a second, after a knock, is made by the failing case)."""
    base = tmp_path_factory.mktemp("commissioned")
    s = base / "sessions"
    assert main(["gather", "--sim", "--session", str(s / "s"), "--repeatability"]) == 0
    assert main(["fit", str(s / "s"), "-o", str(base / "profiles" / "s.toml")]) == 0
    assert main(["test", "--sim", "--session", str(s / "s"), "--profile", str(base / "profiles" / "s.toml"),
                 "--name", "slid"]) == 0
    assert main(["comparator", "--sim", "--session", str(s / "s-comparator"), "--profile",
                 f"s={base / 'profiles' / 's.toml'}"]) == 0
    assert main(["verify", str(base / "profiles" / "s.toml"), "--sim", "--session", str(s / VERIFIED)]) == 0
    assert main(["fit", str(s / "s"), "-o", str(base / "auto.toml"), "--method", "auto"]) == 0   # beside, for fit
    return base


@pytest.fixture
def cell_as(commissioned, monkeypatch):
    """The commissioned cell copied to HERE, the app opened on one step after `change(journal)`."""
    apps = []

    def make(step: str, change=None, target=None) -> MgtuiApp:
        shutil.rmtree(HERE, ignore_errors=True)
        shutil.copytree(commissioned, HERE)
        monkeypatch.chdir(HERE)
        if change is not None:
            with Session.open("sessions/s") as journal:
                change(journal)
        apps.append(MgtuiApp(target or Simulator(seed=0), Station(), "sessions/s", profiles_dir="profiles", step=step))
        return apps[-1]

    yield make
    for app in apps:
        app.bench.close()
    shutil.rmtree(HERE, ignore_errors=True)


def _orientation(tx: float, ty: float, scatter: float):
    def change(journal):
        o = verdict(tx, ty, 0.05, "dot pattern", scatter, MountScrews())
        journal.append(Orientation(camera="simulated camera", method="dot pattern", tilt_x_deg=tx, tilt_y_deg=ty,
                                   threshold_deg=0.05, ok=o.ok, scatter_deg=scatter, advice=None if o.ok else o.advice))
    return change


def _tcp(residual_mm: float):
    def change(journal):
        journal.append(TcpMeasured(camera="simulated camera", tool_mm=(60.2, 4.3, 0.0), two_pose_mm=(60.9, 3.8),
                                   condition=2.4, residual_mm=(0.004, residual_mm, 0.006), poses=[]))
    return change


def _second_pass(miss_mm: float):
    """A second repeatability pass (r again once the first is done): the verdict judges it."""
    def change(journal):
        for p in current_points(journal, TRAIN):
            journal.append(Repeat(phase=TRAIN, pass_no=2, plane=p.plane, dot=p.dot, commanded_mm=p.commanded_mm,
                                  displacement_mm=(miss_mm, 0.0, 0.0)))
    return change


def _stretched_frame(journal):
    """The frame taught with its x dot 5 mm further out: the wrong dot, most likely."""
    f = journal.records(Frame, phase=TRAIN)[-1]
    o, x = np.array(f.origin_mm), np.array(f.x_point_mm)
    x = o + (x - o) * (1 + 5.0 / np.linalg.norm((x - o)[:2]))
    journal.append(Frame(phase=TRAIN, dots=f.dots, origin_mm=f.origin_mm, x_point_mm=tuple(float(v) for v in x),
                         angle_deg=f.angle_deg, r_deg=f.r_deg, height_ref_mm=f.height_ref_mm))


def _auto_profile(then=None):
    """The profile written with auto (it is judged on held-out points); then `then`."""
    def change(journal):
        shutil.copy(HERE / "auto.toml", HERE / "profiles" / "s.toml")
        if then is not None:
            then(journal)
    return change


def _exported(check: bool):
    def change(journal):
        assert main(["export-lua", "profiles/s.toml", "-o", "profiles/s-dobot"]) == 0
        if check:
            assert main(["export-lua", "profiles/s.toml", "--check", "-o", "profiles/s-dobot-check"]) == 0
    return change


def _moved_board(corrected_mm: float):
    def change(journal):
        for p in current_points(journal, TRAIN):
            for method, off in (("uncorrected", 1.2), ("corrected", corrected_mm)):
                journal.append(BoardLanding(phase=moved_board_phase("knocked"), dot=p.dot, method=method,
                                            desired_mm=p.desired_mm, commanded_mm=p.desired_mm,
                                            displacement_mm=(off, 0.0, 0.0)))
    return change


CASES = {
    "orient-pass": ("orient", _orientation(0.012, -0.021, 0.004)),
    "orient-fail": ("orient", _orientation(0.303, -0.212, 0.016)),
    "tcp-pass": ("tcp", _tcp(0.011)),
    "tcp-warn": ("tcp", _tcp(0.35)),
    "frame-pass": ("frame", None),
    "frame-warn": ("frame", _stretched_frame),
    "gather-pass": ("gather", None),
    "repeat-pass": ("repeatability", _second_pass(0.02)),
    "repeat-warn": ("repeatability", None),
    "repeat-fail": ("repeatability", _second_pass(0.3)),
    "fit-by-hand": ("fit", None),
    "fit-pass": ("fit", _auto_profile()),
    "fit-fail": ("fit", _auto_profile(_second_pass(0.005))),       # a profile far off an arm that repeats so well
    "test-pass": ("test", None),
    "test-fail": ("test", _moved_board(0.4)),
    "dial": ("comparator", None),
    "export-warn": ("export", _exported(check=False)),
    "export-pass": ("export", _exported(check=True)),
    "verify-pass": ("verify", None),
}


@pytest.mark.parametrize("case", CASES)
def test_each_steps_verdict(snap_compare, cell_as, case):
    step, change = CASES[case]
    assert snap_compare(cell_as(step, change), run_before=finish)


def test_a_verification_after_a_knock_fails(snap_compare, cell_as):
    def knocked(journal):
        assert main(["verify", "profiles/s.toml", "--sim", "--disturb", "0.3", "--session",
                     "sessions/s-verify-20261224-120500"]) == 3
    assert snap_compare(cell_as("verify", knocked), run_before=finish)


def test_the_overview_of_a_commissioned_cell(snap_compare, cell_as):
    async def overview(pilot):
        await finish(pilot)
        await pilot.press("f2")
        await finish(pilot)

    assert snap_compare(cell_as("export"), run_before=overview)


def test_the_overview_scrolled_to_its_end(snap_compare, cell_as):
    async def overview_end(pilot):
        await finish(pilot)
        await pilot.press("f2")
        await finish(pilot)
        await pilot.press("end")
        await finish(pilot)

    assert snap_compare(cell_as("export"), run_before=overview_end)
