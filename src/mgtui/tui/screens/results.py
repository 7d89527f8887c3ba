"""Steps `fit`, `test` and `export`: choose and write the profile, test it on the moved board,
and hand its path on."""

from __future__ import annotations

from pathlib import Path

from textual import on
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import VerticalScroll
from textual.widgets import Input, Static

from mgtui.core.model_kinds import KINDS
from mgtui.deploy.project import write_project
from mgtui.procedures import moved_board
from mgtui.procedures.export import AUTO, compare, export_profile
from mgtui.report import moved_board_tables, profile_summary
from mgtui.runtime import load_profile
from mgtui.storage.records import BoardLanding, moved_board_phase
from mgtui.tui.messages import JobDone
from mgtui.tui.screens.base import StepScreen

THESIS = ("thesis (one MG400, camera-measured, Tables 5.7–5.8): corrected 0.153 mm on a slid board, "
          "0.111 mm on a turned frame, repeatability 0.066 mm")


class FitScreen(StepScreen):
    AUTO_FOCUS = "#table"
    STEP, TITLE = "fit", "compare the models and write the profile"
    KEYS = "c compare (held-out points) · ↑↓ scroll · m model · tab name · w write"
    HELP = f"""\
Every correction model is fitted on the grid's even rows and columns and judged on the points in
between, which it never saw (mean, std and max error per axis, fit time). auto picks the lowest
held-out mean and keeps the reason in the profile. The profile is written to the profiles
folder; an existing one is never replaced without asking.

Models: {', '.join(KINDS)}, and auto.
{THESIS}.

Keys: c compare; ↑↓ scroll the table; m next model; tab to the name; w write; F1 this help."""
    BINDINGS = [Binding("c", "compare", "Compare"), Binding("m", "model", "Model"), Binding("w", "write", "Write")]
    DEFAULT_CSS = StepScreen.DEFAULT_CSS + """
    FitScreen #table { height: 1fr; min-height: 4; }
    FitScreen Input { margin: 0 1; }
    FitScreen #log { height: 4; }
    """

    def __init__(self) -> None:
        super().__init__()
        self.models = [AUTO, *KINDS]
        self.model = 0
        self.scores = ""

    def compose_body(self) -> ComposeResult:
        with VerticalScroll(id="table"):
            yield Static("c compares the models on held-out points", id="scores", markup=False)
        yield Input(placeholder="profile name (default: the session's) — tab here, type, tab back", id="name",
                    compact=True)

    def job_actions(self) -> set[str]:
        return {"compare", "write"}

    def facts(self) -> str:
        p = self.bench.profile_path
        written = f"written {p}" if p else "no profile written yet"
        return f"model  {self.models[self.model]} (m changes it)\nprofile {self._path()}; {written}"

    def _path(self):
        name = self.query_one("#name", Input).value.strip() or (self.bench.session_dir.name)
        return self.bench.profiles_dir / f"{name}.toml"

    def update_body(self) -> None:
        if self.scores:
            self.query_one("#scores", Static).update(self.scores)

    def action_model(self) -> None:
        self.model = (self.model + 1) % len(self.models)
        self.refresh_view()

    def action_compare(self) -> None:
        def work():
            self.scores = compare(self.bench.session.path) + "\n" + THESIS
        self.run_job(work)

    def action_write(self) -> None:
        path, method = self._path(), self.models[self.model]

        def work(replace: bool = False):
            if path.exists() and not replace:
                self.app.call_from_thread(self.ask_then, f"{path} exists. Replace it?", lambda: work(replace=True))
                return
            profile = export_profile(self.bench.session.path, path, method)
            self.bench.profile_path = path
            self.post_message(JobDone(f"{'replaced' if replace else 'wrote'} {path}: {profile_summary(profile)}"))
        self.run_job(work)

    @on(Input.Changed, "#name")
    def name_changed(self) -> None:
        self.query_one("#facts", Static).update(self.facts())


class MovedBoardScreen(StepScreen):
    STEP, TITLE = "test", "test the profile on the moved board"
    KEYS = "t test · x frame: origin only / with an x axis · move the board when asked"
    HELP = """\
The board is moved (on the simulator its technician slides it; on a cell you are asked to), its
frame is taught — the origin only (fixed-offset counter-correction, thesis §4.6.1) or with an x
axis too (iterative, §4.6.2) — and every dot is visited once uncorrected and once corrected with
the profile the fit step wrote. The tables are the single landings as the camera measured them
(thesis Tables 5.5–5.8).

On a real cell take the moved board's frame poses on the jog screen (o, and x for the x axis).

Keys: t test (or go on); x origin only / with x axis; F1 this help."""
    BINDINGS = [Binding("t", "test", "Test"), Binding("x", "x_axis", "x axis")]
    DEFAULT_CSS = StepScreen.DEFAULT_CSS + "MovedBoardScreen #tables { height: 1fr; min-height: 4; } MovedBoardScreen #log { height: 4; }"

    def __init__(self) -> None:
        super().__init__()
        self.with_x_axis = False

    def compose_body(self) -> ComposeResult:
        with VerticalScroll(id="tables"):
            yield Static("", id="result", markup=False)

    def job_actions(self) -> set[str]:
        return {"test"}

    def _x_dot(self):
        g = self.bench.session.manifest.gather if self.bench.session else None
        return (0, g.rows - 2) if self.with_x_axis and g else None

    def _test_name(self) -> str:
        return "x-axis" if self.with_x_axis else "slid"

    def facts(self) -> str:
        p = self.bench.profile_path
        frame = f"origin and x axis on dot {self._x_dot()}" if self.with_x_axis else "origin only (fixed offset)"
        return f"profile {p or 'none yet — write one in the fit step'}\nframe   {frame}; test '{self._test_name()}'"

    def update_body(self) -> None:
        s = self.bench.session
        if s is not None and s.records(BoardLanding, phase=moved_board_phase(self._test_name())):
            self.query_one("#result", Static).update(moved_board_tables(s, moved_board_phase(self._test_name())))

    def action_x_axis(self) -> None:
        self.with_x_axis = not self.with_x_axis
        self.refresh_view()

    def action_test(self) -> None:
        def work():
            if self.bench.profile_path is None:
                from mgtui.errors import MgtuiError

                raise MgtuiError("no profile to test", "write one in the fit step first")
            profile = load_profile(self.bench.profile_path)
            n = moved_board.run(self.bench.job(self._cancel, self.progress), self._test_name(), profile, self._x_dot())
            self.post_message(JobDone(f"test {self._test_name()}: {n} landings"))
        self.run_job(work, asks=True)


