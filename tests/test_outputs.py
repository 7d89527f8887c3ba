"""Every writer, attacked: hostile names through every generated language, planted links, outputs
that are inputs or session files, overwriting without --replace, and kills mid-write."""

import html.parser
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import lua_with

from mgtui.cli import main
from mgtui.core.kinematics import Tool
from mgtui.deploy.project import check_files, project_files, write_project
from mgtui.errors import MgtuiError, OutputExists
from mgtui.escaping import csv_text, file_name, html_text, lua_comment, lua_string, plot_text, terminal
from mgtui.runtime import Profile
from mgtui.storage import atomic
from mgtui.storage.atomic import write_atomic, write_folder
from mgtui.storage.outputs import check_output
from mgtui.storage.records import BoardLanding, moved_board_phase
from mgtui.storage.session import JOURNAL, MANIFEST, Session

HOSTILE = [
    'b\npwned = 1\n--',
    'b\rpwned = 1 --',
    ']] pwned = 1 --[[',
    '"; pwned = 1; x = "',
    "\\\"; pwned = 1 --",
    "--[==[\npwned = 1\n]==]",
    "<img src=x onerror=alert(1)><script>alert(2)</script>",
    "\"' onmouseover='alert(3)",
    "\x1b]52;c;cHduZWQ=\x07\x1b[2J\x1b[H",
    "\x9b31m\x85\u2028\u2029",
    "\u202eevil\u2066",
    "/../../x/victim",
    "=HYPERLINK(\"http://x\",\"y\")",
    "+1,2\n3",
    "a" * 400,
    "nul\0byte",
    "zelle ä ö 漢字",
    "$x^{$ \\frac",
]
"""Names a profile, a session or a test may carry (a file anyone can edit holds them)."""

BAD_TERMINAL = [chr(c) for c in (*range(0, 9), *range(11, 32), 127, *range(0x80, 0xA0))] + \
    ["\u2028", "\u2029", "\u202e", "\u2066"]


def _named(profile: Profile, name: str) -> Profile:
    return Profile({**profile.meta, "profile": {**profile.meta["profile"], "name": name}}, profile.model,
                   tool=Tool())


@pytest.fixture(scope="module")
def flange_profile(full_profile):
    return full_profile[2].with_tool(Tool())


PROBE = """
local seen = {}
setmetatable(_G, {__index = function(_, k)
  local stub = {}
  setmetatable(stub, {__call = function() return stub end, __index = function() return stub end})
  seen[#seen + 1] = k
  return stub
end})
"""
"""Every global a program reads is a stub that answers anything: the DobotStudio Pro API without the robot."""


@pytest.mark.parametrize("name", HOSTILE, ids=range(len(HOSTILE)))
def test_a_hostile_profile_name_stays_text_in_every_lua_file(flange_profile, name):
    odd = _named(flange_profile, name)
    for files in (project_files(odd, 0), check_files(odd, 0)):
        for file in ("global.lua", "src0.lua"):
            text = files[file].decode("ascii")                       # ASCII, so no editor can misread it
            lua = lua_with(PROBE, "5.3")
            if file == "src0.lua":
                lua.execute(files["global.lua"].decode())
            try:
                lua.execute(text)
            except Exception:                                       # noqa: BLE001 — the stubs cannot move a robot
                pass
            assert lua.eval("rawget(_G, 'pwned')") is None, (file, text[:400])
        lua = lua_with(files["global.lua"].decode(), "5.3")
        assert lua.eval("mgtui.info.name") == name


