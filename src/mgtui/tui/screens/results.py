"""Steps `fit`, `test` and `export`: choose and write the profile, test it on the moved board,
and hand its path on."""

from __future__ import annotations

import textwrap
from pathlib import Path

from textual import on
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, VerticalScroll
from textual.widgets import Input, Label, Static

from mgtui.core.kinematics import check_tool_offsets
from mgtui.core.model_kinds import KINDS
from mgtui.core.numbers import parse_number
from mgtui.correction.methods import for_planes
from mgtui.deploy.lua_module import tool_words
from mgtui.deploy.merge import block_tool, merge_into, merge_summary
from mgtui.deploy.project import check_files, holds_program, project_files, write_project
from mgtui.errors import MgtuiError, OutputExists
from mgtui.escaping import file_name
from mgtui.procedures import moved_board, verdicts
from mgtui.procedures.export import AUTO, compare, export_profile
from mgtui.procedures.job import counted
from mgtui.report import moved_board_tables, profile_summary, robot_time
from mgtui.runtime import Tool, load_profile
from mgtui.storage.records import TRAIN, BoardLanding, moved_board_phase
from mgtui.storage.session import JOURNAL, current_points
from mgtui.tui.bench import companions
from mgtui.tui.dialogs import ErrorDialog
from mgtui.tui.messages import JobDone, Refresh
from mgtui.tui.screens.base import StepScreen
from mgtui.tui.widgets import PlainText

THESIS = ("thesis (one MG400, camera-measured, Tables 5.7–5.8): corrected 0.153 mm on a slid board, "
          "0.111 mm on a turned frame, repeatability 0.066 mm")


class FitScreen(StepScreen):
    AUTO_FOCUS = "#table"
    STEP, TITLE = "fit", "compare the models and write the profile"
    KEYS = "c compare (held-out points) · ↑↓ scroll · m model · tab name · w write"
    HELP = """\
Every correction model is fitted on the grid's even rows and columns and judged on the rows in
between, which it never saw (mean, std and max error per axis, fit time). auto does that from
each of four starts, picks the lowest mean and keeps why and how sure in the profile. The
profile is written to the profiles folder; an existing one is never replaced without asking.

Models (m offers those that can fit the session's planes: the gather step's planes):
""" + "\n".join(textwrap.fill(k.description, 70, initial_indent=f"  {k.name:<13}", subsequent_indent=" " * 15)
               for k in KINDS.values()) + f"""
c judges every model; w writes the one chosen and gives the step its verdict: its held-out mean
against the gathering's repeatability (the MG400's ±0.05 mm until repeat has run).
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
        self.model = 0
        self.scores = ""
        self.written = ""
        """What the last write chose, and why."""
        self._shown_for = None
        """The session the scores and the written line are of."""

    def compose_body(self) -> ComposeResult:
        with VerticalScroll(id="table"):
            yield PlainText("c compares the models on held-out points", id="scores")
        yield Input(placeholder="profile name (default: the session's) — tab here, type, tab back", id="name",
                    compact=True)

    def job_actions(self) -> set[str]:
        return {"compare", "write"}

    @property
    def models(self) -> list[str]:
        """auto and the methods that can fit the session's planes."""
        s = self.bench.session
        planes = len(s.manifest.gather.planes_dz_mm) if s is not None and s.manifest.gather else 1
        return [AUTO, *for_planes(planes)]

    def facts(self) -> str:
        if self._shown_for != self.bench.session_dir:                 # another session: nothing of the last one
            self.scores, self.written, self._shown_for = "", "", self.bench.session_dir
        p = self.bench.profile_path
        written = "" if p is None else "written" if p == self._path() else f"written {p}"
        models = self.models
        try:
            file_name(self._profile_name(), "the profile name")
            target = f"{self._path()}"
        except MgtuiError as exc:
            target = f"not a name w can write: {exc.what}"
        s = self.bench.session
        gathered = robot_time(current_points(s, TRAIN)) if s is not None and s.manifest.gather else ""
        return (f"model   {models[self.model % len(models)]} (m changes it: {len(models) - 1} fit these planes)\n"
                f"profile {target}" + (f" ({written})" if written else ", not written yet")
                + ("\n" + textwrap.fill(self.written, 78, initial_indent=" " * 8, subsequent_indent=" " * 8)
                   if self.written else "")
                + (f"\npoints  {gathered}" if gathered else ""))

    def _profile_name(self) -> str:
        return self.query_one("#name", Input).value.strip() or self.bench.session_dir.name

    def _path(self):
        return self.bench.profiles_dir / f"{self._profile_name()}.toml"

    def update_body(self) -> None:
        self.query_one("#scores", Static).update(self.scores or "c compares the models on held-out points")

    def action_model(self) -> None:
        self.model = (self.model + 1) % len(self.models)
        self.refresh_view()

    def action_compare(self) -> None:
        def work():
            self.scores = compare(self.bench.session_dir, progress=counted(self.progress)) + "\n" + THESIS
        self.run_job(work)

    def action_write(self) -> None:
        path, method = self._path(), self.models[self.model % len(self.models)]
        try:
            file_name(self._profile_name(), "the profile name")
        except MgtuiError as exc:
            field = self.query_one("#name", Input)
            self.app.push_screen(ErrorDialog("fit: check the profile name", str(exc)), lambda _: field.focus())
            return

        def work(replace: bool = False):
            try:
                profile = export_profile(self.bench.session_dir, path, method, replace=replace,
                                         progress=counted(self.progress))
            except OutputExists:
                self.app.call_from_thread(self.ask_then, f"{path} exists. Replace it?", lambda: work(replace=True))
                return
            self.bench.profile_path = path
            self.bench.fit_verdict = verdicts.fit(profile, self.bench.session)
            self.written = _chosen(profile)
            self.post_message(JobDone(f"{'replaced' if replace else 'wrote'} {path}: {profile_summary(profile)}"))
        self.run_job(work)

    @on(Input.Changed, "#name")
    def name_changed(self) -> None:
        self.query_one("#facts", Static).update(self.facts())


