"""The exported Lua, run in real Lua 5.3 and 5.4 (lupa) with io, os and require taken away,
against mgtui.runtime: every model kind, frames, pallets, refusals, and the example program
against a recording stand-in for the Dobot API."""

import json
import zlib

import lupa.lua53
import lupa.lua54
import numpy as np
import pytest

from mgtui.cli import main
from mgtui.core.kinematics import tool_shift_mm
from mgtui.deploy.lua_module import global_lua
from mgtui.deploy.project import FILES, project_files, write_project
from mgtui.errors import MgtuiError
from mgtui.runtime import Tool, load_profile

LUAS = {"5.3": lupa.lua53, "5.4": lupa.lua54}
SANDBOX = "io = nil; os = nil; require = nil; package = nil; dofile = nil; loadfile = nil; bit32 = nil"


def lua_with(source: str, version: str):
    lua = LUAS[version].LuaRuntime(unpack_returned_tuples=True)
    lua.execute(SANDBOX)
    lua.execute(source)
    return lua


def inside(profile, n=40, seed=0):
    a = profile.model.area
    rng = np.random.default_rng(seed)
    (wx, wy), (lo, hi) = a.extent_mm, a.z_range_mm
    lo, hi = max(lo, -5.0), min(hi, 25.0)
    return a.frame.to_base(np.stack([rng.uniform(0, wx, n), rng.uniform(0, wy, n), rng.uniform(lo, hi, n)], 1))


@pytest.fixture(scope="module")
def every_kind(full_profile, profiles):
    return {"bilinear": full_profile[2], **profiles}


@pytest.mark.parametrize("version", LUAS)
@pytest.mark.parametrize("kind", ["bilinear", "trilinear", "nn-cartesian", "nn-joint", "hybrid"])
def test_global_lua_corrects_as_the_runtime_does(every_kind, kind, version):
    p = every_kind[kind]
    lua = lua_with(global_lua(p), version)
    correct = lua.eval("mgtui.correct")
    for q in inside(p):
        assert np.max(np.abs(np.array(correct(*q)) - p.correct(*q))) <= 1e-6
    a = p.model.area
    origin, x_point = (p.correct(*a.frame.to_base(np.array(v))) for v in ([10.0, 8.0, 0.0], [80.0, 10.0, 0.0]))
    frame, lua_frame = p.frame(origin, x_point), lua.eval("mgtui.frame")(lua.table(*origin), lua.table(*x_point))
    for q in ([0.0, 0.0, 0.0], [20.0, 15.0, 0.0], [60.0, 30.0, 5.0]):
        assert np.max(np.abs(np.array(lua_frame.correct(lua_frame, *q)) - frame.correct(*q))) <= 1e-6
    wx, wy = a.extent_mm
    corners = p.correct_many(a.frame.to_base(np.array([[0.1 * wx, 0.1 * wy, 0], [0.9 * wx, 0.12 * wy, 0],
                                                       [0.88 * wx, 0.9 * wy, 0], [0.12 * wx, 0.88 * wy, 0]])))
    slots = p.pallet(corners, 3, 4)
    t = lua.eval("mgtui.pallet")(lua.table(*[lua.table(*c) for c in corners]), 3, 4)
    got = np.array([[[t[i + 1][j + 1][k + 1] for k in range(3)] for j in range(4)] for i in range(3)])
    assert np.max(np.abs(got - slots)) <= 1e-6 and np.array_equal(got[0, 0], corners[0])
    far = a.frame.to_base(np.array([wx + 50.0, wy / 2, 0.0]))
    with pytest.raises(LUAS[version].LuaError, match="beyond the edge of the mapped area"):
        correct(*far)


def test_the_module_keeps_to_the_common_subset_and_its_numbers_read_back(every_kind):
    p = every_kind["hybrid"]
    src = global_lua(p)
    code = "\n".join(line for line in src.splitlines() if not line.lstrip().startswith("--"))
    for banned in ("io.", "os.", "require", "math.pow", "bit32", "math.tanh", "unpack(", "loadstring"):
        assert banned not in code, banned
    assert src.isascii()
    assert f"checksum {p.meta['profile']['checksum']}" in src and "method hybrid" in src
    lua = lua_with(src, "5.4")
    nodes = lua.eval("mgtui.model.residual.nodes")
    assert nodes[1][2][3][1] == p.model.residual.values_mm[0, 1, 2, 0]      # %.17g: exactly the same double


