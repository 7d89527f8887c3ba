"""`mgtui fit|compare|apply|report|points`: commands on recorded data, no cell needed."""

from __future__ import annotations

import argparse
from pathlib import Path

from mgtui.cli import options
from mgtui.errors import MgtuiError, OutsideMappedArea
from mgtui.escaping import one_line


def register(sub) -> None:
    from mgtui.core.model_kinds import KINDS
    from mgtui.procedures.export import AUTO

    method_help = "".join(f"\n  {k:<13} {v.description}" for k, v in KINDS.items())
    method_help += (f"\n  {AUTO:<13} the lowest held-out error over four splits (`mgtui compare` shows one),"
                    f"\n  {'':<13} with why and how sure kept in the profile")
    f = sub.add_parser("fit", help="fit a correction and export a profile",
                       formatter_class=argparse.RawDescriptionHelpFormatter,
                       description="Fit a correction to a session or a points CSV.\n\nmethods:" + method_help)
    f.add_argument("source", type=Path, help="a session directory or a points CSV")
    f.add_argument("--method", choices=[*KINDS, AUTO], default="bilinear", metavar="METHOD",
                   help="one of the methods below (default bilinear)")
    f.add_argument("-o", "--output", type=options.output_file, required=True, help="profile file to write (.toml)")
    options.add_replace(f)
    _source_options(f)
    f.add_argument("--height-band", type=options.finite(at_least=0), default=None,
                   help="mm beyond the gathered planes still accepted (default 25 for one plane, 2 for several)")
    f.set_defaults(run=cmd_fit)

    c = sub.add_parser("compare", help="cross-validate every method on held-out points")
    c.add_argument("source", type=Path, help="a session directory or a points CSV")
    c.add_argument("--stride", type=options.whole(2), default=2, help="train on every Nth row and column (default 2)")
    c.add_argument("--study", action="store_true", help="also thin the grid out: error against points used")
    _source_options(c)
    c.set_defaults(run=cmd_compare)

    a = sub.add_parser("apply", help="correct points with a profile")
    a.add_argument("profile", type=Path)
    a.add_argument("points", nargs="*", type=options.point, metavar="x,y,z", help="desired TCP positions, mm")
    a.add_argument("--csv", type=Path, help="read points from this CSV: x,y,z rows, or a header naming x, y, z (and "
                   "name, kept in the output)")
    a.add_argument("--points-json", type=Path, metavar="FILE",
                   help="a DobotStudio Pro point.json whose coordinates are desired positions (typed or computed, "
                        "not jogged): each point corrected, its joints recomputed; needs -o")
    a.add_argument("--frame", nargs=2, type=options.point, metavar=("ORIGIN", "XPOINT"),
                   help="points are in the frame taught by these two points (iterative counter-correction)")
    a.add_argument("--translated", type=options.point, metavar="ORIGIN",
                   help="points are in the gathering frame slid to this taught origin (fixed offset)")
    a.add_argument("--extrapolate", action="store_true", help="extend the edge cells beyond the mapped area")
    a.add_argument("--tool", type=options.tool, metavar="X,Y,Z",
                   help="the TCP offset of the tool the points are for, if not the one the profile was gathered "
                        "with (with --points-json: the tool of every point whose tool index is not 0)")
    a.add_argument("-o", "--output", type=options.output_file,
                   help="write the desired,command CSV to this file (whole, or not at all) instead of stdout")
    options.add_replace(a)
    a.set_defaults(run=cmd_apply)

    pl = sub.add_parser("pallet", help="corrected pallet slots from the taught points, as PalletCreate lays them out",
                        description="Commands for every slot of a pallet laid out as DobotStudio Pro's "
                                    "PalletCreate(teachPoints, counts) lays it out: --counts N with two teach "
                                    "points (a line P1 -> P2), NX,NY with four (P1 the first slot, P2 the end of "
                                    "its row, P3 opposite, P4 the end of P1's column), NX,NY,NZ with eight (P5..P8 "
                                    "above P1..P4). The teach points come back as taught; every slot in between "
                                    "lands where the blend of the real teach points puts it, at the r Dobot's "
                                    "PalletCreate gives it.")
    pl.add_argument("profile", type=Path)
    pl.add_argument("--teach", nargs="+", type=options.teach_point, required=True, metavar="X,Y,Z[,R]",
                    help="the taught commands P1, P2, ... (base frame, mm, r in degrees; read off the pendant)")
    pl.add_argument("--counts", type=options.counts, required=True, metavar="N|NX,NY|NX,NY,NZ",
                    help="slots along P1 -> P2 (NX), along P1 -> P4 (NY), layers (NZ)")
    pl.add_argument("--tool", type=options.tool, metavar="X,Y,Z",
                    help="the TCP offset of the tool the points were taught with (default: the flange, as "
                         "export-lua)")
    pl.add_argument("--extrapolate", action="store_true", help="extend the edge cells beyond the mapped area")
    how = pl.add_mutually_exclusive_group()
    how.add_argument("--csv", action="store_const", const="csv", dest="format",
                     help="slot,layer,row,col,x,y,z,r rows, 1-based, slot as PalletCreate numbers it (the default)")
    how.add_argument("--lua", action="store_const", const="lua", dest="format",
                     help="a Lua table: slots[m] = {x, y, z, r}, m as PalletCreate numbers the slots")
    pl.add_argument("-o", "--output", type=options.output_file,
                    help="write to this file (whole or not at all) instead of stdout")
    options.add_replace(pl)
    pl.set_defaults(run=cmd_pallet, format="csv")

    r = sub.add_parser("report", help="print a session's tables (--html: with pictures)")
    r.add_argument("session", type=Path)
    r.add_argument("--html", type=Path, metavar="DIR",
                   help="also write the record: heat maps, histograms, verdicts and index.html (opens from disk) "
                        "into DIR")
    r.add_argument("--profile", type=Path, help="with --html: the profile the record is for (its identity and "
                   "every verification of it beside the session)")
    r.add_argument("--comparator", type=Path, metavar="SESSION",
                   help="with --html: the dial test's session (default: SESSION-comparator beside it)")
    options.add_replace(r, "write over an earlier report in DIR (replaced whole)")
    r.set_defaults(run=cmd_report)

    p = sub.add_parser("points", help="export a session's points as CSV")
    p.add_argument("session", type=Path)
    p.add_argument("-o", "--output", type=options.output_file, required=True, help="the CSV to write")
    options.add_replace(p)
    p.set_defaults(run=cmd_points)


