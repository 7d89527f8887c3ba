"""The exported Lua, run in every Lua build lupa has (5.1 to 5.5, LuaJIT 2.0 and 2.1) with io, os
and require taken away, against mgtui.runtime: every model kind, points at their own r, frames,
PalletCreate and point tables, refusals, the example program against a recording stand-in for
the Dobot API, the first-contact check, and merging into existing projects."""

import base64
import io
import json
import zipfile
import zlib

import numpy as np
import pytest

from conftest import LUAS, lua_with
from mgtui.cli import main
from mgtui.deploy.lua_module import BEGIN, END, global_lua, module_block
from mgtui.deploy.project import CRC_FILES, INITIAL_POSE, check_files, project_files, write_project
from mgtui.errors import MgtuiError
from mgtui.runtime import Tool

GRIPPER = Tool(40.0, -10.0, -30.0)


def inside(profile, n=40, seed=0, r_deg=None):
    """Points whose lookup lies on the map (for the profile's tool at r), and their r."""
    a = profile.model.area
    rng = np.random.default_rng(seed)
    (wx, wy), (lo, hi) = a.extent_mm, a.z_range_mm
    g = np.stack([rng.uniform(0.05 * wx, 0.95 * wx, n), rng.uniform(0.05 * wy, 0.95 * wy, n),
                  rng.uniform(max(lo, -5.0), min(hi, 25.0), n)], 1)
    r = rng.uniform(-60.0, 60.0, n) if r_deg is None else np.full(n, r_deg)
    shift = np.array([profile.lookup_shift_mm(v) for v in r])
    return a.frame.to_base(g) - shift, r


@pytest.fixture(scope="module")
def every_kind(full_profile, profiles):
    return {"bilinear": full_profile[2], **profiles}


def point_table(lua, xyz, r, tool, user=0):
    x, y, z = (float(v) for v in xyz)
    return lua.eval("function(x, y, z, r, tool, user) return {armOrientation = 'right', "
                    "coordinate = {x, y, z, r, 0, 0}, joint = {0, 30, 40, r, 0, 0}, tool = tool, user = user} end")(
        x, y, z, float(r), tool, user)


@pytest.mark.parametrize("version", LUAS)
@pytest.mark.parametrize("kind", ["bilinear", "trilinear", "nn-cartesian", "nn-joint", "kinematic", "hybrid"])
def test_the_module_corrects_as_the_runtime_does(every_kind, kind, version):
    p = every_kind[kind].with_tool(GRIPPER)
    lua = lua_with(global_lua(p, 3), version)
    correct = lua.eval("mgtui.correct")
    points, rs = inside(p)
    for q, r in zip(points, rs):
        assert np.max(np.abs(np.array(correct(*q, r)) - p.correct(*q, r_deg=r))) <= 1e-6
    assert np.max(np.abs(np.array(correct(*points[0])) - p.correct(*points[0]))) <= 1e-6      # r: the profile's
    fixed = lua.eval("mgtui.point")(point_table(lua, points[1], rs[1], 3))
    assert [fixed.coordinate[k] for k in (1, 2, 3)] == pytest.approx(p.correct(*points[1], r_deg=rs[1]), abs=1e-6)
    assert fixed.coordinate[4] == rs[1] and fixed.tool == 3 and fixed.user == 0 and fixed.joint[4] == rs[1]

    a = p.model.area
    wx, wy = a.extent_mm
    local = np.array([[0.15 * wx, 0.2 * wy, 0], [0.85 * wx, 0.22 * wy, 0], [0.83 * wx, 0.8 * wy, 0],
                      [0.17 * wx, 0.78 * wy, 0]])
    corners = p.correct_many(a.frame.to_base(local) - p.lookup_shift_mm())
    origin, x_point = corners[0], corners[1]
    frame, lua_frame = p.frame(origin, x_point), lua.eval("mgtui.frame")(lua.table(*origin), lua.table(*x_point))
    for q in ([0.0, 0.0, 0.0], [20.0, 15.0, 0.0], [60.0, 30.0, 5.0]):
        assert np.max(np.abs(np.array(lua_frame.correct(lua_frame, *q)) - frame.correct(*q))) <= 1e-6

    teach_r = [5.0, 12.0, 15.0, 2.0]
    slots = p.pallet(np.column_stack([corners, teach_r]), (4, 3)).reshape(-1, 4)
    result = lua.table()
    lua.eval("mgtui.PalletCreate")(lua.table(*[point_table(lua, c, r, 3) for c, r in zip(corners, teach_r)]),
                                   lua.table(4, 3), result)
    got = np.array([[result[m].coordinate[k] for k in (1, 2, 3, 4)] for m in range(1, 13)])
    assert np.max(np.abs(got - slots)) <= 1e-6 and np.array_equal(got[0], [*corners[0], teach_r[0]])


