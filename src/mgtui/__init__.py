"""mgtui: measure and compensate the absolute positioning error of a Dobot MG400.

Layers (see docs/architecture in ../shared/DESIGN.md): core, runtime, correction,
devices, procedures, storage, tui/cli. `mgtui.runtime` is what pallet programs import.
"""

__version__ = "0.1.0"