def _chosen(profile) -> str:
    """Which model the profile holds and, for auto, why: its held-out mean against the next best."""
    sel = profile.meta.get("selection")
    if not sel:
        return f"model {profile.method} (chosen by hand)"
    if profile.method not in sel["held_out_mean_mm"]:
        return f"auto picked {profile.method}: too few dots to hold any out"
    held = sorted(sel["held_out_mean_mm"].items(), key=lambda kv: kv[1])
    runner = f"; next {held[1][0]} {held[1][1]:.3f} mm" if len(held) > 1 else ""
    mean = f"auto picked {profile.method}: held-out mean {sel['held_out_mean_mm'][profile.method]:.3f} mm"
    return f"{mean} over its splits (c shows the first), {sel['certainty']}" if "certainty" in sel else mean + runner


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
            yield PlainText(id="result")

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
                raise MgtuiError("no profile to test", "write one in the fit step first")
            profile = load_profile(self.bench.profile_path)
            n = moved_board.run(self.bench.job(self._cancel, self.progress), self._test_name(), profile, self._x_dot())
            self.post_message(JobDone(f"test {self._test_name()}: {n} landings"))
        self.run_job(work, asks=True)


class ExportScreen(StepScreen):
    STEP, TITLE = "export", "hand the profile on"
    KEYS = "l Lua project · k check · i merge into the folder below · r report · c/s copy"
    HELP = """\
Where the results go: the profile (profiles/NAME.toml) a Python pallet program loads with
mgtui.runtime.load_profile, and for the robot a DobotStudio Pro (2.6 or later) project:

l writes a new project beside the profile (profiles/NAME-dobot): global.lua holds
mgtui.correct, mgtui.point and mgtui.PalletCreate (DobotStudio Pro's PalletCreate with every
slot corrected); src0.lua is an example pallet program. Import it with File > Import project,
teach P1..P4 again (User 0, the tool below) and Save.
k writes the first-contact check (profiles/NAME-dobot-check): no motion; run it on the
controller and read its log: the Lua version, what it has, three corrections against mgtui's,
PASSED or FAILED. Run it before any corrected pallet.
i writes the mgtui block into the existing project whose folder is typed below (its programs
and points are left alone; fileCRCCode.json is written again).
r writes the session's report with heat maps (sessions/NAME-report/index.html).

The tool: the correction is for the tool the program moves with. Index 0 is the flange (no
offsets); for tool 1-9 type its X,Y,Z offsets in mm as set on the controller. On the robot,
points taught with another tool or in a user frame other than 0 stop with an error naming them.
An existing folder is never written over without asking. c and s copy the profile's and the
session's paths with OSC 52 (over SSH where the terminal allows). docs/commissioning.md has
every step.

Keys: l Lua project (over a project already there: update only its correction); k check
project; i merge; r report; c/s copy; tab to the fields, Enter or Esc back to the keys; F1."""
    BINDINGS = [Binding("l", "lua", "Project"), Binding("k", "check", "Check"),
                Binding("i", "into", "Merge"), Binding("r", "report", "Report"),
                Binding("c", "copy('profile')", "Copy path"),
                Binding("s", "copy('session')", "Copy session", show=False),
                Binding("escape", "keys", "Back to keys")]
    DEFAULT_CSS = StepScreen.DEFAULT_CSS + """
    ExportScreen .field { height: 1; padding: 0 1; }
    ExportScreen .field Label { width: 16; color: $text-muted; }
    """

    def compose_body(self) -> ComposeResult:
        for label, hint, key in (("tool index", "0-9 (empty: 0, the flange)", "tool-index"),
                                 ("tool X,Y,Z mm", "that tool's offsets from the flange (index 1-9)", "tool-xyz"),
                                 ("merge into", "an existing project folder (holds prj.json), then i", "into")):
            with Horizontal(classes="field"):
                yield Label(label)
                yield Input(placeholder=hint, id=key, compact=True)

    def __init__(self) -> None:
        super().__init__()
        self._folders: dict[str, str] = {}
        """What the project (l) and check (k) folders hold, as last read off the disk in a thread."""

    def job_actions(self) -> set[str]:
        return {"lua", "check", "into", "report"}

    def on_screen_resume(self) -> None:
        super().on_screen_resume()
        self.run_worker(self._look_at_folders, thread=True, exclusive=True, group="folders", exit_on_error=False)

    def _look_at_folders(self) -> None:
        """In a thread: which folders are written, and for which tool (read from their global.lua)."""
        self._folders = {key: self._written(self.bench.project_dir(suffix), key)
                         for key, suffix in (("l", ""), ("k", "-check"))}
        self._folders["r"] = self._report_state()
        self.bench.exported = not self._folders["l"].startswith("not written")
        self.bench.check_written = not self._folders["k"].startswith("not written")
        self.post_message(Refresh())

    def facts(self) -> str:
        b = self.bench
        p = b.profile_path
        return (f"profile {p.absolute() if p else 'none yet — write one in the fit step'}\n"
                f"tool    {self._tool_text()}\n"
                f"lua     {self._folders.get('l', 'not written (l)')}\n"
                f"check   {self._folders.get('k', 'not written (k)')}\n"
                f"report  {self._folders.get('r', 'not written (r)')}\n"
                f"dial    {self._comparator()}")

    def _report_state(self) -> str:
        """Whether the report is written, and whether anything it records has changed since."""
        page = self._report_dir() / "index.html"
        if not page.exists():
            return "not written (r)"
        sources = [self.bench.session_dir / JOURNAL, *(c / JOURNAL for c in companions(self.bench.session_dir)),
                   *([self.bench.profile_path] if self.bench.profile_path else [])]
        newest = max((f.stat().st_mtime for f in sources if f.exists()), default=0.0)
        if newest > page.stat().st_mtime:
            return f"{page.absolute()}, older than what it records — r writes it again"
        return str(page.absolute())

    @staticmethod
    def _written(folder: Path | None, key: str) -> str:
        if folder is None or not (folder / "global.lua").exists():
            return f"not written ({key})"
        tool = block_tool(folder / "global.lua")
        return f"{folder.absolute()}" + (f", for {tool}" if tool else "")

    def _tool(self) -> tuple[int, Tool]:
        """The tool index and offsets typed in (MgtuiError saying what is wrong)."""
        index_text = self.query_one("#tool-index", Input).value.strip() or "0"
        xyz_text = self.query_one("#tool-xyz", Input).value.strip()
        if index_text not in [str(n) for n in range(10)]:
            raise MgtuiError(f"tool index {index_text!r} is not 0-9", "type the controller's tool index (0: flange)")
        index = int(index_text)
        if index == 0:
            if xyz_text:
                raise MgtuiError("offsets typed for tool 0, the flange, which has none",
                                 "type the tool's index 1-9, or clear the offsets")
            return 0, Tool()
        if not xyz_text:
            raise MgtuiError(f"tool {index} needs its X,Y,Z offsets",
                             f"type tool {index}'s offsets in mm as set on the controller, e.g. 40,-10,-30")
        try:
            xyz = [parse_number(v) for v in xyz_text.split(",")]
        except ValueError:
            xyz = []
        if len(xyz) != 3:
            raise MgtuiError(f"tool {index}: {xyz_text!r} is not X,Y,Z in mm",
                             f"type tool {index}'s offsets as set on the controller, e.g. 40,-10,-30")
        return index, check_tool_offsets(Tool(*xyz))

    def _tool_text(self) -> str:
        try:
            index, t = self._tool()
        except MgtuiError as exc:
            return f"✗ {exc.what}"
        return "0, the flange" if index == 0 else f"{index}, at {t.x_mm:g}, {t.y_mm:g}, {t.z_mm:g} mm from the flange"

    def _report_dir(self) -> Path:
        return self.bench.session_dir.absolute().with_name(self.bench.session_dir.name + "-report")

    def _write(self, suffix: str, make_files, done: str) -> None:
        folder = self.bench.project_dir(suffix)
        if folder is None:
            self.app.notify("no profile yet: write one in the fit step", severity="warning")
            return
        index, tool = self._tool()

        def work(replace: bool = False):
            if holds_program(folder):
                self.app.call_from_thread(self.ask_then, f"{folder} holds a project. Update only its correction "
                                          "(its P1..P4 and src0.lua stay)?", lambda: self._merge(folder, index, tool))
                return
            profile = load_profile(self.bench.profile_path).with_tool(tool)
            try:
                write_project(make_files(profile, index), folder, replace, (self.bench.profile_path,))
            except OutputExists:
                self.app.call_from_thread(self.ask_then, f"{folder} holds an earlier project. Replace it whole?",
                                          lambda: work(replace=True))
                return
            self._look_at_folders()
            self.post_message(JobDone(f"{'replaced' if replace else 'wrote'} {folder.absolute()}: {done}"))
        self.run_job(work)

    def _merge(self, folder: Path, index: int, tool: Tool) -> None:
        """Job work: the mgtui block into the project in `folder`."""
        profile = load_profile(self.bench.profile_path).with_tool(tool)
        merged = merge_into(profile, index, folder, (self.bench.profile_path,))
        self._look_at_folders()
        self.post_message(JobDone(merge_summary(merged, f"{profile.name} for {tool_words(index, tool)}")))

    def action_lua(self) -> None:
        self._guarded(lambda: self._write("", project_files, "import it (File > Import project, Script mode), teach "
                                          "P1..P4 with user 0 and this tool, Save"))

    def action_check(self) -> None:
        self._guarded(lambda: self._write("-check", check_files, "import it (File > Import project, Script mode), "
                                          "Save, run it, read the log: PASSED or FAILED"))

    def action_into(self) -> None:
        def start():
            if self.bench.profile_path is None:
                raise MgtuiError("no profile to merge", "write one in the fit step first")
            text = self.query_one("#into", Input).value.strip()
            if not text:
                raise MgtuiError("no project folder typed", "tab to the merge into field, type the folder that "
                                 "holds prj.json, Enter, then i")
            index, tool = self._tool()
            folder = Path(text).expanduser()
            self.run_job(lambda: self._merge(folder, index, tool))
        self._guarded(start)

    def _guarded(self, start) -> None:
        """Typed-in values are checked before a job starts; a bad one is a dialog saying which."""
        try:
            start()
        except MgtuiError as exc:
            self.app.push_screen(ErrorDialog("export: check the fields", str(exc)))

    @on(Input.Changed)
    def field_changed(self) -> None:
        self.query_one("#facts", Static).update(self.facts())

    @on(Input.Submitted)
    def field_submitted(self, event: Input.Submitted) -> None:
        if event.input.id != "answer":
            self.query_one("#log").focus()

    def _in_field(self) -> bool:
        return isinstance(self.focused, Input) and self.focused.id != "answer"

    def check_action(self, action: str, parameters: tuple) -> bool | None:
        if action == "keys":
            return not self.busy and self._in_field()
        return super().check_action(action, parameters)

    def action_keys(self) -> None:
        """Esc in a field: back to the keys."""
        self.query_one("#log").focus()

    def action_report(self) -> None:
        folder = self._report_dir()

        def work(replace: bool = False):
            from mgtui.report_pictures import write_html_report  # matplotlib: loaded when first needed

            try:
                profile = load_profile(self.bench.profile_path) if self.bench.profile_path else None
                page = write_html_report(self.bench.reading(), folder, replace, profile, self.bench.comparator_dir,
                                         counted(self.progress))
            except OutputExists:
                self.app.call_from_thread(self.ask_then, f"{folder} holds a report. Write it again?",
                                          lambda: work(replace=True))
                return
            self._look_at_folders()
            self.post_message(JobDone(f"wrote {page}"))
        self.run_job(work)

    def _comparator(self) -> str:
        judged = self.bench.verdict("comparator")
        if judged is not None:
            return f"{judged.mark} {judged.figure}"
        held = self.bench.comparator_holds()
        return f"{self.bench.comparator_dir.absolute()} ({held})" if held else "not run"

    def action_copy(self, what: str) -> None:
        path = self.bench.profile_path if what == "profile" else self.bench.session_dir
        if path is None:
            self.app.notify("no profile yet: write one in the fit step", severity="warning")
            return
        self.app.copy_to_clipboard(str(path.absolute()))
        self.query_one("#log").write(f"the {what}'s path went to the terminal's clipboard (OSC 52; if nothing pastes, "
                                     f"the terminal does not allow it — copy it from here): {path.absolute()}")
