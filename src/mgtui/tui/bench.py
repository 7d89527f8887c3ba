"""What the app works on, shared by every screen: the cell, the session, the profiles.

Opening, closing and every other device or file operation here is called from thread workers;
the screens read the in-memory state (`status`, `summary`) on the event loop.
"""

from __future__ import annotations

import os
import re
import threading
from dataclasses import replace
from pathlib import Path
from typing import NamedTuple

from mgtui.cell import BOARD, PLATE, Cell, Target, open_cell
from mgtui.commissioning import project_dir, verifications
from mgtui.devices.protocols import RobotState
from mgtui.errors import MgtuiError
from mgtui.escaping import one_line
from mgtui.procedures import orientation, repeatability, verdicts, verify
from mgtui.procedures.comparator import plan, teach_steps
from mgtui.procedures.job import Job, ProgressFn, no_progress
from mgtui.procedures.tcp import TCP_PLACES
from mgtui.runtime import load_profile
from mgtui.station import Station, load_station
from mgtui.storage.manifest import GatherSettings, RobotIdentity
from mgtui.storage.records import TRAIN, BoardLanding, Point, Reading, Repeat, TcpMeasured
from mgtui.storage.session import (
    JOURNAL,
    MANIFEST,
    Journal,
    Session,
    current_points,
    deleted_path,
    move_session,
    new_session_path,
)
from mgtui.tui.person import TuiPerson


class StepState(NamedTuple):
    mark: str = ""
    """The step's verdict mark (✓, ⚠ or ✗), or "" while it has none."""

    @property
    def done(self) -> bool:
        """Ended with a verdict to go on from (✓, or ⚠ with its reservation)."""
        return self.mark in (verdicts.PASS, verdicts.WARN)


class SessionInfo(NamedTuple):
    """One session directory, for the station screen's list."""

    path: Path
    robot: str
    holds: str


NOT_WRITTEN = "new: made when a step first writes"


