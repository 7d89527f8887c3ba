"""Every reader of outside input, fed what hypothesis makes up: a named error or a valid result,
never another exception. Profiles, points CSVs, CSVs of points to correct, point.json files, station
files, journals, manifests, numbers typed in, MG400 replies, dial lines."""

import datetime
import json
import math
import tempfile
import tomllib
from pathlib import Path

import numpy as np
import pytest
import tomli_w
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from mgtui.devices.dial import FORMATS, ManualDial, check_reading, parse_line
from mgtui.devices.mg400.client import MG400
from mgtui.errors import DeviceError, FileFormatError, MgtuiError
from mgtui.procedures.export import load_source
from mgtui.runtime import load_profile
from mgtui.station import load_station
from mgtui.storage.manifest import GatherSettings, Manifest, RobotIdentity
from mgtui.storage.profile_format import checksum
from mgtui.storage.records import TRAIN, Point, Start
from mgtui.storage.session import JOURNAL, Session, gathered_points

FUZZ = settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                                       HealthCheck.too_slow])

numbers = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**30, 10**30),
                    st.sampled_from([0, 1, -1, 0.5, 1e308, -1e-308, 2**63, 10**400, -10**400]))
scalars = st.one_of(numbers, st.text(max_size=12), st.booleans(),
                    st.datetimes(max_value=datetime.datetime(2100, 1, 1)).map(lambda d: d.replace(microsecond=0)))
values = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                       st.dictionaries(st.text(max_size=6), inner, max_size=3)),
                      max_leaves=8)


def _paths(node, prefix=()):
    """Every key path into a document (tables and lists), for picking one to change."""
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(node, list):
        for n, v in enumerate(node[:3]):
            yield from _paths(v, (*prefix, n))


def _mutate(doc, path, how, value, name):
    if not path:
        return
    parent = doc
    for part in path[:-1]:
        parent = parent[part]
    last = path[-1]
    if how == "delete":
        del parent[last]
    elif how == "add" and isinstance(parent, dict):
        parent[name] = value
    else:
        parent[last] = value


@pytest.fixture(scope="module")
def profile_docs(full_profile, profiles):
    return [tomllib.loads(p.read_text()) for p in [full_profile[1], *(q.path for q in profiles.values())]]


@FUZZ
@given(data=st.data())
def test_a_forged_profile_loads_whole_or_is_a_named_error(profile_docs, data):
    doc = json.loads(json.dumps(profile_docs[data.draw(st.integers(0, len(profile_docs) - 1))]))
    for _ in range(data.draw(st.integers(1, 3))):
        path = data.draw(st.sampled_from(list(_paths(doc))))
        _mutate(doc, path, data.draw(st.sampled_from(["set", "delete", "add"])), data.draw(values),
                data.draw(st.sampled_from(["extra", "a.b", "c[0]", "d[x]", ""]) | st.text(max_size=6)))
    try:
        doc["profile"]["checksum"] = checksum(doc)           # forged: the checksum recomputed
    except Exception:                                        # noqa: BLE001 — no [profile] table left to sign
        pass
    try:
        text = tomli_w.dumps(doc)
    except (TypeError, ValueError):
        return                                               # not writable as TOML: nothing to read
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "p.toml"
        path.write_text(text)
        try:
            p = load_profile(path)
        except FileFormatError:
            return
        a = p.model.area
        centre = a.frame.to_base(np.array([a.extent_mm[0] / 2, a.extent_mm[1] / 2, 0.0]))
        try:
            out = p.correct(*centre)
        except MgtuiError:
            return
        assert all(math.isfinite(v) for v in out)


@FUZZ
@given(raw=st.binary(max_size=300) | st.text(max_size=300).map(str.encode))
def test_profile_bytes_are_read_or_refused(raw):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "p.toml"
        path.write_bytes(raw)
        with pytest.raises(FileFormatError):
            load_profile(path)


cells = st.one_of(numbers.map(str), st.text(max_size=8), st.just(""), st.just("nan"), st.just("1e999"))


@FUZZ
@given(header=st.lists(st.sampled_from(["desired_x", "desired_y", "desired_z", "commanded_x", "commanded_y",
                                        "commanded_z", "j1", "j2", "j3", "j4", "plane", "colour"]),
                       min_size=0, max_size=9),
       grid=st.tuples(st.integers(1, 5), st.integers(1, 5)), rows=st.lists(st.lists(cells, max_size=10), max_size=4),
       noise=st.floats(0, 60), seed=st.integers(0, 10))
