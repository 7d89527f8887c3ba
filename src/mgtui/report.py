"""Thesis-style tables of a session and other summaries, for the CLI and the terminal app."""

from __future__ import annotations

import numpy as np

from mgtui.core.stats import ErrorTable, error_table, rp_mm
from mgtui.escaping import one_line
from mgtui.procedures import verify
from mgtui.procedures.gather import plan_text
from mgtui.procedures.moved_board import METHODS as TEST_METHODS
from mgtui.storage.records import TRAIN, BoardLanding, PlateFrame, Repeat
from mgtui.storage.session import Journal, current_points


def gathering_summary(session: Journal) -> str:
    m = session.manifest
    g = m.needs_gather()
    pts = current_points(session, TRAIN)
    planes = g.planes_dz_mm
    on = f" on {len(planes)} planes ({', '.join(f'{d:+g}' for d in planes)} mm)" if len(planes) > 1 else ""
    lines = [f"session {one_line(session.name)}: {one_line(m.robot.name)}, created {one_line(m.created)}",
             f"gathered {len(pts)} of {g.total_points} dots ({plan_text(g)}{on}), "
             f"threshold {g.threshold_mm:g} mm"]
    if pts:
        moves = [p.moves for p in pts]
        lines.append(f"landings per dot: mean {np.mean(moves):.2f}, max {max(moves)}; "
                     f"not converged: {sum(not p.converged for p in pts)}")
        said = robot_time(pts)
        if said:
            lines.append(said)
    return "\n".join(lines)


def robot_time(points) -> str:
    """The arm's time on gathered points, by its clock (Point.robot_s), e.g. "robot time 20.0 min over
    286 points (4.2 s a point)"; "" when no point says it (sessions from before it was kept)."""
    clocked = [p.robot_s for p in points if p.robot_s is not None]
    if not clocked:
        return ""
    total = float(sum(clocked))
    return f"robot time {total / 60:.1f} min over {len(clocked)} points ({total / len(clocked):.1f} s a point)"


def position_errors(session: Journal) -> ErrorTable | None:
    """Command needed − desired over the gathered points (thesis Table 5.3)."""
    pts = current_points(session, TRAIN)
    if not pts:
        return None
    return error_table(np.array([p.commanded_mm for p in pts]) - np.array([p.desired_mm for p in pts]))


def repeatability(session: Journal) -> ErrorTable | None:
    """The miss on returning to each gathered point (thesis Table 5.1)."""
    reps = session.records(Repeat, phase=TRAIN)
    return error_table([r.displacement_mm for r in reps]) if reps else None


def format_eta(seconds: float | None) -> str:
    if seconds is None:
        return "ETA --:--"
    m, s = divmod(int(round(seconds)), 60)
    return f"ETA {m:d}:{s:02d}"


def profile_summary(profile) -> str:
    a = profile.meta["gathered"]["mapped_area"]
    z = a["z_range_mm"]
    return (f"{profile.method} from {profile.meta['gathered']['points']} points, mapped area "
            f"{a['extent_mm'][0]:g} × {a['extent_mm'][1]:g} mm, {z[0]:+g}…{z[1]:+g} mm in height")


def structure_note(profile) -> str:
    """What a profile identified of the arm's structure, with each parameter's uncertainty, and which
    parameters its points could not tell apart ("" for a model without one)."""
    fit = profile.meta.get("statistics", {}).get("fit", {})
    if "variance_inflation" not in fit:
        return ""
    sd = fit.get("std_errors", {})                    # identify() claims none for what it could not separate
    labels = {"j2_offset_deg": ("J2 zero", "°"), "j3_offset_deg": ("J3 zero", "°"), "l1x_mm": ("L1x", " mm"),
              "l2_mm": ("L2", " mm"), "l3_mm": ("L3", " mm"), "sag_mm": ("sag", " mm")}
    known = [f"{label} {fit[name]:+.3f}{unit} ±{sd[name]:.3f}" if name.endswith("_deg") else
             f"{label} {fit[name]:.3f}{unit} ±{sd[name]:.3f}"
             for name, (label, unit) in labels.items() if name in sd and name in fit]
    loose = [label for name, (label, _) in labels.items() if name in fit["variance_inflation"] and name not in sd]
    lines = [f"the arm's structure: {', '.join(known)}" if known else ""]
    if loose:
        lines.append(f"not told apart by these points: {', '.join(loose)} (a set that corrects as well as the arm's "
                     "own, not its values; gather several planes to identify them)")
    return "\n".join(line for line in lines if line)


def moved_board_tables(session: Journal, phase: str) -> str:
    recs = session.records(BoardLanding, phase=phase)
    out = [f"test {one_line(phase.removeprefix('test:'))} (single landings, as the camera measured them)"]
    for method in TEST_METHODS:
        measured = [r.displacement_mm for r in recs if r.method == method and r.displacement_mm is not None]
        skipped = sum(1 for r in recs if r.method == method and r.skipped is not None)
        if measured:
            out.append(error_table(measured).format(method.capitalize()[:12]))
        if skipped:
            out.append(f"  {skipped} dot(s) outside the mapped area were not tested")
    return "\n".join(out)


