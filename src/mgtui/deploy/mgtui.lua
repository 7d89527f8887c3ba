-- The body of the mgtui module (deploy/lua_module.py wraps it in a function with M.info, M.area
-- and M.model set, so it adds only the global `mgtui`). Lua 5.1, 5.2, 5.3, 5.4, 5.5 and LuaJIT:
-- no integer division, bit operators, goto, math.type, math.pow, io, os or require.

local floor, sqrt, sin, cos, asin, acos, exp = math.floor, math.sqrt, math.sin, math.cos, math.asin, math.acos, math.exp
local atan2 = math.atan2 or math.atan        -- 5.1, 5.2 and LuaJIT have atan2; 5.3 on take two arguments in atan
local max, abs, huge, pi = math.max, math.abs, math.huge, math.pi
local fmt = string.format
local D2R, R2D = pi / 180, 180 / pi

for _, f in ipairs({floor, sqrt, sin, cos, asin, acos, exp, atan2, max, abs, fmt, pairs, tostring, type, error}) do
  if type(f) ~= "function" then
    error("mgtui: this controller's Lua (" .. tostring(_VERSION) .. ") lacks a function of math or string " ..
          "that mgtui needs: report the version to whoever exported this profile", 0)
  end
end
if abs(atan2(1, -1) - 2.356194490192345) > 1e-12 then
  error("mgtui: this controller's Lua (" .. tostring(_VERSION) .. ") has no two-argument arctangent " ..
        "(math.atan2 or math.atan(y, x)), which mgtui needs: the correction cannot run here", 0)
end

local I, A, MODEL = M.info, M.area, M.model
local EDGE_MM = 1e-6

local function finite(v)
  return type(v) == "number" and v == v and v ~= huge and v ~= -huge
end

local function whole(v)
  return finite(v) and v == floor(v) and v >= 1
end

local LIMIT_MM, LIMIT_DEG = 2000, 360          -- no MG400 point is this far; no r is turned this far

local function copy(v, seen)
  if type(v) ~= "table" then return v end
  seen = seen or {}
  if seen[v] then return seen[v] end
  local out = {}
  seen[v] = out
  for k, x in pairs(v) do out[k] = copy(x, seen) end
  return out
end

local function norm3(a, b)
  return sqrt((a[1] - b[1]) ^ 2 + (a[2] - b[2]) ^ 2 + (a[3] - b[3]) ^ 2)
end

-- where the gathering tool's TCP was, when the map was gathered, for the flange of a TCP at (x, y, z)
-- turned to r: the flange is at p - R(r) t, and was filed under p - R(r) t + R(r_gathered) t_gathered
local function shift(r)
  local c, s, t = cos(r * D2R), sin(r * D2R), I.tool_mm
  local g = A.gathered_offset
  return g[1] - (c * t[1] - s * t[2]), g[2] - (s * t[1] + c * t[2]), g[3] - t[3]
end

local function to_area(x, y, z)
  return A.a * x + A.b * y + A.tx, A.c * x + A.d * y + A.ty, z + A.tz
end