@pytest.mark.parametrize("name", HOSTILE, ids=range(len(HOSTILE)))
def test_a_hostile_profile_name_stays_a_comment_in_pallet_lua(tmp_path, flange_profile, name, capsys):
    from mgtui.storage.profile_writer import write_profile

    meta = flange_profile.meta
    src = tmp_path / "p.toml"
    write_profile(src, name, meta["profile"]["method"], flange_profile.model, meta["gathered"], meta["frames"],
                  meta["statistics"], meta["profile"]["max_correction_mm"])
    corners = flange_profile.model.frame.to_base(np.array([[20.0, 20, 0], [200, 20, 0], [200, 100, 0], [20, 100, 0]]))
    teach = [",".join(f"{v:.3f}" for v in c) for c in corners]
    tool = ",".join(str(v) for v in meta["gathered"]["tool_mm"])
    assert main(["pallet", str(src), "--teach", *teach, "--counts", "3,2", "--tool", tool, "--lua", "-o",
                 str(tmp_path / "p.lua")]) == 0
    text = (tmp_path / "p.lua").read_text()
    assert text.isascii()
    lua = lua_with(text, "5.3")
    assert lua.eval("rawget(_G, 'pwned')") is None and lua.eval("#slots") == 6


TEST_NAMES = ["|".join(HOSTILE[::2]), "|".join(HOSTILE[1::2])]
"""Every hostile name in two tests' names (each test draws three pictures: a test per name is slow)."""


@pytest.fixture
def hostile_session(small_session, tmp_path):
    """The small gathering with moved-board tests under hostile names (as a forged journal has them)."""
    session, _ = small_session
    path = session.path
    session.close()
    with Session.open(path) as s:
        for name in TEST_NAMES:
            for method in ("uncorrected", "corrected"):
                for dot in ((0, 0), (1, 0)):
                    s.append(BoardLanding(phase=moved_board_phase(name), dot=dot, method=method,
                                          desired_mm=(300.0, 0.0, -20.0), commanded_mm=(300.0, 0.0, -20.0),
                                          displacement_mm=(0.01, 0.02, 0.03)))
    return path


def test_hostile_test_names_reach_neither_the_terminal_nor_the_page_nor_the_disk(hostile_session, tmp_path, capsys):
    outside = sorted(p for p in tmp_path.rglob("*"))
    report = tmp_path / "report"
    assert main(["report", str(hostile_session), "--html", str(report)]) == 0
    out = capsys.readouterr().out
    assert not any(c in out for c in BAD_TERMINAL)
    assert sorted(p.name for p in report.iterdir()) == sorted(
        ["gathered.png", "index.html"] + [f"moved-{k}{s}.png" for k in range(1, len(TEST_NAMES) + 1)
                                          for s in ("", "-after", "-histogram")])
    assert sorted(p for p in tmp_path.rglob("*") if report not in p.parents and p != report) == outside

    class Tags(html.parser.HTMLParser):
        def __init__(self):
            super().__init__()
            self.tags, self.attrs = set(), []

        def handle_starttag(self, tag, attrs):
            self.tags.add(tag)
            self.attrs += attrs

    page = Tags()
    page.feed((report / "index.html").read_text())
    assert page.tags <= {"html", "head", "meta", "title", "style", "body", "h1", "h2", "p", "ul", "li", "b", "figure",
                         "img", "figcaption", "pre"}
    assert {k for k, _ in page.attrs} <= {"charset", "name", "content", "alt", "src"}
    assert all(v.startswith("data:image/png;base64,") for k, v in page.attrs if k == "src")


