"""Step `jog`: move the robot in gated steps and look through the camera; take the frame poses."""

from __future__ import annotations

from textual.app import ComposeResult
from textual.binding import Binding
from textual.widgets import Static

from mgtui.devices.protocols import ImageProbe
from mgtui.errors import DeviceError
from mgtui.procedures.jog import STEPS_MM, jog
from mgtui.storage.records import Axes
from mgtui.tui.messages import JobDone
from mgtui.tui.screens.base import StepScreen
from mgtui.tui.widgets import dot_view


class JogScreen(StepScreen):
    STEP, TITLE = "jog", "move the robot by hand"
    AUTO_FOCUS = ""
    """The arrows and PgUp/PgDn jog: nothing focused may take them for scrolling."""
    KEYS = "←→ x · ↑↓ y · PgUp/PgDn z · , . r · + - step · v look · o/x take frame pose"
    HELP = """\
Jog the robot in small steps along the base frame's axes. Every step passes the safety envelope
(workspace, floor above the board, reach, joint limits, longest step), like every other move.

Keys
  ← →        x − / +              ↑ ↓   y + / −
  PgUp PgDn  z + / −              , .   r − / + (degrees)
  + -        step size: 0.01, 0.1, 1 or 10 mm (degrees for r)
  v          look: the dot under the camera, drawn around the image
             centre, and what the probe says
  o          take this pose as the frame's origin (the camera over
             dot (0, 0))
  x          take this pose as the frame's x-axis point (over the last
             dot of row 0, or the test's x dot)

On a real cell the frame, TCP and test steps use the poses taken here (on the simulator its own
technician jogs). A camera measures in millimetres once its image axes are mapped (the first
frame or TCP step maps them); before that the view shows what the camera sees."""
    _MOVE = Binding.Group("Jog", compact=True)
    _SIZE = Binding.Group("Size", compact=True)
    BINDINGS = [Binding("left", "jog('x', -1)", "x−", key_display="←", group=_MOVE),
                Binding("right", "jog('x', 1)", "x+", key_display="→", group=_MOVE),
                Binding("up", "jog('y', 1)", "y+", key_display="↑", group=_MOVE),
                Binding("down", "jog('y', -1)", "y−", key_display="↓", group=_MOVE),
                Binding("pageup", "jog('z', 1)", "z+", key_display="PgUp", group=_MOVE),
                Binding("pagedown", "jog('z', -1)", "z−", key_display="PgDn", group=_MOVE),
                Binding("comma", "jog('r', -1)", "r−", key_display=",", group=_MOVE),
                Binding("full_stop", "jog('r', 1)", "r+", key_display=".", group=_MOVE),
                Binding("plus", "size(1)", "Step +", key_display="+", group=_SIZE),
                Binding("minus", "size(-1)", "Step −", key_display="-", group=_SIZE),
                Binding("v", "look", "Look"), Binding("o", "take('origin')", "Origin"),
                Binding("x", "take('x')", "X point")]

    def __init__(self) -> None:
        super().__init__()
        self.step_index = 2
        self.pose = None
        self.view = None

    def compose_body(self) -> ComposeResult:
        yield Static("", id="view")

    def on_mount(self) -> None:
        super().on_mount()
        self.query_one("#log").can_focus = False

    def on_screen_resume(self) -> None:
        super().on_screen_resume()
        self.action_look()                        # the live pose and view, whenever the step is opened

    def job_actions(self) -> set[str]:
        return {"jog", "look", "take"}

    def facts(self) -> str:
        p = self.pose
        where = "unknown — v reads it" if p is None else \
            f"x {p.x_mm:.3f}  y {p.y_mm:.3f}  z {p.z_mm:.3f} mm  r {p.r_deg:.2f}°"
        origin, x_point = self.bench.person.poses
        taken = ", ".join(f"{n} ({', '.join(f'{v:.2f}' for v in xyz)})" for n, xyz in (("origin", origin),
                                                                                     ("x point", x_point)) if xyz)
        return f"pose   {where}\nstep   {STEPS_MM[self.step_index]:g} mm\ntaken  {taken or 'no frame poses yet'}"

    def update_body(self) -> None:
        if self.view is not None:
            self.query_one("#view", Static).update(self.view)

    def _look(self) -> None:
        """Read the pose and what the probe sees (on the worker)."""
        cell = self.bench.cell
        self.pose = cell.robot.pose()
        probe = cell.probe
        kept = self.bench.session.records(Axes) if self.bench.session is not None else []
        if isinstance(probe, ImageProbe) and probe.mapping is None and kept:
            probe.mapping = kept[-1].mapping
        if isinstance(probe, ImageProbe) and probe.mapping is None:
            self.view = dot_view(None, probe.check() + " (axes not mapped yet: no millimetres)")
            return
        try:
            m = probe.measure()
        except DeviceError as exc:
            self.view = dot_view(None, exc.what)
            return
        self.view = dot_view(m, f"dot {m.dx_mm:+.3f} mm along x, {m.dy_mm:+.3f} mm along y of the centre; "
                                f"{m.height_mm:.2f} mm above the board ({m.method})")

    def action_jog(self, axis: str, sign: int) -> None:
        size = STEPS_MM[self.step_index]

        def work():
            self.bench.open(with_session=False)
            jog(self.bench.cell, axis, sign * size)
            self._look()
        self.run_job(work)

    def action_size(self, delta: int) -> None:
        self.step_index = max(0, min(len(STEPS_MM) - 1, self.step_index + delta))
        self.refresh_view()

    def action_look(self) -> None:
        def work():
            self.bench.open(with_session=False)
            self.bench.look()
            self._look()
        self.run_job(work)

    def action_take(self, which: str) -> None:
        def work():
            self.bench.open(with_session=False)
            pose = self.bench.cell.robot.pose()
            self.bench.person.take_pose(which, (pose.x_mm, pose.y_mm, pose.z_mm))
            self.pose = pose
            self.post_message(JobDone(f"took {which}: {pose.x_mm:.3f}, {pose.y_mm:.3f}, {pose.z_mm:.3f} mm"))
        self.run_job(work)
