"""The error family. Every error says what happened and what to do next.

The TUI shows these in a dialog and the CLI prints them on one line; no traceback
reaches a technician. This module imports nothing heavy: the runtime uses it.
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
        super().__init__(
            f"{self.path}: {field}: {problem}",
            todo or "fix or regenerate the file; mgtui never guesses a missing value",
        )


class OutsideMappedArea(MgtuiError, ValueError):
    """A point lies outside the area the correction was measured on."""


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
