"""The comparator test (step `comparator`, thesis §2.4, §5.9–5.12): a dial gauge on the flange presses the faces
of a milled plate; how much more or less it is pressed than planned is the arm's error.

1. Teach the plate frame, as a technician teaches any frame with the arm itself: press the
   four sides and the top of the first and last spot of the first row where the drawing puts
   them; each spot's taught point is where the arm must be commanded to be on its centre.
2. For each axis (the gauge horizontal pressing sides, or raised pressing tops), each method
   (no correction: the taught frame alone, then each profile counter-corrected to the taught
   frame), each spot and side: go above the spot, down to a stand-off before the face, along
   the plunger onto the face planned to press it by the axis's preload, read, back out.
   Error along the approach = compression − preload.

The gauge's zero is read with the plunger free whenever the tool changes. Every reading is
journaled as it is taken, so a stopped test resumes where it stopped.
"""

from __future__ import annotations

import threading
from dataclasses import replace
from typing import Callable

import numpy as np

from mgtui.core.frames import UserFrame, two_point_frame
from mgtui.core.kinematics import Pose, Tool
from mgtui.core.plate import SIDES, PlateSpec, contact_in_plate
from mgtui.core.stats import ErrorTable, error_table
from mgtui.devices.protocols import Dial, ReEnterLast, Robot
from mgtui.errors import DeviceError, MgtuiError, OutsideMappedArea, ProcedureError
from mgtui.procedures.job import Eta, Job, ProgressFn, check_cancel, no_progress
from mgtui.runtime import Profile
from mgtui.station import PLATE
from mgtui.storage.manifest import ComparatorSettings
from mgtui.storage.records import DialZero, PlateFrame, Reading
from mgtui.storage.session import Journal

UNCORRECTED = "uncorrected"
MountFn = Callable[[str], None]
"""Called before the gauge is needed in the other mounting ("side" or "top"): the technician
re-mounts it (the simulator's gauge turns by itself)."""
TEACH = "teach"
"""The readings that teach the plate frame (method name in the journal)."""


def run(job: Job, profiles: dict[str, Profile]) -> int:
    """Teach the plate frame if needed, then take every reading of the plan not yet in the
    session (the gauge re-mounted by the technician when its mounting changes); how many
    readings of the whole test are done."""
    m = job.session.manifest
    if m.comparator is None or m.plate is None:
        raise MgtuiError(f"session {job.session.name} is a gathering, not a comparator test",
                         "give a new session directory for the comparator test")
    if job.cell.fixture != PLATE:
        raise MgtuiError("the comparator test needs the cell opened with the plate on the table",
                         "open the cell with fixture PLATE (its floor is the plate's)")
    job.cell.ready()
    return run_comparator(job.cell.robot, job.cell.dial, job.session, m.plate, m.comparator, profiles,
                          job.cancel, job.progress, mount=job.technician.mount_gauge)


def teach_spots(plate: PlateSpec) -> tuple[tuple[int, int], tuple[int, int]]:
    return (0, 0), (plate.cols - 1, 0)


PLAN_AXES = ("z", "x", "y")
"""Teaching ends with the gauge raised, so the test starts with z: three gauge mountings in all."""


def plan(plate: PlateSpec, methods: list[str]) -> list[tuple[str, str, tuple[int, int], str]]:
    """(axis, method, spot, side) in the order the test runs them: one gauge mounting per axis kind."""
    return [(axis, m, spot, side) for axis in PLAN_AXES for m in methods
            for spot in plate.spots() for side in SIDES[axis]]


