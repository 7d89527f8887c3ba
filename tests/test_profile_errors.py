"""Every malformed or tampered profile gives an error that names the file and the field."""

import tomllib

import pytest
import tomli_w

from mgtui.errors import FileFormatError
from mgtui.runtime import load_profile
from mgtui.storage.profile_format import checksum


@pytest.fixture
def doc(full_profile):
    _, path, _, _ = full_profile
    return tomllib.loads(path.read_text())


def write(tmp_path, doc, resign=True):
    if resign:
        doc["profile"]["checksum"] = checksum(doc)
    path = tmp_path / "bad.toml"
    path.write_text(tomli_w.dumps(doc))
    return path


def expect(path, field, match=""):
    with pytest.raises(FileFormatError) as err:
        load_profile(path)
    assert str(path) in str(err.value) and err.value.field == field, str(err.value)
    assert match in str(err.value)


def test_valid_profile_loads(full_profile):
    _, path, _, _ = full_profile
    p = load_profile(path)
    assert p.method == "bilinear" and p.model.shape == (11, 26) and p.model.plane_z_mm == (0.0,)
    assert p.meta["gathered"]["points"] == 286


def test_tampered_value_is_caught_by_the_checksum(tmp_path, doc):
    doc["model"]["corrections_mm"][5][2] += 0.5
    expect(write(tmp_path, doc, resign=False), "profile.checksum", "edited or damaged")


@pytest.mark.parametrize("mutate, field, match", [
    (lambda d: d["model"].pop("pitch_mm"), "model.pitch_mm", "missing"),
    (lambda d: d["model"].__setitem__("pitch_mm", [15.0]), "model.pitch_mm", "expected 2 finite numbers"),
    (lambda d: d["model"].__setitem__("pitch_mm", [15.0, -1.0]), "model.pitch_mm", "positive"),
    (lambda d: d["model"].__setitem__("shape", [11, 26]), "model.shape", "[planes, rows, cols]"),
    (lambda d: d["model"].__setitem__("shape", [1, 11, 25]), "model.corrections_mm", "expected 275 rows"),
    (lambda d: d["model"].__setitem__("shape", [2, 11, 26]), "model.shape", "bilinear map cannot have 2"),
    (lambda d: d["model"]["corrections_mm"].__setitem__(3, [0.1, "x", 0.2]), "model.corrections_mm[3]", "finite"),
    (lambda d: d["model"]["corrections_mm"].__setitem__(4, [0.1, float("nan"), 0.2]), "model.corrections_mm[4]", "finite"),
    (lambda d: d["model"].__setitem__("grid_angle_deg", "ninety"), "model.grid_angle_deg", "expected number"),
    (lambda d: d["model"].__setitem__("height_band_mm", -1), "model.height_band_mm", "negative"),
    (lambda d: d["model"].__setitem__("kind", "spline"), "model.kind", "unknown model kind"),
    (lambda d: d["model"].__setitem__("kind", "trilinear"), "model.shape", "trilinear map cannot have 1"),
    (lambda d: d["gathered"].pop("tool_mm"), "gathered.tool_mm", "missing"),
    (lambda d: d["profile"].__setitem__("method", "magic"), "profile.method", "unknown method"),
    (lambda d: d["profile"].__setitem__("schema", 99), "profile.schema", "schema 1"),
    (lambda d: d["profile"].__setitem__("format", "other"), "profile.format", "expected"),
    (lambda d: d["frames"].pop("train"), "frames.train", "missing"),
    (lambda d: d["profile"].__setitem__("schema", 2), "profile.schema", "newer mgtui (schema 2)"),
    (lambda d: d["profile"].__setitem__("colour", "red"), "profile.colour", "unknown key"),
    (lambda d: d.__setitem__("extras", {"a": 1}), "extras", "unknown key"),
    (lambda d: d["model"].__setitem__("spline_order", 3), "model.spline_order", "unknown key"),
    (lambda d: d["gathered"].__setitem__("points", 0), "gathered.points", "≥ 1"),
    (lambda d: d["gathered"]["mapped_area"].pop("extent_mm"), "gathered.mapped_area.extent_mm", "missing"),
    (lambda d: d["statistics"]["position_error"]["total"].__setitem__("mean", "big"),
     "statistics.position_error.total.mean", "expected number"),
    (lambda d: d["statistics"]["fit"].__setitem__("seconds", [1]), "statistics.fit.seconds", "finite number"),
    (lambda d: d["statistics"]["fit"].__setitem__("a[b", {"c.d": "x"}), "statistics.fit.a[b.c.d", "finite number"),
    (lambda d: d["profile"].__setitem__("max_correction_mm", -2.0), "profile.max_correction_mm", "positive"),
    (lambda d: d["profile"].__setitem__("max_correction_mm", 1e20), "profile.max_correction_mm", "guards nothing"),
    (lambda d: d["profile"].__setitem__("name", 7), "profile.name", "expected str"),
])
def test_malformed_fields_are_named(tmp_path, doc, mutate, field, match):
    mutate(doc)
    expect(write(tmp_path, doc), field, match)


