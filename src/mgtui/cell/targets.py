"""Which cell to build: the built-in simulator, an MG400 on the network, or a fake cell."""

from __future__ import annotations

from dataclasses import dataclass, field

from mgtui.devices.mg400.fake import FakeFaults
from mgtui.devices.sim import CAMERA_MOUNT_MM, SimFaults

__all__ = ["CAMERA_MOUNT_MM", "FakeCell", "FakeFaults", "Mg400", "SimFaults", "Simulator", "Target"]


@dataclass(frozen=True)
class Simulator:
    """The built-in simulated MG400 with its board, camera, dial gauge and technician.

    It measures with a direct probe or with a camera rendered at `camera_binning` (None: the
    session's `[gather] camera_binning`; 0: the direct probe), mounted at `camera_mount_mm`
    (None: exactly where the station's camera TCP says, an ideal TCP) with its tilt. The mount
    stays where it was fitted whatever a session measures or is told since."""

    seed: int | None = None
    """The simulated robot (None: the session's, or robot 0 for a new session)."""
    camera_binning: int | None = None
    faults: SimFaults | None = None
    seconds_per_move: float = 0.0
    """Paces the simulated arm like a real one (0: instant)."""
    camera_mount_mm: tuple[float, float, float] | None = None
    camera_tilt_deg: tuple[float, float] = (0.0, 0.0)
    """The simulated mount's tilt about the flange's x and y axes."""
    board_shift_mm: tuple[float, float] = (7.3, 4.1)
    """How far the simulated technician slides the board for a test on a moved board (along its
    own axes; the default puts no dot where one was)."""
    manual_dial: bool = False
    """Readings typed in (each prompt shows what the simulated gauge reads, to practise the flow)."""
    joint_zero_shift_deg: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    """What a knock or a re-mastering did to the arm since its profile was made: added to its
    joint zeros (`mgtui verify --disturb`)."""


@dataclass(frozen=True)
class Mg400:
    """An MG400 over TCP/IP with the camera (or DVS) and the dial gauge of the station file."""

    host: str | None = None
    """None: the station's `[robot] host`."""
    ports: dict = field(default_factory=dict)
    """Overrides of the station's `dashboard`, `motion` and `feedback` ports."""
    manual_dial: bool = False
    """Readings typed in by the technician instead of the station's serial gauge."""


@dataclass(frozen=True)
class FakeCell:
    """The fake MG400, DVS and serial gauge (cell/fake.py) with a simulated arm behind them,
    reached through the real clients: in memory (no sockets, a clock that only moves when
    waited on), or over loopback TCP."""

    seed: int = 0
    faults: SimFaults | None = None
    fake_faults: FakeFaults | None = None
    dvs_pixels: bool = False
    """The fake DVS answers `x;y;radius` in pixels (the thesis's flow) instead of millimetres."""
    over_tcp: bool = False
    manual_dial: bool = False
    """Readings typed in instead of read from the fake serial gauge."""
    run: int = 0
    """The simulated arm's noise draw (cell.noise_draw gives a simulator session's)."""


Target = Simulator | Mg400 | FakeCell
