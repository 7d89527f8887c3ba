"""Each step's verdict, from what the session holds: ✓ / ⚠ / ✗, the figure, the threshold it is held
against and where that threshold comes from, and what to do next (in the manner of OpenPnP's
Issues & Solutions, ../shared/reference/guided-setup.md).

Verdicts are read from the journal only, so the app's step bar and its screens say the same after a
restart as before it, and `report` can print them.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from mgtui.core.stats import error_table, rp_mm
from mgtui.procedures import gather as gather_step
from mgtui.procedures import orientation, verify
from mgtui.procedures import repeatability as repeat_step
from mgtui.procedures.comparator import AS_DRAWN, UNCORRECTED, comparator_complete, comparator_tables
from mgtui.storage.records import TRAIN, BoardLanding, Frame, Orientation, TargetCheck, TcpMeasured
from mgtui.storage.session import Journal, current_points

PASS, WARN, FAIL = "✓", "⚠", "✗"

MG400_REPEATABILITY_MM = 0.05
"""The MG400 datasheet's repeatability, ±0.05 mm (an ISO 9283 RP-type figure)."""
SPEC = "MG400 datasheet"
REPEATABILITY_WARN_FACTOR = 3.0
"""Up to this many times the datasheet is a warning, not a failure: the thesis's MG400, measured with
a camera as here, showed 0.066 mm mean misses (RP about 0.11 mm)."""
THESIS_DIAL_BEST_MM = 0.275
"""The thesis's best corrected mean error on the dial-gauge plate (its network 3, §5.12)."""
MOVED_BOARD_RATIO_PASS, MOVED_BOARD_RATIO_WARN = 2.0, 3.0
MOVED_BOARD_SOURCE = "the thesis reached 1.7–2.3×; published calibrations 1.5–1.9× their arm's repeatability"


class Verdict(NamedTuple):
    mark: str
    """PASS, WARN or FAIL."""
    figure: str
    threshold: str
    source: str
    todo: str

    def text(self) -> str:
        """One paragraph: mark and figure, the threshold and its source, what to do next."""
        return f"{self.mark} {self.figure} — {self.threshold} ({self.source}). {self.todo}"


def orient(session: Journal) -> Verdict | None:
    checks = session.records(Orientation)
    if not checks:
        return None
    o = checks[-1]
    worst = max(abs(o.tilt_x_deg), abs(o.tilt_y_deg))
    scatter = f" ±{o.scatter_deg:.3f}° (the check's own scatter)" if o.scatter_deg is not None else ""
    figure = f"tilt {worst:.3f}°{scatter} at most (x {o.tilt_x_deg:+.3f}°, y {o.tilt_y_deg:+.3f}°)"
    threshold = f"at most {o.threshold_deg:g}°"
    source = f"the check's threshold, default {orientation.DEFAULT_THRESHOLD_DEG:g}°"
    if worst <= o.threshold_deg and orientation.resolves(o.threshold_deg, o.scatter_deg):
        return Verdict(PASS, figure, threshold, source, "The camera is square: go on to tcp.")
    if o.ok:
        return Verdict(WARN, figure, threshold, source, "The check's own scatter is too large to confirm the tilt "
                       "is under the threshold (nor that it is over): go on, or o again; a finer camera (less "
                       "binning) tells more.")
    todo = (o.advice[0].upper() + o.advice[1:]).removesuffix(", then check again") if o.advice else "Adjust the mount"
    return Verdict(FAIL, figure, threshold, source, f"{todo}; then o to check again.")


def tcp(session: Journal) -> Verdict | None:
    found = session.records(TcpMeasured)
    if not found:
        return None
    t = found[-1]
    worst = max(t.residual_mm)
    limit = 2 * MG400_REPEATABILITY_MM
    figure = f"worst pose residual {worst:.4f} mm (condition number {t.condition:.1f})"
    threshold = f"at most {limit:g} mm"
    source = f"two landings of the MG400's ±{MG400_REPEATABILITY_MM:g} mm"
    if worst <= limit:
        return Verdict(PASS, figure, threshold, source, "The TCP is the session's tool: go on to frame.")
    return Verdict(WARN, figure, threshold, source, "More scatter than the arm's own: check the camera is fixed "
                   "tight, then t again.")


