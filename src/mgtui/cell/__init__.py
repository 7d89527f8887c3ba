"""The cell layer: which cell (targets), built in one place (build), opened as one (Cell)."""

from mgtui.cell.cell import Cell, open_cell
from mgtui.cell.targets import FakeCell, Mg400, Simulator, Target
from mgtui.cell.technician import Person, Technician
from mgtui.station import BOARD, PLATE

__all__ = ["BOARD", "PLATE", "Cell", "FakeCell", "Mg400", "Person", "Simulator", "Target", "Technician", "open_cell"]
