"""`mgtui export-lua`: a profile as a DobotStudio Pro project, for pallet programs on the robot."""

from __future__ import annotations

from pathlib import Path

from mgtui.cli import options


def register(sub) -> None:
    e = sub.add_parser("export-lua", help="write a DobotStudio Pro project whose global.lua corrects points",
                       description="A DobotStudio Pro project folder (prj.json, src0.lua, global.lua, point.json, "
                                   "fileCRCCode.json): global.lua defines mgtui.correct(x, y, z), "
                                   "mgtui.frame(origin, x_point) and mgtui.pallet(corners, rows, cols); src0.lua "
                                   "is an example pallet program. Import the folder with File > Import project.")
    e.add_argument("profile", type=Path)
    e.add_argument("-o", "--output", type=Path, required=True, metavar="DIR", help="the project folder to write")
    e.add_argument("--tool", type=options.tool, metavar="X,Y,Z",
                   help="the TCP offset of the tool the program uses, if not the one the profile was gathered with")
    e.add_argument("--tool-index", type=options.whole(0, 9), default=0,
                   help="the controller's tool index in the example program's moves (default 0, the flange)")
    e.add_argument("--replace", action="store_true", help="write over a folder that is not empty")
    e.set_defaults(run=cmd_export_lua)


def cmd_export_lua(args) -> int:
    from mgtui.deploy.project import write_project
    from mgtui.runtime import load_profile

    profile = load_profile(args.profile)
    if args.tool is not None:
        profile = profile.with_tool(args.tool)
    folder = write_project(profile, args.output, args.tool_index, args.replace)
    t = profile.tool
    print(f"wrote {folder}: {profile.name} ({profile.method}) for the tool at {t.x_mm:g}, {t.y_mm:g}, {t.z_mm:g} mm; "
          "import it in DobotStudio Pro (File > Import project) and teach P1..P4")
    return 0