-- `what` names the point when it is not the one given (a teach point's real place, from its command)
local function check(x, y, z, r, what)
  local sx, sy, sz = shift(r)
  local gx, gy, gz = to_area(x + sx, y + sy, z + sz)
  local over = max(-gx, gx - A.wx, -gy, gy - A.wy, 0)
  local where
  if over > EDGE_MM then
    where = fmt("%.2f mm beyond the edge of the mapped area (%g x %g mm)", over, A.wx, A.wy)
  elseif gz < A.lo - EDGE_MM or gz > A.hi + EDGE_MM then
    local side = fmt("%.2f mm above", gz - A.hi)
    if gz < A.lo then side = fmt("%.2f mm below", A.lo - gz) end
    local z0 = -A.tz - sz
    where = fmt("%s the heights mapped for this tool (its TCP from z %.1f to %.1f mm in the base frame)", side,
                z0 + A.lo, z0 + A.hi)
  else
    return
  end
  error(fmt("mgtui: %s (%.3f, %.3f, %.3f) mm, r %.2f deg, is %s: keep points on the gathered board area",
            what or "point", x, y, z, r, where), 0)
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

-- a grid map: corrections at planes x rows x cols nodes, bilinear in a plane, linear between planes
local function grid(G, x, y, z)
  local gx, gy, gz = G.a * x + G.b * y + G.tx, G.c * x + G.d * y + G.ty, z + G.tz
  local u, v = gx / G.px, gy / G.py
  local i, j = clamp(floor(u), 0, G.cols - 2), clamp(floor(v), 0, G.rows - 2)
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
  local e = exp(2 * v)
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
  local reach = G.l2 * sin(j2) + G.l3 * cos(j3) + G.l1x
  local r = j1 + j4
  return cos(j1) * reach + cos(r) * T[1] - sin(r) * T[2],
         sin(j1) * reach + sin(r) * T[1] + cos(r) * T[2],
         -G.l1z + G.l2 * cos(j2) - G.l3 * sin(j3) + T[3]
end

local function ik(x, y, z, r_deg, G, T)
  local r = r_deg * D2R
  local xf = x - (cos(r) * T[1] - sin(r) * T[2])
  local yf = y - (sin(r) * T[1] + cos(r) * T[2])
  local zf = z - T[3]
  local j1 = atan2(yf, xf)
  local rr = sqrt(xf * xf + yf * yf) - G.l1x
  local zz = zf + G.l1z
  local d = sqrt(rr * rr + zz * zz)
  local cos_a = (G.l2 * G.l2 + d * d - G.l3 * G.l3) / (2 * G.l2 * max(d, 1e-9))
  if not (cos_a >= -1 and cos_a <= 1) then
    error(fmt("mgtui: pose (%.2f, %.2f, %.2f) mm is out of the arm's reach: choose a point between about 150 " ..
              "and 440 mm from the J1 axis", x, y, z), 0)
  end
  local phi2 = atan2(zz, rr) + acos(cos_a)
  local phi3 = atan2(zz - G.l2 * sin(phi2), rr - G.l2 * cos(phi2))
  local q4 = (r - j1) * R2D
  return j1 * R2D, (pi / 2 - phi2) * R2D, -phi3 * R2D, (q4 + 180) % 360 - 180
end

-- the identified arm: the command that lands on a desired map position (sag depends on the pose)
local function arm_command(K, nominal, x, y, z, r)
  local T = I.tool_mm
  local c, s = cos(K.rot * D2R), sin(K.rot * D2R)
  local dx, dy, dz = x - K.t[1], y - K.t[2], z - K.t[3]
  local ax, ay, az = c * dx + s * dy, -s * dx + c * dy, dz
  local sag = 0
  local q1, q2, q3, q4
  for _ = 1, 3 do
    q1, q2, q3, q4 = ik(ax, ay, az - sag, r, K.geometry, T)
    local fx, fy = fk(q1, q2, q3, q4, K.geometry, {0, 0, 0})
    local reach = sqrt(fx * fx + fy * fy)
    sag = -K.sag * (reach / K.reach) ^ 2
  end
  return fk(q1, q2 - K.j2, q3 - K.j3, q4, nominal, T)
end

-- the command for a desired TCP position at orientation r, unchecked (correct checks the map first)
local command
if MODEL.kind == "grid" then
  command = function(x, y, z, r)
    local sx, sy, sz = shift(r)
    local dx, dy, dz = grid(MODEL.grid, x + sx, y + sy, z + sz)
    return x + dx, y + dy, z + dz
  end
elseif MODEL.kind == "nn-cartesian" then
  command = function(x, y, z, r)
    local sx, sy, sz = shift(r)
    local gx, gy, gz = to_area(x + sx, y + sy, z + sz)
    local input = {gx, gy}
    if MODEL.use_z then input[3] = gz end
    local e = mlp(MODEL.net, input)
    return x + e[1], y + e[2], z + e[3]
  end
elseif MODEL.kind == "nn-joint" then
  command = function(x, y, z, r)
    local q1, q2, q3, q4 = ik(x, y, z, r, MODEL.nominal, I.tool_mm)
    local dq = mlp(MODEL.net, {q1, q2, q3})
    return fk(q1 + dq[1], q2 + dq[2], q3 + dq[3], q4 - dq[1], MODEL.nominal, I.tool_mm)
  end
elseif MODEL.kind == "kinematic" then
  command = function(x, y, z, r)
    return arm_command(MODEL.kinematics, MODEL.nominal, x, y, z, r)
  end
elseif MODEL.kind == "hybrid" then
  command = function(x, y, z, r)
    local _, _, sz = shift(r)
    local cx, cy, cz = arm_command(MODEL.kinematics, MODEL.nominal, x, y, z, r)
    local rx, ry, rz = grid(MODEL.residual, x, y, z + sz)
    return cx + rx, cy + ry, cz + rz
  end
else
  error("mgtui: this global.lua holds a model of kind " .. tostring(MODEL.kind) .. " it cannot evaluate: " ..
        "export it again with this mgtui", 0)
end

local function corrected(x, y, z, r)
  check(x, y, z, r)
  local cx, cy, cz = command(x, y, z, r)
  local size = sqrt((cx - x) ^ 2 + (cy - y) ^ 2 + (cz - z) ^ 2)
  if not (size <= I.max_correction_mm) then
    error(fmt("mgtui: the correction at (%.2f, %.2f, %.2f) mm would be %.2f mm, over this profile's " ..
              "bound of %g mm: the point is far off the mapped area, or the profile is not this robot's; keep to " ..
              "the gathered area, or gather and fit again", x, y, z, size, I.max_correction_mm), 0)
  end
  return cx, cy, cz
end

-- x, y, z, r checked: finite numbers, the point within LIMIT_MM and r within LIMIT_DEG
local function point_values(x, y, z, r, what)
  if not (finite(x) and finite(y) and finite(z) and finite(r)) then
    error(fmt("mgtui: %s (%s, %s, %s), r %s, is not finite numbers: give x, y, z in mm (and r in degrees)",
              what, tostring(x), tostring(y), tostring(z), tostring(r)), 0)
  end
  if abs(x) > LIMIT_MM or abs(y) > LIMIT_MM or abs(z) > LIMIT_MM or abs(r) > LIMIT_DEG then
    error(fmt("mgtui: %s (%.6g, %.6g, %.6g), r %.6g, is beyond %g mm or %g deg: not a point of this arm", what, x, y,
              z, r, LIMIT_MM, LIMIT_DEG), 0)
  end
  return x, y, z, r
end

function M.correct(x, y, z, r)
  if r == nil then r = I.r_deg end
  return corrected(point_values(x, y, z, r, "point"))
end

-- --- point tables, as the pendant teaches them: {armOrientation, coordinate = {x, y, z, r, 0, 0}, joint, tool, user}

local function name_of(P, what)
  if type(_G) ~= "table" then return what end
  for key, v in pairs(_G) do
    if v == P and type(key) == "string" then return key .. " (" .. what .. ")" end
  end
  return what
end

local TOOL_NAME
if I.tool_index == 0 then
  TOOL_NAME = "tool 0 (the flange)"
else
  TOOL_NAME = fmt("tool %g (%g, %g, %g mm from the flange)", I.tool_index, I.tool_mm[1], I.tool_mm[2], I.tool_mm[3])
end

-- x, y, z, r of a taught point table, after checking it is for the base frame and this tool
local function taught(P, what)
  if type(P) ~= "table" then
    error("mgtui: " .. what .. " is " .. tostring(P) .. ", not a point: teach it first " ..
          "(a taught point is {coordinate = {x, y, z, r, 0, 0}, tool = N, user = 0})", 0)
  end
  local c = P.coordinate
  if type(c) ~= "table" or not (finite(c[1]) and finite(c[2]) and finite(c[3]) and finite(c[4])) then
    error("mgtui: " .. name_of(P, what) .. " has no coordinate {x, y, z, r} of numbers: give a point as the " ..
          "pendant teaches it", 0)
  end
  if (c[5] ~= nil and c[5] ~= 0) or (c[6] ~= nil and c[6] ~= 0) then
    error(fmt("mgtui: %s is tilted or odd (coordinate[5], [6] are %s, %s): an MG400 point has the numbers 0, 0 there",
              name_of(P, what), tostring(c[5]), tostring(c[6])), 0)
  end
  for _, field in ipairs({"user", "tool"}) do
    local v = P[field]
    if type(v) ~= "number" then
      local has = "no " .. field .. " field"
      if v ~= nil then has = fmt("%s = %s, a %s, not a number", field, tostring(v), type(v)) end
      error("mgtui: " .. name_of(P, what) .. " has " .. has .. ": a point for the correction says its frame and " ..
            "tool as numbers, {coordinate = {x, y, z, r}, tool = N, user = 0}", 0)
    end
  end
  point_values(c[1], c[2], c[3], c[4], name_of(P, what))
  if P.user ~= 0 then
    error("mgtui: " .. name_of(P, what) .. " is in user frame " .. tostring(P.user) .. "; the correction is for " ..
          "base-frame points (user 0): re-teach it with User 0 selected on the pendant", 0)
  end
  if P.tool ~= I.tool_index then
    error("mgtui: " .. name_of(P, what) .. " is for tool " .. tostring(P.tool) .. ", but this global.lua is set " ..
          "for " .. TOOL_NAME .. ": re-teach it with tool " .. fmt("%g", I.tool_index) .. ", or export again " ..
          "with mgtui export-lua PROFILE --tool-index N --tool X,Y,Z for the tool it uses", 0)
  end
  return c[1], c[2], c[3], c[4]
end

-- a copy of a point table, its fields read as the program sees them (through a metatable too)
local function point_copy(P)
  local out = copy(P)
  local c = {}
  for k = 1, 6 do c[k] = P.coordinate[k] end
  out.coordinate, out.joint, out.armOrientation = c, copy(P.joint), copy(P.armOrientation)
  out.tool, out.user = P.tool, P.user
  return out
end

function M.point(P)
  local x, y, z, r = taught(P, "the point")
  local out = point_copy(P)
  out.coordinate[1], out.coordinate[2], out.coordinate[3] = corrected(x, y, z, r)
  return out
end

-- where taught commands really land in the map's terms: p <- p + (target - command(p)), all
-- points together until the worst is under 1e-5 mm (as mgtui.runtime's fixed-point inverse);
-- the steps may pass off the map, where the commands land must be on it
local function landing(targets, names)
  local p, res = {}, {}
  local function residuals()
    local worst = 0
    for n, t in ipairs(targets) do
      local cx, cy, cz = command(p[n][1], p[n][2], p[n][3], t[4])
      res[n] = {t[1] - cx, t[2] - cy, t[3] - cz}
      worst = max(worst, sqrt(res[n][1] ^ 2 + res[n][2] ^ 2 + res[n][3] ^ 2))
    end
    return worst
  end
  for n, t in ipairs(targets) do p[n] = {t[1], t[2], t[3], t[4]} end
  local worst, steps = residuals(), 0
  while worst > 1e-5 and steps < 50 do
    for n = 1, #p do p[n] = {p[n][1] + res[n][1], p[n][2] + res[n][2], p[n][3] + res[n][3], p[n][4]} end
    worst, steps = residuals(), steps + 1
  end
  for n, t in ipairs(targets) do
    check(p[n][1], p[n][2], p[n][3], p[n][4], fmt("%s, taught at (%.3f, %.3f, %.3f), really at", names[n], t[1], t[2],
                                                t[3]))
  end
  return p
end

local function frame_point(p, what)
  if type(p) == "table" and p.coordinate ~= nil then
    local x, y, z, r = taught(p, what)
    return {x, y, z, r}
  end
  if type(p) ~= "table" or not (finite(p[1]) and finite(p[2]) and finite(p[3])) then
    error("mgtui: " .. what .. " is not a point {x, y, z} (or a taught point with .coordinate)", 0)
  end
  return {point_values(p[1], p[2], p[3], I.r_deg, what)}
end

-- a board or pallet frame taught by two commands: both inverted to where they really are, the
-- frame rebuilt from those (the origin stays where it was taught, the axes turn back)
function M.frame(origin, x_point)
  local real = landing({frame_point(origin, "the frame's origin"), frame_point(x_point, "the frame's x point")},
                       {"the frame's origin", "the frame's x point"})
  local o, xp = real[1], real[2]
  if sqrt((xp[1] - o[1]) ^ 2 + (xp[2] - o[2]) ^ 2) < 10 then
    error("mgtui: the frame's two points are under 10 mm apart: teach the x point further along", 0)
  end
  local angle = atan2(xp[2] - o[2], xp[1] - o[1]) * R2D
  local f = {origin = o, angle_deg = angle, c = cos(angle * D2R), s = sin(angle * D2R)}
  function f.correct(self, x, y, z, r)
    if type(self) ~= "table" or self.origin == nil then
      error("mgtui: call a frame's correct with a colon, f:correct(x, y, z)", 0)
    end
    if r == nil then r = I.r_deg end
    x, y, z, r = point_values(x, y, z, r, "frame point")
    return M.correct(self.c * x - self.s * y + self.origin[1], self.s * x + self.c * y + self.origin[2],
                     z + self.origin[3], r)
  end
  return f
end

-- --- PalletCreate: Dobot's layout and numbering, every slot corrected -----------------------------

local MIN_SPAN_MM, SAME_SLOT_MM, MAX_SLOTS = 1.0, 1.0, 10000
local MIN_CORNER_SIN = sin(5 * D2R)
local SLERP_BLEND_COS = 0.9995

local function perr(text, todo)
  error("mgtui.PalletCreate: " .. text .. ": " .. todo, 0)
end

local function sub3(a, b) return {a[1] - b[1], a[2] - b[2], a[3] - b[3]} end
local function cross(a, b) return {a[2] * b[3] - a[3] * b[2], a[3] * b[1] - a[1] * b[3], a[1] * b[2] - a[2] * b[1]} end
local function dot(a, b) return a[1] * b[1] + a[2] * b[2] + a[3] * b[3] end
local function len(a) return sqrt(dot(a, a)) end

-- teach points a and b (their numbers) at the two ends of n slots
local function edge(p, a, b, n, count)
  local d = norm3(p[a], p[b])
  if n == 1 and d > SAME_SLOT_MM then
    local line = ""
    if count == "ny" then line = ", or use the line form {n} with P1, P2" end
    perr(fmt("with %s = 1, P%d and P%d are one slot, but they are %.2f mm apart", count, a, b, d),
         fmt("teach P%d on P%d's slot, or give %s > 1%s", b, a, count, line))
  end
  if n > 1 and d < MIN_SPAN_MM then
    perr(fmt("P%d and P%d are %.2f mm apart, but %s = %g puts %g slots between them", a, b, d, count, n, n),
         fmt("teach P%d on the last slot of that row (or give %s = 1)", b, count))
  end
end

local function quad_normal(p, f)
  return cross(sub3(p[f + 2], p[f]), sub3(p[f + 3], p[f + 1]))
end

-- the four corners from teach point f on: P1->P2 and P4->P3 along nx, P1->P4 and P2->P3 along ny
local function quad(p, nx, ny, f)
  edge(p, f, f + 1, nx, "nx"); edge(p, f + 3, f + 2, nx, "nx")
  edge(p, f, f + 3, ny, "ny"); edge(p, f + 1, f + 2, ny, "ny")
  if nx == 1 or ny == 1 then return end
  local names = fmt("P%d, P%d, P%d, P%d", f, f + 1, f + 2, f + 3)
  local normal = quad_normal(p, f)
  for k = 0, 3 do
    local here = p[f + k]
    local after, before = sub3(p[f + (k + 1) % 4], here), sub3(p[f + (k + 3) % 4], here)
    local turn = cross(after, before)
    local sine = len(turn) / (len(after) * len(before))
    if sine < MIN_CORNER_SIN then
      perr(fmt("the corners %s lie on a line (the angle at P%d is %.1f deg)", names, f + k, asin(math.min(sine, 1)) * R2D),
           "teach the four corners of the pallet, in PalletCreate's order around it")
    end
    if dot(turn, normal) <= 0 then
      perr(fmt("the corners %s cross over (at P%d): they are not in order around the pallet", names, f + k),
           fmt("teach them in order: P%d the first slot, P%d the end of its row, P%d opposite P%d, P%d the end " ..
               "of its column", f, f + 1, f + 2, f, f + 3))
    end
  end
end

local function check_layout(p, c)
  if #c == 1 then edge(p, 1, 2, c[1], "n") return end
  quad(p, c[1], c[2], 1)
  if #c == 3 then
    quad(p, c[1], c[2], 5)
    for k = 1, 4 do edge(p, k, k + 4, c[3], "nz") end
    if c[3] > 1 then
      local normal
      if c[1] > 1 and c[2] > 1 then normal = quad_normal(p, 1) else normal = sub3(p[5], p[1]) end
      local first = dot(sub3(p[5], p[1]), normal)
      for k = 2, 4 do
        if dot(sub3(p[k + 4], p[k]), normal) * first <= 0 or first == 0 then
          perr("the top layer's corners P5..P8 are not all on one side of the bottom layer's P1..P4",
               "teach P5..P8 above P1..P4, in the same order")
        end
      end
    end
  end
end

-- n positions from a to b in even steps, as Dobot's line does (a itself when n = 1)
local function line_xyz(a, b, n)
  local out = {}
  if n == 1 then out[1] = {a[1], a[2], a[3]} return out end
  local dx, dy, dz = (b[1] - a[1]) / (n - 1), (b[2] - a[2]) / (n - 1), (b[3] - a[3]) / (n - 1)
  for i = 1, n do out[i] = {a[1] + dx * (i - 1), a[2] + dy * (i - 1), a[3] + dz * (i - 1)} end
  return out
end

-- orientation: z-y-x Euler angles {rx, ry, rz} through quaternions {w, x, y, z}, slerp the shorter way round
local function quaternion(e)
  local c1, s1 = cos(e[1] / 2 * D2R), sin(e[1] / 2 * D2R)
  local c2, s2 = cos(e[2] / 2 * D2R), sin(e[2] / 2 * D2R)
  local c3, s3 = cos(e[3] / 2 * D2R), sin(e[3] / 2 * D2R)
  return {s1 * s2 * s3 + c1 * c2 * c3, -c1 * s2 * s3 + s1 * c2 * c3,
          s1 * c2 * s3 + c1 * s2 * c3, c1 * c2 * s3 - s1 * s2 * c3}
end

local function euler(q)
  local w, x, y, z = q[1], q[2], q[3], q[4]
  local ry = asin(clamp(2 * (y * w - x * z), -1, 1))
  local rx, rz
  if abs(ry) == pi / 2 then
    rx = 0
    rz = 2 * atan2(x, w)
    if ry < 0 then rz = -rz end
  else
    rx = atan2(2 * (x * w + z * y), w * w - x * x - y * y + z * z)
    rz = atan2(2 * (x * y + z * w), w * w + x * x - y * y - z * z)
  end
  return {rx * R2D, ry * R2D, rz * R2D}
end

local function line_turn(a, b, n)
  local p, q = quaternion(a), quaternion(b)
  local cs = p[1] * q[1] + p[2] * q[2] + p[3] * q[3] + p[4] * q[4]
  if cs < 0 then
    q = {-q[1], -q[2], -q[3], -q[4]}
    cs = -cs
  end
  local out = {}
  for i = 1, n do
    local t = 0
    if n > 1 then t = (i - 1) * (1 / (n - 1)) end
    local k0, k1
    if cs > SLERP_BLEND_COS then
      k0, k1 = 1 - t, t
    else
      local sn = sqrt(1 - cs * cs)
      local angle = atan2(sn, cs)
      k0, k1 = sin((1 - t) * angle) / sn, sin(t * angle) / sn
    end
    out[i] = euler({p[1] * k0 + q[1] * k1, p[2] * k0 + q[2] * k1, p[3] * k0 + q[3] * k1, p[4] * k0 + q[4] * k1})
  end
  return out
end

-- every slot in PalletCreate's order, built by `line` from the teach values t (lines, then across)
local function lay_out(t, c, line)
  if #c == 1 then return line(t[1], t[2], c[1]) end
  local function plane(q)
    local left, right, out = line(q[1], q[4], c[2]), line(q[2], q[3], c[2]), {}
    for i = 1, c[2] do
      local row = line(left[i], right[i], c[1])
      for j = 1, c[1] do out[#out + 1] = row[j] end
    end
    return out
  end
  if #c == 2 then return plane(t) end
  local up = {}
  for k = 1, 4 do up[k] = line(t[k], t[k + 4], c[3]) end
  local out = {}
  for layer = 1, c[3] do
    local slots = plane({up[1][layer], up[2][layer], up[3][layer], up[4][layer]})
    for m = 1, #slots do out[#out + 1] = slots[m] end
  end
  return out
end

-- the slot (1-based) each teach point names, in teach order
local function teach_slots(c)
  if #c == 1 then return {1, c[1]} end
  local nx, ny = c[1], c[2]
  local s = {1, nx, nx * ny, (ny - 1) * nx + 1}
  if #c == 3 then
    local top = (c[3] - 1) * nx * ny
    for k = 1, 4 do s[k + 4] = s[k] + top end
  end
  return s
end

-- Dobot's PalletCreate(teachPoints, counts, result), every slot corrected: the teach points are
-- inverted to where they really are, the slots laid out there as Dobot lays them out (r turned as
-- Dobot turns it) and each corrected at its r; the teach points come back as taught, the other
-- slots with P1's armOrientation and joint (as Dobot's), tool and user 0
local function entries(t)
  local n = 0
  for _ in pairs(t) do n = n + 1 end
  return n
end

function M.PalletCreate(teachPoints, counts, result)
  local forms = "give {n} (a line), {nx, ny} (a plane) or {nx, ny, nz} (layers)"
  if type(counts) ~= "table" then perr("counts is " .. tostring(counts), forms) end
  local n = entries(counts)
  if n < 1 or n > 3 then perr(fmt("counts has %d entries", n), forms) end
  local c, total = {}, 1
  for k = 1, n do
    if not whole(counts[k]) then
      perr(fmt("count %d is %s", k, tostring(counts[k])), "give whole numbers of slots, 1 or more")
    end
    c[k] = counts[k]
    total = total * c[k]
  end
  if total > MAX_SLOTS then
    perr(fmt("the counts make %g slots, over %d", total, MAX_SLOTS), "check the counts")
  end
  local needed = ({2, 4, 8})[#c]
  if type(teachPoints) ~= "table" then
    perr("teachPoints is " .. tostring(teachPoints), fmt("give the %d teach points in a table, {P1, ..., P%d}", needed, needed))
  end
  local given = 0
  for k in pairs(teachPoints) do if type(k) == "number" and k > given then given = k end end
  if given > needed then
    perr(fmt("%d teach points for %d counts", given, #c), fmt("give %d: {n} takes P1, P2; {nx, ny} P1..P4; " ..
         "{nx, ny, nz} P1..P8", needed))
  end
  if type(result) ~= "table" then
    perr("result is " .. tostring(result), "give the table to fill, as PalletCreate takes it (local slots = {})")
  end
  local t, r, names, points = {}, {}, {}, {}
  for k = 1, needed do
    local x, y, z, rk = taught(teachPoints[k], "teach point " .. k)
    t[k] = {x, y, z, rk}
    r[k] = {0, 0, rk}
    names[k] = name_of(teachPoints[k], "teach point " .. k)
    points[k] = point_copy(teachPoints[k])         -- copied first: result may be teachPoints itself
  end
  check_layout(t, c)
  local real = landing(t, names)
  local where, turns = lay_out(real, c, line_xyz), lay_out(r, c, line_turn)
  local first = points[1]
  for m = 1, total do
    local p, rz = where[m], turns[m][3]
    local x, y, z = corrected(p[1], p[2], p[3], rz)
    result[m] = {armOrientation = copy(first.armOrientation), coordinate = {x, y, z, rz, 0, 0},
                 joint = copy(first.joint), tool = I.tool_index, user = 0}
  end
  local slots = teach_slots(c)
  for k = needed, 1, -1 do result[slots[k]] = copy(points[k]) end   -- P1 last: it wins a shared slot
  for m = #result, total + 1, -1 do result[m] = nil end
  return result
end
