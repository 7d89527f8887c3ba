"""Grid gathering (step `gather`, thesis §4.3.4): centre on every dot of the board, record what it took."""

from __future__ import annotations

import math
import threading
from dataclasses import replace
from typing import NamedTuple

import numpy as np

from mgtui.core import kinematics as kin
from mgtui.core.kinematics import Pose
from mgtui.core.numbers import parse_position
from mgtui.correction.grid_fit import PlanarLayout
from mgtui.correction.outliers import find_outliers
from mgtui.devices.protocols import DotProbe, Robot
from mgtui.errors import ProcedureError
from mgtui.procedures.centring import centre_on_dot, iteration_journal
from mgtui.procedures.frame import frame_of, frame_record
from mgtui.procedures.job import Eta, Job, ProgressFn, check_cancel, no_progress, ready_probe
from mgtui.storage.records import TRAIN, Discard, Point
from mgtui.storage.session import Journal, current_points, gathered_points


class GatherSummary(NamedTuple):
    points: int
    """Points in the session after this run."""
    gathered_now: int
    moves_mean: float
    not_converged: int


def run(job: Job) -> GatherSummary:
    """Gather every dot the session does not hold yet, on the frame taught by step `frame`."""
    job.session.manifest.needs_gather()          # a gathering's session (a comparator's is refused)
    rec = frame_record(job.session, TRAIN)
    if rec is None:
        raise ProcedureError("the session has no board frame yet", "teach the frame first (step frame)")
    job.cell.ready()
    probe = ready_probe(job, Pose(*rec.origin_mm, rec.r_deg))
    return gather_grid(job.cell.robot, probe, job.session, job.cancel, job.progress)


def set_plan(session: Journal, **changes) -> None:
    """Gather with these changes to the plan from now on (`planes_dz_mm`: heights above the taught
    plane, mm; `every`: the dots' steps) — while no point is in, or to a finer lattice that keeps
    every point gathered (gathering to a target): a gathering is planned once."""
    held = session.records(Point, phase=TRAIN)
    g = replace(session.manifest.needs_gather(), **changes)
    old = session.manifest.needs_gather()
    denser = set(changes) == {"every"} and all(g.planned(p.dot) for p in held)       # a finer lattice keeps them
    if held and not denser and g != old:
        raise ProcedureError(f"the session holds {len(held)} points gathered on its plan: it is fixed now",
                             "to gather other planes or dots, name a new session in the station step")
    session.update_manifest(replace(session.manifest, gather=g))


class Plan(NamedTuple):
    """A typed plan: the lattice's steps, or a target error to gather to (`gather --target-mm`)."""

    every: tuple[int, int] | None
    target_mm: float | None


def parse_plan(text: str, cols: int, rows: int) -> Plan:
    """What a typed plan names: "all", "every K", a number of dots ("N" or "about N": about that many) or
    "to T" (mm)."""
    words = text.strip().lower().split()
    if words == ["all"]:
        return Plan((1, 1), None)
    if len(words) == 2 and words[0] == "every" and words[1].isdigit() and int(words[1]) >= 1:
        return Plan((int(words[1]), int(words[1])), None)
    if words[:1] == ["about"]:
        words = words[1:]
    if len(words) == 1 and words[0].isdigit() and int(words[0]) >= 1:
        return Plan(steps_for(cols, rows, int(words[0])), None)
    if len(words) == 2 and words[0] == "to":
        try:
            target = parse_position(words[1])
        except ValueError:
            target = 0.0
        if target > 0:
            return Plan(None, target)
        raise ProcedureError(f"{text.strip()[:40]!r}: the target is a mean error in mm above 0", "type e.g. to 0.05")
    raise ProcedureError(f"{text.strip()[:40]!r} is not a plan", "type all, every K (e.g. every 3), about N dots "
                         "(e.g. about 36, or 36) or to T (e.g. to 0.05)")


