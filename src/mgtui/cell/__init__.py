"""The cell layer: which cell (targets), built in one place (build), opened as one (Cell)."""

from mgtui.cell.cell import Cell, noise_draw, open_cell
from mgtui.cell.targets import CAMERA_MOUNT_MM, FakeCell, FakeFaults, Mg400, SimFaults, Simulator, Target
from mgtui.cell.technician import Person, Technician
from mgtui.station import BOARD, PLATE

__all__ = ["BOARD", "CAMERA_MOUNT_MM", "PLATE", "Cell", "FakeCell", "FakeFaults", "Mg400", "Person", "SimFaults",
           "Simulator", "Target", "Technician", "noise_draw", "open_cell"]