class _Presser:
    """Moves the gauge onto faces and reads it; keeps track of the tool and its zero."""

    def __init__(self, robot: Robot, dial: Dial, session: Journal, plate: PlateSpec, settings: ComparatorSettings,
                 mount: MountFn):
        self.robot, self.dial, self.session, self.plate, self.settings = robot, dial, session, plate, settings
        self.mount = mount
        self._tool: Tool | None = None
        self._zero = 0.0
        self.last: Reading | DialZero | None = None
        """The last reading or zero journaled (`b` at a typed reading types it again)."""

    def press(self, base: Reading, kind: str, frame: UserFrame, p_plate: np.ndarray, d_plate: np.ndarray,
              command: np.ndarray, uncorrected: np.ndarray) -> Reading:
        """Press the face at `p_plate` (in `frame`) with `command`; the journal record."""
        s = self.settings
        d = _turn(frame, d_plate)
        r_deg = base.r_deg
        tool = s.tools[kind]
        if self._tool != tool:
            self.mount(kind)
            self.robot.set_tool(tool)
            self._zero = self._read_zero(frame, kind, r_deg)
            self._tool = tool
        preload = base.preload_mm
        start = command - d * (s.standoff_mm + preload)
        above = start.copy()
        above[2] = frame.origin_mm[2] + s.clearance_mm
        path = [start] if kind == "top" else [above, start]
        for p in path:
            self.robot.move_to(Pose(*p, r_deg))
        self.robot.move_to(Pose(*command, r_deg), Pose(*uncorrected, r_deg))
        try:
            raw, problem = self._read(_label(base)), ""
        except DeviceError as exc:
            raw, problem = None, exc.what
        for p in reversed(path):
            self.robot.move_to(Pose(*p, r_deg))
        rec = replace(base, commanded_mm=tuple(float(v) for v in command), zero_mm=self._zero)
        return replace(rec, skipped=problem) if raw is None else self._result(rec, raw)

    def _result(self, rec: Reading, raw: float) -> Reading:
        """The reading `raw` against the zero `rec` was pressed with: compression and error along the axis."""
        pressed = raw - rec.zero_mm
        d_plate = contact_in_plate(self.plate, rec.spot, rec.axis, rec.side)[1]
        return replace(rec, raw_mm=raw, pressed_mm=pressed, contact=bool(pressed > self.dial.resolution_mm),
                       error_mm=float((pressed - rec.preload_mm) * d_plate["xyz".index(rec.axis)]), skipped=None)

    def _read(self, what: str) -> float:
        """One reading; `b` typed first re-enters the last reading journaled, then this one is asked again."""
        ask = what
        while True:
            try:
                return self.dial.read_mm(ask)
            except ReEnterLast:
                ask = f"{self._re_enter_last()}; now {what}"

    def _re_enter_last(self) -> str:
        """Type the last reading (or the zero, read since) again; what became of it."""
        last = self.last
        if last is None:
            return "no reading before this one"
        if isinstance(last, DialZero):
            try:
                raw = self.dial.read_mm(f"again, the zero ({last.tool} mounting, was {last.raw_mm:g})")
            except (ReEnterLast, DeviceError):
                return f"the zero kept at {last.raw_mm:g}"
            self.last = self.session.append(DialZero(tool=last.tool, raw_mm=raw))
            self._zero = raw
            return f"the zero now {raw:g}"
        if last.raw_mm is None:
            return f"{_label(last)} was skipped: it is asked again when the test resumes"
        try:
            raw = self.dial.read_mm(f"again, {_label(last)} (was {last.raw_mm:g})")
        except (ReEnterLast, DeviceError):
            return f"{_label(last)} kept at {last.raw_mm:g}"
        self.last = self.session.append(self._result(last, raw))
        return f"{_label(last)} now {raw:g}"

    def _read_zero(self, frame: UserFrame, kind: str, r_deg: float) -> float:
        """The gauge with the plunger free, above the first spot."""
        free = frame.to_base(np.array([0.0, 0.0, self.settings.clearance_mm + self.settings.standoff_mm]))
        self.robot.move_to(Pose(*free, r_deg))
        zero = self._read(f"the zero ({kind} mounting), plunger free above spot (0, 0)")
        self.last = self.session.append(DialZero(tool=kind, raw_mm=zero))
        return zero


def teach_steps(plate: PlateSpec) -> list[tuple[str, str, tuple[int, int], str]]:
    """Sides of both spots with the gauge horizontal, then their tops with it raised."""
    return [(axis, TEACH, spot, side) for axes in (("x", "y"), ("z",)) for spot in teach_spots(plate)
            for axis in axes for side in SIDES[axis]]


def teach_plate(robot: Robot, dial: Dial, session: Journal, plate: PlateSpec, settings: ComparatorSettings,
                cancel: threading.Event | None = None, progress: ProgressFn = no_progress,
                mount: MountFn = lambda kind: None) -> None:
    """Press the first and last spot of the first row where the drawing (`plate`) puts them,
    uncorrected (readings already in the session are kept)."""
    presser = _Presser(robot, dial, session, plate, settings, mount)
    _teach(presser, _Tally(session, teach_steps(plate)), cancel, progress)


def _teach(presser: _Presser, tally: _Tally, cancel, progress) -> None:
    _run(presser, teach_steps(presser.plate), {}, {TEACH: drawing_frame(presser.plate)}, cancel, progress, tally)


def drawing_frame(plate: PlateSpec) -> UserFrame:
    """The plate frame where the drawing puts it: origin on spot (0, 0)'s top."""
    return UserFrame(tuple(float(v) for v in plate.T_base_plate[:3, 3] + (0, 0, plate.boss_height_mm)),
                     plate.angle_deg)


