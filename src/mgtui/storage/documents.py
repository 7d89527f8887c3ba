"""Reading the JSON, TOML and text files mgtui takes in, bounded, each problem a FileFormatError.

One place decides what a readable file is: UTF-8 (a byte-order mark allowed) or UTF-16 with its
byte-order mark (what spreadsheets save as "Unicode text"); JSON without NaN or Infinity; nesting at
most MAX_DEPTH deep (a deeper file is refused by name, never a RecursionError); every number a
float can hold (10**400 is refused where it is found, not as an OverflowError later).
"""

from __future__ import annotations

import codecs
import json
import os
import stat
from pathlib import Path

import tomllib

from mgtui.core.numbers import is_finite_number
from mgtui.errors import FileFormatError

MAX_DEPTH = 16
"""Deepest nesting of lists and tables any mgtui file has (a profile's weights are 6 deep)."""


def read_bytes(path: str | Path) -> bytes:
    """The bytes of the plain file `path` (a pipe, a device or a socket is refused unread: reading
    one could wait for ever or never end)."""
    path = Path(path)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    except FileNotFoundError:
        raise FileFormatError(path, "(file)", "not found", "check the path") from None
    except IsADirectoryError:
        raise FileFormatError(path, "(file)", "is a folder, not a file", "give the file's path") from None
    except OSError as exc:
        raise FileFormatError(path, "(file)", f"cannot be read: {exc.strerror}", "check the path and its "
                              "permissions") from None
    try:
        mode = os.fstat(fd).st_mode
        if stat.S_ISDIR(mode):
            raise FileFormatError(path, "(file)", "is a folder, not a file", "give the file's path")
        if not stat.S_ISREG(mode):
            kind = "a pipe" if stat.S_ISFIFO(mode) else "a socket" if stat.S_ISSOCK(mode) else "a device"
            raise FileFormatError(path, "(file)", f"is {kind}, not a file", "give the path of a plain file")
        with os.fdopen(fd, "rb", closefd=False) as f:
            return f.read()
    except OSError as exc:
        raise FileFormatError(path, "(file)", f"cannot be read: {exc.strerror}", "check the path and its "
                              "permissions") from None
    finally:
        os.close(fd)


def read_text(path: str | Path) -> str:
    """The text of the plain file `path`: UTF-8, or UTF-16 with a byte-order mark."""
    path = Path(path)
    raw = read_bytes(path)
    try:
        if raw.startswith((codecs.BOM_UTF16_LE, codecs.BOM_UTF16_BE)):
            return raw.decode("utf-16")
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise FileFormatError(path, "(file)", f"not UTF-8 text (byte {exc.start}: {raw[exc.start:exc.start + 1]!r})",
                              "save it as UTF-8 (or UTF-16 with a byte-order mark)") from None


def _no_constant(name: str):
    raise ValueError(f"{name} is not a JSON number")


def parse_json(text: str, path: str | Path, field: str = "(file)"):
    """`text` as JSON, bounded (see the module's docstring)."""
    try:
        doc = json.loads(text, parse_constant=_no_constant, object_pairs_hook=_no_duplicate_keys)
    except RecursionError:
        raise FileFormatError(path, field, f"nested deeper than {MAX_DEPTH} levels") from None
    except ValueError as exc:                        # JSONDecodeError, NaN, an integer of over 4300 digits
        why = "an integer of over 4300 digits" if "int_max_str_digits" in str(exc) else str(exc)
        raise FileFormatError(path, field, f"not valid JSON: {why}") from None
    check_plain(doc, path, field)
    return doc


def _no_duplicate_keys(pairs: list[tuple[str, object]]) -> dict:
    """A JSON object, refused when a key comes twice (which value was meant cannot be told)."""
    doc: dict = {}
    for key, value in pairs:
        if key in doc:
            raise ValueError(f"the key {key!r:.60} comes twice in one object")
        doc[key] = value
    return doc


def load_json(path: str | Path):
    return parse_json(read_text(path), path)


def load_toml(path: str | Path) -> dict:
    text = read_text(path)
    try:
        doc = tomllib.loads(text)
    except RecursionError:
        raise FileFormatError(path, "(file)", f"nested deeper than {MAX_DEPTH} levels") from None
    except (tomllib.TOMLDecodeError, ValueError) as exc:
        why = "an integer of over 4300 digits" if "int_max_str_digits" in str(exc) else str(exc)
        raise FileFormatError(path, "(file)", f"not valid TOML: {why}") from None
    check_plain(doc, path, "(file)")
    return doc


def check_plain(doc, path: str | Path, field: str) -> None:
    """Only text, numbers, booleans, lists and tables (no TOML dates, no integer beyond a float's
    range), nested at most MAX_DEPTH deep; a refusal names where. Finite floats are each field's check."""
    stack = [(doc, "", 0)]
    while stack:
        node, where, depth = stack.pop()
        at = field if not where else where if field == "(file)" else f"{field}: {where}"
        if depth > MAX_DEPTH:
            raise FileFormatError(path, at, f"nested deeper than {MAX_DEPTH} levels")
        if isinstance(node, dict):
            stack.extend((v, f"{where}.{k}" if where else str(k), depth + 1) for k, v in node.items())
        elif isinstance(node, list):
            if all(type(v) in (float, str, bool) for v in node):   # a row of plain values needs no visit each
                continue
            stack.extend((v, f"{where}[{k}]", depth + 1) for k, v in enumerate(node))
        elif isinstance(node, int) and not isinstance(node, bool):
            if not is_finite_number(node):
                raise FileFormatError(path, at, f"a {len(str(abs(node)))}-digit integer, too large for any value "
                                      "mgtui reads")
        elif not isinstance(node, (str, bool, float)) and node is not None:
            raise FileFormatError(path, at, f"a {type(node).__name__} ({node}); mgtui files hold text, numbers, "
                                  "lists and tables", "dates are written in quotes")