def _source_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--plane", type=options.integer,
                   help="fit only this plane (a session's plane number or a CSV's label)")
    p.add_argument("--tool", type=options.tool, metavar="X,Y,Z", help="for a CSV: the TCP the points were measured with")
    p.add_argument("--r", type=options.finite(), dest="r_deg", help="for a CSV: the tool orientation kept, degrees")


def cmd_fit(args) -> int:
    from mgtui.cli.progress import StderrProgress
    from mgtui.procedures.export import export_profile
    from mgtui.procedures.job import counted
    from mgtui.report import profile_summary, structure_note

    profile = export_profile(args.source, args.output, args.method, plane=args.plane,
                             height_band_mm=args.height_band, tool=args.tool, r_deg=args.r_deg, replace=args.replace,
                             progress=counted(StderrProgress("fit")))
    print(one_line(f"wrote {args.output}: {profile_summary(profile)}"))
    if structure_note(profile):
        print(structure_note(profile))
    if "selection" in profile.meta:
        sel = profile.meta["selection"]
        print(sel["report"])
        print(one_line(f"auto chose {sel['chosen']}: {sel['by']}" + (f"; {sel['certainty']}" if "certainty" in sel
                                                                    else "")))
    return 0


def cmd_compare(args) -> int:
    from mgtui.cli.progress import StderrProgress
    from mgtui.correction.compare import subsample_study
    from mgtui.procedures.export import compare, load_source
    from mgtui.procedures.job import counted

    print(compare(args.source, args.plane, args.tool, args.r_deg, args.stride, counted(StderrProgress("compare"))))
    if args.study:
        src = load_source(args.source, args.plane, args.tool, args.r_deg)
        print("\nmean held-out error (mm) against the points trained on:")
        for method, rows in subsample_study(src.points, src.ctx).items():
            print(f"  {method:<13}" + "  ".join(f"{n:>4} pts {e:.3f}" for n, e in rows))
    return 0


