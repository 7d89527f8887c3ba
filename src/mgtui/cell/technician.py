"""The person at the cell: what mgtui cannot do itself and asks for.

`Technician` is what the steps ask of whoever stands at the cell; the simulator's own
(devices/sim/technician.py) does it all by itself; at a real cell `Person` answers through the
face: jogged poses given up front (`--origin`, `--x-point`), prompts answered with `ask`.
"""

from __future__ import annotations

from typing import Callable, Protocol

from mgtui.core.kinematics import Pose
from mgtui.core.mount_screws import ScrewTurn
from mgtui.errors import MgtuiError

GAUGE_MOUNTINGS = {"side": "horizontally, plunger along the flange's x", "top": "raised, plunger pointing down"}


class Technician(Protocol):
    def frame_poses(self, dots, z_mm: float, r_deg: float) -> tuple[Pose, Pose | None]:
        """Rough poses (a millimetre or so) with the camera over a frame's origin dot and its
        x-axis dot (None when the frame has no x-axis dot)."""

    def orientation_pose(self, method: str, z_mm: float) -> Pose | None:
        """Where the camera was jogged for the orientation check (over the middle of a cell
        for the dot pattern, over a dot for two heights); None: where it is now."""

    def adjust_mount(self, turns: list[ScrewTurn]) -> None:
        """Turn the camera mount's screws as the last orientation check said."""

    def move_board(self, first_time: bool) -> None:
        """Put the board where a test on a moved board wants it (asked once per test)."""

    def board_as_gathered(self) -> None:
        """Put the board back where it was gathered (asked once per verification)."""

    def mount_gauge(self, kind: str) -> None:
        """Re-mount the dial gauge for `kind` ("side" or "top") before it is needed."""

    def read_dial(self, prompt: str) -> str:
        """A reading typed in from the gauge (empty: skip it)."""


XYZ = tuple[float, float, float]


class Person:
    """A technician at a real cell. `ask(prompt)` returns what they typed (None: nobody to ask);
    `frame_poses` are the jogged positions over the origin dot and the x-axis dot (either may be
    None), if given; `how_to_give_poses` says how to give them (e.g. "--origin and --x-point")."""

    def __init__(self, ask: Callable[[str], str] | None = None,
                 frame_poses: tuple[XYZ | None, XYZ | None] = (None, None),
                 how_to_give_poses: str = "the jogged poses") -> None:
        self.ask, self._poses, self.how = ask, frame_poses, how_to_give_poses

    def frame_poses(self, dots, z_mm: float, r_deg: float) -> tuple[Pose, Pose | None]:
        origin, x_point = self._poses
        if origin is None or (dots[1] is not None and x_point is None):
            x_dot = f" and over dot {tuple(dots[1])}" if dots[1] is not None else ""
            raise MgtuiError(f"the frame needs rough poses over dot {tuple(dots[0])}{x_dot}",
                             f"jog the camera over them with the pendant and give {self.how}")
        return Pose(*origin, r_deg), (None if dots[1] is None else Pose(*x_point, r_deg))

    def orientation_pose(self, method: str, z_mm: float) -> None:
        return None

    def adjust_mount(self, turns: list[ScrewTurn]) -> None:
        """Nothing to ask: the person turned them by hand before asking for the next check."""

    def move_board(self, first_time: bool) -> None:
        if first_time:
            self._prompt("move the board to where it is to be tested, then press Enter")

    def board_as_gathered(self) -> None:
        self._prompt("put the board where it was when the profile was gathered, then press Enter")

    def mount_gauge(self, kind: str) -> None:
        self._prompt(f"mount the dial gauge {GAUGE_MOUNTINGS[kind]}, then press Enter")

    def read_dial(self, prompt: str) -> str:
        return self._prompt(prompt)

    def _prompt(self, text: str) -> str:
        if self.ask is None:
            raise MgtuiError(f"this needs a person at the cell: {text}", "run it where someone can answer")
        return self.ask(text)
