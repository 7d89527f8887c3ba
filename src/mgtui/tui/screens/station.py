"""Step `station`: which cell, its state, the station file, and the session worked on."""

from __future__ import annotations

from textual import on
from textual.app import ComposeResult
from textual.binding import Binding
from textual.widgets import DataTable, Input

from mgtui.cell import FakeCell, Mg400, Simulator
from mgtui.errors import MgtuiError
from mgtui.escaping import file_name
from mgtui.station import DEFAULT_PATH, keep_station
from mgtui.storage.session import new_session_path
from mgtui.tui.bench import NOT_WRITTEN
from mgtui.tui.dialogs import ErrorDialog
from mgtui.tui.messages import JobDone
from mgtui.tui.screens.base import StepScreen
from mgtui.tui.widgets import plain_cell


class StationScreen(StepScreen):
    STEP, TITLE = "station", "the cell and the session"
    KEYS = "c connect · e enable · a alarm · l/w load/write mgtui.toml · n/d rename/delete"
    HELP = """\
The cell mgtui works on and the session it journals into.

Robot: the simulator (type `sim` in the robot field), a fake cell behind the real clients
(`fake`), or an MG400's address (its ports, camera and dial gauge come from the station file
mgtui.toml). The state line says whether it is connected and enabled, and names an alarm with
the controller's id and meaning.

Keys
  c      connect (again): after a dropped link, or to read the state
  e      enable the arm (asks first)
  a      clear the alarm once its cause is fixed (asks first; an
         emergency stop cannot be cleared from here)
  l      load the station file again (after editing it)
  w      write the station file with the values in use (asks first)
  Enter  on a session in the list: open it (a gathering resumes
         where it stopped)
  n      rename the session under the cursor (type the new name
         in the field below, Enter)
  d      delete the session under the cursor (asks first; it is set
         aside in sessions/.deleted, from where it can be moved back)
  tab    to the robot field (Enter applies it) or the new-session
         field (a name, Enter)
  [ ]    previous / next step; F1 this help
  ctrl+q quit (the robot is left stopped)

Every session is a directory: manifest.toml and journal.jsonl; nothing measured is lost. A new
session is made when a step first writes into it; the app reopens the one written last."""
    DEFAULT_CSS = StepScreen.DEFAULT_CSS + """
    StationScreen #sessions { height: 6; }
    StationScreen Input { margin: 0 1; width: 1fr; }
    """
    BINDINGS = [Binding("c", "connect", "Connect"), Binding("e", "enable", "Enable"),
                Binding("a", "clear_alarm", "Alarm"), Binding("l", "load_station", "Load", show=False),
                Binding("w", "write_station", "Write", show=False), Binding("n", "rename", "Rename"),
                Binding("d", "delete", "Delete")]
    AUTO_FOCUS = "#sessions"

    def compose_body(self) -> ComposeResult:
        yield Input(placeholder="robot: sim, fake, or the MG400's address — Enter applies", id="robot", compact=True)
        yield DataTable(id="sessions", cursor_type="row", zebra_stripes=True)
        yield Input(placeholder=NEW_SESSION, id="new-session", compact=True)

    def on_mount(self) -> None:
        self.query_one("#sessions", DataTable).add_columns("session", "robot", "holds")   # before the first refresh
        super().on_mount()

    def __init__(self) -> None:
        super().__init__()
        self.renaming = None
        """The session the name field renames (after n), else None (it names a new session)."""

    def job_actions(self) -> set[str]:
        return {"connect", "enable", "clear_alarm", "load_station", "write_station", "rename", "delete"}

    def facts(self) -> str:
        b = self.bench
        s = b.robot_state
        if b.cell is None:
            robot = "not connected — c connects"
        elif s is None:
            robot = f"{b.cell.label}: connected"
        else:
            mode = f"{s.mode}" + (f" (mode {s.mode_id})" if s.mode_id is not None else "")
            robot = f"{b.cell.label}: {'connected' if s.connected else 'not connected'}, {mode}"
        alarm = "none" if s is None or s.alarm is None else f"{s.alarm[0]}: {s.alarm[1]} — fix the cause, then a"
        st = b.station
        c, d = st.camera, st.dial
        return (f"robot    {robot}\nalarm    {alarm}\n"
                f"station  {st.path or 'defaults (no mgtui.toml)'} · camera {c.backend} · dial {d.port} ({d.format})\n"
                f"{b.summary()}")

    def update_body(self) -> None:
        table = self.query_one("#sessions", DataTable)
        table.clear()
        for info in self.bench.known_sessions:
            table.add_row(plain_cell(_shortened(info.path.name)), plain_cell(_shortened(info.robot, 16)),
                          plain_cell(info.holds), key=str(info.path))

    # --- jobs -------------------------------------------------------------------------------
    def _with_state(self, change=None):
        def work():
            try:
                if change is not None:
                    change()
                self.bench.open()
            finally:
                self.bench.look()
        return work

    def action_connect(self) -> None:
        def work():
            self._with_state()()
            state = self.bench.robot_state
            said = f", {state.mode}" if state is not None else ""
            self.post_message(JobDone(f"connected: {self.bench.cell.label}{said}"))
        self.run_job(work)

    def action_enable(self) -> None:
        self.ask_then("Enable the arm? It may move when a step runs.",
                      self._with_state(lambda: (self.bench.open(), self.bench.cell.robot.enable())))

    def action_clear_alarm(self) -> None:
        self.ask_then("Clear the alarm? Only once its cause is fixed.",
                      self._with_state(lambda: (self.bench.open(), self.bench.cell.clear_alarm())))

    def action_load_station(self) -> None:
        self.run_job(self._with_state(self.bench.reload_station))

    def action_write_station(self) -> None:
        path = self.bench.station.path or str(DEFAULT_PATH)

        self.ask_then(f"Write the station values in use to {path}? An existing file is replaced (its comments too).",
                      lambda: self.post_message(JobDone(f"wrote {keep_station(self.bench.station, path)}")))

    @on(Input.Submitted, "#robot")
    def robot_submitted(self, event: Input.Submitted) -> None:
        text = event.value.strip()
        target = Simulator() if text == "sim" else FakeCell() if text == "fake" else Mg400(text) if text else None
        event.input.value = ""
        self.query_one("#sessions", DataTable).focus()           # the step's keys work again
        if target is not None:
            self.run_job(self._with_state(lambda: self.bench.use_target(target)))

    def _chosen(self):
        """The session under the list's cursor (None, with a word why, when there is none)."""
        table = self.query_one("#sessions", DataTable)
        if not self.bench.known_sessions or table.row_count == 0:
            self.app.notify("no session in the list", severity="warning")
            return None
        return self.bench.known_sessions[min(table.cursor_row, len(self.bench.known_sessions) - 1)]

    def action_rename(self) -> None:
        chosen = self._chosen()
        if chosen is None:
            return
        self.renaming = chosen.path
        field = self.query_one("#new-session", Input)
        field.placeholder = _rename_prompt(chosen.path)
        field.focus()

    def action_delete(self) -> None:
        chosen = self._chosen()
        if chosen is None:
            return
        path = chosen.path
        if chosen.holds == NOT_WRITTEN:
            self.app.notify(f"{path.name}: nothing written yet, nothing to delete", severity="warning")
            return

        def work():
            aside = self.bench.delete_session(path)
            self.bench.look()
            self.post_message(JobDone(f"deleted {path.name}: set aside as {aside}"))
        self.ask_then(f"Delete the session {path.name} ({chosen.holds})? It is set aside in "
                      f"{path.parent / '.deleted'}, from where it can be moved back.", work)

    @on(Input.Submitted, "#new-session")
    def new_session(self, event: Input.Submitted) -> None:
        name = event.value.strip()
        renaming, self.renaming = self.renaming, None
        event.input.placeholder = NEW_SESSION
        if renaming is not None:
            self._rename(event, renaming, name)
            return
        try:
            path = self.bench.session_dir.parent / file_name(name, "the session name") if name else \
                new_session_path(self.bench.session_dir.parent)
        except MgtuiError as exc:
            field = event.input
            self.app.push_screen(ErrorDialog("station: check the session name", str(exc)), lambda _: field.focus())
            return
        event.input.value = ""
        self.query_one("#sessions", DataTable).focus()           # the step's keys (and [ ]) work again
        self.run_job(self._with_state(lambda: self.bench.use_session(path)))

    def _rename(self, event: Input.Submitted, path, name: str) -> None:
        event.input.value = ""
        self.query_one("#sessions", DataTable).focus()
        if not name:
            return
        try:
            to = path.parent / file_name(name, "the session name")
        except MgtuiError as exc:
            self.renaming = path                                       # still renaming: type the name again
            event.input.placeholder = _rename_prompt(path)
            field = event.input
            self.app.push_screen(ErrorDialog("station: check the session name", str(exc)), lambda _: field.focus())
            return

        def work():
            self.bench.rename_session(path, to)
            self.bench.look()
            self.post_message(JobDone(f"renamed {path.name} to {to.name}"))
        self.run_job(work)

    @on(DataTable.RowSelected, "#sessions")
    def session_chosen(self, event: DataTable.RowSelected) -> None:
        from pathlib import Path

        path = Path(event.row_key.value)
        self.run_job(self._with_state(lambda: self.bench.use_session(path)))


NEW_SESSION = "new session: a name (in the sessions folder) — Enter works on it"


def _rename_prompt(path) -> str:
    return f"rename {_shortened(path.name)} to: a name — Enter renames it"


def _shortened(name: str, most: int = 32) -> str:
    """A session's name for the list: a long one cut in the middle, so the other columns stay in view."""
    return name if len(name) <= most else name[:most // 2 - 1] + "…" + name[-(most // 2):]
