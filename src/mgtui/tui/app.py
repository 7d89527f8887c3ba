"""`mgtui --sim` / `mgtui --host H`: the guided terminal app. 80×24 friendly, keyboard only.

One screen per step (tui/steps.py) over one workbench (the cell, the sessions, the profile);
the step bar shows where you are, what is done and what is next; `[` and `]` move between
steps, F1 explains the one on screen, ctrl+q quits (the caller closes the bench: the robot is
left stopped and every link released). SIGTERM and SIGHUP (a closed terminal) quit the same way,
with exit status 128 + the signal's number, after removing any output half-written.

Once the screens are up, the cyclic garbage collector is told to leave them alone (gc.freeze):
its full passes over the app's long-lived objects stalled the event loop for ~0.1 s mid-run.
"""

from __future__ import annotations

import asyncio
import gc
import signal
import time
import traceback
from pathlib import Path

from rich.text import Text
from textual.app import App
from textual.binding import Binding

from mgtui.cell import Target
from mgtui.errors import MgtuiError
from mgtui.escaping import one_line
from mgtui.station import Station
from mgtui.storage.atomic import remove_temporaries, write_text_atomic
from mgtui.storage.manifest import GatherSettings
from mgtui.tui.bench import Workbench
from mgtui.tui.dialogs import ConfirmDialog
from mgtui.tui.person import TuiPerson
from mgtui.tui.steps import NAMES, STEPS


class MgtuiApp(App):
    TITLE = "mgtui"
    ENABLE_COMMAND_PALETTE = False
    BINDINGS = [Binding("ctrl+q", "quit", "Quit", priority=True)]

    def __init__(self, target: Target, station: Station, session_dir: Path, settings: GatherSettings | None = None,
                 person: TuiPerson | None = None, profiles_dir: Path = Path("profiles"), step: str = "station") -> None:
        """`settings`: the gathering for a new session (an existing one keeps its own)."""
        super().__init__()
        if step not in NAMES:
            raise ValueError(f"unknown step {step!r}")
        self.bench = Workbench(target, station, Path(session_dir), settings or station.gather_settings(),
                               person or TuiPerson(), profiles_dir)
        self.first_step = step

    def on_mount(self) -> None:
        for sig in (signal.SIGTERM, signal.SIGHUP):        # kill's default; a closed terminal or SSH link
            asyncio.get_running_loop().add_signal_handler(sig, self._terminated, sig)
        for s in STEPS:
            self.install_screen(s.screen(), name=s.name)
        self.push_screen(self.first_step)
        self.call_after_refresh(self._open_bench)
        self.call_after_refresh(gc.freeze)

    def on_unmount(self) -> None:
        for sig in (signal.SIGTERM, signal.SIGHUP):
            asyncio.get_running_loop().remove_signal_handler(sig)
        gc.unfreeze()

    def _open_bench(self) -> None:
        def work():
            try:
                self.bench.open()
            finally:
                self.bench.look()                       # the sessions are listed even when this one is not open
        self.step_screen().run_job(work)

    def step_screen(self):
        return self.get_screen(self.current_step)

    @property
    def current_step(self) -> str:
        name = getattr(self.screen, "STEP", "")
        return name if name in NAMES else self.first_step

    def step_labels(self) -> list[tuple[str, str]]:
        return [(s.name, s.label) for s in STEPS]

    def go_step(self, delta: int) -> None:
        k = (NAMES.index(self.current_step) + delta) % len(NAMES)
        self.switch_screen(NAMES[k])

    async def action_quit(self) -> None:
        """Quit; while a job runs, ask first (it stops after the current move, all recorded stays)."""
        busy = [name for name in NAMES if self.get_screen(name).busy]
        if not busy or isinstance(self.screen, ConfirmDialog):
            self._quit()
            return
        self.push_screen(ConfirmDialog(f"The {busy[0]} job is running. Stop it after the current move and quit? "
                                       "Everything recorded stays; the step's key goes on next time."),
                         lambda yes: self._quit() if yes else None)

    def _quit(self) -> None:
        for name in NAMES:
            self.get_screen(name).stop()
        self.exit()

    def _handle_exception(self, error: Exception) -> None:
        """An exception no screen handled: the app ends with status 1 and a short message naming the
        file that holds the full traceback (not a screenful of locals on the technician's terminal)."""
        first = self._exception is None
        super()._handle_exception(error)                 # sets the status, stops the app, queues Textual's traceback
        if not first:
            return
        name = Path(f"mgtui-crash-{time.strftime('%Y%m%d-%H%M%S')}.txt")
        said = f"mgtui: internal error (please report it): {type(error).__name__}: {one_line(error)[:200]}"
        try:
            write_text_atomic(name, f"{said}\n\n{''.join(traceback.format_exception(error))}", replace=False)
        except (MgtuiError, OSError):
            self._exit_renderables.insert(0, Text(f"{said}. The report could not be written; the traceback "
                                                  "follows. Everything recorded is kept."))
            return
        self._exit_renderables[:] = [Text(f"{said}. The full report is in {name.resolve()}: attach it. "
                                          "Everything recorded is kept.")]

    def _terminated(self, sig: int) -> None:
        remove_temporaries()
        for name in NAMES:
            self.get_screen(name).stop()
        self.exit(return_code=128 + sig)
