"""Steps `orient` and `tcp`: square the camera to the board, then measure its TCP."""

from __future__ import annotations

from textual.app import ComposeResult
from textual.binding import Binding
from textual.widgets import DataTable

from mgtui.procedures import orientation, tcp
from mgtui.storage.records import Orientation, TcpMeasured
from mgtui.tui.messages import JobDone
from mgtui.tui.screens.base import StepScreen


class OrientScreen(StepScreen):
    STEP, TITLE = "orient", "square the camera to the board"
    KEYS = "o run the check · turn the screws it names · o again until square"
    HELP = f"""\
Is the camera's optical axis square to the board (thesis §4.1)? With an image camera the check
reads the perspective of the four dots around the middle of a cell, averaging frames (3 to 120)
until the average scatters by a third of the threshold; when the vision software reports one
circle only (DVS), it compares two heights over one dot.

It reports the mount's tilt about the flange's x and y axes, the average's own scatter (±, σ/√n
over its frames), and which screw to turn, which way and how far (from the station file's
[camera] mount_* keys: the screws' pitch, where they sit, pull or push; docs/station.md).
✓ the tilt is under the threshold ({orientation.DEFAULT_THRESHOLD_DEG:g}°) and the check's scatter is at most half of it;
⚠ the check's scatter is too large to tell: under the threshold but the scatter over half of it,
or over the threshold by less than twice the scatter (no chasing noise; finer images tell more:
even 120 frames at the simulator's 4 × 4 binning may not); ✗ over it: turn the screws as it says
and press o again.

On the simulator its technician jogs over a cell, and turns the screws (by hand, a little off)
when you press o after a ✗; on a real cell put the camera over the middle of a cell (over a dot
for two heights) on the jog screen first, and turn the screws yourself before o.

Keys: o run the check; F1 this help; [ ] steps."""
    BINDINGS = [Binding("o", "check", "Check")]

    def job_actions(self) -> set[str]:
        return {"check"}

    def facts(self) -> str:
        s = self.bench.session
        checks = s.records(Orientation) if s is not None else []
        if not checks:
            return "no check yet — o runs one"
        o = checks[-1]
        scatter = f" ±{o.scatter_deg:.3f}°" if o.scatter_deg is not None else ""
        return (f"tilt   about x {o.tilt_x_deg:+.3f}°, about y {o.tilt_y_deg:+.3f}°{scatter} ({o.method})\n"
                f"checks {len(checks)} in this session")

    def action_check(self) -> None:
        def work():
            o = orientation.run(self.bench.job(self._cancel, self.progress), screws=self.bench.station.camera.screws,
                                adjusted=True)
            self.post_message(JobDone(f"tilt {o.tilt_x_deg:+.3f}°, {o.tilt_y_deg:+.3f}°: {o.advice}"))
        self.run_job(work)


class TcpScreen(StepScreen):
    STEP, TITLE = "tcp", "measure the camera's TCP"
    KEYS = "t measure (5 places × 3 turns) · the result becomes the session's tool"
    HELP = """\
The camera's TCP (thesis §4.2.2), measured on the board's grid so the arm's own error stays
out: the board frame is taught on two dots, then at five places around the board's middle the
tool turns through three orientations and the camera is centred on whichever dot it lies over.
The board's known pitch ties the dots together; least squares gives the tool.

Shown: the tool, the condition number of the fit (small is good), the residual of every pose,
and what DobotStudio's two-pose method would have given. The result becomes the robot's tool,
the session's gathering tool (when nothing is gathered yet) and, on a real cell, the station
file's [camera] tcp_mm, so later gatherings use it.

On a real cell take the frame poses on the jog screen first (o over dot (0, 0), x over the last
dot of row 0).

Keys: t measure; Esc stops after the current move (all recorded stays; the step's key goes on); F1 this help."""
    BINDINGS = [Binding("t", "measure", "Measure")]
    DEFAULT_CSS = StepScreen.DEFAULT_CSS + "TcpScreen #poses { height: 7; }"

    def compose_body(self) -> ComposeResult:
        yield DataTable(id="poses", show_cursor=False, zebra_stripes=True)

    def on_mount(self) -> None:
        self.query_one("#poses", DataTable).add_columns("place", "r (°)", "dot", "residual (mm)")
        super().on_mount()

    def job_actions(self) -> set[str]:
        return {"measure"}

    def _last(self) -> TcpMeasured | None:
        s = self.bench.session
        found = s.records(TcpMeasured) if s is not None else []
        return found[-1] if found else None

    def facts(self) -> str:
        t = self._last()
        if t is None:
            return "not measured yet — t measures"
        x, y, z = t.tool_mm
        off = ((t.two_pose_mm[0] - x) ** 2 + (t.two_pose_mm[1] - y) ** 2) ** 0.5
        tool = self.bench.session.manifest.gather.tool
        used = "the session gathers with it" if (tool.x_mm, tool.y_mm, tool.z_mm) == t.tool_mm else \
            f"the session gathered with {tool.x_mm:.3f}, {tool.y_mm:.3f} already"
        return (f"TCP    x {x:.3f}  y {y:.3f}  z {z:.3f} mm ({t.camera})\n"
                f"       {used}\n"
                f"fit    condition number {t.condition:.1f}, worst residual {max(t.residual_mm):.4f} mm\n"
                f"       the two-pose method (DobotStudio's) would be {off:.3f} mm off")

    def update_body(self) -> None:
        table = self.query_one("#poses", DataTable)
        table.clear()
        t = self._last()
        if t is not None:
            for p, r in zip(t.poses, t.residual_mm):
                table.add_row(str(p["group"]), f"{p['r_deg']:+.1f}", str(tuple(p["dot"])), f"{r:.4f}")

    def action_measure(self) -> None:
        def work():
            step = tcp.run(self.bench.job(self._cancel, self.progress))
            kept = f"; kept in {step.station_file}" if step.station_file else ""
            self.post_message(JobDone(f"camera TCP {step.tool.x_mm:.3f}, {step.tool.y_mm:.3f}, "
                                      f"{step.tool.z_mm:.3f} mm{kept}"))
        self.run_job(work)
