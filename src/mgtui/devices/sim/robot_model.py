"""The simulated MG400's hidden truth: how its real kinematics differ from the nominal model.

Geometric part: joint zero offsets and link-length errors. Transmission: each of J1–J3 turns a
little more or less than commanded (a belt pulley's or a reducer's ratio a few 0.01 % off), and J1
wanders twice per turn (an out-of-round output bearing) — neither is in mgtui's kinematic model, so
the simulated arm is not the model fitted to it. Non-geometric part: gravity sag
growing with reach, direction-dependent backlash on J1–J3, and path-dependent scatter (a
long move re-draws the landing scatter, a sub-millimetre correction barely changes it —
belt and bearing state persists over short moves, which is why the thesis's repositioning
converges in about two landings while returning from far away scatters by ~0.05 mm).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mgtui.core.kinematics import NOMINAL, Geometry

MAX_REACH_MM = 440.0


@dataclass(frozen=True)
class RobotErrorModel:
    """Everything that makes one simulated arm differ from the controller's model."""

    joint_offsets_deg: tuple[float, float, float, float]
    """True joint angle minus commanded, per joint."""
    geometry: Geometry
    """True link lengths."""
    sag_mm: float
    """Downward deflection at full reach; grows with the square of the flange's reach."""
    backlash_deg: tuple[float, float, float]
    """Full dead band of J1–J3; a joint lands half of it past the commanded angle."""
    scatter_mm: tuple[float, float, float]
    """Landing scatter σ per base axis at full reach (about half of it close in)."""
    scatter_length_mm: float
    """A move of this length keeps e⁻¹ of the previous landing's scatter (correlation
    exp(−(s/L)²): sub-millimetre corrections barely change it, a long move re-draws it)."""
    gear_scale: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """J1–J3: true angle = commanded × (1 + scale) + offset."""
    j1_wobble_deg: tuple[float, float] = (0.0, 0.0)
    """J1's twice-per-turn transmission error: amplitude and phase, degrees."""

    @classmethod
    def from_seed(cls, seed: int) -> "RobotErrorModel":
        """A plausible MG400 drawn from `seed` (same seed, same robot)."""
        rng = np.random.default_rng([seed, 1])

        def signed(lo: float, hi: float) -> float:
            return float(rng.choice((-1.0, 1.0)) * rng.uniform(lo, hi))

        # J2 and J3 both read low, as on the thesis's arm: the errors add up in z (Table 5.3)
        return cls(
            joint_offsets_deg=(signed(0.02, 0.08), float(rng.uniform(0.9, 1.3)), float(rng.uniform(0.4, 0.6)),
                               signed(0.02, 0.08)),
            geometry=Geometry(
                l1x_mm=NOMINAL.l1x_mm + signed(0.1, 0.4),
                l1z_mm=NOMINAL.l1z_mm + signed(0.1, 0.4),
                l2_mm=NOMINAL.l2_mm + signed(0.3, 0.7),
                l3_mm=NOMINAL.l3_mm + signed(0.3, 0.7),
            ),
            sag_mm=float(rng.uniform(2.0, 3.5)),
            backlash_deg=tuple(float(v) for v in rng.uniform(0.001, 0.004, 3)),
            scatter_mm=(0.036, 0.022, 0.041),
            scatter_length_mm=20.0,
            **cls._transmission(np.random.default_rng([seed, 8])),
        )

    @staticmethod
    def _transmission(rng: np.random.Generator) -> dict:
        """Drawn apart from the rest, so that every other part of a seed's arm stays what it was."""
        return {"gear_scale": tuple(float(rng.choice((-1.0, 1.0)) * rng.uniform(1e-4, 3e-4)) for _ in range(3)),
                "j1_wobble_deg": (float(rng.uniform(0.002, 0.005)), float(rng.uniform(-180.0, 180.0)))}

    def true_joints_deg(self, commanded_deg: np.ndarray) -> np.ndarray:
        """The joints' true angles for commanded ones, before backlash."""
        q = np.array(commanded_deg, dtype=float)
        q[:3] *= 1.0 + np.array(self.gear_scale)
        amplitude, phase = self.j1_wobble_deg
        q[0] += amplitude * math.sin(math.radians(2.0 * float(commanded_deg[0]) + phase))
        return q + np.array(self.joint_offsets_deg)

    def sag_offset_mm(self, flange_reach_mm: float) -> np.ndarray:
        """Gravity deflection of the TCP at a given horizontal flange reach."""
        return np.array([0.0, 0.0, -self.sag_mm * (flange_reach_mm / MAX_REACH_MM) ** 2])

    def scatter_sigma_mm(self, flange_reach_mm: float) -> np.ndarray:
        """σ of the landing scatter, larger with the arm stretched (thesis Fig. 5.4)."""
        k = 0.5 + 0.5 * (flange_reach_mm / MAX_REACH_MM) ** 2
        return np.array(self.scatter_mm) * k

    def scatter_keep(self, move_mm: float) -> float:
        """Correlation between consecutive landings after a move of `move_mm`."""
        return math.exp(-((move_mm / self.scatter_length_mm) ** 2))
