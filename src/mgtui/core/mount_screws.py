"""Which adjusting screw of the camera mount to turn, which way and how far, to take out a tilt.

The mount is a plate that pivots under the flange; one screw tilts it about the flange's x axis, one
about its y axis. Each sits `lever` mm from the pivot: the x-tilt screw along the flange's y (on the
+y side when positive), the y-tilt screw along its x. A tilt θ about x (core.camera.Mount's
`tilt_x_deg`: the optical axis leans toward the flange's +y) lifts the plate at y = L toward the
flange by L·sin θ; a tilt φ about y lowers it at x = L by L·sin φ. A screw of pitch p moves its side
by p a turn; "pull" screws draw their side toward the flange when turned clockwise (a screw through
the plate into the flange, springs pushing it away), "push" screws push it away.
"""

from __future__ import annotations

import math
from typing import NamedTuple

PULL, PUSH = "pull", "push"


class MountScrews(NamedTuple):
    """The mount's adjusting screws (station file [camera]; defaults: M3 screws 25 mm out, pulling)."""

    pitch_mm: float = 0.5
    x_lever_mm: float = 25.0
    """The x-tilt screw's offset from the pivot along the flange's y (negative: on the −y side)."""
    y_lever_mm: float = 25.0
    """The y-tilt screw's offset from the pivot along the flange's x (negative: on the −x side)."""
    sense: str = PULL
    """PULL: clockwise draws the screw's side toward the flange; PUSH: clockwise pushes it away."""


class ScrewTurn(NamedTuple):
    axis: str
    """The tilt it takes out: "x" or "y"."""
    side: str
    """Where the screw sits on the flange: "+y", "−y", "+x" or "−x"."""
    turns: float
    """How far, in turns (always positive)."""
    clockwise: bool
    """Seen from the screw's head."""
    tilt_change_deg: float
    """What the turn does to the mount's tilt about `axis`."""

    def text(self) -> str:
        way = "clockwise" if self.clockwise else "anticlockwise"
        return (f"turn the {self.axis}-tilt screw (the flange's {self.side} side) {self.turns:.2f} turn {way} "
                f"(about {self.turns * 360:.0f}°)")


def screw_turns(tilt_x_deg: float, tilt_y_deg: float, screws: MountScrews,
                threshold_deg: float = 0.0) -> list[ScrewTurn]:
    """The turns that take out each tilt over `threshold_deg`."""
    out = []
    for axis, tilt, lever, sign, sides in (("x", tilt_x_deg, screws.x_lever_mm, -1.0, ("+y", "−y")),
                                           ("y", tilt_y_deg, screws.y_lever_mm, 1.0, ("+x", "−x"))):
        if abs(tilt) <= threshold_deg:
            continue
        toward_flange_mm = sign * lever * math.sin(math.radians(tilt))
        clockwise = (toward_flange_mm > 0) == (screws.sense == PULL)
        out.append(ScrewTurn(axis, sides[0] if lever > 0 else sides[1], abs(toward_flange_mm) / screws.pitch_mm,
                             clockwise, -tilt))
    return out

