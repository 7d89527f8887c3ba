"""Step `comparator`: the dial-gauge test on the milled plate, readings typed in or from the gauge."""

from __future__ import annotations

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import VerticalScroll
from textual.widgets import Static

from mgtui.procedures import comparator
from mgtui.procedures.comparator import latest_readings, plan, teach_steps
from mgtui.procedures.job import Job
from mgtui.report import comparator_summary
from mgtui.runtime import load_profile
from mgtui.tui.messages import JobDone, WorkProgress
from mgtui.tui.screens.base import StepScreen
from mgtui.tui.widgets import PlainText


class ComparatorScreen(StepScreen):
    STEP, TITLE = "comparator", "the dial-gauge test on the milled plate"
    KEYS = "k run or go on · m typed / from the gauge · Esc stops — every reading is kept"
    HELP = """\
The comparator test (thesis §5.9–5.12): with the plate on the table, a dial gauge on the flange
presses every face of the milled bosses — sides with the gauge horizontal, tops with it raised —
with no correction and with the profile, after the plate frame is taught by pressing the first
and last spot of row 0. How much more or less the plunger is pressed than planned is the arm's
error. The table fills in as the readings arrive, one row per method (the thesis's full tables:
`mgtui report SESSION`, with the comparator session's directory).

Typed readings (m): before each one the line at the bottom says which spot, face and axis is
read, or that it is the gauge's zero; type what the gauge shows and Enter. Empty or `s REASON`
skips it (a skipped reading is asked again when the test goes on), `b` goes back one reading
to type it again (the new value replaces it; the zero too, at the first reading after it). On the simulator the prompt shows the simulated
gauge's value, to practise the flow. On a cell you are asked to mount the gauge when its
mounting changes (three times in all).

Keys: k run or go on; m typed / gauge; Esc stops after the current reading (k goes on); F1 this help."""
    BINDINGS = [Binding("k", "run_test", "Run"), Binding("m", "mode", "Typed/gauge")]
    DEFAULT_CSS = StepScreen.DEFAULT_CSS + """
    ComparatorScreen #tables { height: auto; max-height: 8; }
    """

    def __init__(self) -> None:
        super().__init__()
        self.typed = False

    def compose_body(self) -> ComposeResult:
        with VerticalScroll(id="tables"):
            yield PlainText("k starts the test (the cell is opened with the plate on the table)", id="report")

    def job_actions(self) -> set[str]:
        return {"run_test", "mode"}

    def facts(self) -> str:
        b = self.bench
        plate = b.station.plate_spec()
        s = b.comparator_session
        planned = len(teach_steps(plate)) + len(plan(plate, ["uncorrected", *(["profile"] if b.profile_path else [])]))
        held = None
        if s is not None:
            readings = latest_readings(s)
            skipped = sum(r.skipped is not None for r in readings)
            done = f"readings {len(readings) - skipped} of {planned}" + (f" ({skipped} skipped)" if skipped else "")
        else:
            done, held = f"{planned} readings", b.comparator_holds()
        return (f"plate    {plate.cols} × {plate.rows} spots at {plate.pitch_mm:g} mm from "
                f"({', '.join(f'{v:g}' for v in plate.origin_mm)}) mm; {done}\n"
                f"profile  {b.profile_path or 'none (the fit step writes one): no correction only'}\n"
                f"session  {b.comparator_dir}" + (f" — {held}; k goes on" if held else "")
                + "\n"
                f"readings {'typed in' if self.typed else 'from the gauge'} (m changes it)")

    def update_body(self) -> None:
        s = self.bench.comparator_session
        if s is not None:
            self.query_one("#report", Static).update(comparator_summary(s))

    def on_work_progress(self, m: WorkProgress) -> None:
        super().on_work_progress(m)
        self.refresh_view()

    def action_mode(self) -> None:
        self.typed = not self.typed
        self.refresh_view()

    def action_run_test(self) -> None:
        typed = self.typed

        def work():
            session = self.bench.comparator(manual=typed)
            p = self.bench.profile_path
            profiles = {load_profile(p).name: load_profile(p)} if p else {}
            n = comparator.run(Job(self.bench.cell, session, self._cancel, self.progress), profiles)
            self.post_message(JobDone(f"comparator: {n} readings done"))
        self.run_job(work, asks=True)
