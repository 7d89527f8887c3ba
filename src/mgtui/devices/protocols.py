"""The interfaces procedures talk to. The simulator and the real back-ends implement them, and
tests/test_contracts.py holds every implementation to the same behaviour."""

from __future__ import annotations

from typing import NamedTuple, Protocol, runtime_checkable

from mgtui.core.camera import AxisMapping, CameraModel
from mgtui.core.kinematics import Pose, Tool
from mgtui.devices.safety import Envelope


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


class RobotState(NamedTuple):
    """What the technician needs to know of the arm before asking it to move."""

    connected: bool
    enabled: bool
    mode: str
    """The controller's mode in words ("enabled", "disabled", "alarm", "running", …)."""
    alarms: tuple[tuple[int, str], ...] = ()
    """Every active alarm id with its meaning."""
    mode_id: int | None = None
    """The controller's RobotMode number."""

    @property
    def alarm(self) -> tuple[int, str] | None:
        return self.alarms[0] if self.alarms else None


class Robot(Protocol):
    """A 4-axis arm that moves its TCP to Cartesian poses in the base frame.

    Lifecycle: `connect` opens the link (not enabled), `enable` lets it move, `state` says where
    it stands without raising for a dropped link, `clear_alarm` and `reconnect` only when the
    technician asks, `close` leaves it stopped. The simulator's are (nearly) no-ops.
    """

    name: str

    @property
    def envelope(self) -> Envelope:
        """The safety envelope every move passes; fixed when the robot is built."""

    @property
    def tool(self) -> Tool:
        """The active TCP offset."""

    @property
    def motion_s(self) -> float:
        """Seconds the arm has spent on moves (each from its command to its arrival) since it was
        built, by the controller's clock or the simulator's motion model: a step's robot time."""

    def connect(self) -> object: ...

    def enable(self) -> None: ...

    def state(self) -> RobotState: ...

    def clear_alarm(self) -> None:
        """After the technician fixed the cause; refused while the cause stands (an e-stop)."""

    def reconnect(self) -> None:
        """Open the links again after a `LinkLost`."""

    def close(self) -> None:
        """Leave the robot stopped and release the link."""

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


class DotProbe(Protocol):
    """Measures the dot under the camera (a camera plus detection, DVS, or the simulator)."""

    name: str

    def measure(self) -> DotMeasurement:
        """Raise NoDotInView when no usable dot is in view."""

    def check(self) -> str:
        """One look through it, in words (`mgtui probe camera`); a DeviceError names what is wrong."""

    def close(self) -> None:
        """Release the camera or the link to the vision software."""


@runtime_checkable
class ImageProbe(Protocol):
    """A probe that finds the dot in image pixels: its image axes are mapped to the robot's by
    two small known moves before it measures, and the camera set-up steps can use it."""

    name: str
    model: CameraModel
    mapping: AxisMapping | None
    pitch_mm: float
    dot_radius_mm: float

    @property
    def sees_images(self) -> bool:
        """Whole frames (the dot pattern around the centre), not just the one circle."""

    def calibrate_axes(self, robot: Robot, pose: Pose) -> AxisMapping: ...

    def dots_in_view(self):
        """(N, 2) pixel centres of the whole dots in one frame (only when `sees_images`)."""

    def measure(self) -> DotMeasurement: ...

    def close(self) -> None: ...


class ReEnterLast(Exception):
    """Raised by a dial's `read_mm` when the technician typed `b`: the reading before this one was
    wrong and is to be typed again."""


class Dial(Protocol):
    """A dial gauge: serial, typed in by the technician, or the simulator's."""

    name: str
    range_mm: tuple[float, float]
    resolution_mm: float

    def read_mm(self, what: str = "") -> float:
        """One reading in mm; DeviceError if none arrives or it cannot be trusted. `what` says which
        reading it is (a spot's face, the zero) for a person typing it in."""

    def close(self) -> None: ...