@pytest.mark.parametrize("version", LUAS)
def test_palletcreate_in_3d_and_1d_lands_as_the_runtime_and_keeps_the_point_fields(every_kind, version):
    p = every_kind["trilinear"]
    lua = lua_with(global_lua(p.with_tool(Tool()), 0), version)
    flange = p.with_tool(Tool())
    a = p.model.area
    wx, wy = a.extent_mm
    lo, hi = a.z_range_mm
    base = [[0.2 * wx, 0.2 * wy], [0.8 * wx, 0.2 * wy], [0.8 * wx, 0.8 * wy], [0.2 * wx, 0.8 * wy]]
    local = np.array([[x, y, lo + 2] for x, y in base] + [[x, y, hi - 2] for x, y in base])
    teach = flange.correct_many(a.frame.to_base(local) - flange.lookup_shift_mm())
    want = flange.pallet(teach, (3, 2, 4)).reshape(-1, 3)
    result = lua.table()
    lua.eval("mgtui.PalletCreate")(lua.table(*[point_table(lua, c, 0.0, 0) for c in teach]), lua.table(3, 2, 4), result)
    got = np.array([[result[m].coordinate[k] for k in (1, 2, 3)] for m in range(1, 25)])
    assert np.max(np.abs(got - want)) <= 1e-6
    line = lua.table()
    lua.eval("mgtui.PalletCreate")(lua.table(*[point_table(lua, c, 0.0, 0) for c in teach[:2]]), lua.table(5), line)
    assert np.max(np.abs(np.array([[line[m].coordinate[k] for k in (1, 2, 3)] for m in range(1, 6)])
                         - flange.pallet(teach[:2], (5,)))) <= 1e-6
    assert line[3].armOrientation == "right" and list(line[3].joint.values()) == [0, 30, 40, 0, 0, 0]


def test_the_module_is_one_global_in_the_common_subset_with_exact_numbers_a_row_per_line(every_kind):
    p = every_kind["hybrid"].with_tool(Tool())
    src = global_lua(p, 0)
    code = "\n".join(line for line in src.splitlines() if not line.lstrip().startswith("--"))
    for banned in ("io.", "os.", "require", "math.pow", "bit32", "math.tanh", "unpack(", "loadstring", "math.type",
                   "//", "goto", "math.ldexp", "table.unpack", "<<", ">>"):
        assert banned not in code, banned
    assert src.isascii() and f"checksum {p.meta['profile']['checksum']}" in src and "method hybrid" in src
    assert max(len(line) for line in src.splitlines()) < 2500 < len(src) / 10       # no table on one long line
    for version in LUAS:
        lua = lua_with("before = {} for k in pairs(_G) do before[k] = true end", version)
        lua.execute(src)
        added = lua.eval("(function() local a = {} for k in pairs(_G) do if not before[k] then a[#a + 1] = k end "
                         "end return a end)()")
        assert list(added.values()) == ["mgtui"], version
        assert lua.eval("mgtui.model.residual.nodes")[1][2][3][1] == p.model.residual.values_mm[0, 1, 2, 0]


@pytest.mark.parametrize("version", ["5.1", "LuaJIT 2.1"])
def test_a_lua_without_a_two_argument_arctangent_refuses_to_load_naming_its_version(every_kind, version):
    with pytest.raises(LUAS[version].LuaError, match=r"this controller's Lua \(Lua 5.1\) has no two-argument"):
        lua_with("math.atan2 = nil\n" + global_lua(every_kind["bilinear"].with_tool(Tool()), 0), version)