def test_not_toml_and_missing_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[profile\nformat = 1")
    expect(bad, "(file)", "not valid TOML")
    expect(tmp_path / "absent.toml", "(file)", "not found")
    bad.write_bytes(b"\xff\xfe\x00")
    expect(bad, "(file)", "not UTF-8")


@pytest.mark.parametrize("mutate, field, match", [
    (lambda d: d["model"]["net"]["x_std"].__setitem__(0, 0.0), "model.net.x_std", "positive"),
    (lambda d: d["model"]["net"]["y_std"].__setitem__(1, -1.0), "model.net.y_std", "positive"),
    (lambda d: d["model"]["net"]["layers"][-1]["bias"].append(0.0), "model.net.layers[LAST].bias", "3 outputs"),
    (lambda d: d["model"]["net"]["x_mean"].append(0.0), "model.net.x_mean", "expected 3 finite numbers"),
    (lambda d: d["model"].__setitem__("use_z", False), "model.net.x_mean", "expected 2 finite numbers"),
    (lambda d: d["model"]["net"]["layers"][0].__setitem__("dropout", 0.1), "model.net.layers[0].dropout", "unknown"),
])
def test_forged_networks_are_refused(tmp_path, profiles, mutate, field, match):
    doc = tomllib.loads(profiles["nn-cartesian"].path.read_text())
    mutate(doc)
    expect(write(tmp_path, doc), field.replace("LAST", str(len(doc["model"]["net"]["layers"]) - 1)), match)


@pytest.mark.parametrize("key", ["l1x_mm", "l2_mm", "l3_mm"])
def test_hybrid_link_lengths_must_be_positive(tmp_path, profiles, key):
    doc = tomllib.loads(profiles["hybrid"].path.read_text())
    doc["model"]["kinematics"][key] = -174.0
    expect(write(tmp_path, doc), f"model.kinematics.{key}", "positive")


def test_a_date_or_deep_nesting_is_a_named_error(tmp_path, full_profile):
    _, path, _, _ = full_profile
    text = path.read_text()
    dated = tmp_path / "dated.toml"
    created = next(line for line in text.splitlines() if line.startswith("created = "))
    dated.write_text(text.replace(created, "created = 2026-12-15T10:00:00Z"))
    expect(dated, "profile.created", "datetime")
    deep = tmp_path / "deep.toml"
    deep.write_text(text + "\n[extra]\nx = " + "[" * 2000 + "]" * 2000 + "\n")
    expect(deep, "(file)", "nested")
    deeper = tmp_path / "deeper.toml"
    deeper.write_text(text + "\n[extra]\nx = " + "[" * 100 + "]" * 100 + "\n")
    expect(deeper, "extra.x" + "[0]" * 15, "nested deeper")
