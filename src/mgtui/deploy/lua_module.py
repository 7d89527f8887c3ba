"""A profile as a Lua module for DobotStudio Pro's `global.lua` (Lua 5.3 and 5.4).

The module defines one global table `mgtui`:

    mgtui.correct(x, y, z) -> x, y, z         desired TCP (base frame, mm) → command to send (user 0)
    mgtui.frame(origin, x_point) -> f         a frame taught by two points; f:correct(x, y, z)
    mgtui.pallet(corners, rows, cols) -> t    t[i][j] = {x, y, z}, corners as PalletCreate's {P1, P2, P3, P4}

with the same arithmetic as `mgtui.runtime` (the same model, the same counter-correction and
the same stopping rule for the inverse), so both agree to rounding. Points off the mapped area
raise `error()` as the runtime raises OutsideMappedArea (and CorrectionTooLarge). Only the 5.3/5.4 common subset is
used: no io, os, require, math.pow or bit32; the data are table constructors (Lua allows at
most 200 locals per function), every number printed so it reads back exactly (%.17g).
"""

from __future__ import annotations

import math

import numpy as np

from mgtui.core.grid_map import GridMap
from mgtui.core.hybrid import REACH_SCALE_MM, Hybrid
from mgtui.core.kinematics import NOMINAL, Geometry, Tool, tool_shift_mm
from mgtui.core.learned import NNCartesian, NNJoint
from mgtui.core.mlp import MLP
from mgtui.runtime import Profile


def lua_number(v: float) -> str:
    v = float(v)
    if not math.isfinite(v):
        raise ValueError(f"{v} cannot be written as a Lua number")
    return f"{v:.17g}"


def lua_value(v) -> str:
    """Nested lists, numbers and strings (escaped to ASCII) as Lua constructors."""
    if isinstance(v, np.ndarray):
        v = v.tolist()
    if isinstance(v, (list, tuple)):
        return "{" + ", ".join(lua_value(x) for x in v) + "}"
    if isinstance(v, str):
        return '"' + "".join(c if " " <= c <= "~" and c not in '"\\' else "".join(f"\\{b:03d}" for b in c.encode())
                             for c in v) + '"'
    if isinstance(v, bool):
        return "true" if v else "false"
    return lua_number(v)


def lua_table(fields: dict, indent: str = "  ") -> str:
    body = ",\n".join(f"{indent}{k} = {lua_value(v) if not isinstance(v, dict) else lua_table(v, indent + '  ')}"
                      for k, v in fields.items())
    return "{\n" + body + "\n" + indent[:-2] + "}"


def global_lua(profile: Profile) -> str:
    """The whole `global.lua` text for `profile` (with the tool it is set for: `with_tool`)."""
    m, t = profile.model, profile.tool
    gathered = profile.meta["gathered"]["tool_mm"]
    area = m.area
    a = area.frame.T_frame_base
    shift = tool_shift_mm(Tool(*gathered), t, profile.r_deg)
    info = {"name": profile.name, "method": profile.method, "checksum": profile.meta["profile"]["checksum"],
            "tool_mm": [t.x_mm, t.y_mm, t.z_mm], "gathered_tool_mm": list(gathered), "r_deg": profile.r_deg,
            "max_correction_mm": profile.max_correction_mm}
    area_fields = {"a": a[0, 0], "b": a[0, 1], "tx": a[0, 3], "c": a[1, 0], "d": a[1, 1], "ty": a[1, 3],
                   "tz": a[2, 3], "wx": area.extent_mm[0], "wy": area.extent_mm[1], "lo": area.z_range_mm[0],
                   "hi": area.z_range_mm[1], "shift": list(shift)}
    model_fields, correct_body = _model(m)
    header = "\n".join([
        "-- mgtui correction for DobotStudio Pro (Lua 5.3 / 5.4), written by mgtui export-lua.",
        f"-- profile {ascii(profile.name)}, method {profile.method}, checksum {info['checksum']}",
        f"-- gathered with the tool at {_xyz(gathered)} mm from the flange; set for the tool at "
        f"{_xyz((t.x_mm, t.y_mm, t.z_mm))} mm, "
        f"r = {profile.r_deg:g} deg",
        "-- mgtui.correct(x, y, z) -> x, y, z       desired TCP (base frame, mm, user 0) -> command to send",
        "-- mgtui.frame(origin, x_point) -> f       a frame taught by two points; f:correct(x, y, z) -> x, y, z",
        "-- mgtui.pallet(corners, rows, cols) -> t  t[i][j] = {x, y, z}; corners = PalletCreate's {P1, P2, P3, P4}",
        "-- A point outside the mapped area, or a correction over info.max_correction_mm, raises error().",
    ])
    return "\n".join([
        header, "",
        "mgtui = {}",
        "mgtui.info = " + lua_table(info),
        "mgtui.area = " + lua_table(area_fields),
        "mgtui.model = " + lua_table(model_fields),
        _COMMON,
        "-- the command for a desired point, unchecked (mgtui.correct checks the mapped area first)",
        "local function command(x, y, z)",
        "  local A, M = mgtui.area, mgtui.model",
        correct_body,
        "end",
        _FRAMES,
    ]) + "\n"