def test_bad_arguments_and_points_in_lua_are_errors_that_say_what(every_kind):
    p = every_kind["bilinear"].with_tool(Tool())
    lua = lua_with(global_lua(p, 0), "5.4")
    q = inside(p, 1, r_deg=0.0)[0][0]
    lua.globals().P7 = point_table(lua, q, 0.0, 0, user=2)
    for call, said in [("mgtui.frame({1, 2}, {3, 4, 5})", "not a point"),
                       ("mgtui.correct(0/0, 1, 2)", "not finite numbers"),
                       ("mgtui.correct(1, math.huge, 2)", "not finite numbers"),
                       ("mgtui.point(P7)", r"P7 \(the point\) is in user frame 2.*User 0"),
                       ("mgtui.point(nil)", "the point is nil, not a point: teach it first"),
                       ("mgtui.point({coordinate = {1, 2, 3, 0, 5, 0}, tool = 0, user = 0})", "is tilted"),
                       ("mgtui.PalletCreate({}, 3, {})", "counts is 3")]:
        with pytest.raises(LUAS["5.4"].LuaError, match=said):
            lua.execute(call)
    far = p.model.area.frame.to_base(np.array([[p.model.area.extent_mm[0] + 50.0, 10.0, 0.0]]))[0]
    with pytest.raises(LUAS["5.4"].LuaError, match="beyond the edge of the mapped area"):
        lua.eval("mgtui.correct")(*far)


def test_a_camera_gathered_profile_is_exported_for_the_flange_unless_told(full_profile, tmp_path, capsys):
    _, path, camera, _ = full_profile
    assert camera.tool != Tool()
    assert main(["export-lua", str(path), "-o", str(tmp_path / "p")]) == 0
    assert "for the flange (tool 0)" in capsys.readouterr().out
    src = (tmp_path / "p" / "global.lua").read_text()
    lua = lua_with(src, "5.3")
    assert lua.eval("mgtui.info.tool_index") == 0 and list(lua.eval("mgtui.info.tool_mm").values()) == [0, 0, 0]
    flange = camera.with_tool(Tool())
    q = inside(flange, 1, r_deg=0.0)[0][0]
    assert lua.eval("mgtui.correct")(*q) == pytest.approx(flange.correct(*q), abs=1e-9)
    assert "set for tool 0 (the flange)" in (tmp_path / "p" / "src0.lua").read_text()
    assert main(["export-lua", str(path), "-o", str(tmp_path / "g"), "--tool-index", "2", "--tool", "40,-10,-30"]) == 0
    assert "tool 2 at 40, -10, -30 mm" in capsys.readouterr().out
    assert "Set for tool 2, 40, -10, -30 mm from the flange" in (tmp_path / "g" / "global.lua").read_text()
    for args, said in [(["--tool-index", "2"], "give --tool X,Y,Z as tool 2 is set on the controller"),
                       (["--tool", "40,-10,-30"], "tool index 0 is the flange, which has no offsets"),
                       (["--check", "--into", str(tmp_path / "p")], "give -o DIR")]:
        assert main(["export-lua", str(path), *(["-o", str(tmp_path / "x")] if "--into" not in args else []),
                     *args]) == 1
        assert said in capsys.readouterr().err
    before = {f.name: f.read_bytes() for f in (tmp_path / "p").iterdir()}
    for replace in ([], ["--replace"]):                    # a project's points and program are never written over
        assert main(["export-lua", str(path), "-o", str(tmp_path / "p"), *replace]) == 1
        assert f"give --into {tmp_path / 'p'} to update only its correction" in capsys.readouterr().err
    assert {f.name: f.read_bytes() for f in (tmp_path / "p").iterdir()} == before
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("mine")
    for replace in ([], ["--replace"]):                    # a folder with files of someone else's: never
        assert main(["export-lua", str(path), "-o", str(tmp_path / "other"), *replace]) == 1
        assert "notes.txt, which is not part of a check project mgtui wrote" in capsys.readouterr().err
    assert [f.name for f in (tmp_path / "other").iterdir()] == ["notes.txt"]
    for _ in range(2):                                     # a check project can be written again
        assert main(["export-lua", str(path), "--check", "-o", str(tmp_path / "c"), "--replace"]) == 0
    with pytest.raises(MgtuiError, match="tool index 0 is the flange, but the correction is set for a tool"):
        module_block(camera, 0)


