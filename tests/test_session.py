import json

import pytest

from mgtui.core.kinematics import Tool
from mgtui.errors import FileFormatError, MgtuiError
from mgtui.storage.manifest import GatherSettings, Manifest, RobotIdentity
from mgtui.storage.records import TRAIN, Frame, Point, Start, from_json
from mgtui.storage.session import JOURNAL, LOCK, MANIFEST, Session

SIM = RobotIdentity("sim", "simulated MG400 (seed 0)", seed=0)


def new(path, gather=None):
    return Session.create(path, Manifest(SIM, gather))


def a_point(**changes) -> Point:
    """A gathered point of dot (3, 1) on plane 0."""
    fields = dict(phase=TRAIN, plane=0, dot=(3, 1), desired_mm=(300.0, 0.0, -20.0), commanded_mm=(301.0, 0.5, -22.0),
                  last_sent_mm=(301.0, 0.5, -22.0), residual_mm=(0.0, 0.0, 0.0), joints_deg=(0.0, 10.0, 20.0, 0.0),
                  moves=2, converged=True, height_method="direct")
    return Point(**(fields | changes))


def test_records_survive_reopening_typed(tmp_path):
    s = new(tmp_path / "s")
    s.append(Start(command="gather"))
    s.append(Frame(phase=TRAIN, dots=((0, 0), None), origin_mm=(1.0, 2.0, 3.0), x_point_mm=None, angle_deg=None,
                   r_deg=0.0, height_ref_mm=100.0))
    s.close()
    again = Session.open(tmp_path / "s")
    frame = again.records(Frame, phase=TRAIN)[0]
    assert frame.origin_mm == (1.0, 2.0, 3.0) and frame.dots == ((0, 0), None) and frame.x_point_mm is None
    assert [r.seq for r in again.records()] == [0, 1] and again.manifest.robot == SIM
    assert again.records(Start)[0].command == "gather" and again.records(Point) == []


def test_a_torn_last_line_is_dropped_and_the_journal_goes_on(tmp_path):
    s = new(tmp_path / "s")
    s.append(Start(command="a"))
    s.close()
    with open(tmp_path / "s" / JOURNAL, "a") as fh:
        fh.write('{"type": "start", "comm')          # killed mid-write
    again = Session.open(tmp_path / "s")
    assert len(again.records(Start)) == 1
    again.append(Start(command="b"))
    again.close()
    lines = (tmp_path / "s" / JOURNAL).read_text().splitlines()
    assert [json.loads(line)["command"] for line in lines] == ["a", "b"]


def test_a_damaged_middle_line_names_the_file_and_line(tmp_path):
    s = new(tmp_path / "s")
    for k in range(3):
        s.append(Start(command=str(k)))
    s.close()
    path = tmp_path / "s" / JOURNAL
    lines = path.read_text().splitlines()
    lines[1] = "garbage"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(FileFormatError, match=r"journal.jsonl: line 2: unreadable record"):
        Session.open(tmp_path / "s")


def test_a_record_with_a_bad_field_names_the_line_and_the_field(tmp_path):
    s = new(tmp_path / "s")
    s.append(Frame(phase=TRAIN, dots=((0, 0), (5, 0)), origin_mm=(1.0, 2.0, 3.0), x_point_mm=(4.0, 5.0, 6.0),
                   angle_deg=90.0, r_deg=0.0, height_ref_mm=100.0))
    s.close()
    path = tmp_path / "s" / JOURNAL
    rec = json.loads(path.read_text())
    for field, value, why in (("origin_mm", [1, 2], "expected 3 numbers"), ("r_deg", "0", "expected a finite number"),
                              ("dots", [[0, 0]], "expected \\[origin dot")):
        path.write_text(json.dumps({**rec, field: value}) + "\n")
        with pytest.raises(FileFormatError, match=rf"line 1: frame.{field}: {why}"):
            Session.open(tmp_path / "s")
    path.write_text(json.dumps({k: v for k, v in rec.items() if k != "height_ref_mm"}) + "\n")
    with pytest.raises(FileFormatError, match="frame.height_ref_mm: missing"):
        Session.open(tmp_path / "s")
    with pytest.raises(FileFormatError, match="unknown record type 'shiny'"):
        from_json({"type": "shiny"}, "here")
    with pytest.raises(FileFormatError, match=r"unknown record type \[\]"):        # was a TypeError (hypothesis)
        from_json({"type": []}, "here")