def serpentine(cols, rows) -> list[tuple[int, int]]:
    """Row by row, alternating direction, so each move is one step long: `cols` and `rows` are
    counts (the whole board) or the column and row numbers to visit."""
    cols = range(cols) if isinstance(cols, int) else list(cols)
    rows = range(rows) if isinstance(rows, int) else list(rows)
    order = []
    for k, row in enumerate(rows):
        order.extend((c, row) for c in (cols if k % 2 == 0 else cols[::-1]))
    return order


def steps_for(cols: int, rows: int, dots: int) -> tuple[int, int]:
    """The steps (every k-th column, every l-th row from dot (0, 0)) whose lattice has about `dots`
    dots, well spread: its count near `dots` (relative), its cells near square and its span near
    the board's (a tenth as much each)."""
    def score(kx: int, ky: int) -> float:
        nc, nr = len(range(0, cols, kx)), len(range(0, rows, ky))
        cover = ((nc - 1) * kx / max(cols - 1, 1) + (nr - 1) * ky / max(rows - 1, 1)) / 2
        return abs(nc * nr - dots) / dots + 0.1 * abs(math.log(kx / ky)) - 0.1 * cover
    return min(((kx, ky) for kx in range(1, cols + 1) for ky in range(1, rows + 1)), key=lambda k: score(*k))


def plan_text(g) -> str:
    """What a gathering plans, e.g. "every 3rd dot: 9 × 4 = 36 dots at 45 × 45 mm, over 360 × 135 mm
    of the board's 375 × 150 mm"."""
    nc, nr = len(g.planned_cols), len(g.planned_rows)
    if g.every == (1, 1):
        return f"every dot: {nc} × {nr} = {nc * nr} dots at {g.pitch_mm:g} mm"
    kx, ky = g.every
    step = every_nth(kx, "dot") if kx == ky else f"{every_nth(kx, 'column')}, {every_nth(ky, 'row')}"
    span = ((nc - 1) * kx * g.pitch_mm, (nr - 1) * ky * g.pitch_mm)
    board = ((g.cols - 1) * g.pitch_mm, (g.rows - 1) * g.pitch_mm)
    over = "" if span == board else f", over {span[0]:g} × {span[1]:g} mm of the board's {board[0]:g} × {board[1]:g} mm"
    return f"{step}: {nc} × {nr} = {nc * nr} dots at {kx * g.pitch_mm:g} × {ky * g.pitch_mm:g} mm{over}"


def every_nth(k: int, what: str) -> str:
    """"every dot", "every 2nd row", "every 5th column"."""
    return f"every {what}" if k == 1 else f"every {({2: '2nd', 3: '3rd'}).get(k, f'{k}th')} {what}"