def _xyz(v) -> str:
    return ", ".join(f"{float(c):g}" for c in v)


def _grid(g: GridMap) -> dict:
    T = g.frame.T_frame_base
    planes, rows, cols, _ = g.values_mm.shape
    return {"a": T[0, 0], "b": T[0, 1], "tx": T[0, 3], "c": T[1, 0], "d": T[1, 1], "ty": T[1, 3], "tz": T[2, 3],
            "px": g.pitch_mm[0], "py": g.pitch_mm[1], "rows": rows, "cols": cols, "zs": list(g.plane_z_mm),
            "nodes": g.values_mm.tolist()}


def _net(n: MLP) -> dict:
    return {"W": [w.tolist() for w in n.weights], "b": [b.tolist() for b in n.biases], "xm": n.x_mean.tolist(),
            "xs": n.x_std.tolist(), "ym": n.y_mean.tolist(), "ys": n.y_std.tolist()}


def _geometry(g: Geometry) -> dict:
    return {"l1x": g.l1x_mm, "l1z": g.l1z_mm, "l2": g.l2_mm, "l3": g.l3_mm}


def _model(m) -> tuple[dict, str]:
    """The model's data and the body of `command` (x, y, z desired → the command)."""
    kin = {"nominal": _geometry(NOMINAL)}
    if isinstance(m, GridMap):
        return {"grid": _grid(m)}, "  local dx, dy, dz = grid(M.grid, x + A.shift[1], y + A.shift[2], z + A.shift[3])\n" \
                                   "  return x + dx, y + dy, z + dz"
    if isinstance(m, NNCartesian):
        inputs = "gx, gy, gz" if m.use_z else "gx, gy"
        return {"net": _net(m.net)}, (
            "  local gx, gy, gz = to_area(x + A.shift[1], y + A.shift[2], z + A.shift[3])\n"
            f"  local e = mlp(M.net, {{{inputs}}})\n"
            "  return x + e[1], y + e[2], z + e[3]")
    if isinstance(m, NNJoint):
        return {"net": _net(m.net), **kin}, (
            "  local I = mgtui.info\n"
            "  local q1, q2, q3, q4 = ik(x, y, z, I.r_deg, M.nominal, I.tool_mm)\n"
            "  local dq = mlp(M.net, {q1, q2, q3})\n"
            "  local cx, cy, cz = fk(q1 + dq[1], q2 + dq[2], q3 + dq[3], q4 - dq[1], M.nominal, I.tool_mm)\n"
            "  return cx, cy, cz")
    if isinstance(m, Hybrid):
        p = m.params
        return {"kinematics": {"j2": p.j2_offset_deg, "j3": p.j3_offset_deg, "geometry": _geometry(p.geometry),
                               "sag": p.sag_mm, "reach": REACH_SCALE_MM, "rot": p.map_rotation_deg,
                               "t": list(p.map_translation_mm)},
                "residual": _grid(m.residual), **kin}, (
            "  local cx, cy, cz = hybrid_command(M.kinematics, M.nominal, x, y, z)\n"
            "  local rx, ry, rz = grid(M.residual, x, y, z + A.shift[3])\n"
            "  return cx + rx, cy + ry, cz + rz")
    raise TypeError(f"no Lua for a {type(m).__name__} model")


