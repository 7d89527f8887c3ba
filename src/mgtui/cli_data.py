"""`mgtui` commands on recorded data: fit, compare, apply, report, points."""

from __future__ import annotations

from pathlib import Path

from mgtui.errors import MgtuiError


def _tool(args):
    from mgtui.core.kinematics import Tool

    return Tool(*args.tool) if args.tool else None


def cmd_fit(args) -> int:
    from mgtui.procedures.export import export_profile
    from mgtui.report import profile_summary

    profile = export_profile(args.source, args.output, args.method, plane=args.plane,
                             height_band_mm=args.height_band, tool=_tool(args), r_deg=args.r_deg)
    print(f"wrote {args.output}: {profile_summary(profile)}")
    if "selection" in profile.meta:
        print(profile.meta["selection"]["report"])
    return 0


def cmd_compare(args) -> int:
    from mgtui.correction.compare import subsample_study
    from mgtui.procedures.export import compare, load_source

    print(compare(args.source, args.plane, _tool(args), args.r_deg, args.stride))
    if args.study:
        src = load_source(args.source, args.plane, _tool(args), args.r_deg)
        print("\nmean held-out error (mm) against the points trained on:")
        for method, rows in subsample_study(src.points, src.ctx).items():
            print(f"  {method:<13}" + "  ".join(f"{n:>4} pts {e:.3f}" for n, e in rows))
    return 0


def cmd_apply(args) -> int:
    import numpy as np

    from mgtui.runtime import load_profile

    profile = load_profile(args.profile)
    pts = list(args.points)
    if args.csv:
        pts += _read_xyz_csv(args.csv)
    if not pts:
        raise MgtuiError("no points given", "pass x,y,z arguments or --csv FILE")
    if args.frame and args.translated:
        raise MgtuiError("--frame and --translated are two different frames", "give one of them")
    if args.frame:
        target = profile.frame(*args.frame, extrapolate=args.extrapolate)
        out = target.correct_many(np.array(pts))
    elif args.translated:
        out = profile.translated_frame(args.translated, extrapolate=args.extrapolate).correct_many(np.array(pts))
    else:
        out = profile.correct_many(np.array(pts), extrapolate=args.extrapolate)
    print("desired_x,desired_y,desired_z,command_x,command_y,command_z")
    for p, c in zip(pts, out, strict=True):
        print(",".join(f"{v:.4f}" for v in (*p, *c)))
    return 0


def _read_xyz_csv(path: Path) -> list[tuple[float, float, float]]:
    from mgtui.errors import FileFormatError

    out = []
    for n, line in enumerate(path.read_text(encoding="utf-8-sig").splitlines(), start=1):
        cells = [c.strip() for c in line.split(",")]
        if not line.strip() or (n == 1 and not _is_number(cells[0])):
            continue
        if len(cells) < 3 or not all(_is_number(c) for c in cells[:3]):
            raise FileFormatError(path, f"line {n}", f"expected x,y,z in mm, found {line.strip()!r}")
        out.append(tuple(float(c) for c in cells[:3]))
    return out


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def cmd_report(args) -> int:
    from mgtui.report import session_report
    from mgtui.storage.session import Session

    with Session.open(args.session) as session:
        print(session_report(session))
    return 0


def cmd_points(args) -> int:
    from mgtui.storage.points_csv import write_points_csv
    from mgtui.storage.session import Session, gathered_points

    with Session.open(args.session) as session:
        points = gathered_points(session)
    write_points_csv(args.output, points)
    print(f"wrote {points.count} points to {args.output}")
    return 0
