"""What pallet programs import: load a profile and correct points. numpy only.

    from mgtui.runtime import load_profile
    profile = load_profile("profiles/cell-a.toml")
    x, y, z = profile.correct(300.0, 20.0, -20.0)          # desired TCP → command to send
    x, y, z = profile.correct(300.0, 20.0, -20.0, r_deg=45.0)  # ... with the tool turned to r = 45°
    pallet = profile.frame(taught_origin, taught_x_point)  # a board or pallet frame
    slid = profile.translated_frame(taught_origin)         # the board slid, axes unchanged
    x, y, z = pallet.correct(30.0, 15.0, 0.0)               # pallet coords → base command
    slots = profile.pallet([p1, p2, p3, p4], (12, 3))      # PalletCreate's teach points → (3, 12, 3)

    gripper = profile.with_tool(Tool(40.0, -15.0, -30.0))  # the same correction for another tool

All coordinates are millimetres; `correct` takes desired TCP positions in the robot base
frame (or, on a frame, in that frame) and returns base-frame coordinates to send with
User 0 and the profile's tool. A point's orientation r (degrees) moves the flange of a tool
with an offset, so it is given with the point (`r_deg=`) where it is not the profile's. Every
model (bilinear, trilinear, nn-cartesian, nn-joint, kinematic, hybrid) is evaluated here with numpy alone.
Points outside the mapped area raise `OutsideMappedArea` (a ValueError) unless
`extrapolate=True` is passed; even then a command
the arm cannot reach raises `Unreachable` (a ValueError): extrapolation widens the map, not the
robot. A correction larger than the profile's bound (`max_correction_mm`, set from its gathering)
raises `CorrectionTooLarge`, and NaN or infinite points raise `NotFinite` (both ValueErrors).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from mgtui.core.correction_model import Lookup
from mgtui.core.frames import UserFrame, two_point_frame
from mgtui.core.inverse import invert
from mgtui.core.kinematics import Tool, Unreachable
from mgtui.core.kinematics import inverse as inverse_kinematics
from mgtui.core.pallet import PalletError, blend_positions, blend_r, check_teach_points
from mgtui.errors import CorrectionTooLarge, NotFinite, OutsideMappedArea
from mgtui.storage.profile_format import read_profile

__all__ = ["CorrectionTooLarge", "FrameCorrection", "NotFinite", "OutsideMappedArea", "PalletError", "Profile", "Tool",
           "Unreachable", "load_profile"]

DEFAULT_MAX_CORRECTION_MM = 8.0
"""The bound for a profile that records none: an MG400 misses by a few mm (the thesis: 3.2 mm mean)."""


def correction_bound_mm(largest_gathered_mm: float) -> float:
    """The bound a profile records: half again its gathering's largest correction, plus 1 mm
    (room for the edges of the map and a tool's lever arm, none for a runaway)."""
    return round(1.5 * largest_gathered_mm + 1.0, 3)


class Profile:
    """A correction profile: the model plus what was gathered to make it.

    Joint-space, kinematic and hybrid models need the tool and its orientation; they default to the
    ones the points were gathered with — `with_tool` gives the profile for another tool. Every
    model takes a point's own r (`r_deg=`): a Cartesian map is read where the gathering tool
    was for that flange position, the joint-space, kinematic and hybrid models turn the arm to it.
    """

    def __init__(self, meta: dict, model, path: Path | None = None, tool: Tool | None = None,
                 r_deg: float | None = None) -> None:
        self.meta = meta
        """The profile file's tables (profile, gathered, frames, statistics, ...)."""
        self.model = model
        self.path = path
        self.gathered_tool = Tool(*meta["gathered"]["tool_mm"])
        self.gathered_r_deg = float(meta["gathered"]["r_deg"])
        self.tool = tool or self.gathered_tool
        self.r_deg = self.gathered_r_deg if r_deg is None else float(r_deg)
        """The orientation of points given without one."""
        self.max_correction_mm = float(meta["profile"].get("max_correction_mm", DEFAULT_MAX_CORRECTION_MM))
        """No correction larger than this is given (`CorrectionTooLarge`)."""
        self._lookup = self._lookup_at(self.r_deg)

    def _lookup_at(self, r_deg) -> Lookup:
        """Maps describe the gathering tool's TCP; another tool's point, or one turned to another
        r, is looked up (and its mapped area checked) where the gathering tool's TCP was for the
        same flange position (thesis §3.1). Joint-space models also need the tool itself."""
        return Lookup.for_tool(self.gathered_tool, self.gathered_r_deg, self.tool, r_deg)

    def _lookup_for(self, r_deg, n: int | None = None) -> Lookup:
        if r_deg is None:
            return self._lookup
        r = np.asarray(r_deg, dtype=float)
        if not np.isfinite(r).all():
            raise NotFinite(f"orientation r = {r_deg!r} is not finite", "give r in degrees")
        if r.ndim == 0 or n is None:
            return self._lookup_at(float(r))
        if r.shape != (n,):
            raise ValueError(f"r_deg has shape {r.shape}: give one orientation, or one per point ({n})")
        return self._lookup_at(r)

    def lookup_shift_mm(self, r_deg: float | None = None) -> np.ndarray:
        """From this tool's TCP at orientation r to where the map is read (and checked): where
        the gathering tool's TCP was for the same flange position."""
        return np.asarray(self._lookup_for(r_deg).shift_mm, dtype=float)

    def with_tool(self, tool: Tool, r_deg: float | None = None) -> "Profile":
        """The same correction for another tool (its offset from the flange); `r_deg`: the
        orientation of points given without one."""
        return Profile(self.meta, self.model, self.path, tool, self.r_deg if r_deg is None else r_deg)

    @property
    def name(self) -> str:
        return self.meta["profile"]["name"]

    @property
    def method(self) -> str:
        return self.meta["profile"]["method"]

    def correct(self, x: float, y: float, z: float, r_deg: float | None = None, *,
                extrapolate: bool = False) -> tuple[float, float, float]:
        """Desired TCP position (base frame, mm), at orientation `r_deg` (default: the
        profile's) → coordinates to send."""
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
            raise _not_finite((x, y, z))
        lookup = self._lookup_for(r_deg)
        e = self.model.evaluate_one(x, y, z, extrapolate, lookup)
        out = (x + e[0], y + e[1], z + e[2])
        if extrapolate:
            self._reachable(np.array([out]), lookup.r_deg)
        size = math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
        if not size <= self.max_correction_mm:
            raise self._too_large((x, y, z), size)
        return out

    def correct_many(self, points, r_deg=None, *, extrapolate: bool = False) -> np.ndarray:
        """(N, 3) desired positions → (N, 3) commands; `r_deg`: one orientation for all, or (N,)."""
        p = np.asarray(points, dtype=float).reshape(-1, 3)
        bad = ~np.isfinite(p).all(axis=1)
        if bad.any():
            raise _not_finite(p[int(np.argmax(bad))], int(np.argmax(bad)))
        lookup = self._lookup_for(r_deg, len(p))
        e = self.model.evaluate(p, extrapolate, lookup)
        out = p + e
        if extrapolate:
            self._reachable(out, lookup.r_deg)
        size = np.linalg.norm(e, axis=1)
        over = ~(size <= self.max_correction_mm)
        if over.any():
            k = int(np.argmax(over))
            raise self._too_large(p[k], float(size[k]), k)
        return out

    def _too_large(self, p, size_mm: float, index: int | None = None) -> CorrectionTooLarge:
        which = "" if index is None else f" (point {index})"
        return CorrectionTooLarge(
            f"the correction at ({', '.join(f'{float(v):.2f}' for v in p)}) mm{which} would be {size_mm:.2f} mm, "
            f"over this profile's bound of {self.max_correction_mm:g} mm",
            "the point is far outside the mapped area, or the profile does not fit this robot: keep to the "
            "gathered area, or gather and fit again")

    def _reachable(self, commands: np.ndarray, r_deg) -> None:
        """Extrapolation widens the map, not the robot: a command the arm cannot reach with this
        tool (joint limits, J3 − J2 included) is refused, naming it."""
        inverse_kinematics(np.column_stack([commands, np.broadcast_to(r_deg, len(commands))]), tool=self.tool)

    def landing(self, commands, r_deg=None, *, extrapolate: bool = False, scheme: str = "fixed-point") -> np.ndarray:
        """Inverse of `correct_many`: where in the map's terms each command really lands (the
        steps towards it may pass off the map; where it lands must be on it unless `extrapolate`)."""
        c = np.asarray(commands, dtype=float).reshape(-1, 3)
        lookup = self._lookup_for(r_deg, len(c))
        points = invert(lambda p: p + self.model.evaluate(p, True, lookup), c, scheme).points_mm
        if not extrapolate:
            self.model.area.check(points + np.asarray(lookup.shift_mm), shift_mm=lookup.shift_mm)
        return points

    def pallet(self, teach_points, counts, *, extrapolate: bool = False) -> np.ndarray:
        """Base-frame commands for every slot of a pallet laid out as DobotStudio Pro's
        `PalletCreate(teachPoints, counts)` lays it out (core/pallet.py).

        `teach_points`: the commands taught (read off the pendant) as x, y, z or x, y, z, r rows
        — two for counts (n,); four for (nx, ny): P1 the first slot, P2 the end of its row (nx
        slots), P3 opposite P1, P4 the end of P1's column (ny slots); eight for (nx, ny, nz): P5..P8
        above P1..P4. A taught command already absorbs the arm's error at its place, so blending
        commands bends the slots with the error in between; here the teach points are inverted
        through the correction to where they really are, the true slots blended there, and each
        slot corrected at its own r (turned from the teach points' as Dobot's does). The teach
        points come back as taught. Returns (n, k), (ny, nx, k) or (nz, ny, nx, k) with k = 3, or
        4 (r last) when r was given; flattened in C order it is PalletCreate's slot numbering.
        """
        shape, taught, r_taught = check_teach_points(teach_points, counts)
        r_teach = np.full(len(taught), self.r_deg) if r_taught is None else r_taught
        real = self.landing(taught, r_teach, extrapolate=True)
        shifts = np.asarray(self._lookup_for(r_teach, len(taught)).shift_mm)
        for k in range(len(real) if not extrapolate else 0):          # named: which teach point is off the map
            try:
                self.model.area.check(real[k] + shifts[k], shift_mm=shifts[k])
            except OutsideMappedArea as exc:
                where = ", ".join(f"{v:.3f}" for v in taught[k])
                raise OutsideMappedArea(f"pallet teach point P{k + 1}, taught at ({where}) mm: its real place, "
                                        f"{exc.what}", "teach the pallet on the gathered area, or pass "
                                        "extrapolate=True") from None
        r = blend_r(r_teach, shape)
        out = self.correct_many(blend_positions(real, shape), r, extrapolate=extrapolate)
        if r_taught is not None:
            out = np.column_stack([out, r])
        given = np.asarray(teach_points, dtype=float)
        for k, slot in reversed(list(enumerate(shape.teach_slots()))):   # P1 last: it wins a shared slot
            out[slot] = given[k]                        # exact, not within the inverse's 1e-5 mm
        return out.reshape(*shape.array_shape, out.shape[1])

    @property
    def gathering_frame(self) -> UserFrame:
        """The frame the points were gathered in (origin and axes of the board at the time)."""
        t = self.meta["frames"]["train"]
        return UserFrame(tuple(t["origin_mm"]), t["angle_deg"])

    def frame(self, origin_mm, x_point_mm, *, inverse: str = "fixed-point",
              extrapolate: bool = False) -> "FrameCorrection":
        """A board or pallet frame taught by two points (commands read off the pendant).

        Iterative counter-correction (thesis §4.6.2): both taught points are inverted through
        the correction — where they really are in the map's terms — and the frame is rebuilt
        from those, so the origin stays exactly where it was taught and the axes turn back to
        where the board really lies. Right for any rotation and translation.
        """
        taught = two_point_frame(origin_mm, x_point_mm)
        try:
            o, xp = self.landing(np.array([origin_mm, x_point_mm], dtype=float), extrapolate=extrapolate,
                                 scheme=inverse)
        except OutsideMappedArea as exc:
            raise OutsideMappedArea(f"a taught frame point is outside the mapped area: {exc.what}",
                                    "teach both frame points on the gathered area, or pass extrapolate=True") from None
        return FrameCorrection(self, taught, two_point_frame(o, xp), np.zeros(3), extrapolate)

    def translated_frame(self, origin_mm, *, extrapolate: bool = False) -> "FrameCorrection":
        """The gathering frame slid to a new taught origin, axes unchanged (thesis §4.6.1).

        The fixed-offset counter-correction: the correction the origin would get is
        subtracted everywhere, so the taught origin is sent unchanged.
        """
        g = self.gathering_frame
        taught = UserFrame(tuple(float(v) for v in origin_mm), g.angle_deg)
        o = np.asarray(origin_mm, dtype=float)
        offset = o - np.array(self.correct(*o, extrapolate=extrapolate))
        return FrameCorrection(self, taught, taught, offset, extrapolate)


class FrameCorrection:
    """Corrects points given in a taught frame; returns base-frame commands."""

    def __init__(self, profile: Profile, taught: UserFrame, frame: UserFrame, offset_mm: np.ndarray,
                 extrapolate: bool) -> None:
        self.profile = profile
        self.taught = taught
        """The frame as taught: where an uncorrected program would put its points."""
        self.frame = frame
        """The frame in the map's terms (after counter-correction)."""
        self.offset_mm = offset_mm
        self.extrapolate = extrapolate
        T = frame.T_base_frame
        self._R = T[:3, :3]
        self._t = T[:3, 3]

    def correct(self, x: float, y: float, z: float) -> tuple[float, float, float]:
        p = self._R @ np.array([x, y, z], dtype=float) + self._t
        c = self.profile.correct(*p, extrapolate=self.extrapolate)
        return (float(c[0] + self.offset_mm[0]), float(c[1] + self.offset_mm[1]), float(c[2] + self.offset_mm[2]))

    def correct_many(self, points_frame) -> np.ndarray:
        p = np.asarray(points_frame, dtype=float).reshape(-1, 3) @ self._R.T + self._t
        return self.profile.correct_many(p, extrapolate=self.extrapolate) + self.offset_mm

    def pallet(self, points_frame, counts) -> np.ndarray:
        """Base-frame commands for every slot of a pallet whose teach points are given in this
        frame (where they are, e.g. from its drawing: x, y, z; forms and order as
        `Profile.pallet`). Returns the same shapes as `Profile.pallet`."""
        shape, corners, r = check_teach_points(points_frame, counts)
        if r is not None:
            raise PalletError("pallet in a frame: give x, y, z per point (the profile's r is used)",
                              "leave r out, or correct the points with Profile.pallet in the base frame")
        out = self.correct_many(blend_positions(corners, shape))
        return out.reshape(*shape.array_shape, 3)


def _not_finite(p, index: int | None = None) -> NotFinite:
    which = "" if index is None else f" (point {index})"
    return NotFinite(f"point ({', '.join(str(float(v)) for v in p)}){which} is not three finite numbers",
                     "give x, y, z in mm")


def load_profile(path: str | Path) -> Profile:
    """Read and verify a profile file; raises FileFormatError naming the file and field."""
    meta, model = read_profile(path)
    return Profile(meta, model, Path(path))
