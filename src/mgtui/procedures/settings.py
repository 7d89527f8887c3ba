"""Gathering settings as the session manifest stores them."""

from __future__ import annotations

from dataclasses import asdict, dataclass

from mgtui.core.kinematics import Tool
from mgtui.errors import FileFormatError
from mgtui.procedures.common import CentringSettings


@dataclass(frozen=True)
class GatherSettings:
    """What a gathering needs to know; stored under [gather] in manifest.toml."""

    cols: int = 26
    rows: int = 11
    pitch_mm: float = 15.0
    threshold_mm: float = 0.02
    max_moves: int = 6
    max_step_mm: float = 5.0
    approach_mm: float = 0.3
    tool_x_mm: float = 59.45
    tool_y_mm: float = 4.905
    tool_z_mm: float = 0.0
    frame_approaches: int = 8
    plane_z_mm: float = -20.0
    """Height the frame is taught at (the simulated technician jogs there)."""
    r_deg: float = 0.0
    """Tool orientation kept over the whole board (thesis: constant)."""
    planes_dz_mm: tuple[float, ...] = (0.0,)
    """Heights above the taught plane to gather the grid at (thesis §5.12 used several)."""
    camera_binning: int = 0
    """Simulator: 0 measures with the direct probe; n ≥ 1 renders images with n × n binning
    and measures them with the detector (1: the full 2592 × 1944 sensor)."""

    def __post_init__(self) -> None:
        if any(b <= a for a, b in zip(self.planes_dz_mm, self.planes_dz_mm[1:])):
            raise ValueError(f"planes {list(self.planes_dz_mm)}: list them from the lowest up, each once "
                             "(e.g. --planes -10,0,10)")

    @property
    def centring(self) -> CentringSettings:
        return CentringSettings(self.threshold_mm, self.max_moves, self.max_step_mm, self.approach_mm)

    @property
    def tool(self) -> Tool:
        return Tool(self.tool_x_mm, self.tool_y_mm, self.tool_z_mm)

    def to_manifest(self) -> dict:
        return {"gather": {**asdict(self), "planes_dz_mm": list(self.planes_dz_mm)}}

    @classmethod
    def from_manifest(cls, manifest: dict) -> "GatherSettings":
        section = manifest.get("gather")
        if not isinstance(section, dict):
            raise FileFormatError("manifest.toml", "gather", "missing table")
        values = {}
        for name, f in cls.__dataclass_fields__.items():
            if name not in section:
                raise FileFormatError("manifest.toml", f"gather.{name}", "missing")
            v = section[name]
            if name == "planes_dz_mm":
                if not isinstance(v, list) or not v or not all(_is_number(d) for d in v) or \
                        any(b <= a for a, b in zip(v, v[1:])):
                    raise FileFormatError("manifest.toml", "gather.planes_dz_mm",
                                          f"expected distinct heights in mm from the lowest up, found {v!r}")
                values[name] = tuple(float(d) for d in v)
                continue
            kind = int if f.type in ("int", int) else float
            if isinstance(v, bool) or not isinstance(v, (int, float)) or (kind is int and not isinstance(v, int)):
                raise FileFormatError("manifest.toml", f"gather.{name}", f"expected a number, found {v!r}")
            values[name] = kind(v)
        return cls(**values)


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)