def gather_grid(robot: Robot, probe: DotProbe, session: Journal, cancel: threading.Event | None = None,
                progress: ProgressFn = no_progress, only: list[tuple[int, int]] | None = None,
                phase: str = TRAIN) -> GatherSummary:
    """Gather every planned dot not yet in the session (or the dots `only`, under `phase`); a resumed
    session carries on where it stopped."""
    s = session.manifest.needs_gather()
    rec = frame_record(session, TRAIN)
    if rec is None:
        raise ProcedureError("the session has no board frame yet", "teach the frame first (step frame)")
    frame = frame_of(rec)
    tool = s.tool
    robot.set_tool(tool)
    done = {p.key: np.array(p.commanded_mm) - np.array(p.desired_mm) for p in current_points(session, phase)}
    dots = serpentine(s.planned_cols, s.planned_rows) if only is None else only
    order = [(k, *dot) for k in range(len(s.planes_dz_mm)) for dot in dots]
    eta = Eta(len(order), len(done))
    centring = s.centring
    moves, failed = [], 0
    for key in order:
        if key in done:
            continue
        check_cancel(cancel)
        plane, dot = key[0], key[1:]
        dz = s.planes_dz_mm[plane]
        desired = frame.to_base(np.array([dot[0] * s.pitch_mm, dot[1] * s.pitch_mm, dz]))
        start = desired + _predicted_correction(done, key)
        clock = robot.motion_s
        c = centre_on_dot(robot, probe, start, rec.r_deg, centring, rec.height_ref_mm + dz, cancel,
                          on_iteration=iteration_journal(session, phase, dot, plane=plane),
                          max_first_offset_mm=s.pitch_mm / 3.0)
        joints = kin.inverse(np.array([*c.commanded_mm, rec.r_deg]), tool=tool, limits=None)
        session.append(Point(phase=phase, plane=plane, dot=dot, desired_mm=tuple(float(v) for v in desired),
                             commanded_mm=c.commanded_mm, last_sent_mm=c.last_sent_mm, residual_mm=c.residual_mm,
                             joints_deg=tuple(float(v) for v in joints), moves=len(c.iterations),
                             converged=c.converged, height_method=c.height_method,
                             robot_s=round(robot.motion_s - clock, 3)))
        done[key] = np.array(c.commanded_mm) - desired
        moves.append(len(c.iterations))
        failed += not c.converged
        where = f"plane {plane} dot {dot}" if len(s.planes_dz_mm) > 1 else f"dot {dot}"
        progress(eta.report(len(done), f"{where}: {len(c.iterations)} landings, residual "
                            f"{np.linalg.norm(c.residual_mm):.3f} mm{'' if c.converged else ' (not converged)'}"))
    return GatherSummary(len(done), len(moves), float(np.mean(moves)) if moves else 0.0, failed)


def redo(session: Journal, dots, reason: str) -> int:
    """Set the gathered points of these dots (every plane) aside, so the gathering takes them
    again; how many were set aside. The old points stay in the journal as history."""
    s = session.manifest.needs_gather()
    held = {p.key for p in current_points(session, TRAIN)}
    dots = [tuple(int(v) for v in d) for d in dots]
    for dot in dots:
        if not (0 <= dot[0] < s.cols and 0 <= dot[1] < s.rows):
            raise ProcedureError(f"dot {dot} is not on the {s.cols} × {s.rows} grid",
                                 f"give COL,ROW with COL 0–{s.cols - 1} and ROW 0–{s.rows - 1}")
        if not s.planned(dot):
            raise ProcedureError(f"dot {dot} is not one this gathering takes ({plan_text(s)})",
                                 "give one of its dots: columns and rows that are multiples of its steps")
        if not any((plane, *dot) in held for plane in range(len(s.planes_dz_mm))):
            raise ProcedureError(f"dot {dot} has not been gathered: there is nothing to gather again",
                                 "gather the grid (it takes every dot not gathered yet)")
    count = 0
    for dot in dots:
        for plane in range(len(s.planes_dz_mm)):
            if (plane, *dot) in held:
                session.append(Discard(phase=TRAIN, plane=plane, dot=dot, reason=reason))
                count += 1
    return count


def outlier_dots(session: Journal) -> list[tuple[int, int]]:
    """The dots whose correction does not fit the smooth error around them (correction/outliers.py),
    worst first: what `fit` refuses."""
    points = gathered_points(session)
    rec = frame_record(session, TRAIN)
    layout = PlanarLayout(points, rec.angle_deg if rec is not None else None)
    found, _ = find_outliers(points, layout)
    return list(dict.fromkeys((int(layout.index[o.index, 2]), int(layout.index[o.index, 1])) for o in found))


def _predicted_correction(done: dict, key: tuple[int, int, int]) -> np.ndarray:
    """The correction of the nearest gathered dot (same plane first): a first move within a
    fraction of a millimetre."""
    if not done:
        return np.zeros(3)
    nearest = min(done, key=lambda d: 1000 * abs(d[0] - key[0]) + (d[1] - key[1]) ** 2 + (d[2] - key[2]) ** 2)
    return done[nearest]
