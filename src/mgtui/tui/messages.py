"""Messages thread workers post to their screen; workers never touch widgets."""

from __future__ import annotations

import threading

from textual.message import Message

from mgtui.procedures.job import Progress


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


class JobDone(Message):
    """A job's result in words, for the log."""

    def __init__(self, text: str) -> None:
        super().__init__()
        self.text = text


class Refresh(Message):
    """The bench changed: redraw what stands now (coalescing)."""

    def can_replace(self, message: Message) -> bool:
        return isinstance(message, Refresh)


class Question(Message):
    """The job asks the technician; it waits until `answered` is set (the answer on the person)."""

    def __init__(self, prompt: str, answered: threading.Event) -> None:
        super().__init__()
        self.prompt = prompt
        self.answered = answered