def dobot_api(lua):
    """A recording stand-in for the motion calls a DobotStudio Pro program makes."""
    lua.execute("""
      moves = {}
      local function copy(P) local c = {} for k = 1, #P.coordinate do c[k] = P.coordinate[k] end
        return {coordinate = c, tool = P.tool, user = P.user} end
      function MovJ(P, opts) local m = copy(P) m.how = "MovJ" moves[#moves + 1] = m end
      function MovL(P, opts) local m = copy(P) m.how = "MovL" moves[#moves + 1] = m end
      function RelPoint(P, d) local m = copy(P) for k = 1, 4 do m.coordinate[k] = m.coordinate[k] + d[k] end
        return m end
      function Sync() end
    """)


@pytest.mark.parametrize("version", ["5.3", "5.4", "LuaJIT 2.1"])
def test_the_example_project_reads_as_dobotstudio_pro_writes_and_moves_to_every_corrected_slot(every_kind, version,
                                                                                               tmp_path):
    p = every_kind["bilinear"].with_tool(GRIPPER)
    folder = write_project(project_files(p, 2), tmp_path / "prj")
    assert json.loads((folder / "prj.json").read_text()) == {"cpus": ["src0.lua"], "global": "global.lua",
                                                             "teach_point": "point.json"}
    crc = json.loads((folder / "fileCRCCode.json").read_text())
    assert crc["fileName"] == list(CRC_FILES)
    assert crc["crcCode"] == [zlib.crc32((folder / name).read_bytes()) for name in CRC_FILES]
    points = json.loads((folder / "point.json").read_text())
    assert points[0] == INITIAL_POSE and [q["name"] for q in points[1:]] == ["P1", "P2", "P3", "P4"]
    assert all(q["tool"] == 2 and q["user"] == 0 and len(q["coordinate"]) == 6 for q in points[1:])
    assert (folder / "global.lua").read_text().startswith("-- Global variable module is only used")
    lua = lua_with((folder / "global.lua").read_text(), version)
    lua.execute((folder / "point.json.lua").read_text())              # the teach points as Lua globals
    assert [lua.globals()[q["name"]].coordinate[1] for q in points] == pytest.approx([q["coordinate"][0]
                                                                                      for q in points])
    dobot_api(lua)
    src0 = (folder / "src0.lua").read_text()
    with pytest.raises(LUAS[version].LuaError, match="P1..P4 still hold the places mgtui wrote"):
        lua.execute(src0)
    taught = np.array([q["coordinate"][:3] for q in points[1:]]) + [[3.1, 2.0, 0.0]]     # taught again, elsewhere
    for n, c in enumerate(taught, start=1):
        lua.globals()[f"P{n}"] = point_table(lua, c, 0.0, 2)
    lua.execute(src0)
    slots = p.pallet(taught, (4, 3)).reshape(-1, 3)
    moves = lua.eval("moves")
    assert len(moves) == 3 * len(slots)
    for m, s in enumerate(slots):
        over, down, up = (moves[3 * m + k + 1] for k in range(3))
        assert (over.how, down.how, up.how) == ("MovJ", "MovL", "MovL")
        assert [down.coordinate[k] for k in (1, 2, 3)] == pytest.approx(s, abs=1e-6)
        assert over.coordinate[3] == pytest.approx(s[2] + 20.0) and up.coordinate[3] == over.coordinate[3]
        assert down.tool == 2 and down.user == 0
    lua.globals().P2 = point_table(lua, taught[1], 0.0, 1)
    with pytest.raises(LUAS[version].LuaError, match="P2 \\(teach point 2\\) is for tool 1"):
        lua.execute(src0)