def test_a_points_csv_is_fitted_from_or_refused_by_name(header, grid, rows, noise, seed):
    full = ["desired_x", "desired_y", "desired_z", "commanded_x", "commanded_y", "commanded_z"]
    if len(header) < 3:
        header = full                                        # mostly well-formed files with odd rows
    rng = np.random.default_rng(seed)
    lines = [",".join(header)]
    for j in range(grid[1]):
        for i in range(grid[0]):
            d = {"desired_x": 250 + 15 * i, "desired_y": 15 * j, "desired_z": -20.0, "plane": 0}
            row = []
            for h in header:
                if h.startswith("commanded"):
                    row.append(repr(d["desired" + h[9:]] + rng.normal(0, 0.05) + (noise if rng.random() < 0.1 else 0)))
                elif h in d:
                    row.append(repr(d[h]))
                else:
                    row.append(repr(float(rng.normal())))
            lines.append(",".join(row))
    lines += [",".join(r) for r in rows]
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "p.csv"
        path.write_text("\n".join(lines) + "\n")
        try:
            src = load_source(path)
        except MgtuiError:
            return
        assert src.points.count >= 4 and np.isfinite(src.points.commanded_mm).all()


station_keys = {
    "robot": ["host", "dashboard_port", "timeout_s", "move_timeout_s", "tool_index"],
    "camera": ["backend", "port", "fields", "binning", "tcp_mm"],
    "dial": ["format", "baud", "timeout_s", "range_mm", "resolution_mm"],
    "board": ["cols", "rows", "pitch_mm", "surface_z_mm"],
    "plate": ["origin_mm", "angle_deg", "cols"],
    "safety": ["x_mm", "z_mm", "reach_mm", "max_speed_percent", "default_speed_percent", "floor_clearance_mm"],
    "comparator": ["preload_mm", "standoff_mm"],
    "bogus": ["x"],
}


@FUZZ
@given(data=st.data())
def test_a_station_file_is_read_or_refused_by_name(data):
    doc = {}
    for section in data.draw(st.lists(st.sampled_from(sorted(station_keys)), max_size=3, unique=True)):
        doc[section] = {k: data.draw(values) for k in data.draw(st.lists(st.sampled_from(station_keys[section]),
                                                                          max_size=3, unique=True))}
    try:
        text = tomli_w.dumps(doc)
    except (TypeError, ValueError):
        return
    if data.draw(st.booleans()):
        cut = data.draw(st.integers(0, len(text)))
        text = text[:cut] + data.draw(st.text(max_size=10)) + text[cut:]
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "mgtui.toml"
        path.write_text(text)
        try:
            station = load_station(path)
        except FileFormatError:
            return
        station.envelope()
        station.gather_settings()


SIM = RobotIdentity("sim", "simulated MG400 (seed 0)", seed=0)


@pytest.fixture(scope="module")
def journal_lines(tmp_path_factory):
    d = tmp_path_factory.mktemp("fuzz") / "s"
    s = Session.create(d, Manifest(SIM, GatherSettings(cols=2, rows=2)))
    s.append(Start(command="gather"))
    for k, dot in enumerate([(0, 0), (1, 0), (1, 1), (0, 1)]):
        x, y = 300.0 + 15 * dot[0], 15.0 * dot[1]
        s.append(Point(phase=TRAIN, plane=0, dot=dot, desired_mm=(x, y, -20.0), commanded_mm=(x + 1, y, -22.0),
                       last_sent_mm=(x + 1, y, -22.0), residual_mm=(0.0, 0.0, 0.0), joints_deg=(0.0, 10.0, 20.0, 0.0),
                       moves=2, converged=True, height_method="direct"))
    s.close()
    return d, (d / JOURNAL).read_text().splitlines()


@FUZZ
@given(data=st.data())
def test_a_journal_is_read_or_refused_by_name(journal_lines, data):
    d, lines = journal_lines
    lines = list(lines)
    for _ in range(data.draw(st.integers(1, 3))):
        k = data.draw(st.integers(0, len(lines) - 1))
        how = data.draw(st.sampled_from(["field", "text", "cut", "drop", "repeat"]))
        if how == "field":
            try:
                doc = json.loads(lines[k])
            except ValueError:
                continue                                     # already mangled
            if not isinstance(doc, dict) or not doc:
                continue
            key = data.draw(st.sampled_from(sorted(doc)))
            doc[key] = json.loads(json.dumps(data.draw(values), default=str))
            lines[k] = json.dumps(doc)
        elif how == "text":
            lines[k] = data.draw(st.text(max_size=40))
        elif how == "cut":
            lines[k] = lines[k][:data.draw(st.integers(0, len(lines[k])))]
        elif how == "drop":
            del lines[k]
            if not lines:
                lines = ["{}"]
        else:
            lines.insert(k, lines[k])
    torn = data.draw(st.booleans())
    with tempfile.TemporaryDirectory() as tmp:
        s = Path(tmp) / "s"
        s.mkdir()
        (s / "manifest.toml").write_bytes((d / "manifest.toml").read_bytes())
        (s / JOURNAL).write_text("\n".join(lines) + ("" if torn else "\n"))
        try:
            with Session.read(s) as session:
                gathered_points(session)
        except MgtuiError:
            return


