"""Modal dialogs: an error that says what to do, a yes/no question, the help of a screen."""

from __future__ import annotations

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Vertical, VerticalScroll
from textual.screen import ModalScreen
from textual.widgets import Label, Static

from mgtui.escaping import terminal
from mgtui.tui.widgets import PlainText


class ErrorDialog(ModalScreen[None]):
    """Shows what happened and what to do; Enter or Esc closes it."""

    BINDINGS = [Binding("escape", "close", "Close"), Binding("enter", "close", "Close")]
    DEFAULT_CSS = """
    ErrorDialog { align: center middle; }
    ErrorDialog > Vertical { width: 72; height: auto; max-height: 20; border: thick $error;
                             background: $surface; padding: 1 2; }
    ErrorDialog #title { text-style: bold; color: $error; }
    """

    def __init__(self, title: str, text: str) -> None:
        super().__init__()
        self._title = title
        self._text = text

    def compose(self) -> ComposeResult:
        with Vertical():
            yield Label(terminal(f"✗ {self._title}"), id="title", markup=False)
            yield PlainText(self._text, id="text")
            yield Label("Enter or Esc to close", id="hint")

    def action_close(self) -> None:
        self.dismiss(None)


class ConfirmDialog(ModalScreen[bool]):
    """A yes/no question: y or Enter for yes, n or Esc for no."""

    BINDINGS = [Binding("y", "answer(True)", "Yes"), Binding("enter", "answer(True)", "Yes", show=False),
                Binding("n", "answer(False)", "No"), Binding("escape", "answer(False)", "No", show=False)]
    DEFAULT_CSS = """
    ConfirmDialog { align: center middle; }
    ConfirmDialog > Vertical { width: 64; height: auto; border: thick $warning; background: $surface; padding: 1 2; }
    """

    def __init__(self, question: str) -> None:
        super().__init__()
        self._question = question

    def compose(self) -> ComposeResult:
        with Vertical():
            yield PlainText(self._question)
            yield Label("y yes · n no")

    def action_answer(self, yes: bool) -> None:
        self.dismiss(yes)


def reflow(text: str) -> str:
    """Paragraphs joined into single lines (the dialog wraps them to its width); indented lines
    (lists of keys) kept as they are."""
    out: list[str] = []
    for line in text.splitlines():
        if line.strip() and not line.startswith(" ") and out and out[-1].strip() and not out[-1].startswith(" "):
            out[-1] += " " + line.strip()
        else:
            out.append(line)
    return "\n".join(out)


class HelpDialog(ModalScreen[None]):
    """A screen's help: what the step does, its figures and its keys. Esc, Enter or F1 closes it."""

    BINDINGS = [Binding("escape", "close", "Close"), Binding("enter", "close", "Close", show=False),
                Binding("f1", "close", "Close", show=False), Binding("question_mark", "close", show=False)]
    DEFAULT_CSS = """
    HelpDialog { align: center middle; }
    HelpDialog > Vertical { width: 76; height: 90%; border: thick $primary; background: $surface; padding: 0 1; }
    HelpDialog #help-title { text-style: bold; }
    HelpDialog VerticalScroll { height: 1fr; }
    """

    def __init__(self, title: str, text: str, flow: bool = True) -> None:
        """`flow`: paragraphs joined into lines the dialog wraps (help text); else shown as written."""
        super().__init__()
        self._title, self._text = title, reflow(text) if flow else text

    def compose(self) -> ComposeResult:
        with Vertical():
            yield Label(self._title, id="help-title")
            with VerticalScroll():
                yield Static(self._text, markup=False)
            yield Label("Esc closes · ↑↓ scroll · F2 or = on any step: the overview")

    def action_close(self) -> None:
        self.dismiss(None)