class Workbench:
    def __init__(self, target: Target, station: Station, session_dir: Path, settings: GatherSettings,
                 person: TuiPerson, profiles_dir: Path) -> None:
        self.target, self.station, self.session_dir, self.settings = target, station, Path(session_dir), settings
        self._planned = settings
        """The plan a new session starts from (every dot, the planes given), whatever the last one typed."""
        self.person, self.profiles_dir = person, Path(profiles_dir)
        self.cell: Cell | None = None
        self.session: Session | None = None
        self.comparator_session: Session | None = None
        self.profile_path: Path | None = None
        """The profile the fit step wrote (tested and exported by the later steps)."""
        self.robot_state: RobotState | None = None
        """As last read (`look`), for the screens."""
        self.known_sessions: list[SessionInfo] = []
        self.comparator_on_disk: verdicts.Verdict | None = None
        """The dial test's verdict as its session on disk holds it (`look`), while it is not open."""
        self.fit_verdict: verdicts.Verdict | None = None
        """The written profile's verdict (held-out error against the repeatability)."""
        self.last_verification: tuple[Path, verify.Verdict] | None = None
        """The latest finished verification beside the gathering, as last looked for: its folder and findings."""
        self.last_verify: verdicts.Verdict | None = None
        """The verdict of the latest finished verification of this session's profile."""
        self.exported = False
        """Whether the profile's DobotStudio Pro project is written (`look`, and the export step)."""
        self.check_written = False
        """Whether its first-contact check project is written (its global.lua there)."""
        self.target_mm: float | None = station.board.target_mm or None
        """The gather step gathers to this checked mean error from a sparse lattice up (None: the plan)."""
        self._lock = threading.Lock()

    # --- in workers ---------------------------------------------------------------------------
    def open(self, fixture: str = BOARD, with_session: bool = True, create: bool = False) -> None:
        """Connect the cell (with `fixture` on the table) and open the gathering session through it,
        unless they are open and connected already. A session is made only when a step is about to
        write (`create`): opening the app, connecting or choosing a new name makes nothing on disk.
        A session that cannot be opened (a named error) leaves the cell connected: jogging
        (`with_session=False`) goes on without one."""
        with self._lock:
            if not (self.cell is not None and self.cell.fixture == fixture and self.cell.state().connected):
                self._close_all()
                self.cell = open_cell(self.target, self.station, fixture=fixture, person=self.person,
                                      new_gather=self.settings)
            if with_session and self.session is None and (create or self.session_on_disk()):
                self.session = self.cell.session(self.session_dir, "tui", gather=self.settings)
                if self.session.manifest.gather is None:            # a dial test opened from the list
                    self.session.close()
                    self.session = None
                    raise MgtuiError(f"{one_line(self.session_dir)}: a dial-test session, not a gathering",
                                     "open the gathering it belongs to (its name without -comparator)")

    def session_on_disk(self) -> bool:
        """Whether the gathering session exists (a folder with its manifest or journal)."""
        return (self.session_dir / MANIFEST).exists() or (self.session_dir / JOURNAL).exists()

    def use_session(self, path: Path) -> None:
        """Make `path` the gathering session (made on this cell when a step first writes, if it is new)."""
        with self._lock:
            self._close_all()
            self.session_dir = Path(path)
            self.profile_path = None                       # the new session's own, found by `look`
            self.settings = replace(self.settings, every=self._planned.every, planes_dz_mm=self._planned.planes_dz_mm)
            self.target_mm = self.station.board.target_mm or None
        self.open()

    def rename_session(self, path: Path, to: Path) -> None:
        """Rename the session at `path` and the folders the app keeps beside it (this one too:
        closed, renamed, opened again); one not written yet just takes the new name."""
        path, to = Path(path), Path(to)
        if path.absolute() == self.session_dir.absolute() and not self.session_on_disk():
            if os.path.lexists(to):
                raise MgtuiError(f"{one_line(to.name)}: already exists", "choose another name (nothing was changed)")
            self.use_session(to)
            return
        profile = self.profiles_dir / f"{path.name}.toml"
        if profile.exists():
            raise MgtuiError(f"{one_line(path.name)}: its profile {one_line(profile)} is named after it, and pallet "
                             "programs may load it by that name", "keep the name, or rename before fitting "
                             "(nothing was changed)")
        moves = [(c, to.with_name(to.name + c.name[len(path.name):])) for c in companions(path)]
        self._move_session(path, to, to, moves)

    def delete_session(self, path: Path) -> Path:
        """Set the session at `path`, and the folders the app keeps beside it, aside in the sessions
        folder's .deleted (nothing is destroyed); deleting this one leaves a new name to work on.
        Where it went."""
        aside = deleted_path(path)
        moves = [(c, deleted_path(c)) for c in companions(Path(path))]
        self._move_session(path, aside, new_session_path(self.session_dir.parent), moves)
        return aside

    def _move_session(self, path: Path, to: Path, then: Path, moves: list[tuple[Path, Path]]) -> None:
        """Move the session, then its companions (a dial test or verification is a session too; a
        report is a plain folder); every target is checked free before anything moves."""
        taken = [t for _, t in moves if os.path.lexists(t)]
        if taken:
            raise MgtuiError(f"{one_line(taken[0])}: already exists", "choose another name (nothing was changed)")
        with self._lock:
            current = Path(path).absolute() == self.session_dir.absolute()
            if current:
                self._close_all()
            try:
                move_session(path, to)
                for c, t in moves:
                    if (c / MANIFEST).exists() or (c / JOURNAL).exists():
                        move_session(c, t)
                    else:
                        t.parent.mkdir(exist_ok=True)
                        os.rename(c, t)
            finally:
                if current and not os.path.lexists(path):
                    self.session_dir = Path(then)
                    if Path(then) != Path(to):                  # deleted: the new name has no profile yet
                        self.profile_path = None
        if current:
            self.open()

    def use_target(self, target: Target) -> None:
        with self._lock:
            self._close_all()
            self.target = target
        self.open()

    def reload_station(self, path: Path | None = None) -> None:
        with self._lock:
            self._close_all()
            self.station = load_station(path or self.station.path or None)
            self.settings = self.station.gather_settings(camera_binning=self.settings.camera_binning)
        self.open()

    def comparator(self, manual: bool) -> Session:
        """The cell with the plate on the table, and the comparator session beside the gathering's."""
        target = replace(self.target, manual_dial=manual)
        if target != self.target:
            with self._lock:
                self._close_all()
                self.target = target
        self.open(PLATE)
        if self.comparator_session is None:
            self.comparator_session = self.cell.session(self.comparator_dir, "tui",
                                                        comparator=self.station.comparator_settings())
        return self.comparator_session

    @property
    def comparator_dir(self) -> Path:
        """The comparator test's session, beside the gathering's."""
        return self.session_dir.with_name(self.session_dir.name + "-comparator")

    def look(self) -> None:
        """Read the robot's state, list the sessions, find the session's profile if one was written."""
        self.robot_state = self.cell.state() if self.cell is not None else None
        self.known_sessions = self.sessions()
        if not self.session_on_disk():                 # the one worked on, before a step first writes it
            self.known_sessions.insert(0, SessionInfo(self.session_dir, "", NOT_WRITTEN))
        mine = self.profiles_dir / f"{self.session_dir.name}.toml"
        if self.profile_path is None and mine.exists():
            self.profile_path = mine
        self.exported = self.project_dir() is not None and (self.project_dir() / "global.lua").exists()
        self.check_written = self.project_dir() is not None and (self.project_dir("-check") / "global.lua").exists()
        profile = self._profile_on_disk()
        self.fit_verdict = verdicts.fit(profile, self.session) if profile is not None else None
        self.last_verification = self._verified_on_disk(profile)
        self.last_verify = verdicts.verified(self.last_verification[1]) if self.last_verification else None
        self.comparator_on_disk = None
        if self.comparator_session is None and (self.comparator_dir / MANIFEST).exists():
            try:
                with Session.read(self.comparator_dir) as s:
                    self.comparator_on_disk = verdicts.comparator(s)
            except MgtuiError:
                pass                                    # listed as unreadable with the sessions

    def project_dir(self, suffix: str = "") -> Path | None:
        """The profile's DobotStudio Pro project (`-check`: its first-contact check), beside it."""
        return project_dir(self.profile_path, suffix) if self.profile_path else None

    def verify_dir(self) -> Path:
        """A new verification's session: beside the gathering, one no run has used."""
        return new_session_path(self.session_dir.parent, f"{self.session_dir.name}-verify")

    def _profile_on_disk(self):
        """The session's profile as written (None: none, or one that does not read)."""
        if self.profile_path is None:
            return None
        try:
            return load_profile(self.profile_path)
        except MgtuiError:
            return None

    def _verified_on_disk(self, profile) -> tuple[Path, verify.Verdict] | None:
        """The latest finished verification beside the gathering, judged again with `profile`: its
        folder and what it found (None: none finished)."""
        if profile is None or not self.session_dir.parent.is_dir():
            return None
        for folder in reversed(verifications(self.session_dir, profile)):
            try:
                with Session.read(folder) as s:
                    found = verify.recorded(s, profile)
            except MgtuiError:
                continue
            if found is not None:
                return folder, found
        return None

    def comparator_holds(self) -> str | None:
        """What the comparator session on disk holds, as last listed (None: there is none)."""
        mine = self.comparator_dir.absolute()
        return next((s.holds for s in self.known_sessions if s.path.absolute() == mine), None)

    def reading(self) -> Journal:
        """The gathering session to read: the open one, else as it stands on disk (a folder this
        process may not write in still reads)."""
        return self.session if self.session is not None else Session.read(self.session_dir)

    def job(self, cancel: threading.Event | None = None, progress: ProgressFn = no_progress) -> Job:
        """A job on the gathering session, the board on the table."""
        if self.cell is None or self.cell.fixture != BOARD or self.session is None:
            self.open(BOARD, create=True)
        return Job(self.cell, self.session, cancel, progress)

    def sessions(self) -> list[SessionInfo]:
        """The session directories next to this one, newest first, with what each holds; one that
        cannot be read is listed as unreadable, saying why."""
        root = self.session_dir.parent
        found = []
        if root.is_dir():
            candidates = []
            for p in root.iterdir():
                try:
                    if (p / MANIFEST).exists() or (p / JOURNAL).exists():
                        candidates.append((p.stat().st_mtime, p))
                except OSError:                       # no permission to look inside: listed as unreadable
                    candidates.append((0.0, p))
            for _, d in sorted(candidates, key=lambda c: c[0], reverse=True):
                try:
                    with Session.read(d) as s:
                        found.append(SessionInfo(d, robot_short(s.manifest.robot), holds(s)))
                except MgtuiError as exc:
                    found.append(SessionInfo(d, "?", f"unreadable: {exc.what}"))
                except OSError as exc:
                    found.append(SessionInfo(d, "?", f"unreadable: {exc.strerror or exc}"))
        return found

    def close(self) -> None:
        with self._lock:
            self._close_all()

    def _close_all(self) -> None:
        """Sessions are opened through a cell (the simulator's is drawn from its session): both go."""
        if self.comparator_session is not None:            # its verdict stays in view once it is closed
            self.comparator_on_disk = verdicts.comparator(self.comparator_session)
        for s in (self.session, self.comparator_session):
            if s is not None:
                s.close()
        self.session = self.comparator_session = None
        if self.cell is not None:
            cell, self.cell = self.cell, None
            cell.close()

    # --- on the event loop (memory only) --------------------------------------------------------
    def status(self) -> dict[str, StepState]:
        """Every step's mark, from what the sessions hold (the same after a restart)."""
        s = self.session
        out = {"station": StepState(verdicts.PASS if self.cell is not None else "")}   # a session is then ready
        if s is None or s.manifest.gather is None:
            return out
        for step in verdicts.GATHERING:
            v = self.verdict(step)
            out[step] = StepState(v.mark if v is not None else "")
        out["fit"] = StepState(self.fit_verdict.mark if self.fit_verdict is not None else "")
        dial = self.verdict("comparator")
        out["comparator"] = StepState(dial.mark if dial is not None else "")
        judged = self.verdict("export")
        out["export"] = StepState(judged.mark if judged is not None else "")
        out["verify"] = StepState(self.last_verify.mark if self.last_verify is not None else "")
        return out

    def verdict(self, step: str) -> verdicts.Verdict | None:
        """The verdict of `step` as the gathering session holds it (None: not run, or not one it holds)."""
        if step == "comparator":
            c = self.comparator_session
            return verdicts.comparator(c) if c is not None else self.comparator_on_disk
        if step == "verify":
            return self.last_verify
        if step == "fit":
            return self.fit_verdict
        if step == "export":
            return verdicts.exported(self.exported, self.check_written)
        s = self.session
        judge = verdicts.GATHERING.get(step)
        if judge is None or s is None or s.manifest.gather is None:
            return None
        return judge(s)

    def overview(self, steps: list[tuple[str, str]]) -> str:
        """Every step (name, label) with its mark and verdict, or what is left and about how long it takes."""
        state = self.status()
        lines = []
        for name, label in steps:
            v = self.verdict(name)
            mark = state.get(name, StepState()).mark or "·"
            said = v.text()[2:] if v is not None else self._left(name)
            lines.append(f"{mark} {label:<7} {said}")
        return "\n\n".join(lines)

    def _left(self, step: str) -> str:
        """What a step without a verdict still needs, with the robot time it is likely to take."""
        s = self.session
        g = s.manifest.gather if s is not None and s.manifest.gather else self.settings
        points = len(current_points(s, TRAIN)) if s is not None else 0
        gathered = s.records(Point, phase=TRAIN) if s is not None else []
        pace = _seconds_per_landing(gathered)
        if step == "gather":
            left = g.total_points - points
            per_point = sum(p.moves for p in gathered) / len(gathered) if gathered else 2.0
            return f"{left} of {g.total_points} points to gather (g), {_robot_time(round(left * per_point), pace)}"
        if step == "repeatability":
            done = len(repeatability.passes(s).get(repeatability.pass_to_run(s), [])) if s is not None else 0
            left = max(points, 1) - done if points else 0
            return f"{left} returns left (r), {_robot_time(left, pace)}" if points else "gather first, then r"
        if step == "station":
            return f"{self.cell.label}: connected" if self.cell is not None else "c connects the cell"
        if step == "fit":
            return f"{self.profile_path} written" if self.profile_path else \
                "c compares, w writes the profile (no robot)"
        if step == "export":
            return ("the profile's project is written" if self.exported
                    else "l writes the profile's project (no robot)")
        if step == "jog":
            return "whenever a pose is needed (o/x take the frame poses)"
        if step == "orient":
            return f"not run yet — one pose, {orientation.MIN_FRAMES} to {orientation.MAX_FRAMES} frames (o)"
        landings = self._landings(step, g)
        if landings is None:
            return "not run yet — its key runs it (F1 says how)"
        return f"not run yet — {landings} landings, {_robot_time(landings, pace)}"

    def _landings(self, step: str, g: GatherSettings) -> int | None:
        """About how many landings a step makes (None: none to count)."""
        frame = 2 * g.frame_approaches
        if step == "tcp":
            return frame + len(TCP_PLACES) * 3               # five places, three turns each
        if step == "frame":
            return frame
        if step == "test":
            return g.frame_approaches + 2 * g.cols * g.rows   # the origin taught, then every dot of the board twice
        if step == "comparator":
            plate = self.station.plate_spec()
            return len(teach_steps(plate)) + len(plan(plate, ["uncorrected", "profile"]))
        if step == "verify":
            return frame + verify.DOTS
        return None

    def summary(self) -> str:
        if self.session is None:
            if not self.session_on_disk():
                return f"session {self.session_dir}: new — made when a step first writes"
            return f"session {self.session_dir}: not open"
        return f"session {self.session.path}: {holds(self.session)}"


