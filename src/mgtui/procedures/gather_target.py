"""Gathering that stops when it is good enough (`gather --target-mm T`).

Start on a sparse lattice of the board (every k-th dot, k a power of two), fit the profile auto
would choose, then check it as `verify` does on a few dots of the next finer lattice it has not
used: each is gathered (centred) and its command compared with what the profile predicts. Within
the target on average: stop. Otherwise the lattice halves its step, the checked dots join it (their
landings are not taken again), and so on until the target is met or every dot is in.
"""

from __future__ import annotations

import tempfile
from dataclasses import replace
from pathlib import Path
from typing import NamedTuple

import numpy as np

from mgtui.core.kinematics import Pose
from mgtui.errors import MgtuiError
from mgtui.procedures import gather
from mgtui.procedures.export import AUTO, export_profile
from mgtui.procedures.frame import frame_record
from mgtui.procedures.job import Job, Progress, ready_probe
from mgtui.storage.records import TRAIN, TargetCheck
from mgtui.storage.session import current_points

CHECK = "check"
"""The phase of the dots gathered to check a sparse profile."""
CHECK_DOTS = 6
"""How many dots of the next finer lattice check a sparse profile."""


class Round(NamedTuple):
    every: tuple[int, int]
    dots: int
    """Gathered on this round's lattice."""
    checked_mean_mm: float | None
    """The profile's mean error on the check dots (None: the last, full lattice)."""
    method: str | None

    def text(self) -> str:
        """E.g. "every 4, 6 dots; kinematic checked on dots between: 0.044 mm"."""
        checked = "every dot is in" if self.checked_mean_mm is None else \
            f"{self.method} checked on dots between: {self.checked_mean_mm:.3f} mm"
        return f"every {self.every[0]}, {self.dots} dots; {checked}"


def ladder(cols: int, rows: int) -> list[int]:
    """The steps from the coarsest lattice still 3 × 2 dots or more down to 1, halving."""
    k = 1
    while len(range(0, cols, 2 * k)) >= 3 and len(range(0, rows, 2 * k)) >= 2:
        k *= 2
    steps = [k]
    while steps[-1] > 1:
        steps.append(steps[-1] // 2)
    return steps


def check_dots(g, finer: int, n: int = CHECK_DOTS) -> list[tuple[int, int]]:
    """About `n` dots of the finer lattice the current one has not got, spread by farthest-point picks."""
    last_col, last_row = g.planned_cols[-1], g.planned_rows[-1]            # inside the current lattice's map
    new = [(c, r) for r in range(0, last_row + 1, finer) for c in range(0, last_col + 1, finer)
           if not g.planned((c, r))]
    if not new:
        return []
    pts = np.array(new, dtype=float)
    picked = [int(np.argmin(np.hypot(*(pts - pts.mean(axis=0)).T)))]
    while len(picked) < min(n, len(new)):
        d = np.min(np.hypot(pts[:, None, 0] - pts[picked][None, :, 0], pts[:, None, 1] - pts[picked][None, :, 1]),
                   axis=1)
        picked.append(int(np.argmax(d)))
    return [new[k] for k in picked]


def run(job: Job, target_mm: float) -> list[Round]:
    """Gather until the profile auto chooses is within `target_mm` on the check dots; the rounds. Resumes."""
    session = job.session
    g = session.manifest.needs_gather()
    if target_mm <= 0:
        raise MgtuiError(f"target {target_mm:g} mm: must be above 0", "give the mean error to reach, e.g. 0.05")
    steps = ladder(g.cols, g.rows)
    if current_points(session, TRAIN):                  # resumed: carry on from the lattice it holds
        steps = [k for k in steps if k <= g.every[0]]
    rounds = []
    for k, step in enumerate(steps):
        gather.set_plan(session, every=(step, step))
        g = session.manifest.needs_gather()
        _take_checked(session, g)
        summary = gather.run(job)
        if step == 1:
            rounds.append(Round(g.every, summary.points, None, None))
            break
        with tempfile.TemporaryDirectory() as tmp:
            profile = export_profile(session.path, Path(tmp) / "check.toml", AUTO)
        dots = check_dots(g, steps[k + 1])
        mean = _check(job, profile, dots)
        session.append(TargetCheck(step=step, method=profile.method, dots=len(dots), checked_mean_mm=mean,
                                   target_mm=target_mm))
        rounds.append(Round(g.every, summary.points, mean, profile.method))
        job.progress(_said(rounds[-1], target_mm))
        if mean <= target_mm:
            break
    return rounds


def _said(r: Round, target_mm: float) -> Progress:
    verdict = "within" if r.checked_mean_mm <= target_mm else "over"
    return Progress(r.dots, r.dots, f"{r.text()}, {verdict} the target {target_mm:g} mm", None)


def _check(job: Job, profile, dots: list[tuple[int, int]]) -> float:
    """Gather the check dots (phase CHECK, on every plane) and the profile's mean error on them."""
    session = job.session
    rec = frame_record(session, TRAIN)
    probe = ready_probe(job, Pose(*rec.origin_mm, rec.r_deg))
    gather.gather_grid(job.cell.robot, probe, session, job.cancel, job.progress, only=dots, phase=CHECK)
    wanted = set(dots)
    found = [p for p in current_points(session, CHECK) if p.dot in wanted]            # on every plane
    commanded = np.array([p.commanded_mm for p in found])
    return float(np.mean(np.linalg.norm(commanded - profile.correct_many([p.desired_mm for p in found]), axis=1)))


def _take_checked(session, g) -> None:
    """The check dots the lattice now plans join it as gathered points (the same landings)."""
    have = {p.key for p in current_points(session, TRAIN)}
    for p in current_points(session, CHECK):
        if g.planned(p.dot) and p.key not in have:
            session.append(replace(p, phase=TRAIN))
