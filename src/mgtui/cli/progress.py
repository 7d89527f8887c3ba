"""Progress on stderr for long CLI work: one rewritten line on a terminal, sparse lines otherwise."""

from __future__ import annotations

import sys

from mgtui.procedures.job import Progress
from mgtui.report import format_eta


class StderrProgress:
    def __init__(self, label: str, stream=None, every_percent: int = 10) -> None:
        self.label = label
        self.stream = stream or sys.stderr
        self.tty = self.stream.isatty()
        self.every = every_percent
        self._last_bucket = -1

    def __call__(self, p: Progress) -> None:
        pct = 100 * p.done // max(p.total, 1)
        line = f"{self.label}: {p.done}/{p.total} ({pct}%) {format_eta(p.eta_s)} — {p.message}"
        if self.tty:
            getattr(self.stream, "controls", self.stream).write("\r\x1b[K")   # past cli.TerminalText
            self.stream.write(line[:200])
            if p.done >= p.total:
                self.stream.write("\n")
        elif pct // self.every != self._last_bucket or p.done >= p.total:
            self._last_bucket = pct // self.every
            self.stream.write(line + "\n")
        self.stream.flush()
