"""The app's steps in order: one screen each (`mgtui --sim --step NAME` opens one). Adding a step
is its screen module and one line here."""

from __future__ import annotations

from typing import NamedTuple

from mgtui.tui.screens.camera import OrientScreen, TcpScreen
from mgtui.tui.screens.comparator import ComparatorScreen
from mgtui.tui.screens.gathering import FrameScreen, GatherScreen, RepeatabilityScreen
from mgtui.tui.screens.jog import JogScreen
from mgtui.tui.screens.results import ExportScreen, FitScreen, MovedBoardScreen
from mgtui.tui.screens.station import StationScreen
from mgtui.tui.screens.verify import VerifyScreen


class Step(NamedTuple):
    name: str
    label: str
    """How the step bar names it (short: the bar fits 80 columns)."""
    screen: type


STEPS = (Step("station", "station", StationScreen), Step("jog", "jog", JogScreen),
         Step("orient", "orient", OrientScreen), Step("tcp", "tcp", TcpScreen), Step("frame", "frame", FrameScreen),
         Step("gather", "gather", GatherScreen), Step("repeatability", "repeat", RepeatabilityScreen),
         Step("fit", "fit", FitScreen), Step("test", "test", MovedBoardScreen),
         Step("comparator", "dial", ComparatorScreen), Step("export", "export", ExportScreen),
         Step("verify", "verify", VerifyScreen))

NAMES = tuple(s.name for s in STEPS)
