"""`mgtui export-lua`: a profile as a DobotStudio Pro project, for pallet programs on the robot."""

from __future__ import annotations

import argparse
from pathlib import Path

from mgtui.cli import options


def register(sub) -> None:
    e = sub.add_parser(
        "export-lua", help="write a DobotStudio Pro project (or merge into one) whose global.lua corrects points",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="The correction as Lua for DobotStudio Pro 2.6 or later: global.lua defines mgtui.correct,\n"
                    "mgtui.point, mgtui.PalletCreate (DobotStudio Pro's PalletCreate, every slot corrected) and\n"
                    "mgtui.frame.\n\n"
                    "  export-lua P -o DIR            a new project: the example pallet program src0.lua, P1..P4 to\n"
                    "                                 teach again; import it with File > Import project\n"
                    "  export-lua P --into PROJECT    the mgtui block into an existing project's global.lua\n"
                    "                                 (its programs and points are left alone)\n"
                    "  export-lua P --check -o DIR    a project with no motion that prints what the controller's\n"
                    "                                 Lua has and checks three corrections: run it first\n\n"
                    "The correction is for the tool the program moves with: the flange (tool index 0) unless\n"
                    "--tool-index N and --tool X,Y,Z name another. Step by step: docs/commissioning.md.")
    e.add_argument("profile", type=Path)
    where = e.add_mutually_exclusive_group(required=True)
    where.add_argument("-o", "--output", type=Path, metavar="DIR", help="the new project folder to write")
    where.add_argument("--into", type=Path, metavar="PROJECT",
                       help="an existing project folder (with prj.json): write the mgtui block into its global.lua")
    e.add_argument("--tool-index", type=options.whole(0, 9), default=0, metavar="N",
                   help="the controller's index of the tool the points are taught and sent with (default 0, "
                        "the flange)")
    e.add_argument("--tool", type=options.tool, metavar="X,Y,Z",
                   help="that tool's TCP offset from the flange in mm, as set on the controller (needed with "
                        "--tool-index 1..9)")
    e.add_argument("--check", action="store_true",
                   help="write the first-contact check project to -o DIR instead of the pallet example")
    e.add_argument("--replace", action="store_true", help="write a new project over a folder that is not empty")
    e.set_defaults(run=cmd_export_lua)


def cmd_export_lua(args) -> int:
    from mgtui.deploy.lua_module import tool_words
    from mgtui.deploy.project import check_files, project_files, write_project
    from mgtui.errors import MgtuiError
    from mgtui.escaping import one_line
    from mgtui.runtime import Tool, load_profile

    if args.check and args.output is None:
        raise MgtuiError("--check writes a project of its own", "give -o DIR for it (not --into)")
    if args.tool_index == 0 and args.tool is not None:
        raise MgtuiError("tool index 0 is the flange, which has no offsets", "leave --tool out, or give the "
                         "controller's index of that tool with --tool-index 1..9")
    if args.tool_index > 0 and args.tool is None:
        raise MgtuiError(f"tool {args.tool_index}: its offsets are needed (the correction depends on where the "
                         "TCP is)", f"give --tool X,Y,Z as tool {args.tool_index} is set on the controller, in mm")
    profile = load_profile(args.profile).with_tool(args.tool or Tool())
    tool = tool_words(args.tool_index, profile.tool)
    if args.into is not None:
        from mgtui.deploy.merge import merge_into, merge_summary

        merged = merge_into(profile, args.tool_index, args.into, (args.profile,))
        print(one_line(merge_summary(merged, f"{profile.name} ({profile.method}) for {tool}")))
        return 0
    files = check_files(profile, args.tool_index) if args.check else project_files(profile, args.tool_index)
    folder = write_project(files, args.output, args.replace, (args.profile,))
    what = "the first-contact check (run it, read the log)" if args.check else \
        "teach P1..P4 with user 0 and that tool"
    print(one_line(f"wrote {folder}: {profile.name} ({profile.method}) for {tool}; import it in DobotStudio Pro "
                   f"(File > Import project), {what}"))
    return 0
