"""The CLI as a technician uses it: results on stdout, one-line reasons and non-zero exits on failure."""

import numpy as np
import pytest

from mgtui.cli import main


@pytest.fixture
def gathered(tmp_path):
    sdir = tmp_path / "s"
    assert main(["gather", "--sim", "--session", str(sdir), "--cols", "6", "--rows", "4", "--repeatability"]) == 0
    return sdir


def test_gather_fit_apply_report(capsys, gathered, tmp_path):
    out = capsys.readouterr()
    assert "gathered 24 points" in out.out and "repeatability pass: 24 points" in out.out
    assert "gathering:" in out.err                                    # progress goes to stderr
    prof = tmp_path / "p.toml"
    assert main(["fit", str(gathered), "--method", "bilinear", "-o", str(prof)]) == 0
    assert "bilinear from 24 points, mapped area 75 × 45 mm" in capsys.readouterr().out
    from mgtui.runtime import load_profile

    p = load_profile(prof)
    inside = p.model.frame.to_base(np.array([20.0, 10.0, 0.0]))
    assert main(["apply", str(prof), ",".join(str(v) for v in inside)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("desired_x") and len(lines) == 2
    assert np.allclose([float(v) for v in lines[1].split(",")[3:]], p.correct(*inside), atol=1e-3)
    assert main(["report", str(gathered)]) == 0
    report = capsys.readouterr().out
    assert "Position errors" in report and "Repeatability" in report and "Average" in report


def test_apply_with_a_csv_and_frames(gathered, tmp_path, capsys):
    prof = tmp_path / "p.toml"
    main(["fit", str(gathered), "-o", str(prof)])
    from mgtui.runtime import load_profile

    p = load_profile(prof)
    o = p.correct(*p.model.frame.to_base(np.array([5.0, 5.0, 0.0])))
    x = p.correct(*p.model.frame.to_base(np.array([60.0, 6.0, 0.0])))
    csv = tmp_path / "pts.csv"
    csv.write_text("x,y,z\n0,0,0\n10,10,0\n")
    capsys.readouterr()
    assert main(["apply", str(prof), "--csv", str(csv), "--frame", ",".join(map(str, o)), ",".join(map(str, x))]) == 0
    rows = capsys.readouterr().out.splitlines()[1:]
    assert len(rows) == 2 and np.allclose([float(v) for v in rows[0].split(",")[3:]], o, atol=1e-3)
    assert main(["apply", str(prof), "0,0,0", "--translated", ",".join(map(str, o))]) == 0


@pytest.mark.parametrize("argv, reason", [
    (["apply", "{prof}", "0,0,0"], "beyond the edge of the mapped area"),
    (["apply", "{prof}"], "no points given"),
    (["fit", "{tmp}/nowhere", "-o", "{tmp}/x.toml"], "no session directory or points CSV here"),
    (["report", "{tmp}/nowhere"], "no session here"),
    (["apply", "{tmp}/missing.toml", "1,2,3"], "not found"),
    (["test", "--sim", "--session", "{tmp}/nowhere", "--profile", "{prof}"], "no session here"),
    (["apply", "{prof}", "-20,5,3"], "point (-20.000, 5.000, 3.000) mm is "),            # a negative x is a point
    (["apply", "{prof}", "--extrapolate", "5000,0,900"], "out of the arm's reach"),       # points after an option
    (["apply", "{prof}", "300,0,-20", "--tool", "-35,0,-95"],                             # and a negative tool offset
     "point (300.000, 0.000, -20.000) mm (for the tool the profile was gathered with: ("),
])
def test_failures_exit_non_zero_with_one_line(gathered, tmp_path, capsys, argv, reason):
    prof = tmp_path / "p.toml"
    main(["fit", str(gathered), "-o", str(prof)])
    capsys.readouterr()
    argv = [a.format(prof=prof, tmp=tmp_path) for a in argv]
    assert main(argv) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("mgtui: error:") and reason in err


def test_a_fault_stops_with_the_alarm_and_the_same_command_resumes(tmp_path, capsys):
    sdir = tmp_path / "s"
    base = ["gather", "--sim", "--session", str(sdir), "--cols", "6", "--rows", "4"]
    assert main(base + ["--fault", "alarm@30"]) == 1
    assert "alarm 112: collision detected" in capsys.readouterr().err
    assert main(base) == 0
    assert "gathered 24 points" in capsys.readouterr().out
    assert main(base + ["--seed", "5"]) == 1
    assert "not 5" in capsys.readouterr().err


def test_test_run_on_a_slid_board_prints_the_thesis_tables(gathered, tmp_path, capsys):
    prof = tmp_path / "p.toml"
    main(["fit", str(gathered), "-o", str(prof)])
    capsys.readouterr()
    assert main(["test", "--sim", "--session", str(gathered), "--profile", str(prof), "--shift", "4.2,3.1"]) == 0
    out = capsys.readouterr().out
    assert "Uncorrected" in out and "Corrected" in out and "outside the mapped area" in out
    html_dir = tmp_path / "report"                                  # and the report with pictures
    assert main(["report", str(gathered), "--html", str(html_dir)]) == 0
    assert f"wrote {html_dir / 'index.html'}" in capsys.readouterr().out
    page = (html_dir / "index.html").read_text()
    pngs = sorted(p.name for p in html_dir.glob("*.png"))
    assert pngs == ["gathered.png", "moved-1-after.png", "moved-1-histogram.png", "moved-1.png"]
    assert page.count("data:image/png;base64,") == 4 and "http" not in page.replace("http-equiv", "")
    assert "RP = l̄ + 3·S" in page and "AP, test test, corrected" in page and "Position errors" in page
    assert all((html_dir / n).read_bytes().startswith(b"\x89PNG") for n in pngs)


def test_points_export(gathered, tmp_path, capsys):
    assert main(["points", str(gathered), "-o", str(tmp_path / "p.csv")]) == 0
    assert (tmp_path / "p.csv").read_text().startswith("desired_x,desired_y,desired_z,commanded_x")


def test_the_app_needs_a_robot(capsys):
    assert main([]) == 1
    assert "mgtui --sim" in capsys.readouterr().err


@pytest.mark.parametrize("args, named", [(["--sim", "--seed", "-3"], "--seed: -3 is out of range"),
                                          (["--sim", "--camera", "9"], "--camera: 9 is out of range"),
                                          (["--sim", "--camera", "x"], "--camera: 'x' is not a whole number"),
                                          (["--sim", "--step", "dial"], "--step: invalid choice: 'dial'"),
                                          (["--sim", "--dashboard-port", "70000"], "70000 is out of range"),
                                          (["gather", "--sim", "--session", "s", "--cols", "0"], "--cols: 0 is out"),
                                          (["gather", "--sim", "--session", "s", "--threshold", "nan"],
                                           "'nan' is not a finite number"),
                                          (["gather", "--sim", "--session", "s", "--max-moves", "0"], "0 is out"),
                                          (["apply", "p.toml", "330,nan,0"], "is not a finite number")])
def test_options_are_checked_before_anything_opens(capsys, args, named):
    with pytest.raises(SystemExit) as exit_:
        main(args)
    assert exit_.value.code == 2 and named in capsys.readouterr().err


def test_a_file_where_the_session_should_be_is_named(capsys, tmp_path):
    (tmp_path / "s").write_text("not a session")
    assert main(["gather", "--sim", "--session", str(tmp_path / "s")]) == 1
    assert "a file is in the way, not a session directory" in capsys.readouterr().err


def test_fit_help_lists_every_method(capsys):
    with pytest.raises(SystemExit):
        main(["fit", "--help"])
    out = capsys.readouterr().out
    for m in ("bilinear", "trilinear", "nn-cartesian", "nn-joint", "hybrid", "auto"):
        assert f"  {m} " in out


def test_compare_prints_every_method_side_by_side(capsys, tmp_path):
    sdir = tmp_path / "s"
    assert main(["gather", "--sim", "--session", str(sdir), "--cols", "7", "--rows", "5", "--planes", "0,10"]) == 0
    capsys.readouterr()
    assert main(["compare", str(sdir)]) == 0
    out = capsys.readouterr().out
    header = [line for line in out.splitlines() if line.startswith("Error (mm)")][0]
    assert all(m in header for m in ("trilinear", "nn-cartesian", "nn-joint", "hybrid"))
    assert "Fit (s)" in out and "Total Average" in out


def test_gather_takes_the_camera_tcp_given_or_kept_in_the_station(tmp_path, capsys):
    from mgtui.core.kinematics import Tool
    from mgtui.storage.session import Session

    assert main(["gather", "--sim", "--session", str(tmp_path / "s"), "--cols", "4", "--rows", "3",
                 "--tool", "60.2,4.3,0"]) == 0
    with Session.open(tmp_path / "s") as s:
        assert s.manifest.gather.tool == Tool(60.2, 4.3, 0.0)
    station = tmp_path / "mgtui.toml"
    station.write_text("# the cell by the window\n[camera]\ntcp_mm = [60.1, 4.4, 0.0]   # measured\n")
    assert main(["gather", "--sim", "--config", str(station), "--session", str(tmp_path / "t"), "--cols", "4",
                 "--rows", "3"]) == 0
    with Session.open(tmp_path / "t") as s:
        assert s.manifest.gather.tool == Tool(60.1, 4.4, 0.0)


def test_pallet_prints_or_writes_the_slots_and_keeps_the_teach_points(capsys, tmp_path, full_profile):
    from mgtui.runtime import Tool

    _, profile_path, camera, _ = full_profile
    p = camera.with_tool(Tool())                                             # the flange, as export-lua
    local = np.array([[30.0, 20, 0], [340, 25, 0], [335, 130, 0], [25, 125, 0]])
    corners = p.correct_many(p.model.frame.to_base(local) - p.lookup_shift_mm())
    given = [",".join(f"{v:.4f}" for v in c) for c in corners]
    assert main(["pallet", str(profile_path), "--teach", *given, "--counts", "4,3"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "slot,layer,row,col,x,y,z,r" and len(lines) == 1 + 12
    assert lines[1] == "1,1,1,1," + given[0] + ",0.0000" and lines[4] == "4,1,1,4," + given[1] + ",0.0000"
    assert lines[12] == "12,1,3,4," + given[2] + ",0.0000" and lines[9].startswith("9,1,3,1," + given[3])
    out = tmp_path / "slots.lua"
    turned = [f"{c},{r}" for c, r in zip(given, (0, 10, 10, 0))]
    assert main(["pallet", str(profile_path), "--teach", *turned, "--counts", "4,3", "--lua", "-o", str(out)]) == 0
    assert capsys.readouterr().out == f"wrote 12 slots to {out}\n"
    lua = out.read_text()
    assert lua.startswith(f"-- {p.name!r} ({p.method}): 12 slots, counts {{4, 3}}") and lua.count("{") == 3 + 12
    assert len(lua.splitlines()) == 2 + 12 + 1                               # a slot per line
    assert main(["pallet", str(profile_path), "--teach", *given[:2], "--counts", "5"]) == 0
    assert len(capsys.readouterr().out.splitlines()) == 1 + 5
    with pytest.raises(SystemExit):
        main(["pallet", str(profile_path), "--teach", *given, "--counts", "0,4"])
    assert "--counts: '0,4' is not N" in capsys.readouterr().err
    crossed = [given[0], given[2], given[1], given[3]]
    assert main(["pallet", str(profile_path), "--teach", *crossed, "--counts", "3,2"]) == 1
    assert "cross over" in capsys.readouterr().err
    assert main(["pallet", str(profile_path), "--teach", turned[0], *given[1:], "--counts", "3,2"]) == 1
    assert "some teach points have r and some do not" in capsys.readouterr().err
    assert main(["pallet", str(profile_path), "--teach", "1000,0,0", given[1], "--counts", "3"]) == 1
    err = capsys.readouterr().err
    assert "teach point P1, taught at (1000.000, 0.000, 0.000) mm" in err and "beyond the edge of the mapped area" \
        in err and "--extrapolate" in err


def test_apply_filters_a_csv_into_a_file_whole_or_not_at_all(capsys, tmp_path, full_profile):
    _, profile_path, p, _ = full_profile
    inside = p.model.frame.to_base(np.array([[20.0, 10.0, 0.0], [200.0, 80.0, 0.0]]))
    src, out = tmp_path / "in.csv", tmp_path / "out.csv"
    src.write_text("x,y,z\n" + "".join(",".join(f"{v:.3f}" for v in q) + "\n" for q in inside))
    assert main(["apply", str(profile_path), "--csv", str(src), "-o", str(out)]) == 0
    rows = out.read_text().splitlines()
    assert len(rows) == 3 and np.allclose([float(v) for v in rows[2].split(",")[3:]], p.correct(*inside[1]), atol=1e-3)
    kept = out.read_text()
    src.write_text(src.read_text() + "5000,0,0\n")
    assert main(["apply", str(profile_path), "--csv", str(src), "-o", str(out)]) == 1
    assert "already exists" in capsys.readouterr().err and out.read_text() == kept
    assert main(["apply", str(profile_path), "--csv", str(src), "-o", str(out), "--replace"]) == 1
    err = capsys.readouterr().err
    assert f"{src}: line 4: point (5000.000" in err and "--extrapolate" in err and out.read_text() == kept


def test_apply_filters_a_dobotstudio_point_json(capsys, tmp_path, full_profile):
    import json

    from mgtui.core import kinematics as kin

    _, profile_path, p, _ = full_profile
    flange = p.with_tool(kin.FLANGE)
    inside = p.model.frame.to_base(np.array([[60.0, 40.0, 0.0], [250.0, 90.0, 0.0]]))
    inside -= kin.tool_shift_mm(p.tool, kin.FLANGE, p.r_deg)               # the flange over those places
    points = [{"id": k, "name": f"P{k}", "coordinate": [*map(float, q), 5.0, 0, 0], "tool": 0, "user": 0,
               "armOrientation": "right", "joint": [0, 0, 0, 0, 0, 0]} for k, q in enumerate(inside, start=1)]
    src, out = tmp_path / "point.json", tmp_path / "corrected.json"
    src.write_text(json.dumps(points))
    assert main(["apply", str(profile_path), "--points-json", str(src), "-o", str(out)]) == 0
    got = json.loads(out.read_text())
    assert [g["name"] for g in got] == ["P1", "P2"] and got[0]["coordinate"][3:] == [5.0, 0, 0]
    assert np.allclose(got[1]["coordinate"][:3], flange.correct(*inside[1]), atol=1e-4)
    q = kin.inverse(np.array(got[1]["coordinate"][:4]))
    assert np.allclose(got[1]["joint"][:4], q, atol=1e-3) and got[1]["joint"][4:] == [0, 0]
    points[1]["tool"], points[1]["user"] = 3, 0
    src.write_text(json.dumps(points))
    assert main(["apply", str(profile_path), "--points-json", str(src), "-o", str(tmp_path / "no.json")]) == 1
    assert "[1] (P2): is for tool 3" in capsys.readouterr().err and not (tmp_path / "no.json").exists()
    points[1]["user"] = 1
    src.write_text(json.dumps(points))
    assert main(["apply", str(profile_path), "--points-json", str(src), "-o", str(tmp_path / "no.json")]) == 1
    assert "[1] (P2).user" in capsys.readouterr().err


def test_fit_names_an_outlier_dot_and_gather_redo_takes_it_again(gathered, tmp_path, capsys):
    import json

    journal = gathered / "journal.jsonl"
    lines = journal.read_text().splitlines()
    k = next(i for i, line in enumerate(lines) if '"type":"point"' in line and '"dot":[3,2]' in line)
    rec = json.loads(lines[k])
    rec["commanded_mm"][2] += 1.5                                  # the dot misread by 1.5 mm in height
    lines[k] = json.dumps(rec, separators=(",", ":"))
    journal.write_text("\n".join(lines) + "\n")
    capsys.readouterr()
    assert main(["fit", str(gathered), "-o", str(tmp_path / "p.toml")]) == 1
    err = capsys.readouterr().err
    assert "dot (3, 2): correction" in err and f"mgtui gather --session {gathered} --redo 3,2" in err
    assert main(["gather", "--sim", "--session", str(gathered), "--redo", "3,2"]) == 0
    assert "gathered 24 points into" in (out := capsys.readouterr().out) and "(1 this run" in out
    assert main(["fit", str(gathered), "-o", str(tmp_path / "p.toml")]) == 0
    assert main(["gather", "--sim", "--session", str(gathered), "--redo", "9,0"]) == 1
    assert "dot (9, 0) is not on the 6 × 4 grid" in capsys.readouterr().err
