import json

import pytest

from mgtui.errors import FileFormatError, MgtuiError
from mgtui.storage.session import JOURNAL, MANIFEST, Session


def test_records_survive_reopening(tmp_path):
    s = Session.create(tmp_path / "s", {"robot": {"kind": "sim"}})
    s.append({"type": "point", "dot": [0, 0]})
    s.append({"type": "point", "dot": [1, 0]})
    s.close()
    again = Session.open(tmp_path / "s")
    assert [r["dot"] for r in again.records("point")] == [[0, 0], [1, 0]]
    assert [r["seq"] for r in again.records()] == [0, 1]
    assert again.manifest["format"] == "mgtui-session"


def test_a_torn_last_line_is_dropped_and_the_journal_goes_on(tmp_path):
    s = Session.create(tmp_path / "s", {})
    s.append({"type": "point", "dot": [0, 0]})
    s.close()
    with open(tmp_path / "s" / JOURNAL, "a") as fh:
        fh.write('{"type": "point", "dot": [1,')          # killed mid-write
    again = Session.open(tmp_path / "s")
    assert len(again.records("point")) == 1
    again.append({"type": "point", "dot": [1, 0]})
    again.close()
    lines = (tmp_path / "s" / JOURNAL).read_text().splitlines()
    assert [json.loads(line)["dot"] for line in lines] == [[0, 0], [1, 0]]


def test_a_damaged_middle_line_names_the_file_and_line(tmp_path):
    s = Session.create(tmp_path / "s", {})
    for k in range(3):
        s.append({"type": "point", "dot": [k, 0]})
    s.close()
    path = tmp_path / "s" / JOURNAL
    lines = path.read_text().splitlines()
    lines[1] = "garbage"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(FileFormatError, match=r"journal.jsonl: line 2: unreadable record"):
        Session.open(tmp_path / "s")


def test_manifest_problems_are_named(tmp_path):
    with pytest.raises(MgtuiError, match="no session here"):
        Session.open(tmp_path)
    Session.create(tmp_path / "s", {}).close()
    with pytest.raises(MgtuiError, match="already exists"):
        Session.create(tmp_path / "s", {})
    m = tmp_path / "s" / MANIFEST
    m.write_text(m.read_text().replace("version = 1", "version = 7"))
    with pytest.raises(FileFormatError, match="manifest.toml: version"):
        Session.open(tmp_path / "s")
    m.write_text("not = [toml")
    with pytest.raises(FileFormatError, match="not valid TOML"):
        Session.open(tmp_path / "s")


def test_bad_gathering_settings_are_named(tmp_path):
    from mgtui.procedures.settings import GatherSettings

    s = Session.create(tmp_path / "s", GatherSettings().to_manifest())
    s.close()
    m = tmp_path / "s" / MANIFEST
    m.write_text(m.read_text().replace("threshold_mm = 0.02", 'threshold_mm = "small"'))
    with pytest.raises(FileFormatError, match="gather.threshold_mm: expected a number"):
        GatherSettings.from_manifest(Session.open(tmp_path / "s").manifest)
    m.write_text(m.read_text().replace('threshold_mm = "small"\n', ""))
    with pytest.raises(FileFormatError, match="gather.threshold_mm: missing"):
        GatherSettings.from_manifest(Session.open(tmp_path / "s").manifest)


def test_a_complete_but_damaged_last_line_is_an_error_not_a_silent_loss(tmp_path):
    s = Session.create(tmp_path / "s", {})
    s.append({"type": "point", "dot": [0, 0]})
    s.close()
    with open(tmp_path / "s" / JOURNAL, "a") as fh:
        fh.write("{not json}\n")
    with pytest.raises(FileFormatError, match="line 2"):
        Session.open(tmp_path / "s")