class _Scripted:
    """A dashboard link that answers every command with the same bytes."""

    def __init__(self, reply: bytes) -> None:
        self.reply, self.pending = reply, b""

    def send(self, data: bytes) -> None:
        self.pending = self.reply

    def recv(self, timeout_s: float) -> bytes:
        data, self.pending = self.pending, b""
        if not data:
            raise TimeoutError
        return data

    def close(self) -> None:
        pass


replies = st.one_of(
    st.binary(max_size=60),
    st.builds(lambda err, vals, echo: f"{err},{{{','.join(vals)}}},{echo};".encode(),
              st.one_of(st.integers(-50000, 10).map(str), st.text(max_size=4)),
              st.lists(st.one_of(numbers.map(str), st.text(max_size=5), st.just("9" * 5000)), max_size=6),
              st.sampled_from(["RobotMode()", "GetPose()", ""])))


@FUZZ
@given(reply=replies, query=st.sampled_from(["mode", "pose", "joints", "alarms", "enable", "clear_alarm"]))
@example(reply=b"0,{" + b"9" * 5000 + b"},GetErrorID();", query="alarms")       # was int()'s ValueError
def test_an_mg400_reply_is_a_result_or_a_device_error(reply, query):
    robot = MG400("10.0.0.9", timeout_s=0.5, connect=lambda host, port, timeout: _Scripted(reply))
    robot.dashboard.open()
    try:
        out = getattr(robot, query)()
    except DeviceError:
        return
    if query in ("pose", "joints"):
        assert all(math.isfinite(v) for v in out)


@FUZZ
@given(fmt=st.sampled_from(sorted(FORMATS)), line=st.one_of(st.text(max_size=30), st.from_regex(
    r"\A(0?\d\dA|GN\d\d,)?[+-]?\d{1,400}(\.\d{0,5})?( ?mm)?\Z")))
def test_a_dial_line_is_a_reading_or_a_device_error(fmt, line):
    try:
        value = check_reading("dial", parse_line(fmt, line), (0.0, 12.7))
    except DeviceError:
        pass
    else:
        assert 0.0 <= value <= 12.7
    typed = ManualDial(lambda prompt: line)
    try:
        assert 0.0 <= typed.parse(line) <= 12.7
    except DeviceError:
        pass


@FUZZ
@given(text=st.one_of(st.text(max_size=20), st.from_regex(r"\A[+-]?[0-9_.eE]{0,8}\Z")))
@example(text="3_30")
@example(text="1e999")
def test_a_number_typed_in_is_a_plain_finite_number_or_refused(text):
    from mgtui.core.numbers import parse_number

    try:
        v = parse_number(text)
    except ValueError:
        return
    assert math.isfinite(v) and "_" not in text and v == float(text)


xyz_cells = st.one_of(numbers.map(str), st.sampled_from(["x", "y", "z", "name", "33O", "3_30", "", " 1 ", "nan"]),
                      st.text(max_size=6))


@FUZZ
@given(rows=st.lists(st.lists(xyz_cells, min_size=0, max_size=5), max_size=5),
       encoding=st.sampled_from(["utf-8", "utf-8-sig", "utf-16", "latin-1"]))
@example(rows=[["33O", "0", "-20"], ["330", "0", "-20"]], encoding="utf-8")
@example(rows=[["3_30", "0", "-20"]], encoding="utf-8")
def test_a_csv_of_points_to_correct_is_read_or_refused_by_name(rows, encoding):
    from mgtui.storage.points_csv import read_xyz_csv

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "in.csv"
        text = "\n".join(",".join(r) for r in rows) + "\n"
        try:
            path.write_bytes(text.encode(encoding))
        except UnicodeEncodeError:
            return
        try:
            got = read_xyz_csv(path)
        except FileFormatError as exc:
            assert str(path) in str(exc)
            return
    numeric = [r for r in rows if any(c.strip() for c in r) and all(_plain(c) for c in r)]
    assert len(got) in (len(numeric), len([r for r in rows if any(c.strip() for c in r)]) - 1)
    assert all(all(math.isfinite(v) for v in p) for _, _, p in got)


def _plain(cell: str) -> bool:
    from mgtui.core.numbers import parse_number

    try:
        parse_number(cell)
    except ValueError:
        return False
    return True


point_json_values = st.recursive(st.one_of(numbers, st.text(max_size=6), st.booleans(), st.none()),
                                 lambda inner: st.one_of(st.lists(inner, max_size=7),
                                                         st.dictionaries(st.text(max_size=6), inner, max_size=3)),
                                 max_leaves=12)


