"""Step `verify`: does the profile still hold? A few dots instead of a full gathering."""

from __future__ import annotations

from textual.app import ComposeResult
from textual.binding import Binding
from textual.widgets import DataTable

from mgtui.procedures import verdicts, verify
from mgtui.procedures.job import Job
from mgtui.runtime import load_profile
from mgtui.tui.messages import JobDone
from mgtui.tui.screens.base import StepScreen


class VerifyScreen(StepScreen):
    STEP, TITLE = "verify", "does the profile still hold?"
    KEYS = "v verify the profile on 9 dots (the board where it was gathered)"
    HELP = f"""\
After a knock, a crash, a re-mastering or a service the arm no longer matches its profile, and
nothing else would tell. With the board back where it was gathered, the camera re-centres on 9
dots spread over the map, starting where the profile puts each, and returns to each once: the
command needed now minus the profile's is what the profile gets wrong today, the return miss
is the arm's repeatability today. The profile holds while the residual stays within
{verify.MEAN_FACTOR:g}× the noise floor in the mean and {verify.POINT_FACTOR:g}× at every dot (the floor: the largest of
today's repeatability, the profile's recorded one and its held-out error).

Each verification is a session of its own beside the gathering (NAME-verify-TIME); a stopped
one goes on with v. `mgtui verify PROFILE` does the same from the command line.

Keys: v verify (or go on); Esc stops after the current move (v goes on); F1 this help."""
    BINDINGS = [Binding("v", "verify", "Verify")]
    DEFAULT_CSS = StepScreen.DEFAULT_CSS + "VerifyScreen #dots { height: auto; max-height: 11; }"

    def __init__(self) -> None:
        super().__init__()
        self.result: verify.Verdict | None = None
        self.journal_dir = None
        """This app run's verification (a new one once it is complete)."""

    def compose_body(self) -> ComposeResult:
        yield DataTable(id="dots", show_cursor=False, zebra_stripes=True)

    def on_mount(self) -> None:
        self.query_one("#dots", DataTable).add_columns("dot", "dx (mm)", "dy", "dz", "off by", "repeat")
        super().on_mount()

    def job_actions(self) -> set[str]:
        return {"verify"}

    def facts(self) -> str:
        p = self.bench.profile_path
        head = f"profile {p or 'none yet — write one in the fit step (or open a session that has one)'}"
        if self.result is None:
            last = self.bench.last_verification
            said = f"the last verification, {last[0]}, below" if last else "not verified yet"
            return head + f"\n{said} — v verifies it now"
        return head + f"\nsession {self.journal_dir}"

    def update_body(self) -> None:
        table = self.query_one("#dots", DataTable)
        table.clear()
        shown = self.result or (self.bench.last_verification[1] if self.bench.last_verification else None)
        for d in shown.dots if shown else []:
            off = sum(v * v for v in d.residual_mm) ** 0.5
            table.add_row(str(d.dot), *(f"{v:+.3f}" for v in d.residual_mm), f"{off:.3f}", f"{d.miss_mm:.3f}")

    def action_verify(self) -> None:
        if self.journal_dir is None or self.result is not None:
            self.journal_dir = self.bench.verify_dir()
        folder = self.journal_dir

        def work():
            if self.bench.profile_path is None:
                from mgtui.errors import MgtuiError

                raise MgtuiError("no profile to verify", "write one in the fit step first")
            profile = load_profile(self.bench.profile_path)
            cell = self.bench.job().cell                                  # opened with the board on the table
            settings = verify.settings_for(profile, self.bench.reading().manifest.needs_gather())
            with cell.session(folder, "tui", gather=settings) as journal:
                result = verify.run(Job(cell, journal, self._cancel, self.progress), profile)
            self.result = result
            self.bench.last_verification = (folder, result)
            self.bench.last_verify = verdicts.verified(result)
            self.post_message(JobDone(result.text))
        self.result = None
        self.run_job(work, asks=True)