def test_a_hostile_name_in_a_csv_is_text_to_a_spreadsheet(tmp_path, full_profile, capsys):
    import csv

    _, profile_path, p, _ = full_profile
    inside = p.model.frame.to_base(np.array([20.0, 10.0, 0.0]))
    src = tmp_path / "in.csv"
    with open(src, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["name", "x", "y", "z"])
        for name in HOSTILE:
            if "\0" not in name:                                    # the csv module refuses NUL itself
                w.writerow([name, *(f"{v:.3f}" for v in inside)])
    assert main(["apply", str(profile_path), "--csv", str(src), "-o", str(tmp_path / "out.csv")]) == 0
    with open(tmp_path / "out.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0][0] == "name" and all(len(r) == 7 for r in rows)
    assert not any(r[0][:1] in "=+-@" for r in rows[1:])
    assert not any(c in r[0] for r in rows[1:] for c in BAD_TERMINAL)


def test_each_escape_holds_its_promise():
    for name in HOSTILE:
        assert "\n" not in lua_comment(name) and "\r" not in lua_comment(name) and lua_comment(name).isascii()
        assert lua_string(name).isascii() and lua_string(name).count('"') == 2
        assert not set(html_text(name)) & set("<>\"'") and not any(c in html_text(name) for c in BAD_TERMINAL)
        assert not any(c in terminal(name, keep_newlines=False) for c in BAD_TERMINAL + ["\n"])
        assert csv_text(name)[:1] not in "=+-@"
        assert plot_text(name).count("$") == plot_text(name).count(r"\$")
    assert terminal("a\nb\tc") == "a\nb\tc" and terminal("\x1b[2J") == "\\x1b[2J"
    for bad in ("", "..", ".", "a/b", "..\\x", ".hidden", " lead", "x" * 81, "a\nb", "\u202eexe"):
        with pytest.raises(MgtuiError, match="cannot name a file"):
            file_name(bad, "the test name")
    assert file_name("slid board 2", "the test name") == "slid board 2"


# ---- planted links, inputs and session files as outputs, --replace ----

def test_a_link_planted_at_any_temporary_name_is_never_written_through(tmp_path, monkeypatch):
    victim = tmp_path / "victim.txt"
    victim.write_text("keep me")
    out = tmp_path / "out.csv"
    (tmp_path / "out.csv.tmp").symlink_to(victim)                  # the old fixed temporary name
    write_atomic(out, b"new")
    assert victim.read_text() == "keep me" and out.read_bytes() == b"new"
    monkeypatch.setattr(atomic.secrets, "token_hex", lambda n: "f" * (2 * n))   # a name an attacker predicted
    (tmp_path / f".out.csv.{'f' * 12}.tmp").symlink_to(victim)
    with pytest.raises(MgtuiError, match="no free temporary name"):
        write_atomic(out, b"newer")
    (tmp_path / f".prj.{'f' * 12}.tmp").symlink_to(tmp_path)
    with pytest.raises(MgtuiError, match="cannot be written"):
        write_folder(tmp_path / "prj", {"a.lua": b"x"})
    assert victim.read_text() == "keep me" and out.read_bytes() == b"new" and not (tmp_path / "a.lua").exists()
    out.unlink()
    out.symlink_to(victim)                                           # a link at the output itself is replaced
    monkeypatch.undo()
    write_atomic(out, b"third")
    assert victim.read_text() == "keep me" and not out.is_symlink() and out.read_bytes() == b"third"


def test_a_failed_check_or_write_leaves_the_old_output_and_no_temporary(tmp_path):
    out = tmp_path / "p.toml"
    out.write_text("old")

    def refuse(tmp):
        raise MgtuiError("does not read back")
    with pytest.raises(MgtuiError):
        write_atomic(out, b"new", refuse)
    with pytest.raises(ValueError):
        write_folder(tmp_path / "prj", {"../escape": b"x"})
    assert out.read_text() == "old" and sorted(p.name for p in tmp_path.iterdir()) == ["p.toml"]


@pytest.fixture
def outputs_case(small_session, tmp_path):
    session, _ = small_session
    session.close()
    profile = tmp_path / "p.toml"
    assert main(["fit", str(session.path), "-o", str(profile)]) == 0
    pts = tmp_path / "pts.csv"
    assert main(["points", str(session.path), "-o", str(pts)]) == 0
    return session.path, profile, pts


def _inside(profile_path, x_mm):
    from mgtui.runtime import load_profile

    p = load_profile(profile_path)
    return ",".join(f"{v:.3f}" for v in p.model.frame.to_base(np.array([x_mm, 10.0, 0.0])))


def test_no_command_writes_over_its_input_or_a_session_file(outputs_case, tmp_path, capsys):
    s, profile, pts = outputs_case
    kept = {f: f.read_bytes() for f in (s / JOURNAL, s / MANIFEST, profile, pts)}
    cases = [
        ["fit", str(pts), "-o", str(pts), "--replace"],
        ["fit", str(s), "-o", str(s / MANIFEST), "--replace"],
        ["fit", str(s), "-o", str(s / "other.toml")],
        ["points", str(s), "-o", str(s / JOURNAL), "--replace"],
        ["points", str(s), "-o", str(s)],
        ["apply", str(profile), "330,0,-20", "-o", str(profile), "--replace"],
        ["pallet", str(profile), "--teach", "300,0,-20", "330,0,-20", "--counts", "2", "-o", str(profile),
         "--replace"],
        ["report", str(s), "--html", str(s), "--replace"],
        ["export-lua", str(profile), "-o", str(s), "--replace"],
    ]
    for argv in cases:
        assert main(argv) == 1, argv
        err = capsys.readouterr().err
        assert "this command's input" in err or "the session" in err or "is a session" in err, (argv, err)
    assert {f: f.read_bytes() for f in kept} == kept
    assert sorted(p.name for p in s.iterdir()) == sorted([JOURNAL, MANIFEST, ".lock"])


def test_every_command_overwrites_only_with_replace(outputs_case, tmp_path, capsys):
    s, profile, pts = outputs_case
    from mgtui.runtime import load_profile

    gathered_tool = ",".join(str(v) for v in load_profile(profile).meta["gathered"]["tool_mm"])
    teach = ["--teach", _inside(profile, 10), _inside(profile, 40), "--counts", "2", "--tool", gathered_tool]
    for argv, out in [(["fit", str(s), "-o"], tmp_path / "f.toml"),
                      (["points", str(s), "-o"], tmp_path / "q.csv"),
                      (["apply", str(profile), _inside(profile, 20), "-o"], tmp_path / "a.csv"),
                      (["pallet", str(profile), *teach, "-o"], tmp_path / "pl.csv"),
                      (["report", str(s), "--html"], tmp_path / "rep"),
                      (["export-lua", str(profile), "--check", "-o"], tmp_path / "chk")]:
        assert main([*argv, str(out)]) == 0, argv
        before = sorted((p.name, p.read_bytes()) for p in out.iterdir()) if out.is_dir() else out.read_bytes()
        assert main([*argv, str(out)]) == 1
        assert "already exists — give --replace" in capsys.readouterr().err
        assert (sorted((p.name, p.read_bytes()) for p in out.iterdir()) if out.is_dir() else out.read_bytes()) == before
        assert main([*argv, str(out), "--replace"]) == 0, argv


def test_a_folder_with_other_files_is_never_replaced_whole(tmp_path, flange_profile):
    home = tmp_path / "home"
    home.mkdir()
    (home / "thesis.pdf").write_text("years of work")
    for replace in (True, False):                                     # refused before anyone is asked
        with pytest.raises(MgtuiError, match="thesis.pdf, which is not part of a check project mgtui wrote"):
            write_project(check_files(flange_profile), home, replace=replace)
    assert sorted(p.name for p in home.iterdir()) == ["thesis.pdf"]
    own = tmp_path / "own"                                             # a user's files with mgtui's names
    own.mkdir()
    (own / "src0.lua").write_text("my program")
    (own / "global.lua").write_text("my globals")
    with pytest.raises(MgtuiError, match="not a check project mgtui wrote"):
        write_project(check_files(flange_profile), own, replace=True)
    assert (own / "src0.lua").read_text() == "my program"
    write_project(check_files(flange_profile), tmp_path / "chk")
    with pytest.raises(OutputExists):
        write_project(check_files(flange_profile), tmp_path / "chk")
    write_project(check_files(flange_profile), tmp_path / "chk", replace=True)
    with pytest.raises(MgtuiError, match="a file is in the way"):
        check_output(home / "thesis.pdf", folder=True)


# ---- kills ----

CHILD = """
import sys, time
from pathlib import Path
from mgtui.storage.atomic import write_atomic, write_folder, update_folder
kind, target = sys.argv[1], Path(sys.argv[2])
print("ready", flush=True)
n = 0
while True:
    n += 1
    body = {name: (f"{name} {n} " * 20000).encode() for name in ("global.lua", "src0.lua", "fileCRCCode.json")}
    if kind == "file":
        write_atomic(target, body["global.lua"])
    elif kind == "folder":
        write_folder(target, body)
    else:
        update_folder(target, {k: v for k, v in body.items() if k != "src0.lua"})
"""


@pytest.mark.parametrize("kind", ["file", "folder", "update"])
def test_a_writer_killed_at_any_instant_leaves_the_old_output_or_the_new(tmp_path, kind):
    target = tmp_path / ("out.lua" if kind == "file" else "prj")
    if kind == "update":
        target.mkdir()
        for name in ("global.lua", "fileCRCCode.json"):
            (target / name).write_bytes((f"{name} 0 " * 20000).encode())
        (target / "src0.lua").write_text("the user's own program")
    rng = np.random.default_rng(7)
    for _ in range(6):
        child = subprocess.Popen([sys.executable, "-c", CHILD, kind, str(target)], stdout=subprocess.PIPE,
                                 env={**os.environ, "PYTHONPATH": str(Path(__file__).parents[1] / "src")})
        child.stdout.readline()
        time.sleep(float(rng.uniform(0.05, 0.25)))
        child.send_signal(signal.SIGKILL)
        child.wait()
        if kind == "file":
            words = target.read_bytes().split()
            assert len(set(words[1::2])) == 1 and len(words) == 40000
            continue
        versions = set()
        for f in target.iterdir():
            if f.name == "src0.lua" and kind == "update":
                assert f.read_text() == "the user's own program"
                continue
            words = f.read_bytes().split()
            assert len(words) == 40000
            versions |= set(words[1::2])
        assert len(versions) == 1, versions                      # every file from the same write
    leftovers = [p.name for p in tmp_path.iterdir() if p.name.startswith(".")]
    for name in leftovers:                                       # kill -9 may leave a hidden temporary, never a mix
        assert name.endswith((".tmp", ".old")), name
        shutil.rmtree(tmp_path / name, ignore_errors=True) if (tmp_path / name).is_dir() else None


TERM_CHILD = """
import signal, sys, time
from pathlib import Path
import mgtui.storage.atomic as atomic
from mgtui.cli import STOPPING, _terminate
for sig in STOPPING:
    signal.signal(sig, _terminate)
kind, target = sys.argv[1], Path(sys.argv[2])
def slow(*a):
    print("writing", flush=True)
    time.sleep(30)
if kind == "file":
    atomic.write_atomic(target, b"x", check=slow)
else:
    atomic._fsync_dir = slow
    atomic.write_folder(target, {"index.html": b"x"})
"""


@pytest.mark.parametrize("kind, sig", [("file", signal.SIGTERM), ("folder", signal.SIGTERM), ("file", signal.SIGHUP),
                                       ("folder", signal.SIGQUIT)])
def test_a_stopping_signal_mid_write_removes_the_temporary(tmp_path, kind, sig):
    target = tmp_path / ("out.toml" if kind == "file" else "report")
    child = subprocess.Popen([sys.executable, "-c", TERM_CHILD, kind, str(target)], stdout=subprocess.PIPE,
                             stderr=subprocess.DEVNULL,
                             env={**os.environ, "PYTHONPATH": str(Path(__file__).parents[1] / "src")})
    assert child.stdout.readline().strip() == b"writing"
    assert any(p.name.startswith(f".{target.name}.") for p in tmp_path.iterdir())
    child.send_signal(sig)
    child.wait(timeout=10)
    assert list(tmp_path.iterdir()) == []


def test_of_two_racing_writers_without_replace_one_gets_output_exists(tmp_path):
    out = tmp_path / "p.toml"
    write_atomic(out, b"first", replace=False)
    with pytest.raises(OutputExists):                                  # as if it appeared after the check
        write_atomic(out, b"second", replace=False)
    write_folder(tmp_path / "r", {"index.html": b"first"})
    with pytest.raises(OutputExists):
        write_folder(tmp_path / "r", {"index.html": b"second"})
    assert out.read_bytes() == b"first" and (tmp_path / "r" / "index.html").read_bytes() == b"first"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.toml", "r"]


def test_no_output_anywhere_under_a_session_nor_over_a_folder_that_holds_an_input(outputs_case, tmp_path, capsys):
    s, profile, _ = outputs_case
    for argv in (["fit", str(s), "-o", str(s / "sub" / "p.toml")], ["report", str(s), "--html", str(s / "sub" / "h")],
                 ["export-lua", str(profile), "--check", "-o", str(s / "sub" / "prj")]):
        assert main(argv) == 1 and "is in the session" in capsys.readouterr().err
    assert not (s / "sub").exists()
    folder = tmp_path / "gl"
    folder.mkdir()
    shutil.copy(profile, folder / "global.lua")
    assert main(["export-lua", str(folder / "global.lua"), "--check", "-o", str(folder), "--replace"]) == 1
    assert "holds this command's input" in capsys.readouterr().err and (folder / "global.lua").exists()


def test_into_follows_a_link_to_the_project_and_names_a_pipe_in_it(tmp_path, flange_profile):
    from mgtui.deploy.merge import merge_into

    real = tmp_path / "real"
    write_project(project_files(flange_profile), real)
    (tmp_path / "link").symlink_to(real)
    merge_into(flange_profile, 0, tmp_path / "link")
    assert (tmp_path / "link").is_symlink() and (real / "global.lua").read_bytes().count(b"mgtui correction") >= 1
    os.mkfifo(real / "pipe")
    with pytest.raises(MgtuiError, match="pipe, which is not a file, a folder or a link"):
        merge_into(flange_profile, 0, real)


def test_the_cli_gives_sigterm_back_and_reads_csv_and_options_strictly(outputs_case, tmp_path, capsys):
    s, profile, _ = outputs_case
    before = [signal.getsignal(sig) for sig in (signal.SIGTERM, signal.SIGHUP)]
    assert main(["report", str(s)]) == 0 and [signal.getsignal(sig) for sig in (signal.SIGTERM, signal.SIGHUP)] == before
    big = tmp_path / "big.csv"
    big.write_text("x,y,z\n" + "1" * 200_000 + ",0,0\n")
    assert main(["apply", str(profile), "--csv", str(big)]) == 1
    assert "line 2: not readable as CSV" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["fit", str(s), "-o", str(tmp_path / "x.toml"), "--plane", "1_0"])
    assert "'1_0' is not a whole number" in capsys.readouterr().err