def method_frame(session: Journal, plate: PlateSpec, settings: ComparatorSettings,
                 profile: Profile | None = None) -> UserFrame:
    """The plate frame as the teaching readings place it — for no correction, in commanded
    coordinates (what teaching by hand gives); for a profile, in the profile's terms: each
    teaching command is mapped to where the profile says it landed, with the tool and
    orientation it was pressed with, and the faces found from there."""
    drawing = drawing_frame(plate)
    tops = []
    for spot in teach_spots(plate):
        along: dict = {}
        for r in latest_readings(session, method=TEACH, spot=spot):
            if not r.contact:
                continue
            c = np.array(r.commanded_mm)
            if profile is not None:
                tool = settings.tools["top" if r.axis == "z" else "side"]
                c = profile.with_tool(tool, r.r_deg).landing(c[None])[0]
            face, d_plate = contact_in_plate(plate, spot, r.axis, r.side)
            i = "xyz".index(r.axis)
            landed = drawing.from_base(c) + (0.0, 0.0, plate.boss_height_mm)        # plate coordinates
            centre_to_face = face[i] - (spot[i] * plate.pitch_mm if i < 2 else plate.boss_height_mm)
            along.setdefault(i, []).append(landed[i] - r.pressed_mm * d_plate[i] - centre_to_face)
        if len(along) < 3:
            raise ProcedureError(f"spot {spot}: the gauge did not read on every face, the plate frame cannot be taught",
                                 "check the plate's position in mgtui.toml ([plate] origin_mm, angle_deg) "
                                 "and the preloads, then run the test again")
        top = np.array([float(np.mean(along[i])) for i in range(3)])
        tops.append(drawing.to_base(top - (0.0, 0.0, plate.boss_height_mm)))
    return two_point_frame(*tops)


def run_comparator(robot: Robot, dial: Dial, session: Journal, plate: PlateSpec, settings: ComparatorSettings,
                   profiles: dict[str, Profile], cancel: threading.Event | None = None,
                   progress: ProgressFn = no_progress, mount: MountFn = lambda kind: None) -> int:
    """Teach the plate frame if needed, then take every reading of the plan not yet in the
    session; returns how many readings are done."""
    tally = _Tally(session, teach_steps(plate) + plan(plate, [UNCORRECTED, *profiles]))
    presser = _Presser(robot, dial, session, plate, settings, mount)          # one gauge, mounted once per kind
    _teach(presser, tally, cancel, progress)
    frames: dict[str, UserFrame | str] = {UNCORRECTED: method_frame(session, plate, settings)}
    for name, p in profiles.items():
        try:
            frames[name] = method_frame(session, plate, settings, p)
        except OutsideMappedArea as exc:
            frames[name] = f"the profile cannot place the plate: {exc.what}"
    kept = {r.method for r in session.records(PlateFrame)}
    for name, f in frames.items():
        if name not in kept:
            session.append(PlateFrame(method=name, refused=f) if isinstance(f, str) else
                           PlateFrame(method=name, origin_mm=tuple(f.origin_mm), angle_deg=f.angle_deg))
    return _run(presser, plan(plate, list(frames)), profiles, frames, cancel, progress, tally)


class _Tally:
    """Progress over the whole test (teaching and plan), resumed runs included."""

    def __init__(self, session: Journal, steps) -> None:
        self.keys = {_step_key(s) for s in steps}
        self.done = {r.key for r in latest_readings(session) if not _asked_again(r)} & self.keys
        self.eta = Eta(len(self.keys), len(self.done))

    def report(self, key, message: str):
        self.done.add(key)
        return self.eta.report(len(self.done), message)


