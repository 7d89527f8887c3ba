"""Neural-network corrections (thesis §3.3, §4.5.2–4.5.3), evaluated with numpy.

Cartesian: grid-frame x, y (and z when several planes were gathered) in, the correction
(commanded − desired, base axes) out. Joint space: J1–J3 of the desired pose in, joint
corrections out, J4 left out so a tool change does not disturb it; forward kinematics
turns the corrected joints into the Cartesian command.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from mgtui.core import kinematics as kin
from mgtui.core.area import MappedArea
from mgtui.core.mlp import MLP


class NNCartesian(NamedTuple):
    area: MappedArea
    net: MLP
    use_z: bool
    """True when the training data spanned several planes."""
    kind: str = "nn-cartesian"

    def evaluate(self, p_base_mm, extrapolate: bool = False, tool: kin.Tool | None = None,
                 r_deg: float | None = None) -> np.ndarray:
        g = self.area.to_grid(p_base_mm)
        if not extrapolate:
            self.area.check(p_base_mm, g)
        return self.net(g if self.use_z else g[:, :2])


class NNJoint(NamedTuple):
    area: MappedArea
    net: MLP
    kind: str = "nn-joint"

    def evaluate(self, p_base_mm, extrapolate: bool = False, tool: kin.Tool | None = None,
                 r_deg: float | None = None, lookup_shift_mm=(0.0, 0.0, 0.0)) -> np.ndarray:
        """`lookup_shift_mm`: from `tool`'s TCP to where the gathering tool's would be for the
        same flange pose — the point the mapped area is checked at."""
        p = np.asarray(p_base_mm, dtype=float).reshape(-1, 3)
        if not extrapolate:
            self.area.check(p + np.asarray(lookup_shift_mm))
        tool = tool or kin.FLANGE
        r = 0.0 if r_deg is None else r_deg
        q = kin.inverse(np.column_stack([p, np.full(len(p), r)]), tool=tool, limits=None)
        return joint_corrected(q, self.net(q[:, :3]), tool)[:, :3] - p


def joint_corrected(q_deg: np.ndarray, dq_deg: np.ndarray, tool: kin.Tool) -> np.ndarray:
    """Pose (N, 4) after adding J1–J3 corrections; J4 takes −ΔJ1 so the orientation r is kept."""
    q = q_deg.copy()
    q[:, :3] += dq_deg
    q[:, 3] -= dq_deg[:, 0]
    return kin.forward(q, tool=tool)
