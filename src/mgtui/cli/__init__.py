"""The `mgtui` command: `mgtui --sim` opens the terminal app; subcommands work headless.

One module per family of commands (each registers its own); they parse, open the cell the
options name, run the steps of mgtui.procedures and print. Results go to stdout, progress to
stderr; any failure exits non-zero with one line. Everything printed passes `escaping.terminal`
(a name read from a file cannot drive the terminal), and SIGTERM stops a command as Ctrl-C does,
removing any output half-written.
"""

from __future__ import annotations

import argparse
import re
import signal
import sys
import threading
from pathlib import Path

from mgtui.cli import app, camera, comparator, data, deploy, devices, gathering, options
from mgtui.errors import Cancelled, MgtuiError
from mgtui.escaping import one_line, terminal
from mgtui.storage.atomic import os_error_text

STEP_NAMES = ("station", "jog", "orient", "tcp", "frame", "gather", "repeatability", "fit", "test", "comparator",
              "export", "verify")
"""The app's steps (tui/steps.py; listed here so `mgtui --help` does not load the app)."""
EXIT_FAILURE = 1
EXIT_CANCELLED = 130


class Terminated(BaseException):
    """A stopping signal arrived: unwinds like Ctrl-C, so every `finally` (robot stopped, temporaries
    removed) runs."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


STOPPING = (signal.SIGTERM, signal.SIGHUP, signal.SIGQUIT)
"""Stop the command as Ctrl-C does: kill's default, a closed terminal or SSH link, Ctrl-\\."""


class TerminalText:
    """A text stream whose writes pass `escaping.terminal`; `controls` is the stream itself, for the
    progress line's own cursor codes."""

    def __init__(self, stream) -> None:
        self.controls = stream

    def write(self, text: str) -> int:
        return self.controls.write(terminal(text))

    def __getattr__(self, name: str):
        return getattr(self.controls, name)


def _terminate(signum, frame) -> None:
    from mgtui.storage.atomic import remove_temporaries

    remove_temporaries()
    raise Terminated(signum)


class Parser(argparse.ArgumentParser):
    """argparse that takes `-35,0,-95` (a point, a tool) as a value, not an unknown option: plain
    argparse only lets a lone negative number through. No mgtui option starts with a digit."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = re.compile(r"^-\.?\d")


class CommandParser(Parser):
    """A command's parser: options and positionals in any order (`apply P --extrapolate 300,0,-20`;
    plain argparse stops taking points once an option has come between)."""

    _intermixing = False

    def parse_known_args(self, args=None, namespace=None):
        if self._intermixing:                     # parse_known_intermixed_args calls back in here
            return super().parse_known_args(args, namespace)
        self._intermixing = True
        try:
            return self.parse_known_intermixed_args(args, namespace)
        finally:
            self._intermixing = False


def build_parser() -> argparse.ArgumentParser:
    ap = Parser(prog="mgtui", description="Measure and compensate the absolute positioning "
                "error of a Dobot MG400 with a flange camera and a circle-grid board.")
    face = ap.add_mutually_exclusive_group()
    face.add_argument("--sim", action="store_true", help="open the terminal app on the built-in simulator")
    face.add_argument("--host", help="open the terminal app on the MG400 at this address (see --config)")
    ap.add_argument("--seed", type=options.whole(0), default=None, help="simulated robot (with --sim; default 0)")
    ap.add_argument("--session", type=Path, help="session directory to open or resume (default: the gathering in "
                    "./sessions written last, else a new one, made when a step first writes)")
    ap.add_argument("--camera", type=options.whole(0, 8), default=4, metavar="BINNING",
                    help="with --sim, a new session: measure from camera images rendered at this binning "
                         "(0 to 8, default 4; 1 is the full sensor, slower; 0 a direct probe, quick, but no camera "
                         "orientation or TCP steps)")
    ap.add_argument("--step", choices=STEP_NAMES, default="station", metavar="NAME",
                    help=f"open the app at this step: {', '.join(STEP_NAMES)} (default station)")
    options.add_station(ap)
    options.add_frame_dots(ap, "with --host, a new session: ")
    ap.set_defaults(run=app.run_app)
    sub = ap.add_subparsers(dest="command", metavar="COMMAND", parser_class=CommandParser)
    for family in (gathering, data, deploy, camera, comparator, devices):
        family.register(sub)
    return ap


def main(argv: list[str] | None = None) -> int:
    streams = sys.stdout, sys.stderr
    if not isinstance(sys.stdout, TerminalText):
        sys.stdout, sys.stderr = TerminalText(sys.stdout), TerminalText(sys.stderr)
    try:
        return _run(argv)
    finally:
        if sys.stdout is not None:
            sys.stdout, sys.stderr = streams


def _run(argv: list[str] | None) -> int:
    args = build_parser().parse_args(argv)
    handling = args.run is not app.run_app and threading.current_thread() is threading.main_thread()
    before = {sig: signal.signal(sig, _terminate) for sig in STOPPING} if handling else {}  # the app has its own
    try:
        return args.run(args)
    except Terminated as stop:
        print(f"mgtui: stopped ({signal.Signals(stop.signum).name}) — everything recorded is kept, nothing "
              "half-written is left", file=sys.stderr)
        return 128 + stop.signum
    except Cancelled as exc:
        print(f"mgtui: {one_line(exc)}", file=sys.stderr)
        return EXIT_CANCELLED
    except KeyboardInterrupt:
        print("mgtui: interrupted — everything recorded is kept and nothing half-written is left (a gathering "
              "resumes when the same command is run again)", file=sys.stderr)
        return EXIT_CANCELLED
    except BrokenPipeError:          # the reader (e.g. `| head`) has gone: nothing left to tell it
        sys.stdout = None
        return EXIT_FAILURE
    except MgtuiError as exc:
        print(f"mgtui: error: {one_line(exc)}", file=sys.stderr)
        return EXIT_FAILURE
    except OSError as exc:
        print(f"mgtui: error: {one_line(os_error_text(exc))}", file=sys.stderr)
        return EXIT_FAILURE
    except Exception as exc:  # noqa: BLE001 — no traceback reaches a technician
        print(f"mgtui: internal error (please report it): {type(exc).__name__}: {one_line(exc)}", file=sys.stderr)
        return EXIT_FAILURE
    finally:
        for sig, handler in before.items():
            signal.signal(sig, handler)
