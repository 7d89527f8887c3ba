"""Steps `frame`, `gather` and `repeatability`: the board frame, the grid, the return to every point."""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np
from textual import on
from textual.app import ComposeResult
from textual.binding import Binding
from textual.widgets import DataTable, Input

from mgtui.core.numbers import parse_position
from mgtui.core.stats import error_table, rp_mm
from mgtui.errors import MgtuiError
from mgtui.procedures import frame, gather, gather_target, repeatability
from mgtui.report import position_errors
from mgtui.storage.records import TRAIN, Frame, Point, Repeat, TcpMeasured
from mgtui.storage.session import current_points
from mgtui.tui.dialogs import ErrorDialog
from mgtui.tui.messages import JobDone, WorkProgress
from mgtui.tui.screens.base import StepScreen
from mgtui.tui.widgets import Heatmap

REDRAW_S = 0.3
"""How often a running gathering redraws the heat map and the counts."""


class FrameScreen(StepScreen):
    STEP, TITLE = "frame", "teach the board frame"
    KEYS = "f teach the frame on dot (0, 0) and the last dot of row 0"
    HELP = """\
The board frame the grid is gathered in: the camera is centred on dot (0, 0) and on the last dot
of row 0, each from several fresh approaches (averaged, so one landing's scatter does not tilt
the whole frame). The origin also fixes the reference height.

The spacing check compares how far apart the two dots were found with what the board says; a
frame taught on the wrong dot is refused (it would tilt or stretch everything after it).

On a real cell take the rough poses on the jog screen first (o over dot (0, 0), x over the last
dot of row 0); on the simulator its technician jogs there.

Keys: f teach; Esc stops after the current move; F1 this help."""
    BINDINGS = [Binding("f", "teach", "Teach")]

    def job_actions(self) -> set[str]:
        return {"teach"}

    def facts(self) -> str:
        s = self.bench.session
        found = s.records(Frame, phase=TRAIN) if s is not None else []
        if not found:
            return "not taught yet — f teaches it"
        f, g = found[-1], s.manifest.gather
        apart = math.dist(f.origin_mm[:2], f.x_point_mm[:2])
        expected = (g.cols - 1) * g.pitch_mm
        o, x = f.origin_mm, f.x_point_mm
        return (f"origin   {o[0]:.3f}, {o[1]:.3f}, {o[2]:.3f} mm over dot {f.dots[0]}\n"
                f"x point  {x[0]:.3f}, {x[1]:.3f}, {x[2]:.3f} mm over dot {f.dots[1]}; x axis at {f.angle_deg:.3f}°\n"
                f"spacing  {apart:.3f} mm found, {expected:.3f} on the board ({apart - expected:+.3f} mm: "
                f"the arm's error)\n"
                f"height   camera {f.height_ref_mm:.3f} mm above the board (the reference for every dot)")

    def action_teach(self) -> None:
        def work():
            f = frame.run(self.bench.job(self._cancel, self.progress))
            self.post_message(JobDone(f"frame taught: x axis at {f.angle_deg:.3f}°"))
        self.run_job(work)