@pytest.mark.parametrize("version", list(LUAS))
def test_the_check_project_prints_what_the_lua_has_and_passes(every_kind, version, tmp_path):
    p = every_kind["nn-joint"].with_tool(Tool())
    files = check_files(p, 0)
    lua = lua_with("printed = {} function print(...) local t = {} for k = 1, select('#', ...) do t[k] = "
                   "tostring(select(k, ...)) end printed[#printed + 1] = table.concat(t, ' ') end", version)
    lua.execute(files["global.lua"].decode())
    lua.execute(files["src0.lua"].decode())
    printed = list(lua.eval("printed").values())
    assert printed[0].startswith(f"mgtui check: {lua.eval('_VERSION')}")
    assert "io no, os no, require no" in printed[2]
    assert sum(" OK" in line for line in printed) == 3 and printed[-1].startswith("mgtui check: PASSED")
    crippled = lua_with("printed = {} function print(s) printed[#printed + 1] = s end math.atan2 = nil "
                        "math.atan = function(y) return 0 end", version)
    crippled.execute(files["global.lua"].decode())
    crippled.execute(files["src0.lua"].decode())
    printed = list(crippled.eval("printed").values())
    assert any("module did not load" in line and "has no two-argument arctangent" in line for line in printed)
    assert printed[-1].startswith("mgtui check: FAILED")


def dsp_project(folder, blockly: bool, newline: str = "\n"):
    """A project as DobotStudio Pro saves one: Blockly-made (scratch.xml, variables and a helper in
    global.lua, UTF-8 comments, CRLF) or Script-mode."""
    folder.mkdir()
    (folder / "prj.json").write_text('{"cpus":["src0.lua"],"global":"global.lua","teach_point":"point.json"}')
    own = newline.join(["-- Global variable module is only used to define global variables and module functions. "
                        "The motion command cannot be called here.", "-- Version: Lua 5.3.5", "COUNT = 0",
                        "-- 托盘 (pallet) helper of the project's own",
                        "function lift(P) return RelPoint(P, {0, 0, 30, 0}) end",
                        ""])
    (folder / "global.lua").write_bytes(own.encode("utf-8"))
    (folder / "src0.lua").write_text("local out = {}\nmgtui.PalletCreate({P1, P2, P3, P4}, {3, 2}, out)\n"
                                     "for m = 1, #out do MovJ(lift(out[m])) MovL(out[m]) COUNT = COUNT + 1 end\n")
    (folder / "point.json").write_text(json.dumps([INITIAL_POSE]))
    (folder / "point.json.lua").write_text('InitialPose={armOrientation="right", coordinate={350.000000, 0.000000, '
                                           '0.000000, 0.000000, 0.000000, 0.000000}, joint={0.000000, 32.290001, '
                                           '32.849998, 0.000000, 0.000000, 0.000000}, tool=0, user=0 }\n')
    names = ["global.lua", "point.json", "prj.json", "src0.lua"]
    if blockly:
        zipped = io.BytesIO()
        with zipfile.ZipFile(zipped, "w") as z:
            z.writestr("scratchData.xml", '<xml xmlns="https://developers.google.com/blockly/xml"></xml>')
        blocks = base64.b64encode(zipped.getvalue()).decode()
        (folder / "scratch.xml").write_text("data:application/zip;base64," + blocks)
        names = ["scratch.xml", *names]
    crc = {"fileName": names, "crcCode": [zlib.crc32((folder / n).read_bytes()) for n in names]}
    (folder / "fileCRCCode.json").write_text(json.dumps(crc, separators=(",", ":")))
    return own.encode("utf-8")