_COMMON = r'''
local EDGE_MM = 1e-6
local D2R, R2D = math.pi / 180, 180 / math.pi

local function to_area(x, y, z)
  local A = mgtui.area
  return A.a * x + A.b * y + A.tx, A.c * x + A.d * y + A.ty, z + A.tz
end

local function check(x, y, z)
  local A = mgtui.area
  local gx, gy, gz = to_area(x, y, z)
  local over = math.max(-gx, gx - A.wx, -gy, gy - A.wy, 0)
  local where
  if over > EDGE_MM then
    where = string.format("%.2f mm beyond the edge of", over)
  elseif gz < A.lo - EDGE_MM or gz > A.hi + EDGE_MM then
    where = string.format("%.2f mm above or below the heights of", math.max(A.lo - gz, gz - A.hi))
  else
    return
  end
  error(string.format("mgtui: point (%.3f, %.3f, %.3f) mm is %s the mapped area (%g x %g mm, %+g..%+g mm in " ..
                      "height): keep points on the gathered board area", x, y, z, where, A.wx, A.wy, A.lo, A.hi), 0)
end

local function clamp(v, lo, hi)
  if v < lo then return lo elseif v > hi then return hi end
  return v
end

local function bilerp(P, i, j, fu, fv)
  local n00, n01, n10, n11 = P[j + 1][i + 1], P[j + 1][i + 2], P[j + 2][i + 1], P[j + 2][i + 2]
  local w00, w01, w10, w11 = (1 - fu) * (1 - fv), fu * (1 - fv), (1 - fu) * fv, fu * fv
  return w00 * n00[1] + w01 * n01[1] + w10 * n10[1] + w11 * n11[1],
         w00 * n00[2] + w01 * n01[2] + w10 * n10[2] + w11 * n11[2],
         w00 * n00[3] + w01 * n01[3] + w10 * n10[3] + w11 * n11[3]
end

-- the grid map: corrections at planes x rows x cols nodes, bilinear in a plane, linear between planes
local function grid(G, x, y, z)
  local gx, gy, gz = G.a * x + G.b * y + G.tx, G.c * x + G.d * y + G.ty, z + G.tz
  local u, v = gx / G.px, gy / G.py
  local i, j = clamp(math.floor(u), 0, G.cols - 2), clamp(math.floor(v), 0, G.rows - 2)
  local fu, fv = u - i, v - j
  local zs = G.zs
  if #zs == 1 then return bilerp(G.nodes[1], i, j, fu, fv) end
  local below = 0
  for n = 1, #zs do if zs[n] < gz then below = n end end
  local k = clamp(below, 1, #zs - 1)
  local fz = (gz - zs[k]) / (zs[k + 1] - zs[k])
  local ax, ay, az = bilerp(G.nodes[k], i, j, fu, fv)
  local bx, by, bz = bilerp(G.nodes[k + 1], i, j, fu, fv)
  return (1 - fz) * ax + fz * bx, (1 - fz) * ay + fz * by, (1 - fz) * az + fz * bz
end

local function tanh(v)
  if v > 20 then return 1 elseif v < -20 then return -1 end
  local e = math.exp(2 * v)
  return (e - 1) / (e + 1)
end

-- a small network: tanh hidden layers, linear output, inputs and outputs standardised
local function mlp(N, input)
  local h = {}
  for n = 1, #input do h[n] = (input[n] - N.xm[n]) / N.xs[n] end
  local last = #N.W
  for l = 1, last do
    local W, b, out = N.W[l], N.b[l], {}
    for o = 1, #b do
      local s, row = 0, W[o]
      for n = 1, #h do s = s + row[n] * h[n] end
      s = s + b[o]
      if l < last then out[o] = tanh(s) else out[o] = s end
    end
    h = out
  end
  local y = {}
  for o = 1, #h do y[o] = h[o] * N.ys[o] + N.ym[o] end
  return y
end

-- MG400 kinematics: J3 absolute from the horizontal, flange parallel to the base, r = J1 + J4
local function fk(q1, q2, q3, q4, G, T)
  local j1, j2, j3, j4 = q1 * D2R, q2 * D2R, q3 * D2R, q4 * D2R
  local reach = G.l2 * math.sin(j2) + G.l3 * math.cos(j3) + G.l1x
  local r = j1 + j4
  return math.cos(j1) * reach + math.cos(r) * T[1] - math.sin(r) * T[2],
         math.sin(j1) * reach + math.sin(r) * T[1] + math.cos(r) * T[2],
         -G.l1z + G.l2 * math.cos(j2) - G.l3 * math.sin(j3) + T[3], r * R2D
end

local function ik(x, y, z, r_deg, G, T)
  local r = r_deg * D2R
  local xf = x - (math.cos(r) * T[1] - math.sin(r) * T[2])
  local yf = y - (math.sin(r) * T[1] + math.cos(r) * T[2])
  local zf = z - T[3]
  local j1 = math.atan(yf, xf)
  local rr = math.sqrt(xf * xf + yf * yf) - G.l1x
  local zz = zf + G.l1z
  local d = math.sqrt(rr * rr + zz * zz)
  local cos_a = (G.l2 * G.l2 + d * d - G.l3 * G.l3) / (2 * G.l2 * math.max(d, 1e-9))
  if not (cos_a >= -1 and cos_a <= 1) then
    error(string.format("mgtui: pose (%.2f, %.2f, %.2f) mm is out of the arm's reach", x, y, z), 0)
  end
  local phi2 = math.atan(zz, rr) + math.acos(cos_a)
  local phi3 = math.atan(zz - G.l2 * math.sin(phi2), rr - G.l2 * math.cos(phi2))
  local q4 = (r - j1) * R2D
  return j1 * R2D, (math.pi / 2 - phi2) * R2D, -phi3 * R2D, (q4 + 180) % 360 - 180
end

-- the identified arm: the command that lands on a desired map position (sag depends on the pose)
local function hybrid_command(K, nominal, x, y, z)
  local I = mgtui.info
  local c, s = math.cos(K.rot * D2R), math.sin(K.rot * D2R)
  local dx, dy, dz = x - K.t[1], y - K.t[2], z - K.t[3]
  local ax, ay, az = c * dx + s * dy, -s * dx + c * dy, dz
  local sag = 0
  local q1, q2, q3, q4
  for _ = 1, 3 do
    q1, q2, q3, q4 = ik(ax, ay, az - sag, I.r_deg, K.geometry, I.tool_mm)
    local fx, fy = fk(q1, q2, q3, q4, K.geometry, {0, 0, 0})
    local reach = math.sqrt(fx * fx + fy * fy)
    sag = -K.sag * (reach / K.reach) ^ 2
  end
  local cx, cy, cz = fk(q1, q2 - K.j2, q3 - K.j3, q4, nominal, I.tool_mm)
  return cx, cy, cz
end
'''

