"""The technician as the app stands in for them: poses taken on the jog screen, questions asked on
the screen that runs the job (the job's thread waits for the answer; Esc there stops the job)."""

from __future__ import annotations

import threading
from typing import Callable

from mgtui.cell import Person
from mgtui.errors import Cancelled, MgtuiError

Ask = Callable[[str, threading.Event], None]
"""Shows a question on the screen; sets the event once the answer is in `TuiPerson.answer`."""


class TuiPerson(Person):
    def __init__(self, origin=None, x_point=None) -> None:
        super().__init__(self._ask_on_screen, (origin, x_point), "the poses taken on the jog screen (o, x)")
        self._screen: Ask | None = None
        self._cancel: threading.Event | None = None
        self.answer = ""

    def take_pose(self, which: str, xyz: tuple[float, float, float]) -> None:
        """`which`: "origin" (over dot (0, 0)) or "x" (over the frame's x-axis dot)."""
        origin, x_point = self._poses
        self._poses = (xyz, x_point) if which == "origin" else (origin, xyz)

    @property
    def poses(self) -> tuple:
        return self._poses

    def attend(self, show: Ask | None, cancel: threading.Event | None = None) -> None:
        """The screen that asks the questions of the job it runs (None: nobody is asking)."""
        self._screen, self._cancel = show, cancel

    def _ask_on_screen(self, prompt: str) -> str:
        if self._screen is None:
            raise MgtuiError(f"this needs a person at the cell: {prompt}", "run the step from its screen")
        answered = threading.Event()
        self._screen(prompt, answered)
        while not answered.wait(0.05):
            if self._cancel is not None and self._cancel.is_set():
                raise Cancelled("cancelled", "everything measured so far is in the session; resume it to go on")
        return self.answer