def test_links_devices_and_user_files_named_like_outputs_are_never_written_over(outputs_case, tmp_path, capsys):
    s, profile, _ = outputs_case
    (s / "sub").mkdir()
    (tmp_path / "to-sub").symlink_to(s / "sub")                        # a link into a session is still the session
    assert main(["fit", str(s), "-o", str(tmp_path / "to-sub" / "p.toml")]) == 1
    assert "is in the session" in capsys.readouterr().err and not any((s / "sub").iterdir())
    os.mkfifo(tmp_path / "fifo")
    for out, what in (("/dev/null", "a device"), (str(tmp_path / "fifo"), "a pipe")):
        assert main(["apply", str(profile), _inside(profile, 20), "-o", out, "--replace"]) == 1
        assert f"{what} is in the way" in capsys.readouterr().err
    assert Path("/dev/null").is_char_device() and (tmp_path / "fifo").is_fifo()
    report = tmp_path / "rep"
    assert main(["report", str(s), "--html", str(report)]) == 0
    (report / "moved-5.png").write_bytes(b"a user's picture")          # a report's kind of name, not written by it
    assert main(["report", str(s), "--html", str(report), "--replace"]) == 1
    assert "moved-5.png, which is not part of the report" in capsys.readouterr().err
    assert (report / "moved-5.png").read_bytes() == b"a user's picture"
    (report / "moved-5.png").unlink()
    assert main(["report", str(s), "--html", str(report), "--replace"]) == 0