def cmd_apply(args) -> int:
    import numpy as np

    from mgtui.escaping import csv_text
    from mgtui.runtime import load_profile
    from mgtui.storage.atomic import write_text_atomic
    from mgtui.storage.outputs import check_output
    from mgtui.storage.points_csv import csv_lines, read_xyz_csv

    if args.output is not None:
        check_output(args.output, [args.profile, *filter(None, (args.csv, args.points_json))], args.replace)
    profile = load_profile(args.profile)
    if args.points_json is not None:
        if args.output is None or args.points or args.csv or args.frame or args.translated:
            raise MgtuiError("--points-json filters one file into another",
                             "give it with -o OUT only (no other points, no --frame)")
        from mgtui.deploy.points_json import correct_points_json

        n = correct_points_json(profile, args.points_json, args.output, args.tool, args.extrapolate, args.replace)
        print(one_line(f"wrote {n} corrected points to {args.output}"))
        return 0
    if args.tool is not None:
        profile = profile.with_tool(args.tool)
    given = [(f"point {k} on the command line", "", p) for k, p in enumerate(args.points, start=1)]
    if args.csv:
        given += [(f"{args.csv}: line {n}", name, p) for n, name, p in read_xyz_csv(args.csv)]
    if not given:
        raise MgtuiError("no points given", "pass x,y,z arguments or --csv FILE")
    if args.frame and args.translated:
        raise MgtuiError("--frame and --translated are two different frames", "give one of them")
    try:
        if args.frame:
            target = profile.frame(*args.frame, extrapolate=args.extrapolate)
        elif args.translated:
            target = profile.translated_frame(args.translated, extrapolate=args.extrapolate)
        else:
            target = None
    except OutsideMappedArea as exc:
        raise OutsideMappedArea(exc.what, "teach the frame on the gathered area, or pass --extrapolate") from None

    def correct(points):
        p = np.array(points, dtype=float)
        return target.correct_many(p) if target is not None else profile.correct_many(p, extrapolate=args.extrapolate)

    pts = [p for _, _, p in given]
    try:
        out = correct(pts)
    except OutsideMappedArea:
        for where, _, p in given:                       # name the first point that is outside
            try:
                correct([p])
            except OutsideMappedArea as exc:
                raise OutsideMappedArea(f"{where}: {exc.what}", "keep points on the gathered board area, or pass "
                                        "--extrapolate (nothing was written)") from None
        raise
    named = any(name for _, name, _ in given)
    rows = [(["name"] if named else []) + ["desired_x", "desired_y", "desired_z", "command_x", "command_y",
                                          "command_z"]]
    rows += [([csv_text(name)] if named else []) + [f"{v:.4f}" for v in (*p, *c)]
             for (_, name, p), c in zip(given, out, strict=True)]
    text = csv_lines(rows)
    if args.output is None:
        print(text, end="")
    else:
        write_text_atomic(args.output, text, replace=args.replace)
        print(one_line(f"wrote {len(pts)} corrected points to {args.output}"))
    return 0


def cmd_pallet(args) -> int:
    from mgtui.core.pallet import PalletError
    from mgtui.deploy.lua_module import lua_value
    from mgtui.escaping import lua_comment
    from mgtui.runtime import Tool, load_profile
    from mgtui.storage.atomic import write_text_atomic
    from mgtui.storage.outputs import check_output

    if args.output is not None:
        check_output(args.output, [args.profile], args.replace)
    profile = load_profile(args.profile).with_tool(args.tool or Tool())
    if len({len(p) for p in args.teach}) != 1:
        raise PalletError("pallet: some teach points have r and some do not", "give every point as x,y,z,r, "
                          "or every one as x,y,z (the profile's r)")
    teach = [p if len(p) == 4 else (*p, profile.r_deg) for p in args.teach]
    try:
        slots = profile.pallet(teach, args.counts, extrapolate=args.extrapolate)
    except OutsideMappedArea as exc:
        raise OutsideMappedArea(exc.what, "teach the points on the gathered area, or pass --extrapolate") from None
    flat = slots.reshape(-1, 4)
    nx, ny = (*args.counts, 1)[:2]
    if args.format == "lua":
        text = (f"-- {lua_comment(repr(profile.name))} ({profile.method}): {flat.shape[0]} slots, counts "
                f"{{{', '.join(str(n) for n in args.counts)}}}, slots[m] = {{x, y, z, r}} as PalletCreate numbers "
                "them\nslots = {\n" + ",\n".join("  " + lua_value(s) for s in flat) + "\n}\n")
    else:
        rows = ["slot,layer,row,col,x,y,z,r"] + [
            f"{m + 1},{m // (nx * ny) + 1},{m // nx % ny + 1},{m % nx + 1}," + ",".join(f"{v:.4f}" for v in s)
            for m, s in enumerate(flat)]
        text = "\n".join(rows) + "\n"
    if args.output is None:
        print(text, end="")
    else:
        write_text_atomic(args.output, text, replace=args.replace)
        print(one_line(f"wrote {flat.shape[0]} slots to {args.output}"))
    return 0


def cmd_report(args) -> int:
    from mgtui.report import session_report
    from mgtui.runtime import load_profile
    from mgtui.storage.session import Session

    profile = load_profile(args.profile) if args.profile is not None else None
    with Session.read(args.session) as session:
        written = None
        if args.html is not None:                   # first: a refused output prints nothing else
            from mgtui.cli.progress import StderrProgress
            from mgtui.procedures.job import counted
            from mgtui.report_pictures import write_html_report

            written = write_html_report(session, args.html, args.replace, profile, args.comparator,
                                        counted(StderrProgress("report")))
        print(session_report(session, profile))
        if written is not None:
            print(one_line(f"wrote {written}"))
    return 0


def cmd_points(args) -> int:
    from mgtui.storage.outputs import check_output
    from mgtui.storage.points_csv import write_points_csv
    from mgtui.storage.session import Session, gathered_points

    check_output(args.output, [args.session], args.replace)
    with Session.read(args.session) as session:
        points = gathered_points(session)
    write_points_csv(args.output, points, args.replace)
    print(one_line(f"wrote {points.count} points to {args.output}"))
    return 0