@pytest.mark.parametrize("blockly", [True, False], ids=["blockly", "script"])
def test_into_an_existing_project_writes_only_the_block_and_the_checksums(full_profile, tmp_path, capsys, blockly):
    _, path, camera, _ = full_profile
    folder = tmp_path / "prj"
    own = dsp_project(folder, blockly, "\r\n" if blockly else "\n")
    untouched = {n: (folder / n).read_bytes() for n in ("prj.json", "src0.lua", "point.json", "point.json.lua",
                                                         *(["scratch.xml"] if blockly else []))}
    assert main(["export-lua", str(path), "--into", str(folder)]) == 0
    assert "added the mgtui block to" in capsys.readouterr().out
    text = (folder / "global.lua").read_bytes()
    assert text.startswith(own) and text.count(BEGIN.encode()) == 1 and text.rstrip().endswith(END.encode())
    assert (b"\r\n" in text[len(own):]) == blockly and (b"\n" in text.replace(b"\r\n", b"")) != blockly
    assert {n: (folder / n).read_bytes() for n in untouched} == untouched
    crc = json.loads((folder / "fileCRCCode.json").read_text())
    assert crc["fileName"][0] == ("scratch.xml" if blockly else "global.lua")
    assert crc["crcCode"] == [zlib.crc32((folder / n).read_bytes()) for n in crc["fileName"]]
    assert main(["export-lua", str(path), "--into", str(folder), "--tool-index", "1", "--tool", "59.45,4.905,0"]) == 0
    assert "replaced the mgtui block in" in capsys.readouterr().out
    again = (folder / "global.lua").read_bytes()
    assert again.startswith(own) and again.count(BEGIN.encode()) == 1 and b"tool_index = 1" in again
    lua = lua_with(again.decode("utf-8"), "5.3")                     # the project's own code still runs beside it
    dobot_api(lua)
    flange_area = camera.with_tool(camera.tool)
    a = flange_area.model.area
    wx, wy = a.extent_mm
    corners = camera.correct_many(a.frame.to_base(np.array([[0.2 * wx, 0.2 * wy, 0], [0.8 * wx, 0.2 * wy, 0],
                                                           [0.8 * wx, 0.8 * wy, 0], [0.2 * wx, 0.8 * wy, 0]])))
    for n, c in enumerate(corners, start=1):
        lua.globals()[f"P{n}"] = point_table(lua, c, 0.0, 1)
    lua.execute((folder / "src0.lua").read_text())
    assert lua.eval("COUNT") == 6 and len(lua.eval("moves")) == 12


def test_into_refuses_a_project_that_defines_mgtui_elsewhere_or_whose_block_is_damaged(full_profile, tmp_path, capsys):
    _, path, _, _ = full_profile
    folder = tmp_path / "prj"
    dsp_project(folder, blockly=False)
    (folder / "src0.lua").write_text("-- mgtui = nil is only a comment\nmgtui = {correct = function(x, y, z) "
                                     "return x, y, z end}\n")
    before = {p.name: p.read_bytes() for p in folder.iterdir()}
    assert main(["export-lua", str(path), "--into", str(folder)]) == 1
    err = capsys.readouterr().err
    assert "src0.lua: line 2 defines mgtui outside mgtui's block" in err and "nothing was written" in err
    assert {p.name: p.read_bytes() for p in folder.iterdir()} == before
    (folder / "src0.lua").write_text("local x = mgtui.correct(1, 2, 3)\nif mgtui.info.tool_index == 0 then end\n")
    with (folder / "global.lua").open("a") as f:
        f.write(BEGIN + "\nmgtui = {}\n")
    assert main(["export-lua", str(path), "--into", str(folder)]) == 1
    assert "its mgtui block is damaged (1 start and 0 end marker(s))" in capsys.readouterr().err
    assert main(["export-lua", str(path), "--into", str(tmp_path)]) == 1
    assert "no prj.json here, so not a DobotStudio Pro project folder" in capsys.readouterr().err


def test_a_profile_name_with_quotes_newlines_or_umlauts_reads_back(every_kind):
    from mgtui.runtime import Profile

    p = every_kind["bilinear"].with_tool(Tool())
    name = 'zelle "a"\nlinie-ä\\2]]\nos.execute("x")'
    odd = Profile({**p.meta, "profile": {**p.meta["profile"], "name": name}}, p.model, tool=Tool())
    for files in (project_files(odd, 0), check_files(odd, 0)):
        for text in (files["global.lua"].decode(), files["src0.lua"].decode()):
            assert text.isascii() and "\nos.execute" not in text
        lua = lua_with(files["global.lua"].decode(), "5.3")
        assert lua.eval("mgtui.info.name") == name