def frame(session: Journal) -> Verdict | None:
    found = session.records(Frame, phase=TRAIN)
    if not found:
        return None
    f, g = found[-1], session.manifest.needs_gather()
    expected = math.hypot(f.dots[1][0] - f.dots[0][0], f.dots[1][1] - f.dots[0][1]) * g.pitch_mm
    off = math.dist(f.origin_mm[:2], f.x_point_mm[:2]) - expected
    figure = f"frame dots {off:+.3f} mm off their {expected:.1f} mm apart"
    threshold = f"within a quarter pitch, {g.pitch_mm / 4:g} mm"
    source = "half a pitch off is the wrong dot"
    if abs(off) <= g.pitch_mm / 4:
        return Verdict(PASS, figure, threshold, source, "That is the arm's error, which the gathering maps: go on "
                       "to gather.")
    return Verdict(WARN, figure, threshold, source, "Check on the jog screen that it was taught on dot (0, 0) and "
                   "the last dot of row 0, then f again.")


def gather(session: Journal) -> Verdict | None:
    """Once every planned point is in (a part-gathered session has progress, not a verdict)."""
    g = session.manifest.needs_gather()
    points = len(current_points(session, TRAIN))
    if points < g.total_points:
        return None
    checks = session.records(TargetCheck)
    if not checks:
        return Verdict(PASS, f"all {points} points gathered", "every point planned", "the session's plan",
                       "Go on to repeat.")
    last = checks[-1]
    threshold, source = f"checked mean at most {last.target_mm:g} mm (the target)", "gather to a target"
    lattice = gather_step.every_nth(last.step, "dot")
    if last.step == g.every[0] and last.checked_mean_mm <= last.target_mm:
        return Verdict(PASS, f"gathered to {last.target_mm:g} mm: {lattice}, {points} points; {last.method} checked "
                       f"{last.checked_mean_mm:.3f} mm on {last.dots} dots between", threshold, source,
                       "Go on to repeat.")
    return Verdict(PASS, f"all {points} points gathered: the sparser lattices missed the target ({lattice}: "
                   f"{last.method} checked {last.checked_mean_mm:.3f} mm)", threshold, source, "Go on to repeat.")


def repeatability(session: Journal) -> Verdict | None:
    """Once every gathered point has been returned to (the latest finished pass). A miss is the
    distance between two landings, each scattered about the arm's mean as much as the other, so the
    ISO 9283 RP (about the mean) is the misses' RP over √2."""
    reps = repeat_step.judged(session)
    if len(reps) < 2:
        return None
    misses = rp_mm(np.linalg.norm([r.displacement_mm for r in reps], axis=1))
    rp = misses / math.sqrt(2)
    warn = REPEATABILITY_WARN_FACTOR * MG400_REPEATABILITY_MM
    which = f"pass {reps[0].pass_no}, " if reps[0].pass_no > 1 else ""
    figure = (f"RP {rp:.3f} mm over {which}{len(reps)} points (the misses' {misses:.3f} ÷ √2: a miss spans two "
              "landings)")
    threshold = f"at most {MG400_REPEATABILITY_MM:g} mm, {warn:g} warns"
    if rp <= MG400_REPEATABILITY_MM:
        return Verdict(PASS, figure, threshold, SPEC, "The arm repeats as specified: go on to fit.")
    if rp <= warn:
        single = float(np.mean(np.linalg.norm([r.displacement_mm for r in reps], axis=1))) / math.sqrt(2)
        return Verdict(WARN, figure, threshold, SPEC + "; the thesis's MG400 about 0.11", "No profile lands closer "
                       f"than the arm's own scatter (about {single:.3f} mm mean a landing): go on to fit, or let the "
                       "arm warm up and r again.")
    return Verdict(FAIL, figure, threshold, SPEC, "Check the base and the camera mount are tight and the speed is as "
                   "in production, let the arm warm up, then r again.")