def test_another_tool_is_exported_for_that_tool(every_kind):
    p = every_kind["nn-joint"].with_tool(Tool(40.0, -10.0, -30.0))
    lua = lua_with(global_lua(p), "5.3")
    shift = tool_shift_mm(Tool(*p.meta["gathered"]["tool_mm"]), p.tool, p.r_deg)
    q = inside(p, 5)[2] - shift                                   # the new TCP, the flange over the same place
    assert np.max(np.abs(np.array(lua.eval("mgtui.correct")(*q)) - p.correct(*q))) <= 1e-6
    assert "set for the tool at 40, -10, -30 mm" in global_lua(p)


def test_bad_arguments_in_lua_are_errors_that_say_what(every_kind):
    lua = lua_with(global_lua(every_kind["bilinear"]), "5.4")
    for call, said in [("mgtui.pallet({}, 2, 2)", "four corners"),
                       ("mgtui.pallet({{1,2,3},{1,2,3},{1,2,3},{1,2,3}}, 0, 2)", "whole numbers"),
                       ("mgtui.frame({1, 2}, {3, 4, 5})", "not a point"),
                       ("mgtui.correct(0/0, 1, 2)", "not three finite numbers"),
                       ("mgtui.correct(1, math.huge, 2)", "not three finite numbers")]:
        with pytest.raises(lupa.lua54.LuaError, match=said):
            lua.execute(call)


def test_the_example_program_moves_to_every_corrected_slot(every_kind):
    p = every_kind["bilinear"]
    files = project_files(p, tool_index=2)
    lua = lua_with(files["global.lua"].decode(), "5.4")
    a = p.model.area
    wx, wy = a.extent_mm
    corners = p.correct_many(a.frame.to_base(np.array([[20.0, 15, 0], [wx - 20, 15, 0], [wx - 20, wy - 15, 0],
                                                       [20, wy - 15, 0]])))
    for n, c in enumerate(corners, start=1):
        x, y, z = (float(v) for v in c)
        lua.execute(f"P{n} = {{coordinate = {{{x!r}, {y!r}, {z!r}, 0.0, 0, 0}}, tool = 2, user = 0}}")
    lua.execute("moves = {}; function MovL(p, opts) moves[#moves + 1] = p end; function Sync() end")
    lua.execute(files["src0.lua"].decode())
    moves = lua.eval("moves")
    slots = p.pallet(corners, 3, 4).reshape(-1, 3)
    assert len(moves) == 3 * len(slots)
    down = [moves[3 * k + 2] for k in range(len(slots))]
    assert all(m.user == 0 and m.tool == 2 for m in down)
    got = np.array([[m.coordinate[i] for i in (1, 2, 3)] for m in down])
    assert np.max(np.abs(got - slots)) <= 1e-6
    assert moves[1].coordinate[3] == pytest.approx(slots[0, 2] + 20.0)              # from above
    lua.execute("P1 = nil")
    with pytest.raises(lupa.lua54.LuaError, match="teach the pallet's corners"):
        lua.execute(files["src0.lua"].decode())


def test_the_project_folder_is_what_dobotstudio_pro_reads(every_kind, tmp_path, capsys, full_profile):
    folder = write_project(every_kind["hybrid"], tmp_path / "prj")
    assert json.loads((folder / "prj.json").read_text()) == {"cpus": ["src0.lua"], "global": "global.lua",
                                                             "teach_point": "point.json"}
    crc = json.loads((folder / "fileCRCCode.json").read_text())
    assert crc["fileName"] == list(FILES)
    assert crc["crcCode"] == [zlib.crc32((folder / name).read_bytes()) for name in FILES]
    assert json.loads((folder / "point.json").read_text()) == []
    with pytest.raises(MgtuiError, match="not empty"):
        write_project(every_kind["hybrid"], folder)
    _, profile_path, _, _ = full_profile
    assert main(["export-lua", str(profile_path), "-o", str(tmp_path / "cli"), "--tool", "40,-10,-30"]) == 0
    assert "for the tool at 40, -10, -30 mm" in capsys.readouterr().out
    assert "set for the tool at 40, -10, -30 mm" in (tmp_path / "cli" / "global.lua").read_text()
    assert main(["export-lua", str(profile_path), "-o", str(tmp_path / "cli")]) == 1
    assert "--replace" in capsys.readouterr().err
    assert load_profile(profile_path).name in (tmp_path / "cli" / "src0.lua").read_text()


def test_a_profile_name_with_quotes_newlines_or_umlauts_reads_back(every_kind):
    from mgtui.runtime import Profile

    p = every_kind["bilinear"]
    name = 'zelle "a"\nlinie-ä\\2'
    odd = Profile({**p.meta, "profile": {**p.meta["profile"], "name": name}}, p.model)
    src = global_lua(odd)
    assert src.isascii() and lua_with(src, "5.3").eval("mgtui.info.name") == name
