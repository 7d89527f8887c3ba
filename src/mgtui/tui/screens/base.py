"""What every step's screen has: the step bar, what stands now, the job's progress and log, a
question line for what only the technician can answer, F1 help, and the footer's keys.

Jobs run in one thread worker at a time (group "robot"); they post messages, and the handlers on
the event loop alone touch widgets. A failed job opens a dialog that says what to do, and the
screen stays usable after it.
"""

from __future__ import annotations

import threading
import traceback
from typing import Callable

from rich.text import Text
from textual import on
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal
from textual.screen import Screen
from textual.widgets import Footer, Input, Label, ProgressBar, RichLog, Static
from textual.worker import Worker, WorkerState

from mgtui.errors import Cancelled, MgtuiError
from mgtui.escaping import terminal
from mgtui.procedures.job import Progress
from mgtui.report import format_eta
from mgtui.tui.dialogs import ConfirmDialog, ErrorDialog, HelpDialog
from mgtui.tui.messages import JobDone, LogLine, Question, Refresh, WorkProgress
from mgtui.tui.widgets import MARK_STYLES, PlainLog, PlainText, StepBar


class StepScreen(Screen):
    AUTO_FOCUS = "#log"
    """Letters go to the step's keys, arrows scroll the log."""
    STEP = ""
    """The step's name (`mgtui --step NAME`)."""
    HELP = ""
    """F1: what the step does, its figures and thresholds, its keys."""
    KEYS = ""
    """One line under the facts: what to press now (the footer lists every key too)."""
    DEFAULT_CSS = """
    StepScreen #facts { height: auto; max-height: 6; padding: 0 1; }
    StepScreen #verdict { height: auto; max-height: 5; padding: 0 1; display: none; }
    StepScreen #keys { height: 1; padding: 0 1; color: $text-muted; }
    StepScreen #progress-row { height: 1; padding: 0 1; display: none; }
    StepScreen.busy #progress-row { display: block; }
    StepScreen #progress-row ProgressBar { width: 32; }
    StepScreen #eta { width: 1fr; padding: 0 1; }
    StepScreen #log { height: 1fr; min-height: 3; border: round $primary; scrollbar-gutter: stable; }
    StepScreen #question { height: auto; display: none; padding: 0 1; }
    StepScreen.asking #question { display: block; }
    StepScreen.asking #progress-row { display: none; }
    StepScreen #question Label { width: 1fr; }
    StepScreen Footer.-compact FooterLabel { margin: 0 1 0 0; }
    """
    _STEPS = Binding.Group("Steps", compact=True)
    BINDINGS = [
        Binding("f1", "help", "Help"),
        Binding("question_mark", "help", "Help", show=False),
        Binding("f2", "overview", "Overview", show=False),                   # named in every help's last line
        Binding("equals_sign", "overview", "Overview", show=False),
        Binding("escape", "cancel", "Stop"),
        Binding("left_square_bracket", "step(-1)", "Previous step", key_display="[", group=_STEPS),
        Binding("right_square_bracket", "step(1)", "Next step", key_display="]", group=_STEPS),
    ]

    def __init__(self) -> None:
        super().__init__()
        self.busy = False
        self._cancel = threading.Event()
        self._answered: threading.Event | None = None

    @property
    def bench(self):
        return self.app.bench

    # --- layout -----------------------------------------------------------------------------
    def compose(self) -> ComposeResult:
        yield StepBar(id="steps")
        yield PlainText(id="facts")
        yield PlainText(id="verdict")
        yield Label(self.KEYS, id="keys", markup=False)
        yield from self.compose_body()
        with Horizontal(id="progress-row"):
            yield ProgressBar(total=None, show_eta=False, id="progress")
            yield Label("", id="eta")
        yield PlainLog(id="log", max_lines=2000, wrap=True, min_width=20)
        with Horizontal(id="question"):
            yield Label("", id="question-text", markup=False)
        yield Input(id="answer", placeholder="type the answer, Enter; Esc stops the job", compact=True)
        yield Footer(compact=True, show_command_palette=False)

    def compose_body(self) -> ComposeResult:
        """The step's own widgets, between the facts and the log."""
        yield from ()

    def on_mount(self) -> None:
        self.query_one("#answer", Input).display = False
        self.refresh_view()

    def on_screen_resume(self) -> None:
        self.refresh_view()

    # --- what stands now (event loop, memory only) --------------------------------------------------
    def refresh_view(self) -> None:
        self.query_one(StepBar).show(self.app.step_labels(), self.STEP, self.bench.status())
        self.query_one("#facts", Static).update(self.facts())
        verdict = self.bench.verdict(self.STEP)
        shown = self.query_one("#verdict", Static)
        shown.display = verdict is not None
        if verdict is not None:
            line = Text(terminal(verdict.text()))
            line.stylize(MARK_STYLES[verdict.mark], 0, 1)
            shown.update(line)
        self.update_body()
        self.app.refresh_bindings()

    def facts(self) -> str:
        """A few lines on where the step stands."""
        return ""

    def update_body(self) -> None:
        """Refresh the step's own widgets from the bench."""

    def on_refresh(self, _: Refresh) -> None:
        self.refresh_view()

    # --- jobs (the work in a thread, posting messages) --------------------------------------------
    def check_action(self, action: str, parameters: tuple) -> bool | None:
        if action == "cancel":
            return self.busy
        if action == "step":
            return not self.busy
        if action in self.job_actions():
            return None if self.busy else True
        return True

    def job_actions(self) -> set[str]:
        """Actions that start a job (greyed out while one runs)."""
        return set()

    def run_job(self, work: Callable[[], object], asks: bool = False) -> None:
        """Run `work` in the robot worker; `asks`: it may ask the technician (the question line)."""
        if self.busy:
            return
        self.busy = True
        self._cancel.clear()
        self.set_class(True, "busy")
        self.query_one("#progress", ProgressBar).update(total=None, progress=0)
        self.app.refresh_bindings()
        person = self.bench.person

        def job() -> object:
            person.attend(self._show_question if asks else None, self._cancel)
            try:
                return work()
            finally:
                person.attend(None)
                self.post_message(Refresh())

        self.run_worker(job, thread=True, exclusive=True, exit_on_error=False, group="robot")

    def ask_then(self, question: str, work: Callable[[], object]) -> None:
        """A yes/no dialog; yes runs `work` as the next job (e.g. writing over a file after all)."""
        def answer(yes: bool) -> None:
            if yes:
                self.run_job(work)
        self.app.push_screen(ConfirmDialog(question), answer)

    def progress(self, p: Progress) -> None:
        """The job's progress callback (thread-safe: it posts)."""
        self.post_message(WorkProgress(p))
        self.post_message(LogLine(p.message))

    def log_line(self, text: str) -> None:
        """From a job: one line in the log."""
        self.post_message(LogLine(text))

    def action_cancel(self) -> None:
        self._cancel.set()
        self.query_one("#eta", Label).update("stopping after this move… all recorded stays")

    def stop(self) -> None:
        """Ask a running job to stop after the current landing (quitting calls this)."""
        self._cancel.set()

    def action_help(self) -> None:
        self.app.push_screen(HelpDialog(f"{self.STEP}: {self.TITLE}", self.HELP))

    def action_overview(self) -> None:
        """Every step with its verdict, or what it still needs and about how long (F2 or = from any step)."""
        self.app.push_screen(HelpDialog("overview: every step", self.bench.overview(self.app.step_labels()),
                                        flow=False))

    def action_step(self, delta: int) -> None:
        self.app.go_step(delta)

    # --- questions from the job -----------------------------------------------------------------
    def _show_question(self, prompt: str, answered: threading.Event) -> None:
        self.post_message(Question(prompt, answered))

    def on_question(self, m: Question) -> None:
        self._answered = m.answered
        self.refresh_view()
        self.set_class(True, "asking")
        self.query_one("#question-text", Label).update(terminal(m.prompt))
        answer = self.query_one("#answer", Input)
        answer.display = True
        answer.value = ""
        answer.focus()

    @on(Input.Submitted, "#answer")
    def answer_submitted(self, event: Input.Submitted) -> None:
        if self._answered is None:
            return
        self.bench.person.answer = event.value
        self.query_one("#log", RichLog).write(f"› {event.value or '(Enter)'}")
        self._close_question()

    def _close_question(self) -> None:
        answered, self._answered = self._answered, None
        self.set_class(False, "asking")
        self.query_one("#answer", Input).display = False
        if answered is not None:
            answered.set()

    # --- message handlers (event loop) --------------------------------------------------------------
    def on_work_progress(self, m: WorkProgress) -> None:
        p = m.progress
        self.query_one("#progress", ProgressBar).update(total=p.total, progress=p.done)
        self.query_one("#eta", Label).update(f"{p.done}/{p.total}  {format_eta(p.eta_s)}  Esc stops")

    def on_log_line(self, m: LogLine) -> None:
        self.query_one("#log", RichLog).write(m.text)

    def on_job_done(self, m: JobDone) -> None:
        self.query_one("#log", RichLog).write(m.text)

    def on_worker_state_changed(self, event: Worker.StateChanged) -> None:
        if event.worker.group != "robot" or event.state not in (WorkerState.SUCCESS, WorkerState.ERROR,
                                                                 WorkerState.CANCELLED):
            return                                       # a job's end; a screen's own reader keeps to itself
        self.busy = False
        self.set_class(False, "busy")
        if self._answered is not None:
            self._close_question()
        self.query_one("#eta", Label).update("")
        self.refresh_view()
        error = event.worker.error
        if isinstance(error, Cancelled):
            again = self.KEYS.split(" · ")[0]                        # the step's own key, e.g. "g gather or go on"
            self.query_one("#log", RichLog).write(f"stopped: everything measured so far is kept — {again}")
        elif isinstance(error, MgtuiError):
            self.app.push_screen(ErrorDialog(f"{self.STEP}: the job stopped", str(error)))
        elif isinstance(error, OSError):
            where = f"{error.filename}: " if error.filename else ""
            self.app.push_screen(ErrorDialog(f"{self.STEP}: a file could not be read or written",
                                             f"{where}{error.strerror or error} — check that it exists, that you "
                                             "may read and write there and that the disk is not full; nothing "
                                             "recorded is lost"))
        elif error is not None:
            detail = "".join(traceback.format_exception_only(type(error), error)).strip()
            self.app.push_screen(ErrorDialog("Internal error (please report it)", detail))