def comparator_report(session: Journal) -> str:
    """The comparator test's tables side by side, one column per method (thesis §5.12 layout)."""
    from mgtui.procedures.comparator import AS_DRAWN, comparator_tables

    tables = comparator_tables(session)
    if not tables:
        return f"comparator test {one_line(session.name)}: no spot measured on all three axes yet"
    names = list(tables)
    lines = [f"comparator test {one_line(session.name)}: {one_line(session.manifest.robot.name)}, errors in mm",
             f"({AS_DRAWN}: teaching spots against the drawing; others against the taught frame)"]
    for col, label in (("total", "Error tot"), ("x", "Error x"), ("y", "Error y"), ("z", "Error z")):
        lines += ["", f"{label + ' (mm)':<14}" + "".join(f"{n[:13]:>14}" for n in names)]
        for row, title in (("mean", "Average"), ("std", "Std"), ("max", "Max")):
            lines.append(f"{title:<14}" + "".join(f"{getattr(getattr(tables[n], col), row):>14.3f}" for n in names))
    lines += ["", f"{'spots':<14}" + "".join(f"{tables[n].n:>14d}" for n in names)]
    return "\n".join(lines + _comparator_notes(session, names))


def comparator_summary(session: Journal) -> str:
    """The comparator test in a few lines, one row per method (the terminal app's view; the
    thesis layout is `comparator_report`)."""
    from mgtui.procedures.comparator import AS_DRAWN, comparator_tables

    tables = comparator_tables(session)
    if not tables:
        return "no spot measured on all three axes yet: the table fills in as the readings arrive"
    lines = [f"{'error in mm':<16}{'tot avg':>9}{'tot max':>9}{'x avg':>8}{'y avg':>8}{'z avg':>8}{'spots':>7}"]
    for name, t in tables.items():
        lines.append(f"{name[:15]:<16}{t.total.mean:>9.3f}{t.total.max:>9.3f}{t.x.mean:>8.3f}{t.y.mean:>8.3f}"
                     f"{t.z.mean:>8.3f}{t.n:>7d}")
    lines.append(f"({AS_DRAWN}: teaching spots against the drawing; others against the taught frame)")
    return "\n".join(lines + _comparator_notes(session, list(tables)))


def _comparator_notes(session: Journal, names: list[str]) -> list[str]:
    """What the tables leave out: methods not tested, readings skipped or without contact."""
    from mgtui.procedures.comparator import AS_DRAWN, TEACH, spot_errors

    lines = [f"  {r.method}: not tested — {r.refused}" for r in session.records(PlateFrame) if r.refused is not None]
    for n in names:
        left = spot_errors(session, TEACH if n == AS_DRAWN else n)[1]
        if left["skipped"] or left["no_contact"]:
            lines.append(f"  {n}: {left['skipped']} reading(s) skipped (off scale or outside the map), "
                         f"{left['no_contact']} without contact")
    return lines


def session_report(session: Journal, profile=None) -> str:
    """What `report` prints for a gathering, a dial test or a verification (its verdict with `profile`)."""
    if session.manifest.comparator is not None:
        return comparator_report(session)
    if verify.is_verification(session):
        return verification_report(session, profile)
    parts = [gathering_summary(session)]
    for title, label, table in (
            ("Position errors: command needed − desired (thesis Table 5.3)", "Position (mm)", position_errors(session)),
            ("Repeatability: miss on returning to each point (thesis Table 5.1)", "Repeat. (mm)", repeatability(session))):
        if table:
            parts += ["", title, table.format(label)]
    misses_mm = [float(np.linalg.norm(r.displacement_mm)) for r in session.records(Repeat, phase=TRAIN)]
    if misses_mm:
        parts.append(f"RP = l̄ + 3·S = {rp_mm(misses_mm):.3f} mm (ISO 9283's form, l the miss at each of "
                     f"{len(misses_mm)} returns)")
    for phase in sorted({r.phase for r in session.records(BoardLanding)}):
        parts += ["", moved_board_tables(session, phase)]
    return "\n".join(parts)


def verification_report(session: Journal, profile=None) -> str:
    """A verification: its dots and, against `profile`, each one's distance from it and the verdict."""
    m = session.manifest
    dots = {p.dot for p in current_points(session, verify.VERIFY)}
    head = f"verification {one_line(session.name)}: {one_line(m.robot.name)}, created {one_line(m.created)}, " \
           f"{len(dots)} dots"
    if profile is None:
        return head + "\n(give --profile, the profile it checked, for each dot's distance from it and the verdict)"
    found = verify.recorded(session, profile)
    if found is None:
        return head + "\nnot finished: verify again with the same --session to finish it"
    return "\n".join([head, verify.table(found), found.text])


def tcp_report(step, guess) -> str:
    """What `mgtui camera tcp` prints: the tool, where it is kept, the two-pose comparison, the fit per pose."""
    res, tool = step.result, step.tool
    tx, ty = tool.x_mm, tool.y_mm
    lines = [f"camera TCP x {tx:.3f} y {ty:.3f} z {tool.z_mm:.3f} mm (set as the robot's tool; "
             f"was {guess.x_mm:.3f}, {guess.y_mm:.3f})",
             "this session gathers with it" if step.session_tool else
             "this session gathered with another tool already: gather in a new session to use it",
             f"kept in {step.station_file} ([camera] tcp_mm): new gatherings on this cell use it"
             if step.station_file else
             f"new sessions elsewhere: mgtui gather --tool {tx:.3f},{ty:.3f},{tool.z_mm:.3f} ...",
             f"two-pose method (DobotStudio) would give {res.two_pose_mm[0]:.3f}, {res.two_pose_mm[1]:.3f}: "
             f"{float(np.hypot(res.two_pose_mm[0] - tx, res.two_pose_mm[1] - ty)):.3f} mm off",
             f"condition number {res.fit.condition:.1f}; residual per pose (mm):"]
    lines += [f"  place {p['group']} r {p['r_deg']:+6.1f}° dot {tuple(p['dot'])}: {r:.4f}"
              for p, r in zip(res.poses, res.fit.residual_mm)]
    return "\n".join(lines)
