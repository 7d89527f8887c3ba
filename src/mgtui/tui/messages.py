"""Messages thread workers post to the app; workers never touch widgets."""

from __future__ import annotations

from textual.message import Message

from mgtui.procedures.job import Progress


class CellOpened(Message):
    def __init__(self, text: str) -> None:
        super().__init__()
        self.text = text


class SessionReady(Message):
    def __init__(self, summary: str, points: int, total: int) -> None:
        super().__init__()
        self.summary = summary
        self.points = points
        self.total = total


class WorkProgress(Message):
    """Coalescing: a queued report is replaced by a newer one."""

    def __init__(self, progress: Progress) -> None:
        super().__init__()
        self.progress = progress

    def can_replace(self, message: Message) -> bool:
        return isinstance(message, WorkProgress)


class LogLine(Message):
    def __init__(self, text: str) -> None:
        super().__init__()
        self.text = text


class Tables(Message):
    """Result tables: title → rows of (label, total, x, y, z)."""

    def __init__(self, tables: dict[str, list[tuple[str, ...]]]) -> None:
        super().__init__()
        self.tables = tables


class WorkFailed(Message):
    def __init__(self, title: str, text: str) -> None:
        super().__init__()
        self.title = title
        self.text = text


class WorkFinished(Message):
    def __init__(self, text: str) -> None:
        super().__init__()
        self.text = text
