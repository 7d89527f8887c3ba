"""The app's own widgets: plain text and a plain log (no markup, no control character reaches the
terminal: names come from files anyone can edit), the step bar, the error heat map, the camera's view."""

from __future__ import annotations

import math

import numpy as np
from rich.style import Style
from rich.text import Text
from textual.widgets import RichLog, Static

from mgtui.devices.protocols import DotMeasurement
from mgtui.escaping import terminal
from mgtui.procedures import verdicts

UNTICKED = ("jog", "export", "verify")
"""Steps used whenever needed, never "done": the bar does not point at them as next."""
MARK_STYLES = {verdicts.PASS: "green", verdicts.WARN: "yellow", verdicts.FAIL: "red"}


class PlainText(Static):
    """Text shown as it is: never read as markup, every control character shown as an escape."""

    def __init__(self, text: str = "", **kwargs) -> None:
        super().__init__(terminal(text), markup=False, **kwargs)

    def update(self, content="") -> None:
        super().update(terminal(content) if isinstance(content, str) else content)


class PlainLog(RichLog):
    """A log whose lines are shown as they are (see PlainText)."""

    def __init__(self, **kwargs) -> None:
        super().__init__(markup=False, **kwargs)

    def write(self, content, *args, **kwargs):
        return super().write(terminal(content) if isinstance(content, str) else content, *args, **kwargs)


def plain_cell(text: str) -> Text:
    """A table cell shown as it is (a str cell is read as markup)."""
    return Text(terminal(text, keep_newlines=False))


class StepBar(Static):
    """Every step on one line: done ones ticked, the current one highlighted, the next one marked."""

    DEFAULT_CSS = "StepBar { height: 1; background: $panel; }"

    def show(self, steps: list[tuple[str, str]], current: str, state: dict) -> None:
        """`steps`: (name, label) in order; `state`: name → StepState (its verdict mark)."""
        todo = [n for n, _ in steps if n not in UNTICKED and not getattr(state.get(n), "done", False)]
        following = next((n for n in todo if n != current), None)
        line = Text()
        for k, (name, label) in enumerate(steps):
            mark = getattr(state.get(name), "mark", "")
            if name == current:
                style = "bold reverse"
            elif name == following:
                style = "bold underline"
            elif mark:
                style = MARK_STYLES[mark]
            else:
                style = "dim" if name in UNTICKED else ""
            line.append(label + mark, style=style)
            if k < len(steps) - 1:
                line.append(" ")
        self.update(line)


class Heatmap(Static):
    """The gathered corrections (commanded − desired) of one plane as coloured cells, one axis at a
    time on one scale shared by x, y and z, so the axes compare at a glance (the total on its own,
    0 to its largest)."""

    DEFAULT_CSS = "Heatmap { height: auto; }"
    AXES = ("total", "x", "y", "z")

    def show(self, cols: int, rows: int, points: list, axis: str) -> None:
        """`points`: (plane, (col, row), correction xyz) of one plane."""
        if not points:
            self.update(Text("the map fills in as the dots are gathered", style="dim"))
            return
        c = np.array([p[2] for p in points])
        values = np.linalg.norm(c, axis=1) if axis == "total" else c[:, "xyz".index(axis)]
        scale = float(values.max() if axis == "total" else np.abs(c).max()) or 1.0
        grid: dict = {p[1]: v for p, v in zip(points, values)}
        text = Text()
        for row in range(rows):
            if row:
                text.append("\n")
            for col in range(cols):
                v = grid.get((col, row))
                if v is None:
                    text.append("· ", style="dim")
                else:
                    text.append("██", style=Style(color=_colour(v / scale, axis == "total")))
            if row == 0:
                text.append(f" {axis} {'0' if axis == 'total' else f'{-scale:+.2f}'}…{scale:+.2f} mm")
            elif row == 1:
                text.append(" one scale for x, y, z")
            elif row == 2:
                text.append(" a: next axis")
        self.update(text)


def _colour(u: float, sequential: bool) -> str:
    """-1…1 → blue…white…red (0…1 → white…red for the total)."""
    u = max(-1.0, min(1.0, u))
    if sequential or u >= 0:
        return f"rgb({255},{int(255 * (1 - abs(u)))},{int(255 * (1 - abs(u)))})"
    return f"rgb({int(255 * (1 + u))},{int(255 * (1 + u))},255)"


def dot_view(m: DotMeasurement | None, verdict: str, dot_radius_mm: float = 3.0) -> Text:
    """The dot under the camera drawn around the image centre (+): ±6 mm across, ±4 mm down."""
    width, height, sx, sy = 31, 9, 0.4, 0.9
    cells = [[" "] * width for _ in range(height)]
    cx, cy = width // 2, height // 2
    for x in range(width):
        cells[cy][x] = "─"
    for y in range(height):
        cells[y][cx] = "│"
    cells[cy][cx] = "┼"
    if m is not None:
        for k in range(72):
            a = 2 * math.pi * k / 72
            x = cx + round((m.dx_mm + dot_radius_mm * math.cos(a)) / sx)
            y = cy - round((m.dy_mm + dot_radius_mm * math.sin(a)) / sy)
            if 0 <= x < width and 0 <= y < height:
                cells[y][x] = "●"
    text = Text("\n".join("".join(r) for r in cells) + "\n")
    text.append(verdict)
    return text
