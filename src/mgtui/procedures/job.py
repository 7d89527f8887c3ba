"""What every step shares: the job it runs as (cell, session, cancel, progress), progress
reports with an ETA, and the probe made ready to measure."""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from typing import Callable, NamedTuple

from mgtui.cell import Cell, Technician
from mgtui.core.kinematics import Pose
from mgtui.devices.protocols import DotProbe, ImageProbe
from mgtui.errors import Cancelled, MgtuiError
from mgtui.storage.manifest import GatherSettings
from mgtui.storage.records import Axes
from mgtui.storage.session import Journal


class Progress(NamedTuple):
    """One progress report; `eta_s` is None until there is a rate to go by."""

    done: int
    total: int
    message: str
    eta_s: float | None = None


ProgressFn = Callable[[Progress], None]


def no_progress(_: Progress) -> None:
    pass


def check_cancel(cancel: threading.Event | None) -> None:
    if cancel is not None and cancel.is_set():
        raise Cancelled("cancelled", "everything measured so far is in the session; resume it to go on")


@dataclass
class Eta:
    """Estimates the time left from the pace of the items done in this run."""

    total: int
    done_before: int = 0
    _start: float = field(default_factory=time.monotonic)

    def report(self, done: int, message: str) -> Progress:
        ran = done - self.done_before
        elapsed = time.monotonic() - self._start
        eta = elapsed / ran * (self.total - done) if ran > 0 else None
        return Progress(done, self.total, message, eta)


def counted(progress: ProgressFn) -> Callable[[int, int, str], None]:
    """A `(done, total, what)` callback, as the fitting and the report pictures take, that reports to
    `progress` with a count and, after the first item, the time left."""
    eta: Eta | None = None

    def report(done: int, total: int, what: str) -> None:
        nonlocal eta
        eta = eta or Eta(total)
        progress(eta.report(done, what))
    return report


@dataclass
class Job:
    """One run of a step: the cell it moves, the session it journals into, who to ask for what
    only a person can do (default: the cell's technician), and the face's cancel and progress."""

    cell: Cell
    session: Journal
    cancel: threading.Event | None = None
    progress: ProgressFn = no_progress
    technician: Technician | None = None

    def __post_init__(self) -> None:
        if self.technician is None:
            self.technician = self.cell.technician

    @property
    def settings(self) -> GatherSettings:
        return self.session.manifest.needs_gather()


def ready_probe(job: Job, pose: Pose) -> DotProbe:
    """The cell's probe, ready to measure: a camera's image axes are measured once, by two small
    known moves over the dot at `pose`, and kept in the session (a resumed run reads them back)."""
    probe = job.cell.probe
    if isinstance(probe, ImageProbe):
        kept = job.session.records(Axes)
        if kept:
            probe.mapping = kept[-1].mapping
        else:
            job.session.append(Axes(camera=probe.name, mapping=probe.calibrate_axes(job.cell.robot, pose)))
    return probe


def image_probe(job: Job) -> ImageProbe:
    """The probe, for the steps that need the dot's place in the image (camera set-up)."""
    probe = job.cell.probe
    if not isinstance(probe, ImageProbe):
        raise MgtuiError(f"{probe.name}: camera set-up needs the dot's place in the image",
                         "use a camera back-end (station file [camera] backend), or a vision flow that reports "
                         "the circle's x, y, radius in pixels; on the simulator, start it with --camera 2 or any "
                         "binning 1–8 (0 is the direct probe, which sees no image)")
    return probe
