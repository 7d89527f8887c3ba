"""The app's own widgets: plain text and a plain log (no markup, no control character reaches the
terminal: names come from files anyone can edit), the step bar, the error heat map, the camera's view."""

from __future__ import annotations

import math

import numpy as np
from rich.text import Text
from textual.widgets import RichLog, Static

from mgtui.devices.protocols import DotMeasurement
from mgtui.escaping import terminal
from mgtui.procedures import verdicts

UNTICKED = ("jog", "export", "verify")
"""Steps used whenever needed, never "done": the bar does not point at them as next."""
MARK_STYLES = {verdicts.PASS: "#00ff00", verdicts.WARN: "#ffff00", verdicts.FAIL: "#ff0000"}
"""As colours, not ANSI names: the theme turns a named yellow orange, which a 16-colour terminal shows
red like a failure; these come down to bright green, yellow and red there."""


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
        marks = [getattr(state.get(name), "mark", "") for name, _ in steps]
        spaced = sum(len(label) + len(m) for (_, label), m in zip(steps, marks)) + len(steps) - 1
        roomy = spaced <= (self.size.width or 80)                   # else a mark parts two labels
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
            if k < len(steps) - 1 and (roomy or not mark):
                line.append(" ")
        self.update(line)


class Heatmap(Static):
    """The gathered corrections (commanded − desired) of one plane as cells, one axis at a time on one
    scale shared by x, y and z, so the axes compare at a glance (the total on its own, 0 to its largest).
    A cell's glyph says its size in quarters of the scale (░ ▒ ▓ █) and its colour its sign (blue −,
    red +), so the map and its legend read the same in 16 colours or none."""

    DEFAULT_CSS = "Heatmap { height: auto; }"
    AXES = ("total", "x", "y", "z")

    def show(self, cols: int, rows: int, points: list, axis: str) -> None:
        """`points`: (plane, (col, row), correction xyz) of one plane."""
        self.update(heat_text(cols, rows, points, axis))


def heat_text(cols: int, rows: int, points: list, axis: str) -> Text:
    """The map of `points` (as `Heatmap.show`'s) for one axis, its legend beside the first row."""
    if not points:
        return Text("the map fills in as the dots are gathered", style="dim")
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
                glyph, colour = _cell(v / scale)
                text.append(glyph * 2, style=colour)
        if row == 0:
            text.append_text(_legend(axis, scale))
        elif row == 1:
            text.append(" one scale for x, y, z" if axis != "total" else " the total on its own")
        elif row == 2:
            text.append(" a: next axis")
    return text


SHADES = "░▒▓█"
"""A cell's size in quarters of the scale."""
NEGATIVE, POSITIVE = "#5c5cff", "#ff0000"
"""Blue and red that come down to bright blue and bright red in 16 colours (named ANSI colours go
through the theme, which turned red into magenta)."""


def _cell(u: float) -> tuple[str, str]:
    """-1…1 → (glyph for |u| in quarters, blue below 0, red above)."""
    level = min(len(SHADES), max(1, math.ceil(abs(u) * len(SHADES) - 1e-9)))
    return SHADES[level - 1], NEGATIVE if u < 0 else POSITIVE


def _legend(axis: str, scale_mm: float) -> Text:
    """` x −0.52 █▓▒░░▒▓█ +0.52 mm` (the total: ` total 0 ░▒▓█ 0.52 mm`)."""
    text = Text(f" {axis} ")
    if axis == "total":
        text.append("0 ")
        text.append(SHADES, style=POSITIVE)
        text.append(f" {scale_mm:.2f} mm")
        return text
    text.append(f"{-scale_mm:+.2f} ")
    text.append(SHADES[::-1], style=NEGATIVE)
    text.append(SHADES, style=POSITIVE)
    text.append(f" {scale_mm:+.2f} mm")
    return text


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