_FRAMES = r'''
local function finite(v)
  return type(v) == "number" and v == v and v ~= math.huge and v ~= -math.huge
end

function mgtui.correct(x, y, z)
  if not (finite(x) and finite(y) and finite(z)) then
    error(string.format("mgtui: point (%s, %s, %s) is not three finite numbers", tostring(x), tostring(y),
                        tostring(z)), 0)
  end
  local A = mgtui.area
  check(x + A.shift[1], y + A.shift[2], z + A.shift[3])
  local cx, cy, cz = command(x, y, z)
  local size = math.sqrt((cx - x) ^ 2 + (cy - y) ^ 2 + (cz - z) ^ 2)
  if not (size <= mgtui.info.max_correction_mm) then
    error(string.format("mgtui: the correction at (%.2f, %.2f, %.2f) mm would be %.2f mm, over this profile's " ..
                        "bound of %g mm", x, y, z, size, mgtui.info.max_correction_mm), 0)
  end
  return cx, cy, cz
end

local function xyz(p, what)
  local c = p.coordinate or p
  local x, y, z = tonumber(c[1] or c.x), tonumber(c[2] or c.y), tonumber(c[3] or c.z)
  if x == nil or y == nil or z == nil then
    error("mgtui: " .. what .. " is not a point {x, y, z} (or a taught point with .coordinate)", 0)
  end
  return {x, y, z}
end

-- where taught commands really land in the map's terms: p <- p + (target - correct(p)), all
-- points together until the worst is under 1e-5 mm (as mgtui.runtime's fixed-point inverse);
-- the steps may pass off the map, where the commands land must be on it
local function landing(targets)
  local p, r = {}, {}
  local function residuals()
    local worst = 0
    for n, t in ipairs(targets) do
      local cx, cy, cz = command(p[n][1], p[n][2], p[n][3])
      r[n] = {t[1] - cx, t[2] - cy, t[3] - cz}
      worst = math.max(worst, math.sqrt(r[n][1] ^ 2 + r[n][2] ^ 2 + r[n][3] ^ 2))
    end
    return worst
  end
  for n, t in ipairs(targets) do p[n] = {t[1], t[2], t[3]} end
  local worst, steps = residuals(), 0
  while worst > 1e-5 and steps < 50 do
    for n = 1, #p do p[n] = {p[n][1] + r[n][1], p[n][2] + r[n][2], p[n][3] + r[n][3]} end
    worst, steps = residuals(), steps + 1
  end
  local A = mgtui.area
  for n = 1, #p do check(p[n][1] + A.shift[1], p[n][2] + A.shift[2], p[n][3] + A.shift[3]) end
  return p
end

-- a board or pallet frame taught by two commands: both inverted to where they really are, the
-- frame rebuilt from those (the origin stays where it was taught, the axes turn back)
function mgtui.frame(origin, x_point)
  local real = landing({xyz(origin, "origin"), xyz(x_point, "x_point")})
  local o, xp = real[1], real[2]
  if math.sqrt((xp[1] - o[1]) ^ 2 + (xp[2] - o[2]) ^ 2) < 10 then
    error("mgtui: the frame's two points are under 10 mm apart: teach the x point further along", 0)
  end
  local angle = math.atan(xp[2] - o[2], xp[1] - o[1]) * R2D
  local f = {origin = o, angle_deg = angle, c = math.cos(angle * D2R), s = math.sin(angle * D2R)}
  function f:correct(x, y, z)
    return mgtui.correct(self.c * x - self.s * y + self.origin[1], self.s * x + self.c * y + self.origin[2],
                         z + self.origin[3])
  end
  return f
end

-- a pallet taught by its corner slots (0,0), (0,cols-1), (rows-1,cols-1), (rows-1,0): the corners
-- inverted to where they really are, the slots blended there and each corrected; corners as taught
function mgtui.pallet(corners, rows, cols)
  if type(corners) ~= "table" or #corners ~= 4 then error("mgtui: pallet needs the four corners {P1, P2, P3, P4}", 0) end
  if math.type(rows) ~= "integer" or math.type(cols) ~= "integer" or rows < 1 or cols < 1 then
    error("mgtui: pallet rows and cols must be whole numbers of 1 or more", 0)
  end
  local taught = {}
  for n = 1, 4 do taught[n] = xyz(corners[n], "corner " .. n) end
  local real = landing(taught)
  local p1, p2, p3, p4 = real[1], real[2], real[3], real[4]
  local t = {}
  for i = 1, rows do
    local v = 0
    if rows > 1 then v = (i - 1) / (rows - 1) end
    t[i] = {}
    for j = 1, cols do
      local u = 0
      if cols > 1 then u = (j - 1) / (cols - 1) end
      local s = {}
      for k = 1, 3 do
        local left = p1[k] + v * (p4[k] - p1[k])
        local right = p2[k] + v * (p3[k] - p2[k])
        s[k] = left + u * (right - left)
      end
      t[i][j] = {mgtui.correct(s[1], s[2], s[3])}
    end
  end
  t[1][1] = taught[1]
  t[1][cols] = taught[2]
  t[rows][cols] = taught[3]
  t[rows][1] = taught[4]
  return t
end
'''
