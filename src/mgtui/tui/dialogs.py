"""Modal dialogs."""

from __future__ import annotations

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Vertical
from textual.screen import ModalScreen
from textual.widgets import Label, Static


class ErrorDialog(ModalScreen[None]):
    """Shows what happened and what to do; Enter or Esc closes it."""

    BINDINGS = [Binding("escape", "close", "Close"), Binding("enter", "close", "Close")]
    DEFAULT_CSS = """
    ErrorDialog { align: center middle; }
    ErrorDialog > Vertical { width: 70; height: auto; max-height: 20; border: thick $error;
                             background: $surface; padding: 1 2; }
    ErrorDialog #title { text-style: bold; color: $error; }
    """

    def __init__(self, title: str, text: str) -> None:
        super().__init__()
        self._title = title
        self._text = text

    def compose(self) -> ComposeResult:
        with Vertical():
            yield Label(f"✗ {self._title}", id="title")
            yield Static(self._text, id="text", markup=False)
            yield Label("Enter or Esc to close", id="hint")

    def action_close(self) -> None:
        self.dismiss(None)
