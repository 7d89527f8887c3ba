"""The CSV files mgtui reads and writes, strictly: numbers as `core.numbers` reads them, a header
recognised by its names (never guessed from a cell that is not a number), bad rows named by line.

Points CSV: desired and commanded TCP positions, for data gathered by other means.
Columns (mm, base frame): desired_x, desired_y, desired_z, commanded_x, commanded_y,
commanded_z; optional j1, j2, j3, j4 (degrees, the controller's joints at the commanded
pose) and plane (an integer label). `commanded` is what had to be sent for the TCP to
arrive at `desired`.

Points to correct (`apply --csv`): x,y,z rows, or a first line naming the columns x, y, z and
optionally name (desired_x, desired_y, desired_z are taken for x, y, z).
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

from mgtui.core.dataset import GatheredPoints
from mgtui.core.numbers import parse_integer, parse_position
from mgtui.errors import FileFormatError
from mgtui.storage.atomic import write_text_atomic
from mgtui.storage.documents import read_text

REQUIRED = ("desired_x", "desired_y", "desired_z", "commanded_x", "commanded_y", "commanded_z")
JOINTS = ("j1", "j2", "j3", "j4")
PLANE = "plane"


def _csv_rows(path: Path) -> list[tuple[int, list[str]]]:
    """(line number, cells) for every row of the CSV at `path`; a row csv cannot read is named."""
    reader = csv.reader(io.StringIO(read_text(path), newline=""))
    rows = []
    try:
        for row in reader:
            rows.append((reader.line_num, row))
    except csv.Error as exc:
        raise FileFormatError(path, f"line {reader.line_num}", f"not readable as CSV: {exc}") from None
    return rows


def read_points_csv(path: str | Path) -> GatheredPoints:
    path = Path(path)
    every = _csv_rows(path)
    if not every:
        raise FileFormatError(path, "header", "the file is empty",
                              f"the first line must name the columns {', '.join(REQUIRED)}")
    header = [h.strip() for h in every[0][1]]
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
    for line_no, row in every[1:]:
        if not any(cell.strip() for cell in row):
            continue
        if len(row) != len(header):
            problems.append(f"line {line_no}: {len(row)} fields, expected {len(header)}")
            continue
        try:
            rows.append([_cell(row[col[c]], c, parse_position) for c in REQUIRED])
            if has_joints:
                joints.append([_cell(row[col[j]], j, parse_position) for j in JOINTS])
            if PLANE in col:
                planes.append(_cell(row[col[PLANE]], PLANE, parse_integer))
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


def _cell(text: str, column: str, parse):
    try:
        return parse(text)
    except ValueError as exc:
        raise ValueError(f"{column}: {exc}") from None


def write_points_csv(path: str | Path, points: GatheredPoints, replace: bool = False) -> Path:
    """Write `points` (whole, or not at all; over an existing file only with `replace`) as a points
    CSV that `read_points_csv` reads back."""
    header = list(REQUIRED)
    if points.joints_deg is not None:
        header += JOINTS
    if points.plane is not None:
        header.append(PLANE)
    rows = [header]
    for k in range(len(points.desired_mm)):
        row = [repr(float(v)) for v in (*points.desired_mm[k], *points.commanded_mm[k])]
        if points.joints_deg is not None:
            row += [repr(float(v)) for v in points.joints_deg[k]]
        if points.plane is not None:
            row.append(str(int(points.plane[k])))
        rows.append(row)
    return write_text_atomic(path, csv_lines(rows), read_points_csv, replace)


def csv_lines(rows: list[list[str]]) -> str:
    """`rows` as CSV text, each cell quoted where it needs it (text cells go through escaping.csv_text)."""
    out = io.StringIO()
    csv.writer(out, lineterminator="\n").writerows(rows)
    return out.getvalue()


XYZ_NAMES = {"x": "x", "y": "y", "z": "z", "desired_x": "x", "desired_y": "y", "desired_z": "z", "name": "name"}
"""The column names `read_xyz_csv` recognises in a header, and what each is."""


def read_xyz_csv(path: str | Path) -> list[tuple[int, str, tuple[float, float, float]]]:
    """(line number, name or "", (x, y, z) mm) for each row of a CSV of points to correct."""
    path = Path(path)
    rows = [(n, row) for n, row in _csv_rows(path) if any(cell.strip() for cell in row)]
    if not rows:
        raise FileFormatError(path, "rows", "no points", "give one x,y,z row per point")
    header = [cell.strip().lower() for cell in rows[0][1]]
    if all(cell in XYZ_NAMES for cell in header):
        named = [XYZ_NAMES[cell] for cell in header]
        if sorted(named) not in (["x", "y", "z"], ["name", "x", "y", "z"]):
            raise FileFormatError(path, f"line {rows[0][0]}", f"the header {','.join(header)!r} must name x, y and "
                                  "z once each (and name at most once)")
        col = {what: k for k, what in enumerate(named)}
        rows = rows[1:]
    else:
        col = {"x": 0, "y": 1, "z": 2}
    columns = ",".join(sorted(col, key=col.get))
    out = []
    for n, row in rows:
        if len(row) != len(col):
            raise FileFormatError(path, f"line {n}", f"{len(row)} fields where {len(col)} ({columns}) were due")
        try:
            xyz = tuple(parse_position(row[col[a]]) for a in "xyz")
        except ValueError as exc:
            raise FileFormatError(path, f"line {n}", f"expected {columns} in mm: {exc}", "a first line of "
                                  "column names names x, y, z and optionally name, and nothing else") from None
        out.append((n, row[col["name"]].strip() if "name" in col else "", xyz))
    if not out:
        raise FileFormatError(path, "rows", "no points under the header", "give one row per point")
    return out