def test_into_never_changes_its_own_input_nor_copies_a_pipe_at_any_depth(tmp_path, flange_profile):
    from mgtui.deploy.merge import merge_into

    project = tmp_path / "prj"
    write_project(project_files(flange_profile), project)
    given = project / "global.lua"
    before = given.read_bytes()
    with pytest.raises(MgtuiError, match="this command's input"):
        merge_into(flange_profile, 0, project, (given,))
    assert given.read_bytes() == before
    (project / "sub").mkdir()
    os.mkfifo(project / "sub" / "pipe")
    with pytest.raises(MgtuiError, match="holds sub/pipe, which is not a file"):
        merge_into(flange_profile, 0, project)
    assert given.read_bytes() == before


def test_a_refused_rename_is_a_named_error_and_leaves_the_output(tmp_path, monkeypatch):
    out = tmp_path / "p.toml"
    write_atomic(out, b"old")
    write_folder(tmp_path / "r", {"index.html": b"old"})

    def refused(*args, **kwargs):
        raise PermissionError(1, "Operation not permitted")
    monkeypatch.setattr(atomic.os, "replace", refused)
    monkeypatch.setattr(atomic.os, "rename", refused)
    monkeypatch.setattr(atomic, "_rename", refused)
    with pytest.raises(MgtuiError, match=r"p.toml: cannot be written \(Operation not permitted\)"):
        write_atomic(out, b"new")
    with pytest.raises(MgtuiError, match=r"r: cannot be written \(Operation not permitted\)"):
        write_folder(tmp_path / "r", {"index.html": b"new"}, replace=True)
    assert out.read_bytes() == b"old" and (tmp_path / "r" / "index.html").read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.toml", "r"]


