"""Points CSV: desired and commanded TCP positions, for data gathered by other means.

Columns (mm, base frame): desired_x, desired_y, desired_z, commanded_x, commanded_y,
commanded_z; optional j1, j2, j3, j4 (degrees, the controller's joints at the commanded
pose) and plane (an integer label). `commanded` is what had to be sent for the TCP to
arrive at `desired`. Bad rows are reported with their line numbers.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from mgtui.core.dataset import GatheredPoints
from mgtui.errors import FileFormatError

REQUIRED = ("desired_x", "desired_y", "desired_z", "commanded_x", "commanded_y", "commanded_z")
JOINTS = ("j1", "j2", "j3", "j4")
PLANE = "plane"


def read_points_csv(path: str | Path) -> GatheredPoints:
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise FileFormatError(path, "(file)", f"cannot be read: {exc}", "check the path and the encoding (UTF-8)") from None
    reader = csv.reader(text.splitlines())
    try:
        header = [h.strip() for h in next(reader)]
    except StopIteration:
        raise FileFormatError(path, "header", "the file is empty", f"the first line must name the columns {', '.join(REQUIRED)}") from None
    missing = [c for c in REQUIRED if c not in header]
    if missing:
        raise FileFormatError(path, "header", f"missing column(s) {', '.join(missing)}",
                              f"the first line must name the columns {', '.join(REQUIRED)}")
    unknown = [h for h in header if h not in (*REQUIRED, *JOINTS, PLANE)]
    if unknown:
        raise FileFormatError(path, "header", f"unknown column(s) {', '.join(unknown)}")
    if len(set(header)) != len(header):
        raise FileFormatError(path, "header", "a column is named twice")
    has_joints = any(j in header for j in JOINTS)
    if has_joints and not all(j in header for j in JOINTS):
        raise FileFormatError(path, "header", "give all of j1, j2, j3, j4 or none")
    col = {h: k for k, h in enumerate(header)}
    rows, joints, planes, lines, problems = [], [], [], [], []
    for line_no, row in enumerate(reader, start=2):
        if not any(cell.strip() for cell in row):
            continue
        if len(row) != len(header):
            problems.append(f"line {line_no}: {len(row)} fields, expected {len(header)}")
            continue
        try:
            rows.append([_number(row[col[c]], c) for c in REQUIRED])
            if has_joints:
                joints.append([_number(row[col[j]], j) for j in JOINTS])
            if PLANE in col:
                planes.append(_integer(row[col[PLANE]]))
            lines.append(line_no)
        except ValueError as exc:
            problems.append(f"line {line_no}: {exc}")
            for lst in (rows, joints, planes):
                del lst[len(lines):]
    if problems:
        more = f" (and {len(problems) - 5} more)" if len(problems) > 5 else ""
        raise FileFormatError(path, "rows", "; ".join(problems[:5]) + more, "fix those rows and fit again")
    if not rows:
        raise FileFormatError(path, "rows", "no data rows", "add one row per measured point")
    a = np.array(rows, dtype=float)
    return GatheredPoints(a[:, :3], a[:, 3:], np.array(joints) if has_joints else None,
                          np.array(planes, dtype=int) if PLANE in col else None, np.array(lines))


def write_points_csv(path: str | Path, points: GatheredPoints) -> None:
    header = list(REQUIRED)
    if points.joints_deg is not None:
        header += JOINTS
    if points.plane is not None:
        header.append(PLANE)
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for k in range(len(points.desired_mm)):
            row = [repr(float(v)) for v in (*points.desired_mm[k], *points.commanded_mm[k])]
            if points.joints_deg is not None:
                row += [repr(float(v)) for v in points.joints_deg[k]]
            if points.plane is not None:
                row.append(str(int(points.plane[k])))
            w.writerow(row)


def _number(text: str, column: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise ValueError(f"{column} = {text.strip()!r} is not a number") from None
    if not math.isfinite(v):
        raise ValueError(f"{column} = {text.strip()!r} is not finite")
    return v


def _integer(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise ValueError(f"plane = {text.strip()!r} is not an integer") from None