class GatherScreen(StepScreen):
    STEP, TITLE = "gather", "gather the grid"
    KEYS = "g gather or go on · o outliers again · a heat map axis · Esc stops"
    HELP = """\
The camera is re-centred over every dot of the grid (thesis §4.3.4): move, measure, correct by
what was seen, until the residual is under the threshold; the command that centred it is stored.
Every landing is journaled as it happens, so a pause, a cancel, a dropped link or a crash loses
nothing: g goes on where it stopped.

The heat map shows the correction each dot needed (command − desired) for one axis at a time, on
one scale shared by x, y and z (a cycles total, x, y, z); the log keeps the last points.

o gathers again the dots whose correction does not fit the smooth error around them (a misread
dot, dust): what the fit step refuses. Their first points stay in the journal as history.

Planes: tab to the heights field and type the heights above the taught plane to gather on, in
mm from the lowest up (0 for one plane; e.g. 0,10,20 for three, as `gather --planes`), Enter.
Dots: tab on to the dots field: all, every K (every K-th column and row from dot (0, 0), as
`gather --every`), a number N (a well-spread lattice of about N dots, as `gather --dots`), or
to T (e.g. to 0.05: start on a sparse lattice, check its profile on dots between, and gather finer
lattices until the check is within T mm, as `gather --target-mm`; the station file's [board]
target_mm makes it the default), Enter.
Both can be changed until the first point is gathered (then the fields go); several planes let the fit step offer
trilinear; fewer dots take less robot time (the moved-board test still lands on every dot).

Keys: g gather or go on; o outliers again; Esc stops after the landing under way (g goes on);
a heat map axis; tab the heights field; F1 this help."""
    BINDINGS = [Binding("g", "gather", "Gather"), Binding("o", "outliers", "Outliers"), Binding("a", "axis", "Axis")]

    def __init__(self) -> None:
        super().__init__()
        self.axis = 0
        self._drawn = 0.0

    DEFAULT_CSS = StepScreen.DEFAULT_CSS + "GatherScreen Input { margin: 0 1; }"

    def compose_body(self) -> ComposeResult:
        yield Input(placeholder="planes: heights in mm, 0 or e.g. 0,10,20 — Enter, before the first point",
                    id="planes", compact=True)
        yield Input(placeholder="dots: all, every K, about N, or to T mm (e.g. to 0.05) — Enter",
                    id="dots", compact=True)
        yield Heatmap(id="heatmap")

    def job_actions(self) -> set[str]:
        return {"gather", "outliers"}

    def facts(self) -> str:
        s = self.bench.session
        if s is None:
            if self.bench.session_on_disk():
                return f"{self.bench.summary()} — see the station step"
            g = self.bench.settings
            if self.bench.target_mm is not None:
                return (f"grid   {g.cols} × {g.rows} at {g.pitch_mm:g} mm{_planes(g)}: g gathers to the target"
                        f"{self._target()}\n{self.bench.summary()}")
            return (f"grid   {gather.plan_text(g)}{_planes(g)}, {g.total_points} points: g "
                    f"gathers them\n{self.bench.summary()}")
        g = s.manifest.gather
        pts = current_points(s, TRAIN)
        planes = _planes(g)
        speed = self.bench.cell.envelope.default_speed_percent if self.bench.cell is not None else "?"
        grid = f"{g.cols} × {g.rows} at {g.pitch_mm:g} mm" if g.every == (1, 1) else gather.plan_text(g)
        line = (f"grid   {grid}{planes}; threshold {g.threshold_mm:g} mm; "
                f"speed {speed} %{self._target()}\npoints {len(pts)} of {g.total_points}")
        if pts:
            moves = [p.moves for p in pts]
            t = position_errors(s)
            line += (f"; {np.mean(moves):.2f} landings each, {sum(not p.converged for p in pts)} not converged; "
                     f"error mean {t.total.mean:.3f} mm, max {t.total.max:.3f} mm")
        elif not s.records(TcpMeasured):
            tool = g.tool
            line += (f"\ntool   {tool.x_mm:g}, {tool.y_mm:g}, {tool.z_mm:g} mm, not measured in this session: "
                     "the tcp step measures it (every point is gathered with it)")
        return line

    def _target(self) -> str:
        t = self.bench.target_mm
        return "" if t is None else f"\ntarget {t:g} mm mean error: sparse first, finer until a check is within it"

    def update_body(self) -> None:
        s = self.bench.session
        held = bool(s is not None and s.manifest.gather is not None and s.records(Point, phase=TRAIN))
        for field in self.query("#planes, #dots"):
            field.display = not held                                   # the plan is fixed once a point is in
        if s is None or s.manifest.gather is None:
            self.query_one(Heatmap).show(0, 0, [], Heatmap.AXES[self.axis])     # a new session: nothing yet
            return
        g = s.manifest.gather
        pts = current_points(s, TRAIN)
        plane = pts[-1].plane if pts else 0
        cells = [(p.plane, p.dot, np.subtract(p.commanded_mm, p.desired_mm)) for p in pts if p.plane == plane]
        self.query_one(Heatmap).show(g.cols, g.rows, cells, Heatmap.AXES[self.axis])

    @on(Input.Submitted, "#planes")
    def planes_submitted(self, event: Input.Submitted) -> None:
        try:
            planes = tuple(parse_position(v) for v in event.value.split(","))
            settings = replace(self.bench.settings, planes_dz_mm=planes)          # checked: lowest up, each once
        except (ValueError, MgtuiError) as exc:
            said = exc.what if isinstance(exc, MgtuiError) else str(exc)
            field = event.input
            self.app.push_screen(ErrorDialog("gather: check the heights", f"{event.value!r}: {said} — type the "
                                             "heights in mm from the lowest up, e.g. 0,10,20"),
                                 lambda _: field.focus())            # back to the field, to type them again
            return
        self._plan(event, settings, {"planes_dz_mm": planes}, f"planes {_heights(planes)} mm: g gathers on them")

    @on(Input.Submitted, "#dots")
    def dots_submitted(self, event: Input.Submitted) -> None:
        g = self.bench.settings
        try:
            plan = gather.parse_plan(event.value, g.cols, g.rows)
            settings = replace(g, every=plan.every) if plan.every else g           # checked against the board
        except MgtuiError as exc:
            field = event.input
            self.app.push_screen(ErrorDialog("gather: check the dots", f"{exc.what} — {exc.todo}"),
                                 lambda _: field.focus())
            return
        self.bench.target_mm = plan.target_mm
        if plan.target_mm is not None:                                  # the plan grows as it goes: nothing to set
            event.input.value = ""
            self.query_one("#log").focus()
            self.refresh_view()
            return
        self._plan(event, settings, {"every": plan.every}, f"{gather.plan_text(settings)}: g gathers them")

    def _plan(self, event: Input.Submitted, settings, changes: dict, said: str) -> None:
        """A checked change of the plan: kept for the session to be made, or written into the one open."""
        event.input.value = ""
        self.query_one("#log").focus()                                 # the step's keys work again
        if self.bench.session is None and not self.bench.session_on_disk():
            self.bench.settings = settings                             # the session is made with them
            self.refresh_view()
            return

        def work():
            gather.set_plan(self.bench.job().session, **changes)
            self.bench.settings = settings
            self.post_message(JobDone(said))
        self.run_job(work)

    def on_work_progress(self, m: WorkProgress) -> None:
        super().on_work_progress(m)
        now = time.monotonic()
        if now - self._drawn >= REDRAW_S:                 # the map and the counts, a few times a second
            self._drawn = now
            self.query_one("#facts").update(self.facts())
            self.update_body()

    def action_axis(self) -> None:
        self.axis = (self.axis + 1) % len(Heatmap.AXES)
        self.update_body()

    def action_gather(self) -> None:
        target = self.bench.target_mm

        def work():
            job = self.bench.job(self._cancel, self.progress)
            frame.run(job)
            if target is not None:
                rounds = gather_target.run(job, target)
                self.post_message(JobDone(f"gathered to {target:g} mm: {rounds[-1].text()}"))
                return
            summary = gather.run(job)
            self.post_message(JobDone(f"gathered {summary.points} points ({summary.gathered_now} this run, "
                                      f"{summary.moves_mean:.2f} landings per point)"))
        self.run_job(work)

    def action_outliers(self) -> None:
        def work():
            job = self.bench.job(self._cancel, self.progress)
            dots = gather.outlier_dots(job.session)
            if not dots:
                self.post_message(JobDone("no outliers: every point fits the smooth error around it"))
                return
            gather.redo(job.session, dots, "an outlier: its correction did not fit its neighbours'")
            frame.run(job)
            summary = gather.run(job)
            n = summary.gathered_now
            self.post_message(JobDone(f"gathered {', '.join(map(str, dots))} again ({n} point{'s' * (n != 1)})"))
        self.run_job(work)