def companions(path: Path) -> list[Path]:
    """The folders the app keeps beside a gathering: its dial test, its verifications and its report."""
    name = re.compile(rf"{re.escape(path.name)}-(comparator|report|verify-\d{{8}}-\d{{6}}(-\d+)?)")
    return sorted(p for p in path.parent.iterdir() if name.fullmatch(p.name)) if path.parent.is_dir() else []


def _seconds_per_landing(points) -> float | None:
    """The arm's time per landing over the gathered points, by its own clock (None: no point says
    it, as in older sessions)."""
    clocked = [p for p in points if p.robot_s is not None and p.moves > 0]
    return sum(p.robot_s for p in clocked) / sum(p.moves for p in clocked) if clocked else None


def _robot_time(items: int, seconds_each: float | None) -> str:
    if items <= 0:
        return "none left"
    if seconds_each is None:
        return "robot time not known until a few are done"
    minutes = items * seconds_each / 60
    if minutes < 1:
        return "under a minute of the arm's time (by its clock)"
    return f"about {minutes:.0f} min of the arm's time (by its clock)"


def holds(session: Session) -> str:
    """What a session holds, in a few words (the station step's list fits 80 columns)."""
    m = session.manifest
    if m.gather is None:
        return f"dial test, {len(session.records(Reading))} readings"
    checked = {r.dot for r in session.records(Repeat) if r.phase != TRAIN}
    if checked and not current_points(session, TRAIN):
        return f"verification, {len(checked)} dots"
    parts = [f"{len(current_points(session, TRAIN))}/{m.gather.total_points} points"]
    if session.records(TcpMeasured):
        parts.append("TCP")
    if session.records(Repeat):
        parts.append("repeat")
    if session.records(BoardLanding):
        parts.append("tested")
    return ", ".join(parts)


def robot_short(robot: RobotIdentity) -> str:
    """Which arm, in a few characters: `sim 3`, or the MG400's address (its name if it has none)."""
    if robot.kind == "sim":
        return f"sim {robot.seed}" if robot.seed is not None else "sim"
    return robot.host or robot.name