def test_no_project_merge_and_no_new_session_inside_a_session(outputs_case, tmp_path, flange_profile, capsys):
    from mgtui.deploy.merge import merge_into

    s, profile, _ = outputs_case
    inside = s / "sub" / "prj"
    write_project(project_files(flange_profile), tmp_path / "prj")
    shutil.copytree(tmp_path / "prj", inside)
    (tmp_path / "to-sub").symlink_to(s / "sub")
    for folder in (inside, tmp_path / "to-sub" / "prj"):
        with pytest.raises(MgtuiError, match="in the session"):
            merge_into(flange_profile, 0, folder)
    shutil.copytree(s, tmp_path / "prj" / "sess")                      # a session inside the project
    with pytest.raises(MgtuiError, match="holds the session"):
        merge_into(flange_profile, 0, tmp_path / "prj")
    assert main(["gather", "--sim", "--session", str(s / "sub" / "nested"), "--cols", "3", "--rows", "2"]) == 1
    assert "inside the session" in capsys.readouterr().err and not (s / "sub" / "nested").exists()


def test_a_link_at_a_file_output_is_refused_and_a_station_file_is_updated_through_its_link(outputs_case, tmp_path,
                                                                                        capsys):
    from mgtui.station import keep_camera_tcp, load_station

    s, profile, _ = outputs_case
    (tmp_path / "victim.csv").write_text("keep")
    (tmp_path / "out.csv").symlink_to(tmp_path / "victim.csv")
    assert main(["points", str(s), "-o", str(tmp_path / "out.csv"), "--replace"]) == 1
    assert "a link is in the way" in capsys.readouterr().err
    assert (tmp_path / "out.csv").is_symlink() and (tmp_path / "victim.csv").read_text() == "keep"
    (tmp_path / "real.toml").write_text("[camera]\n")
    (tmp_path / "station.toml").symlink_to(tmp_path / "real.toml")
    keep_camera_tcp(tmp_path / "station.toml", Tool(1.0, 2.0, 3.0))
    assert (tmp_path / "station.toml").is_symlink() and load_station(tmp_path / "real.toml").camera.tcp_mm == (1, 2, 3)
    with pytest.raises(MgtuiError, match="is in the session"):
        keep_camera_tcp(s / "station.toml", Tool(1.0, 2.0, 3.0))