def _planes(g) -> str:
    """The planes of a gathering, for its facts ("" for one plane at 0)."""
    return "" if g.planes_dz_mm == (0.0,) else f", planes {_heights(g.planes_dz_mm)} mm"


def _heights(planes_dz_mm) -> str:
    return ", ".join(f"{d:+g}" for d in planes_dz_mm)


class RepeatabilityScreen(StepScreen):
    STEP, TITLE = "repeatability", "return to every point"
    KEYS = "r return to every gathered point and measure the miss"
    HELP = """\
The repeatability pass (thesis §4.4.2): the robot returns to every gathered command, from its
approach, and the camera measures how far it lands from where it landed when the point was
gathered. Shown: the mean and max miss, and the ISO 9283 figure RP: mean + 3·S of the misses (the
miss at each point) over √2, since a miss spans two landings each scattered about the arm's mean;
always with the count of points it is based on. A corrected point cannot land closer than this.

Once a pass is done, r runs another (after the arm has warmed up, say); the verdict judges the
latest finished pass.

Keys: r run (or go on); Esc stops after the current move (r goes on); F1 this help."""
    BINDINGS = [Binding("r", "run_pass", "Run")]
    DEFAULT_CSS = StepScreen.DEFAULT_CSS + "RepeatabilityScreen #points { height: 7; }"

    def compose_body(self) -> ComposeResult:
        yield DataTable(id="points", show_cursor=False, zebra_stripes=True)

    def on_mount(self) -> None:
        self.query_one("#points", DataTable).add_columns("dot", "plane", "x (mm)", "y (mm)", "z (mm)", "miss (mm)")
        super().on_mount()

    def job_actions(self) -> set[str]:
        return {"run_pass"}

    def _repeats(self) -> list[Repeat]:
        """The pass in view: the one running or last run."""
        s = self.bench.session
        found = repeatability.passes(s) if s is not None else {}
        return found[max(found)] if found else []

    def facts(self) -> str:
        reps = self._repeats()
        points = len(current_points(self.bench.session, TRAIN)) if self.bench.session else 0
        if not reps:
            return f"not run yet — r returns to the {points} gathered points" if points else \
                "nothing gathered yet — gather first, then r returns to every point"
        t = error_table([r.displacement_mm for r in reps])
        misses = rp_mm(np.linalg.norm([r.displacement_mm for r in reps], axis=1))
        which = f"pass {reps[0].pass_no}: " if reps[0].pass_no > 1 else ""
        return (f"miss   {which}mean {t.total.mean:.3f} mm, max {t.total.max:.3f} mm (x {t.x.mean:.3f}, "
                f"y {t.y.mean:.3f}, z {t.z.mean:.3f})\n"
                f"ISO    RP {misses / math.sqrt(2):.3f} mm (the misses' mean + 3·S {misses:.3f} ÷ √2), "
                f"over {len(reps)} of {points} points")

    def update_body(self) -> None:
        """The table gains the points measured since it was last drawn (newest in view)."""
        table = self.query_one("#points", DataTable)
        reps = self._repeats()
        if len(reps) < table.row_count:
            table.clear()
        for r in reps[table.row_count:]:
            d = r.displacement_mm
            table.add_row(str(r.dot), str(r.plane), *(f"{v:+.3f}" for v in d), f"{math.hypot(*d):.3f}")
        table.scroll_end(animate=False)

    def on_work_progress(self, m: WorkProgress) -> None:
        super().on_work_progress(m)
        self.refresh_view()

    def action_run_pass(self) -> None:
        def work():
            job = self.bench.job(self._cancel, self.progress)
            pass_no = repeatability.pass_to_run(job.session)
            n = repeatability.run(job, pass_no)
            self.post_message(JobDone(f"repeatability pass {pass_no}: {n} points"))
        self.run_job(work)