def test_manifest_problems_are_named(tmp_path):
    with pytest.raises(MgtuiError, match="no session here"):
        Session.open(tmp_path)
    new(tmp_path / "s").close()
    with pytest.raises(MgtuiError, match="already exists"):
        new(tmp_path / "s")
    m = tmp_path / "s" / MANIFEST
    m.write_text(m.read_text().replace("version = 1", "version = 7"))
    with pytest.raises(FileFormatError, match="manifest.toml: version"):
        Session.open(tmp_path / "s")
    m.write_text("not = [toml")
    with pytest.raises(FileFormatError, match="not valid TOML"):
        Session.open(tmp_path / "s")


def test_bad_gathering_settings_are_named(tmp_path):
    new(tmp_path / "s", GatherSettings(tool=Tool(60.0, 4.0, 0.0))).close()
    m = tmp_path / "s" / MANIFEST
    text = m.read_text()
    assert Session.open(tmp_path / "s").manifest.gather.tool == Tool(60.0, 4.0, 0.0)
    m.write_text(text.replace("threshold_mm = 0.02", 'threshold_mm = "small"'))
    with pytest.raises(FileFormatError, match="gather.threshold_mm: expected a number"):
        Session.open(tmp_path / "s")
    m.write_text(text.replace("threshold_mm = 0.02\n", ""))
    with pytest.raises(FileFormatError, match="gather.threshold_mm: missing"):
        Session.open(tmp_path / "s")
    m.write_text(text.replace('kind = "sim"', 'kind = "sim"\nseeed = 1').replace("seed = 0\n", ""))
    with pytest.raises(FileFormatError, match="robot.seed: missing"):
        Session.open(tmp_path / "s")
    m.write_text(text.replace("every = [\n    1,\n    1,\n]\n", ""))            # written before subsets
    with Session.read(tmp_path / "s") as s:
        assert s.manifest.gather.every == (1, 1)
    m.write_text(text.replace("every = [\n    1,\n    1,\n]", "every = [0, 1]"))
    with pytest.raises(FileFormatError, match=r"gather.every: expected two whole numbers 1–1000"):
        Session.open(tmp_path / "s")


def test_a_complete_but_damaged_last_line_is_an_error_not_a_silent_loss(tmp_path):
    s = new(tmp_path / "s")
    s.append(Start(command="a"))
    s.close()
    with open(tmp_path / "s" / JOURNAL, "a") as fh:
        fh.write("{not json}\n")
    with pytest.raises(FileFormatError, match="line 2"):
        Session.open(tmp_path / "s")


def test_one_writer_at_a_time_and_the_second_is_told_who_holds_it(tmp_path):
    s = new(tmp_path / "s")
    held = r"in use \(held by a running mgtui process: pid \d+ on .*\) — close mgtui there"
    with pytest.raises(MgtuiError, match=held):
        Session.open(tmp_path / "s")
    with pytest.raises(MgtuiError, match="in use"):
        new(tmp_path / "s")
    assert "deleting this file does not release it" in (tmp_path / "s" / LOCK).read_text()
    s.close()
    Session.open(tmp_path / "s").close()                       # closing let go of it


@pytest.mark.parametrize("how", ["deleted", "replaced"])
def test_a_stolen_lock_lets_no_second_writer_in_and_stops_the_first(tmp_path, how):
    s = new(tmp_path / "s")
    s.append(Start(command="a"))
    lock = tmp_path / "s" / LOCK
    lock.unlink()
    if how == "replaced":
        lock.write_text("stale")
    with pytest.raises(MgtuiError, match="another process is writing this session's journal"):
        Session.open(tmp_path / "s")                          # the journal itself is still locked
    with pytest.raises(MgtuiError, match=r"\.lock was deleted or replaced while this process held it"):
        s.append(Start(command="b"))
    s.close()
    with Session.open(tmp_path / "s") as again:                # one record, intact, and writable again
        assert [r.command for r in again.records()] == ["a"]
        again.append(Start(command="c"))
    assert [r.seq for r in Session.read(tmp_path / "s").records()] == [0, 1]


def test_a_killed_writer_leaves_the_session_free(tmp_path):
    import subprocess
    import sys

    new(tmp_path / "s").close()
    holder = subprocess.Popen([sys.executable, "-c", "import sys, time; from mgtui.storage.session import Session; "
                               f"Session.open({str(tmp_path / 's')!r}); print('held', flush=True); time.sleep(60)"],
                              stdout=subprocess.PIPE, text=True)
    assert holder.stdout.readline().strip() == "held"
    with pytest.raises(MgtuiError, match=f"pid {holder.pid}"):
        Session.open(tmp_path / "s")
    holder.kill()                                                # kill -9: the OS drops the lock
    holder.wait()
    Session.open(tmp_path / "s").close()


