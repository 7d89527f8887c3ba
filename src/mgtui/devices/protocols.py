"""The interfaces procedures talk to. The simulator and real back-ends implement them."""

from __future__ import annotations

from typing import NamedTuple, Protocol

from mgtui.core.kinematics import Pose, Tool


class DotMeasurement(NamedTuple):
    """Where the dot nearest the camera's optical axis is, seen from the TCP."""

    dx_mm: float
    """Dot centre minus TCP along base x."""
    dy_mm: float
    """Dot centre minus TCP along base y."""
    height_mm: float
    """TCP height above the board surface at the dot."""
    method: str = "direct"
    """How the height was measured (a camera: "spacing" of the dots in view, or "radius")."""


class Robot(Protocol):
    """A 4-axis arm that moves its TCP to Cartesian poses in the base frame."""

    name: str

    def move_to(self, pose: Pose, desired: Pose | None = None) -> None:
        """Move and return once the motion is complete; raise DeviceError on a fault.

        Every target passes the robot's safety envelope first (`MoveRefused`); `desired` is
        the point a corrected `pose` stands for, checked against the largest correction."""

    def pose(self) -> Pose:
        """The TCP pose the controller reports (its nominal model of where it is)."""

    def joints(self) -> tuple[float, float, float, float]:
        """The controller's joint angles in degrees."""

    def set_tool(self, tool: Tool) -> None:
        """Make `tool` the active TCP offset."""

    def close(self) -> None:
        """Leave the robot stopped and release the link."""


class DotProbe(Protocol):
    """Measures the dot under the camera (a camera plus detection, or the simulator)."""

    name: str

    def measure(self) -> DotMeasurement:
        """Raise NoDotInView when no usable dot is in view."""

    def close(self) -> None:
        """Release the camera or the link to the vision software."""