def test_lua_source_tells_code_from_strings_and_comments():
    from mgtui.deploy.lua_source import defines_mgtui, ends_with_return, scan

    defines = ['x = 1 - 1; mgtui = {}', 'print("a-b") mgtui = nil', '_G.mgtui = {}', '_G["mgtui"] = {}',
               'rawset(_G, "mgtui", {})', 'mgtui["correct"] = f', 'mgtui.info.tool_index = 1', 'local mgtui = 3',
               'function mgtui.correct() end', '-- only a comment\nmgtui = {}']
    uses = ['print("mgtui = broken")', 'local t = {mgtui = 1}', 'cfg = { a = 2, mgtui = 1 }', '--[[ mgtui = {} ]]',
            'h = [==[ mgtui = {} ]==]', 'if mgtui.info.tool_index == 0 then end', 'local x = mgtui.correct(1, 2, 3)']
    assert all(defines_mgtui(scan(t.encode()).code) for t in defines)
    assert not any(defines_mgtui(scan(t.encode()).code) for t in uses)
    text = b"a = 1\nhelp = [[\n" + BEGIN.encode() + b"\n]]\n" + BEGIN.encode() + b"\n"
    assert sorted(scan(text).code_lines) == [0, 1, 4, 5]                # line 2 is inside the long string
    assert ends_with_return(scan(b"x = 1\nreturn M\n").code) and not ends_with_return(scan(b"return f()\nend\n").code)


def test_into_refuses_what_would_break_the_project_and_keeps_a_lookalike_block_in_a_string(full_profile, tmp_path,
                                                                                          capsys):
    _, path, _, _ = full_profile
    folder = tmp_path / "prj"
    dsp_project(folder, blockly=False)
    (folder / "sub").mkdir()
    for name, said in [("prj.json", "not a global module of its own"), ("src0.lua", "not a global module of its own"),
                       ("..", "not the name of a file"), ("sub", "not a global module of its own"),
                       ("../x.lua", "not the name of a file")]:
        (folder / "prj.json").write_text(json.dumps({"cpus": ["src0.lua"], "global": name,
                                                     "teach_point": "point.json"}))
        before = {f.name: f.read_bytes() for f in folder.iterdir() if f.is_file()}
        assert main(["export-lua", str(path), "--into", str(folder)]) == 1
        assert said in capsys.readouterr().err, name
        assert {f.name: f.read_bytes() for f in folder.iterdir() if f.is_file()} == before
    (folder / "prj.json").write_text('{"cpus":["src0.lua"],"global":"global.lua","teach_point":"point.json"}')
    own = (folder / "global.lua").read_bytes()
    for tail, said in [(b"return COUNT\n", "ends with a return statement"), (b"\x00", "not UTF-8 text")]:
        (folder / "global.lua").write_bytes(own + tail)
        assert main(["export-lua", str(path), "--into", str(folder)]) == 1 and said in capsys.readouterr().err
    lookalike = own + b"HELP = [[\n" + BEGIN.encode() + b"\nkeep me\n" + END.encode() + b"\n]]\n"
    (folder / "global.lua").write_bytes(lookalike)
    assert main(["export-lua", str(path), "--into", str(folder)]) == 0
    text = (folder / "global.lua").read_bytes()
    assert text.startswith(lookalike) and "added the mgtui block" in capsys.readouterr().out
    lua = lua_with(text.decode(), "5.4")
    assert "keep me" in lua.eval("HELP") and lua.eval("mgtui.info.tool_index") == 0
    assert main(["export-lua", str(path), "--into", str(folder), "--tool-index", "2", "--tool", "40,-10,-30"]) == 0
    said = capsys.readouterr().out
    assert "replaced the mgtui block" in said and "set for tool 0 (0, 0, 0 mm) before" in said
    assert (folder / "global.lua").read_bytes().startswith(lookalike) and "mgtui.PalletCreate(" in said
    (folder / "global.lua").unlink()
    (folder / "global.lua").symlink_to(folder / "src0.lua")
    assert main(["export-lua", str(path), "--into", str(folder)]) == 1
    assert "not a plain file" in capsys.readouterr().err
    assert main(["export-lua", str(path), "--into", str(folder / "prj.json")]) == 1
    assert "a file, not a project folder" in capsys.readouterr().err


def test_a_tool_offset_no_arm_has_is_refused(full_profile, tmp_path, capsys):
    _, path, camera, _ = full_profile
    for offsets, said in (("1e308,0,0", "out of range: a position or angle within ±10000"),
                          ("600,0,0", "beyond ±500 mm or not finite")):
        with pytest.raises(SystemExit):
            main(["export-lua", str(path), "-o", str(tmp_path / "x"), "--tool-index", "3", "--tool", offsets])
        assert said in capsys.readouterr().err
    with pytest.raises(MgtuiError, match="beyond ±500 mm"):
        module_block(camera.with_tool(Tool(0.0, 0.0, 1e9)), 3)
