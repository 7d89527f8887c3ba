"""The error family (layer 0 of ../shared/DESIGN.md). Every error says what happened and what to do.

The TUI shows these in a dialog and the CLI prints them on one line; anything else that escapes
is a bug, shown as an internal error. This module imports nothing heavy: the runtime uses it.

Who raises what, by DESIGN's layers:
- core, runtime: `OutsideMappedArea` (a point off the measured map), `NotFinite` (a NaN or an
  infinity given as a point), `CorrectionTooLarge` (over the profile's bound), `Unreachable` (core.kinematics:
  out of the arm's reach), `FrameTooShort` (core.frames: frame points too close);
- storage, station: `FileFormatError` (a session, profile, points CSV or station file, naming the
  file and the field);
- devices, vision: `DeviceError` and its kinds — `RobotAlarm` (with the controller's id and meaning),
  `LinkLost` (each device turns its OSErrors into it in one place), `NoDotInView`, `MoveRefused`
  (the safety envelope; nothing was sent);
- procedures: `ProcedureError` (a step cannot go on: did not converge, wrong dot, no frame yet),
  `Cancelled` (the person stopped it; what was measured is kept);
- storage.outputs: `OutputExists` (an output is there already: --replace, or the app asks);
- cell and the faces: plain `MgtuiError` (a session made on another robot, a missing option).
"""


class MgtuiError(Exception):
    """Root of every error mgtui raises on purpose.

    `what` is what happened; `todo` is what the person should do next.
    """

    def __init__(self, what: str, todo: str = "") -> None:
        self.what = what
        self.todo = todo
        super().__init__(f"{what} — {todo}" if todo else what)


class FileFormatError(MgtuiError, ValueError):
    """A session, profile or points file is malformed; names the file and the field."""

    def __init__(self, path: object, field: str, problem: str, todo: str = "") -> None:
        self.path = str(path)
        self.field = field
        self.problem = problem
        super().__init__(
            f"{self.path}: {field}: {problem}",
            todo or "fix or regenerate the file; mgtui never guesses a missing value",
        )


class OutsideMappedArea(MgtuiError, ValueError):
    """A point lies outside the area the correction was measured on."""


class NotFinite(MgtuiError, ValueError):
    """A point with a NaN or an infinity in it."""


class CorrectionTooLarge(MgtuiError, ValueError):
    """A correction over the bound its profile records (`max_correction_mm`): the point is far off
    the map or the profile is wrong; nothing that large is sent."""


class DeviceError(MgtuiError):
    """A device (robot, camera, dial) failed; the message names it."""


class RobotAlarm(DeviceError):
    """The robot controller raised an alarm."""

    def __init__(self, device: str, alarm_id: int, meaning: str, todo: str = "") -> None:
        self.alarm_id = alarm_id
        self.meaning = meaning
        super().__init__(
            f"{device}: alarm {alarm_id}: {meaning}",
            todo or "clear the cause, then clear the alarm on the robot and resume the session",
        )


class LinkLost(DeviceError):
    """The link to a device dropped."""


class NoDotInView(DeviceError):
    """The camera found no usable dot where one was expected."""


class Cancelled(MgtuiError):
    """The person cancelled a running procedure; what was recorded is kept."""


class ProcedureError(MgtuiError):
    """A procedure cannot go on (did not converge, frame unusable, ...)."""


class MoveRefused(DeviceError):
    """The safety envelope refused a motion before it left the process."""


class OutputExists(MgtuiError):
    """An output would be written over; the CLI needs --replace, the app asks first."""