class ExportScreen(StepScreen):
    STEP, TITLE = "export", "hand the profile on"
    KEYS = "l Lua project · r report with pictures · c/s copy a path (OSC 52)"
    HELP = """\
Where the results go: the profile (profiles/NAME.toml) a Python pallet program loads with
mgtui.runtime.load_profile; l writes a DobotStudio Pro project beside it (profiles/NAME-dobot:
global.lua defines mgtui.correct, mgtui.frame and mgtui.pallet; src0.lua is an example pallet
program; import it with File > Import project and teach P1..P4); r writes the session's report
with heat maps before and after correction (sessions/NAME-report/index.html, opens from disk).
An existing folder is never written over without asking. c and s copy the profile's and the
session's paths to the clipboard with OSC 52, which works over SSH where the terminal allows.

Keys: l Lua project; r report; c copy the profile path; s copy the session path; F1 this help."""
    BINDINGS = [Binding("l", "lua", "Lua project"), Binding("r", "report", "Report"),
                Binding("c", "copy('profile')", "Copy profile"), Binding("s", "copy('session')", "Copy session")]

    def job_actions(self) -> set[str]:
        return {"lua", "report"}

    def facts(self) -> str:
        b = self.bench
        p = b.profile_path
        lua, report = self._lua_dir(), self._report_dir()
        return (f"profile     {p.absolute() if p else 'none yet — write one in the fit step'}\n"
                f"session     {b.session_dir.absolute()}\n"
                f"comparator  {self._comparator()}\n"
                f"lua         {lua.absolute() if lua and lua.exists() else 'not written (l)'}\n"
                f"report      {report / 'index.html' if (report / 'index.html').exists() else 'not written (r)'}")

    def _lua_dir(self) -> Path | None:
        p = self.bench.profile_path
        return p.with_name(p.stem + "-dobot") if p else None

    def _report_dir(self) -> Path:
        return self.bench.session_dir.absolute().with_name(self.bench.session_dir.name + "-report")

    def action_lua(self) -> None:
        folder = self._lua_dir()
        if folder is None:
            self.app.notify("no profile yet: write one in the fit step", severity="warning")
            return

        def work(replace: bool = False):
            if folder.exists() and any(folder.iterdir()) and not replace:
                self.app.call_from_thread(self.ask_then, f"{folder} is not empty. Write the project over it?",
                                          lambda: work(replace=True))
                return
            write_project(load_profile(self.bench.profile_path), folder, replace=True)
            self.post_message(JobDone(f"wrote the DobotStudio Pro project {folder.absolute()}"))
        self.run_job(work)

    def action_report(self) -> None:
        folder = self._report_dir()

        def work(replace: bool = False):
            if (folder / "index.html").exists() and not replace:
                self.app.call_from_thread(self.ask_then, f"{folder} holds a report. Write it again?",
                                          lambda: work(replace=True))
                return
            from mgtui.report_pictures import write_html_report  # matplotlib: loaded when first needed

            page = write_html_report(self.bench.session, folder)
            self.post_message(JobDone(f"wrote {page}"))
        self.run_job(work)

    def _comparator(self) -> str:
        held = self.bench.comparator_holds()
        return f"{self.bench.comparator_dir.absolute()} ({held})" if held else "not run"

    def compose_body(self) -> ComposeResult:
        yield Static("", id="usage", markup=False)

    def update_body(self) -> None:
        p = self.bench.profile_path
        self.query_one("#usage", Static).update(
            "" if p is None else "in a pallet program (Python, numpy only):\n"
                                 "    from mgtui.runtime import load_profile\n"
                                 f"    profile = load_profile(\"{p.absolute()}\")\n"
                                 "    x, y, z = profile.correct(x, y, z)   # the point to command instead")

    def action_copy(self, what: str) -> None:
        path = self.bench.profile_path if what == "profile" else self.bench.session_dir
        if path is None:
            self.app.notify("no profile yet: write one in the fit step", severity="warning")
            return
        self.app.copy_to_clipboard(str(path.absolute()))
        self.query_one("#log").write(f"copied {path.absolute()}")
