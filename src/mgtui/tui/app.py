"""`mgtui --sim` / `mgtui --host H`: the terminal app. 80×24 friendly, keyboard only, ctrl+q quits.

The app holds no state of its own: each screen owns its workers, its cell and its session.
Later screens (camera set-up, TCP, comparator) join the gathering screen here.
"""

from __future__ import annotations

from pathlib import Path

from textual.app import App
from textual.binding import Binding

from mgtui.cell import Person, Target
from mgtui.station import Station
from mgtui.storage.manifest import GatherSettings
from mgtui.tui.gather_screen import GatherScreen


class MgtuiApp(App):
    TITLE = "mgtui"
    BINDINGS = [Binding("ctrl+q", "quit", "Quit", priority=True)]

    def __init__(self, target: Target, station: Station, session_dir: Path, settings: GatherSettings | None = None,
                 person: Person | None = None, profiles_dir: Path = Path("profiles")) -> None:
        """`settings`: the gathering for a new session (an existing one keeps its own)."""
        super().__init__()
        self.gather = GatherScreen(target, station, Path(session_dir), settings or station.gather_settings(),
                                   person, profiles_dir)

    def on_mount(self) -> None:
        self.push_screen(self.gather)

    async def action_quit(self) -> None:
        self.gather.stop()
        self.exit()