@FUZZ
@given(data=st.data())
@example(data=None)
def test_a_point_json_is_corrected_or_refused_by_name(full_profile, data):
    from mgtui.deploy.points_json import correct_points_json

    point = {"name": "P1", "alias": "", "armOrientation": "right", "coordinate": [350.0, 0.0, -20.0, 0.0, 0, 0],
             "tool": 0, "user": 0, "joint": [0.0, 30.0, 30.0, 0.0, 0, 0]}
    if data is None:
        point["joint"] = 5                                           # was a TypeError
    else:
        key = data.draw(st.sampled_from([*point, "extra"]))
        point[key] = data.draw(point_json_values)
    with tempfile.TemporaryDirectory() as tmp:
        src, out = Path(tmp) / "point.json", Path(tmp) / "out.json"
        try:
            src.write_text(json.dumps([point]))
        except ValueError:                                           # an int json.dumps will not write
            return
        try:
            correct_points_json(full_profile[2], src, out, extrapolate=True)
        except MgtuiError as exc:
            assert str(src) in str(exc) or "tool" in str(exc)
            assert not out.exists()
        else:
            assert json.loads(out.read_text())[0]["name"] == point["name"]


@pytest.mark.parametrize("reader", ["profile", "station", "points.json", "manifest", "journal"])
def test_deep_nesting_and_huge_integers_are_named_errors(tmp_path, reader, small_session):
    from mgtui.deploy.points_json import read_points_json

    deep_toml, deep_json = "x = " + "[" * 5000 + "]" * 5000 + "\n", "[" * 100000 + "]" * 100000
    huge_toml, huge_json = f"x = {10**400}\n", f"[{{\"coordinate\": [{10**400}, 0, 0, 0]}}]"
    twice_toml, twice_json = "x = 1\nx = 2\n", '[{"coordinate": [1, 0, 0, 0], "coordinate": [2, 0, 0, 0]}]'
    session, _ = small_session
    session.close()
    for text in ((deep_toml, huge_toml, twice_toml) if reader in ("profile", "station", "manifest")
                 else (deep_json, huge_json, twice_json)):
        if reader == "profile":
            (tmp_path / "p.toml").write_text(text)
            read = lambda: load_profile(tmp_path / "p.toml")  # noqa: E731
        elif reader == "station":
            (tmp_path / "s.toml").write_text(text)
            read = lambda: load_station(tmp_path / "s.toml")  # noqa: E731
        elif reader == "points.json":
            (tmp_path / "point.json").write_text(text)
            read = lambda: read_points_json(tmp_path / "point.json")  # noqa: E731
        elif reader == "manifest":
            (session.path / "manifest.toml").write_text(text)
            read = lambda: Session.read(session.path)  # noqa: E731
        else:
            (session.path / JOURNAL).write_text(text.replace("[", "{\"a\":[", 1) + "\n" if text is deep_json
                                               else '{"type":"start","seq":1,"seq":2}\n' if text is twice_json
                                               else '{"type":"start","seq":' + str(10**400) + '}\n' + "\n")
            read = lambda: Session.read(session.path)  # noqa: E731
        with pytest.raises(FileFormatError, match="nested deeper|integer|too large|whole number|not valid|twice"):
            read()


@FUZZ
@given(name=st.text(max_size=40))
@example(name="]]\n--[[\r\x00\x1b[2J\u202e")
def test_any_name_comes_back_as_it_was_from_every_language_it_is_written_in(name):
    """The writers' escapes, read back by the real readers: Lua, an HTML parser, the csv module."""
    import csv
    import html.parser
    import io

    from conftest import LUAS

    from mgtui.escaping import csv_text, html_text, lua_comment, lua_string, terminal

    lua = LUAS["5.3"].LuaRuntime(encoding=None)
    assert lua.execute("return " + lua_string(name)) == name.encode("utf-8", "surrogatepass")
    assert lua.execute("-- " + lua_comment(name) + "\nreturn 1") == 1          # the comment ends on its line

    class Text(html.parser.HTMLParser):
        def __init__(self):
            super().__init__(convert_charrefs=True)
            self.text, self.tags = "", 0

        def handle_data(self, data):
            self.text += data

        def handle_starttag(self, tag, attrs):
            self.tags += 1

    page = Text()
    page.feed(f"<p>{html_text(name)}</p>")
    assert page.tags == 1 and page.text == terminal(name)
    out = io.StringIO()
    csv.writer(out).writerow([csv_text(name), "1.0"])
    row = next(csv.reader(io.StringIO(out.getvalue())))
    shown = terminal(name, keep_newlines=False)
    assert len(row) == 2 and row[0] == ("'" + shown if shown[:1] in ("=", "+", "-", "@") else shown)