@pytest.mark.parametrize("special", ["fifo", "device"])
def test_a_pipe_or_device_given_to_read_is_refused_unread(outputs_case, tmp_path, special, capsys):
    s, profile, _ = outputs_case
    if special == "fifo":
        os.mkfifo(tmp_path / "in")
        given, what = str(tmp_path / "in"), "is a pipe"
    else:
        given, what = "/dev/zero", "is a device"
    for argv in (["apply", given, "400,-150,-20"], ["apply", str(profile), "--csv", given],
                 ["fit", given, "-o", str(tmp_path / "z.toml")]):
        assert main(argv) == 1, argv                                   # (a pipe read would wait for ever)
        assert what in capsys.readouterr().err


def test_a_folder_holding_an_immutable_file_is_not_replaced(tmp_path, flange_profile):
    chk = tmp_path / "chk"
    write_project(check_files(flange_profile), chk)
    fixed = chk / "global.lua"
    if subprocess.run(["chattr", "+i", str(fixed)], capture_output=True).returncode != 0:
        pytest.skip("chattr +i is not available here (not root, or no such marks on this file system)")
    try:
        with pytest.raises(MgtuiError, match="global.lua: cannot be written \\(marked immutable"):
            write_project(check_files(flange_profile), chk, replace=True)
        assert sorted(p.name for p in tmp_path.iterdir()) == ["chk"]
    finally:
        subprocess.run(["chattr", "-i", str(fixed)])