def test_readers_take_no_lock_and_never_write(tmp_path):
    s = new(tmp_path / "s")
    s.append(Start(command="a"))
    with open(tmp_path / "s" / JOURNAL, "a") as fh:
        fh.write('{"type": "start", "comm')                       # a write in flight
    before = (tmp_path / "s" / JOURNAL).read_bytes()
    look = Session.read(tmp_path / "s")                            # while the writer holds it
    assert len(look.records(Start)) == 1 and (tmp_path / "s" / JOURNAL).read_bytes() == before
    with pytest.raises(MgtuiError, match="opened to read only"):
        look.append(Start(command="b"))
    look.close()
    s.close()


def test_a_journal_without_its_manifest_is_refused_not_restarted(tmp_path):
    s = new(tmp_path / "s")
    s.append(Start(command="a"))
    s.close()
    (tmp_path / "s" / MANIFEST).unlink()
    for attempt in (lambda: Session.open(tmp_path / "s"), lambda: new(tmp_path / "s", GatherSettings())):
        with pytest.raises(MgtuiError, match="the journal is here but its manifest.toml is missing"):
            attempt()
    assert len((tmp_path / "s" / JOURNAL).read_text().splitlines()) == 1


def test_a_file_that_does_not_read_back_never_replaces_the_good_one(tmp_path):
    from mgtui.storage.atomic import write_atomic

    good = tmp_path / "p.toml"
    good.write_text("good")

    def refuse(tmp):
        assert tmp.read_bytes() == b"half"
        raise MgtuiError("does not read back")

    with pytest.raises(MgtuiError, match="does not read back"):
        write_atomic(good, b"half", refuse)
    assert good.read_text() == "good" and [p.name for p in tmp_path.iterdir()] == ["p.toml"]
    write_atomic(good, b"new", lambda tmp: None)
    assert good.read_text() == "new"


def test_interleaved_or_repeated_records_are_named_not_fitted_twice(tmp_path):
    from mgtui.storage.session import gathered_points

    s = new(tmp_path / "s")
    point = a_point()
    s.append(point)
    s.append(point)                                              # a hand-edited journal: the dot twice
    with pytest.raises(FileFormatError, match=r"seq 1: dot \(3, 1\) on plane 0 was already gathered \(seq 0\)"):
        gathered_points(s)
    s.close()
    journal = tmp_path / "s" / JOURNAL
    lines = journal.read_text().splitlines()
    journal.write_text("\n".join([lines[0], lines[0], lines[1]]) + "\n")    # two writers: seq 0, 0, 1
    with pytest.raises(FileFormatError, match=r"line 2: seq 0 where 1 was due: .*interleaved"):
        Session.read(tmp_path / "s")


def test_a_record_that_would_not_read_back_is_never_written(tmp_path):
    s = new(tmp_path / "s")
    s.append(Start(command="gather"))
    before = (tmp_path / "s" / JOURNAL).read_bytes()
    nan = float("nan")
    with pytest.raises(MgtuiError, match="a point record was not written: .*not a finite number; the session is "
                                         "unchanged"):
        s.append(a_point(commanded_mm=(nan, 0.0, -22.0)))
    assert (tmp_path / "s" / JOURNAL).read_bytes() == before
    assert s.append(Start(command="test")).seq == 1               # the journal goes on, seq unbroken
    s.close()
    assert len(Session.read(tmp_path / "s").records()) == 2


def test_a_discarded_point_no_longer_counts_and_its_dot_is_gathered_anew(tmp_path):
    from dataclasses import replace

    from mgtui.storage.records import Discard
    from mgtui.storage.session import current_points

    s = new(tmp_path / "s")
    first = a_point()
    s.append(first)
    s.append(Discard(phase=TRAIN, plane=0, dot=(3, 1), reason="misread"))
    assert current_points(s, TRAIN) == []
    again = s.append(replace(first, commanded_mm=(301.0, 0.5, -20.5)))
    assert current_points(s, TRAIN) == [again] and len(s.records(Point)) == 2    # the first stays as history
    s.close()
    assert [p.commanded_mm for p in current_points(Session.read(tmp_path / "s"), TRAIN)] == [(301.0, 0.5, -20.5)]


def test_a_session_in_use_is_never_moved_and_a_deleted_one_is_set_aside_whole(small_session, tmp_path):
    from mgtui.storage.session import DELETED, deleted_path, move_session

    session, _ = small_session
    with pytest.raises(MgtuiError, match="the session is in use"):
        move_session(session.path, tmp_path / "elsewhere")
    before = (session.path / "journal.jsonl").read_bytes()
    session.close()
    aside = move_session(session.path, deleted_path(session.path))
    assert aside.parent.name == DELETED and (aside / "journal.jsonl").read_bytes() == before
    assert not session.path.exists()
    with pytest.raises(MgtuiError, match="no session here"):
        move_session(session.path, tmp_path / "x")