def _run(presser: _Presser, steps, profiles, frames: dict[str, UserFrame | str], cancel, progress,
         tally: _Tally) -> int:
    """`frames`: the plate frame each method commands in (or why it has none); the first one
    also places the moves. Returns how many readings of the whole test are done."""
    session, plate, settings = presser.session, presser.plate, presser.settings
    frame = next(iter(frames.values()))
    for axis, method, spot, side in steps:
        if _step_key((axis, method, spot, side)) in tally.done:
            continue
        check_cancel(cancel)
        kind = "top" if axis == "z" else "side"
        face, d_plate = contact_in_plate(plate, spot, axis, side)
        preload = float(settings.preload_mm[axis])
        p_plate = face + d_plate * preload - (0.0, 0.0, plate.boss_height_mm)   # frame origin: spot (0, 0)'s top
        r_deg = _tool_r_deg(_turn(frame, d_plate))
        uncorrected = frame.to_base(p_plate)
        base = Reading(axis=axis, method=method, spot=tuple(spot), side=side,
                       plate_mm=tuple(float(v) for v in p_plate), r_deg=r_deg, preload_mm=preload)
        try:
            if isinstance(frames[method], str):
                raise OutsideMappedArea(frames[method])
            if method in profiles:
                command = np.array(profiles[method].with_tool(settings.tools[kind], r_deg).correct(
                    *frames[method].to_base(p_plate)))
            else:
                command = frames[method].to_base(p_plate)
        except OutsideMappedArea as exc:
            rec = session.append(replace(base, skipped=exc.what))
        else:
            rec = presser.last = session.append(presser.press(base, kind, frame, p_plate, d_plate, command,
                                                              uncorrected))
        what = rec.skipped or f"{rec.error_mm:+.3f} mm"
        progress(tally.report(rec.key, f"{method}: spot {tuple(spot)} {axis}{side}: {what}"))
    return len(tally.done)


def _label(r: Reading) -> str:
    return f"{r.method}: spot {r.spot} {r.axis}{r.side}"


def latest_readings(session: Journal, **match) -> list[Reading]:
    """The readings that stand: for each axis, method, spot and side the last one journaled (a
    reading typed again supersedes the earlier one)."""
    last: dict = {}
    for r in session.records(Reading, **match):
        last[r.key] = r
    return list(last.values())


def comparator_complete(session: Journal) -> bool:
    """Every reading of the plan stands (for the methods the plate frames were placed for)."""
    m = session.manifest
    methods = [r.method for r in session.records(PlateFrame)]
    if m.plate is None or not methods:
        return False
    steps = {_step_key(s) for s in teach_steps(m.plate) + plan(m.plate, methods)}
    return steps <= {r.key for r in latest_readings(session) if not _asked_again(r)}


def _asked_again(r: Reading) -> bool:
    """Skipped at the gauge (pressed, but no reading): asked again when the test resumes."""
    return r.skipped is not None and r.commanded_mm is not None


def _turn(frame: UserFrame, d_plate: np.ndarray) -> np.ndarray:
    return frame.T_base_frame[:3, :3] @ d_plate


def _step_key(step) -> tuple:
    axis, method, spot, side = step
    return (axis, method, tuple(spot), side)


def _tool_r_deg(direction: np.ndarray) -> float:
    """The orientation that points the side plunger (flange +x) along a horizontal approach;
    0 for the raised gauge pressing down."""
    if abs(direction[2]) > 0.5:
        return 0.0
    return round(float(np.degrees(np.arctan2(direction[1], direction[0]))), 9)


def _spot_error(session: Journal, method: str, spot) -> np.ndarray | None:
    """Plate-axis error of one spot (x and y: the mean of both sides), None unless every
    axis has a reading in contact."""
    per_axis: dict = {}
    for r in latest_readings(session, method=method, spot=tuple(spot)):
        if r.contact:
            per_axis.setdefault(r.axis, []).append(r.error_mm)
    if not all(a in per_axis for a in "xyz"):
        return None
    return np.array([float(np.mean(per_axis[a])) for a in "xyz"])


def spot_errors(session: Journal, method: str) -> tuple[np.ndarray, dict]:
    """(N, 3) base-frame errors of the spots measured on all three axes, and counts of the
    readings left out (skipped: off scale, outside the map; no contact)."""
    readings = latest_readings(session, method=method)
    rows = []
    for spot in sorted({r.spot for r in readings}):
        e = _spot_error(session, method, spot)
        if e is not None:
            rows.append(e)
    left = {"skipped": sum(r.skipped is not None for r in readings),
            "no_contact": sum(r.skipped is None and not r.contact for r in readings)}
    R = session.manifest.plate.T_base_plate[:3, :3]
    return np.array(rows).reshape(-1, 3) @ R.T, left


AS_DRAWN = "as drawn"
"""The teaching readings' table: the arm against the plate's drawing position, no frame
taught — the absolute error the thesis's "no correction" column reports (two spots only)."""


def comparator_tables(session: Journal) -> dict[str, ErrorTable]:
    """Thesis-style error tables per method, the teaching spots first (as `AS_DRAWN`)."""
    out = {}
    for m in dict.fromkeys(r.method for r in latest_readings(session)):
        e, _ = spot_errors(session, m)
        if len(e):
            out[AS_DRAWN if m == TEACH else m] = error_table(e)
    return out