def moved_board(session: Journal, phase: str) -> Verdict | None:
    """The test `phase`: the corrected landings' mean error against the repeatability gathered."""
    records = session.records(BoardLanding, phase=phase)
    landed = [r for r in records if r.displacement_mm is not None]
    corrected = [r.displacement_mm for r in landed if r.method == "corrected"]
    plain = [r.displacement_mm for r in landed if r.method == "uncorrected"]
    if not corrected:
        return None
    mean = error_table(corrected).total.mean
    off_map = sum(1 for r in records if r.method == "corrected" and r.skipped is not None)
    untested = f", {off_map} off the profile's map untested" if off_map else ""
    before = f" (uncorrected {error_table(plain).total.mean:.3f} mm)" if plain else ""
    floor, floor_from = _floor(session)
    ratio = mean / floor
    figure = (f"corrected {mean:.3f} mm over {len(corrected)} dots{untested}{before}, {ratio:.2f}× {floor_from} "
              f"({floor:.3f} mm)")
    threshold = f"at most {MOVED_BOARD_RATIO_PASS:g}×, {MOVED_BOARD_RATIO_WARN:g}× warns"
    if ratio <= MOVED_BOARD_RATIO_PASS:
        return Verdict(PASS, figure, threshold, MOVED_BOARD_SOURCE, "The profile carries to a moved board: go on "
                       "to dial.")
    mark = WARN if ratio <= MOVED_BOARD_RATIO_WARN else FAIL
    return Verdict(mark, figure, threshold, MOVED_BOARD_SOURCE, "Check the moved board's frame dots and that it "
                   "lies flat, then test again; if it stays, fit another method.")


def _floor(session: Journal | None) -> tuple[float, str]:
    """What no correction beats, and what it is: the session's mean repeatability miss, else the datasheet's."""
    reps = repeat_step.judged(session) if session is not None else []
    if reps:
        return float(np.mean(np.linalg.norm([r.displacement_mm for r in reps], axis=1))), "the mean repeatability miss"
    return MG400_REPEATABILITY_MM, f"the MG400's ±{MG400_REPEATABILITY_MM:g} mm"


def fit(profile, session: Journal | None) -> Verdict:
    """A written profile (runtime.Profile): the model's mean error on the held-out points between
    those it was fitted on (auto measures it while choosing), against the gathering's repeatability."""
    sel, method = profile.meta.get("selection"), profile.method
    floor, floor_from = _floor(session)
    threshold = (f"at most {MOVED_BOARD_RATIO_PASS * floor:.3f} mm ({MOVED_BOARD_RATIO_PASS:g}× {floor_from}, "
                 f"{floor:.3f} mm), {MOVED_BOARD_RATIO_WARN:g}× warns")
    if not sel:
        return Verdict(WARN, f"{method}, chosen by hand: not judged on held-out points", threshold,
                       MOVED_BOARD_SOURCE, "Write it with auto (m) to have it judged, or go on to test.")
    if method not in sel.get("held_out_mean_mm", {}):
        return Verdict(WARN, f"{method}, auto's pick for too few dots to hold any out: not judged on held-out "
                       "points", threshold, MOVED_BOARD_SOURCE, "Test it on a moved board: that judges it.")
    held = sel["held_out_mean_mm"][method]
    ratio = held / floor
    figure = f"{method}: held-out mean {held:.3f} mm, {ratio:.2f}× {floor_from}"
    if ratio <= MOVED_BOARD_RATIO_PASS:
        return Verdict(PASS, figure, threshold, MOVED_BOARD_SOURCE, "Go on to test it on a moved board.")
    mark = WARN if ratio <= MOVED_BOARD_RATIO_WARN else FAIL
    return Verdict(mark, figure, threshold, MOVED_BOARD_SOURCE, "Points the model misses: c compare to see which "
                   "axis; gather planes for z, or redo the points fit refuses, then w again.")