def test_long_names_trailing_slashes_and_huge_positions_are_named_and_leave_nothing(outputs_case, tmp_path, capsys):
    s, profile, _ = outputs_case
    long = "a" * 300
    for argv in (["fit", str(s), "-o", str(tmp_path / "n1" / "n2" / f"{long}.toml")],
                 ["report", str(s), "--html", str(tmp_path / "r1" / "r2" / long)]):
        assert main(argv) == 1
        assert "longer than the file system allows, 255 bytes" in capsys.readouterr().err
    assert not (tmp_path / "n1").exists() and not (tmp_path / "r1").exists()     # no empty folders left made
    with pytest.raises(SystemExit):
        main(["fit", str(s), "-o", f"{tmp_path}/x/"])
    assert "names a folder" in capsys.readouterr().err and not (tmp_path / "x").exists()
    for argv in (["apply", str(profile), "1e308,0,-20"], ["apply", str(profile), "0,0,0", "--translated", "0,-1e12,0"],
                 ["gather", "--sim", "--session", str(tmp_path / "g"), "--planes", "0,1e308"]):
        with pytest.raises(SystemExit):
            main(argv)
        assert "is out of range: a position or angle within ±10000" in capsys.readouterr().err
    huge = tmp_path / "huge.csv"
    huge.write_text("x,y,z\n1e308,0,-20\n")
    assert main(["apply", str(profile), "--csv", str(huge)]) == 1
    assert "huge.csv: line 2" in (err := capsys.readouterr().err) and "out of range" in err and len(err) < 400
    assert not (tmp_path / "g").exists()
