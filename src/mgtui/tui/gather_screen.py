"""The gathering screen: gather the board, return to every point, fit and export a profile.

All robot and file work runs in thread workers (group "robot", one at a time) owned by this
screen; they post messages, and the handlers on the event loop only update widgets.
"""

from __future__ import annotations

import threading
import traceback
from pathlib import Path

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal
from textual.screen import Screen
from textual.widgets import DataTable, Footer, Header, Label, ProgressBar, RichLog, Static
from textual.worker import Worker, WorkerState

from mgtui.cell import Cell, Person, Target, open_cell
from mgtui.errors import Cancelled, MgtuiError
from mgtui.procedures import frame, gather, repeatability
from mgtui.procedures.export import export_profile
from mgtui.procedures.job import Job, Progress
from mgtui.report import format_eta, gathering_summary, position_errors, profile_summary
from mgtui.report import repeatability as repeatability_table
from mgtui.station import Station
from mgtui.storage.manifest import GatherSettings
from mgtui.storage.records import TRAIN, Point
from mgtui.tui.dialogs import ErrorDialog
from mgtui.tui.messages import CellOpened, LogLine, SessionReady, Tables, WorkFailed, WorkFinished, WorkProgress


class GatherScreen(Screen):
    DEFAULT_CSS = """
    #status { height: 3; padding: 0 1; }
    #progress-row { height: 1; padding: 0 1; }
    #progress-row ProgressBar { width: 40; }
    #eta { width: 1fr; padding: 0 1; }
    #log { height: 1fr; border: round $primary; }
    #results { height: auto; max-height: 8; display: none; }
    #results.shown { display: block; }
    """
    BINDINGS = [
        Binding("g", "gather", "Gather"),
        Binding("r", "repeatability", "Repeatability"),
        Binding("f", "fit", "Fit & export"),
        Binding("escape", "cancel", "Cancel"),
    ]

    def __init__(self, target: Target, station: Station, session_dir: Path, settings: GatherSettings,
                 person: Person | None = None, profiles_dir: Path = Path("profiles")) -> None:
        super().__init__()
        self.target, self.station, self.session_dir, self.settings = target, station, session_dir, settings
        self.person = person
        self.profiles_dir = Path(profiles_dir)
        self.cell: Cell | None = None
        self.session = None
        self.busy = False
        self._cancel = threading.Event()
        self.exported: Path | None = None

    def compose(self) -> ComposeResult:
        yield Header()
        yield Static("Opening the session…", id="status", markup=False)
        with Horizontal(id="progress-row"):
            yield ProgressBar(total=None, show_eta=False, id="progress")
            yield Label("", id="eta")
        yield RichLog(id="log", max_lines=2000, wrap=False, markup=False)
        yield DataTable(id="results", show_cursor=False, zebra_stripes=True)
        yield Footer()

    def on_mount(self) -> None:
        self.sub_title = f"opening the cell — {self.session_dir}"
        table = self.query_one("#results", DataTable)
        table.add_columns("Error (mm)", "Total", "X", "Y", "Z")
        self._start(self._open_session)

    # --- actions ------------------------------------------------------------------------
    def check_action(self, action: str, parameters: tuple) -> bool | None:
        if action in ("gather", "repeatability", "fit"):
            return not self.busy and self.session is not None
        if action == "cancel":
            return self.busy
        return True

    def action_gather(self) -> None:
        self._start(self._gather)

    def action_repeatability(self) -> None:
        self._start(self._repeatability)

    def action_fit(self) -> None:
        self._start(self._fit)

    def action_cancel(self) -> None:
        self._cancel.set()
        self.query_one("#eta", Label).update("cancelling after this landing…")

    def stop(self) -> None:
        """Ask a running job to stop after the current landing (quitting calls this)."""
        self._cancel.set()

    def _start(self, job) -> None:
        self.busy = True
        self._cancel.clear()
        self.app.refresh_bindings()
        def run() -> None:
            try:
                job()
            finally:  # cancelled or failed too: show what the session now holds
                if self.session is not None:
                    self._post_tables()

        self.run_worker(run, thread=True, exclusive=True, exit_on_error=False, group="robot")

    # --- work in threads (post messages only) ---------------------------------------------
    def _progress(self, p: Progress) -> None:
        self.post_message(WorkProgress(p))
        self.post_message(LogLine(p.message))

    def _job(self) -> Job:
        return Job(self.cell, self.session, self._cancel, self._progress)

    def _open_session(self) -> None:
        self.cell = open_cell(self.target, self.station, person=self.person)
        self.session = self.cell.session(self.session_dir, "tui", gather=self.settings)
        self.post_message(CellOpened(f"{self.cell.label} — {self.session_dir}"))

    def _gather(self) -> None:
        job = self._job()
        frame.run(job)
        summary = gather.run(job)
        self.post_message(LogLine(f"gathered {summary.points} points ({summary.gathered_now} this run, "
                                  f"{summary.moves_mean:.2f} landings per point)"))

    def _repeatability(self) -> None:
        n = repeatability.run(self._job())
        self.post_message(LogLine(f"repeatability pass: {n} points"))

    def _fit(self) -> None:
        out = self.profiles_dir / f"{self.session.name}.toml"
        profile = export_profile(self.session.path, out)
        self.exported = out
        self.post_message(WorkFinished(f"profile written: {out} ({profile_summary(profile)})"))

    def _post_tables(self) -> None:
        s = self.session
        rows = {}
        for name, t in (("Position", position_errors(s)), ("Repeat.", repeatability_table(s))):
            if t is not None:
                rows[name] = [(f"{name} {label}", *(f"{getattr(getattr(t, c), stat):.3f}" for c in ("total", "x", "y", "z")))
                              for stat, label in (("mean", "avg"), ("std", "std"), ("max", "max"))]
        self.post_message(SessionReady(gathering_summary(s), len(s.records(Point, phase=TRAIN)),
                                       s.manifest.needs_gather().total_points))
        self.post_message(Tables(rows))

    # --- message handlers (event loop) --------------------------------------------------
    def on_cell_opened(self, m: CellOpened) -> None:
        self.sub_title = m.text

    def on_session_ready(self, m: SessionReady) -> None:
        hint = "g gathers the board" if m.points < m.total else "r returns to every point, f fits and exports"
        self.query_one("#status", Static).update(f"{m.summary}\n{hint}; Esc cancels — nothing measured is lost.")
        self.query_one("#progress", ProgressBar).update(total=m.total, progress=m.points)

    def on_work_progress(self, m: WorkProgress) -> None:
        p = m.progress
        self.query_one("#progress", ProgressBar).update(total=p.total, progress=p.done)
        self.query_one("#eta", Label).update(f"{p.done}/{p.total}  {format_eta(p.eta_s)}  Esc to cancel")

    def on_log_line(self, m: LogLine) -> None:
        self.query_one("#log", RichLog).write(m.text)

    def on_tables(self, m: Tables) -> None:
        table = self.query_one("#results", DataTable)
        table.clear()
        for rows in m.tables.values():
            for row in rows:
                table.add_row(*row)
        table.set_class(bool(m.tables), "shown")

    def on_work_finished(self, m: WorkFinished) -> None:
        self.query_one("#log", RichLog).write(m.text)
        self.app.notify(m.text)

    def on_work_failed(self, m: WorkFailed) -> None:
        self.app.push_screen(ErrorDialog(m.title, m.text))

    def on_worker_state_changed(self, event: Worker.StateChanged) -> None:
        if event.state not in (WorkerState.SUCCESS, WorkerState.ERROR, WorkerState.CANCELLED):
            return
        self.busy = False
        self.app.refresh_bindings()
        self.query_one("#eta", Label).update("")
        error = event.worker.error
        if isinstance(error, Cancelled):
            self.query_one("#log", RichLog).write(f"cancelled: {error.todo}")
        elif isinstance(error, MgtuiError):
            self.post_message(WorkFailed("The job stopped", str(error)))
        elif error is not None:
            detail = "".join(traceback.format_exception_only(type(error), error)).strip()
            self.post_message(WorkFailed("Internal error (please report it)", detail))

    def on_unmount(self) -> None:
        self._cancel.set()
        if self.session is not None:
            self.session.close()
        if self.cell is not None:
            self.cell.close()