def last_moved_board(session: Journal) -> Verdict | None:
    """The verdict of the moved-board test run last."""
    landed = session.records(BoardLanding)
    return moved_board(session, landed[-1].phase) if landed else None


GATHERING = {"orient": orient, "tcp": tcp, "frame": frame, "gather": gather, "repeatability": repeatability,
             "test": last_moved_board}
"""The steps whose verdict the gathering session holds, by the app's step names."""


def exported(project: bool, check: bool) -> Verdict | None:
    """The export step: whether the profile's DobotStudio Pro project and its first-contact check are
    written (what runs on the controller is judged there, by the check project's log)."""
    if not project:
        return None
    threshold = "written; what runs on the controller is judged there"
    source = "the check project's log must say PASSED"
    if check:
        return Verdict(PASS, "project and its first-contact check written, not run yet", threshold, source,
                       "Run the check project on the controller and read PASSED in its log before any corrected "
                       "pallet; then verify.")
    return Verdict(WARN, "project written, no first-contact check", threshold, source,
                   "k writes the check project: run it on the controller before any corrected pallet.")


def comparator(session: Journal) -> Verdict | None:
    """The dial-gauge test, once every reading stands: the profile's mean error on the plate. (The
    teaching spots against the drawing are where the plate lies, not an error of the arm.)"""
    if not comparator_complete(session):
        return None
    tables = comparator_tables(session)
    tested = {name: t for name, t in tables.items() if name not in (AS_DRAWN, UNCORRECTED)}
    if not tested:
        return None
    name, t = min(tested.items(), key=lambda kv: kv[1].total.mean)
    plain = f", uncorrected {tables[UNCORRECTED].total.mean:.3f}" if UNCORRECTED in tables else ""
    figure = f"{name}: mean {t.total.mean:.3f} mm (judged; max {t.total.max:.3f}) over {t.n} spots{plain}"
    limit = 2 * MG400_REPEATABILITY_MM
    threshold = f"mean at most {limit:g} mm, up to {THESIS_DIAL_BEST_MM:g} warns"
    source = (f"{limit:g}: twice the {SPEC}'s ±{MG400_REPEATABILITY_MM:g} mm; {THESIS_DIAL_BEST_MM:g}: the thesis's "
              "best")
    if t.total.mean <= limit:
        return Verdict(PASS, figure, threshold, source, "The profile holds on the plate: go on to export.")
    mark = WARN if t.total.mean <= THESIS_DIAL_BEST_MM else FAIL
    return Verdict(mark, figure, threshold, source, "Check the plate is clamped and the gauge's tools are as in the "
                   "station file; if z is off, gather planes at the plate's height and fit again.")


def verified(v: verify.Verdict) -> Verdict:
    """A verification's verdict (procedures.verify judges it; this says it as every step does)."""
    figure = (f"{v.mean_mm:.3f} mm mean from the profile, max {v.max_mm:.3f}, over {len(v.dots)} dots (the height "
              f"all share, {v.common_dz_mm:+.3f} mm, left out)")
    threshold = (f"mean at most {verify.MEAN_FACTOR:g}× the noise floor {v.floor_mm:.3f} mm, every dot "
                 f"{verify.POINT_FACTOR:g}×")
    if v.holds:
        return Verdict(PASS, figure, threshold, v.floor_from, "The profile still holds (r on the export step adds "
                       "this verification to the record).")
    return Verdict(FAIL, figure, threshold, v.floor_from, "Has the arm been hit, re-mastered or serviced, or the "
                   "board moved? Gather again and fit a new profile.")
