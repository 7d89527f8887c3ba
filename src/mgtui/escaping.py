"""Text that crosses into another language, each through its one function (layer 0, like errors).

Names (of profiles, sessions, tests, robots) come from people and from files anyone can edit; they
reach Lua the controller runs, HTML a browser opens, CSV a spreadsheet opens and the terminal a
technician reads. Nothing else in mgtui builds code, markup or terminal output out of such text:

- `lua_string`, `lua_comment`: a Lua literal; the text of a one-line Lua comment;
- `html_text`: HTML text or a quoted attribute's value;
- `csv_text`: a CSV cell a spreadsheet will not run as a formula;
- `terminal`: text for a terminal, with no control sequence in it; `one_line`: a name or path
  within one line of a message (no line break either, so no line can be forged);
- `plot_text`: a title or label matplotlib draws as it is (no mathtext);
- `file_name`: a name that becomes a file name, refused unless it is one plain name.
"""

from __future__ import annotations

import html
import unicodedata

from mgtui.errors import MgtuiError

_BIDI = frozenset("\u061c\u200e\u200f\u202a\u202b\u202c\u202d\u202e\u2066\u2067\u2068\u2069")
"""Bidirectional controls: they reorder what a reader sees (the "Trojan Source" trick)."""

FILE_NAME_MAX = 80
"""The longest name mgtui turns into a file name (characters)."""


def _is_control(c: str) -> bool:
    """C0, DEL, C1, line and paragraph separators, bidirectional controls."""
    return unicodedata.category(c) in ("Cc", "Zl", "Zp") or c in _BIDI


def _visible(c: str) -> str:
    return f"\\x{ord(c):02x}" if ord(c) < 0x100 else f"\\u{ord(c):04x}"


def terminal(text: str, keep_newlines: bool = True) -> str:
    """`text` with every control character (ESC, CR, BEL, C1, bidirectional marks…) shown as an escape
    such as `\\x1b`: nothing in it can move the cursor, clear the screen or set the clipboard.
    Newlines and tabs stay when `keep_newlines`."""
    kept = "\n\t" if keep_newlines else ""
    return "".join(_visible(c) if _is_control(c) and c not in kept else c for c in text)


def one_line(text: object) -> str:
    """A name or path as it is shown inside one line: `terminal` without newlines or tabs."""
    return terminal(str(text), keep_newlines=False)


def lua_string(text: str) -> str:
    """A Lua string literal of `text` for every Lua from 5.1 on: printable ASCII as it is, quotes,
    backslashes and every other byte (UTF-8 included) as decimal escapes."""
    return '"' + "".join(c if " " <= c <= "~" and c not in '"\\' else "".join(f"\\{b:03d}" for b in c.encode())
                         for c in text) + '"'


def lua_comment(text: str) -> str:
    """`text` made safe to follow `-- ` on one line, ASCII only: a line break (Lua ends a comment at CR
    or LF), any other control character and anything beyond ASCII are shown as escapes (`\\x0a`)."""
    return "".join(c if " " <= c <= "~" else _visible(c) for c in text)


def html_text(text: str) -> str:
    """`text` for HTML, in an element or a double- or single-quoted attribute; control characters
    (not allowed in HTML) shown as escapes."""
    return html.escape(terminal(text), quote=True)


def csv_text(text: str) -> str:
    """A CSV cell's text a spreadsheet shows as text: one that starts like a formula (=, +, -, @) gets
    a leading apostrophe; control characters (tab, CR, LF…) are shown as escapes. The csv module quotes it."""
    shown = terminal(text, keep_newlines=False)
    return "'" + shown if shown[:1] in ("=", "+", "-", "@") else shown


def plot_text(text: str) -> str:
    """`text` for a matplotlib title or label: control characters shown as escapes, `$` escaped so
    it is drawn, not parsed as mathtext (an unmatched `$` would stop the picture)."""
    return terminal(text, keep_newlines=False).replace("$", r"\$")


def file_name(name: str, what: str) -> str:
    """`name` if it can be a file name as it is: one plain name, no separator, not `.` or `..`, no
    control character, not hidden, at most FILE_NAME_MAX characters; else a named refusal."""
    problem = None
    if not name.strip():
        problem = "it is empty"
    elif len(name) > FILE_NAME_MAX:
        problem = f"it is {len(name)} characters long (at most {FILE_NAME_MAX})"
    elif any(_is_control(c) for c in name):
        problem = "it has a control character in it"
    elif "/" in name or "\\" in name or "\0" in name:
        problem = "it has a / or \\ in it"
    elif name.startswith(".") or name != name.strip():
        problem = "it starts with a dot or a space, or ends with a space"
    if problem is not None:
        raise MgtuiError(f"{what} {terminal(repr(name))} cannot name a file: {problem}",
                         "give a plain name: letters, digits, - _ and spaces, no / or leading dot")
    return name
