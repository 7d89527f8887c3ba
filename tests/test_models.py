"""Every correction model: fit, profile round trip, numpy runtime vs torch, frames, refusal outside."""

import numpy as np
import pytest
from conftest import gather_board, sim_session

from mgtui.core import kinematics as kin
from mgtui.core.kinematics import Tool
from mgtui.core.model_kinds import KINDS
from mgtui.correction.nn_train import torch_forward
from mgtui.devices.sim import SimCell
from mgtui.procedures.export import export_profile, load_source
from mgtui.runtime import OutsideMappedArea, load_profile
from mgtui.storage.manifest import GatherSettings
from mgtui.storage.records import TRAIN, Point
from mgtui.storage.session import Session


def inside_points(profile, n=40, seed=0):
    a = profile.model.area
    rng = np.random.default_rng(seed)
    (wx, wy), (lo, hi) = a.extent_mm, a.z_range_mm
    local = np.stack([rng.uniform(0, wx, n), rng.uniform(0, wy, n), rng.uniform(lo + 2, hi - 2, n)], 1)
    return a.frame.to_base(local)


def test_multi_plane_gathering_records_each_plane(planes_session):
    with Session.open(planes_session) as s:
        pts = s.records(Point, phase=TRAIN)
        assert sorted({p.plane for p in pts}) == [0, 1, 2] and len(pts) == 7 * 5 * 3
        by_plane = {k: np.mean([p.desired_mm[2] for p in pts if p.plane == k]) for k in range(3)}
        assert by_plane[1] - by_plane[0] == pytest.approx(10.0) and by_plane[2] - by_plane[0] == pytest.approx(20.0)


@pytest.mark.parametrize("method", ["trilinear", "nn-cartesian", "nn-joint", "kinematic", "hybrid"])
def test_every_model_corrects_the_gathered_points(profiles, planes_session, method):
    src = load_source(planes_session)
    p = profiles[method]
    predicted = p.correct_many(src.points.desired_mm)
    miss = np.linalg.norm(predicted - src.points.commanded_mm, axis=1)
    assert miss.mean() < 0.06                      # within repeatability of what was measured
    assert np.linalg.norm(src.points.corrections_mm, axis=1).mean() > 0.5


@pytest.mark.parametrize("method", ["trilinear", "nn-cartesian", "nn-joint", "kinematic", "hybrid"])
def test_profile_round_trip_frames_and_refusal(profiles, method):
    p = profiles[method]
    again = load_profile(p.path)
    pts = inside_points(p)
    assert np.allclose(again.correct_many(pts), p.correct_many(pts), atol=1e-12)
    assert np.allclose([again.correct(*q) for q in pts[:5]], again.correct_many(pts[:5]), atol=1e-9)
    a = p.model.area
    origin = p.correct(*a.frame.to_base(np.array([10.0, 10.0, 5.0])))
    x_point = p.correct(*a.frame.to_base(np.array([80.0, 12.0, 5.0])))
    for frame in (p.frame(origin, x_point), p.translated_frame(origin)):
        assert np.allclose(frame.correct(0.0, 0.0, 0.0), origin, atol=1e-4)
    outside = a.frame.to_base(np.array([a.extent_mm[0] + 3.0, 10.0, 5.0]))
    with pytest.raises(OutsideMappedArea):
        p.correct(*outside)
    assert np.all(np.isfinite(p.correct(*outside, extrapolate=True)))


def test_numpy_runtime_agrees_with_torch(profiles):
    cart, joint = profiles["nn-cartesian"], profiles["nn-joint"]
    pts = inside_points(cart)
    g = cart.model.area.to_grid(pts)
    via_torch = pts + torch_forward(cart.model.net, g)
    assert np.max(np.abs(cart.correct_many(pts) - via_torch)) < 1e-6
    q = kin.inverse(np.column_stack([pts, np.zeros(len(pts))]), tool=joint.tool, limits=None)
    dq = torch_forward(joint.model.net, q[:, :3])
    q2 = q.copy()
    q2[:, :3] += dq
    q2[:, 3] -= dq[:, 0]
    via_torch = kin.forward(q2, tool=joint.tool)[:, :3]
    assert np.max(np.abs(joint.correct_many(pts) - via_torch)) < 1e-6


def test_hybrid_identifies_the_simulated_arm_from_three_planes(tmp_path, full_profile, monkeypatch):
    """On an arm of the model's own structure: the simulator's transmission errors (gear ratios, J1's
    twice-per-turn wander) are not in the model, and the values it finds for them are a compensating set."""
    from mgtui.correction.kinematic import identify
    from mgtui.devices.sim.robot_model import RobotErrorModel

    monkeypatch.setattr(RobotErrorModel, "_transmission", staticmethod(lambda rng: {}))
    d = tmp_path / "three"
    cell, session = sim_session(d, GatherSettings(frame_approaches=2, planes_dz_mm=(0.0, 10.0, 20.0)))
    with cell, session:
        gather_board(cell, session)
    src = load_source(d)
    ident = identify(src.points, src.ctx.tool, src.ctx.r_deg)
    truth = SimCell.create(0).robot.model
    k, sd = ident.params, ident.std_errors
    assert ident.inseparable == ()                   # three planes tell every parameter of the arm apart
    for got, true, name in ((k.j2_offset_deg, truth.joint_offsets_deg[1], "j2_offset_deg"),
                            (k.j3_offset_deg, truth.joint_offsets_deg[2], "j3_offset_deg"),
                            (k.geometry.l1x_mm, truth.geometry.l1x_mm, "l1x_mm"),
                            (k.geometry.l2_mm, truth.geometry.l2_mm, "l2_mm"),
                            (k.geometry.l3_mm, truth.geometry.l3_mm, "l3_mm"), (k.sag_mm, truth.sag_mm, "sag_mm")):
        assert abs(got - true) <= 3 * sd[name], name  # the truth within its stated uncertainty
    assert ident.rms_mm < 0.08                      # what is left is scatter, backlash and noise
    one_plane = load_source(full_profile[0])
    loose = identify(one_plane.points, one_plane.ctx.tool, one_plane.ctx.r_deg)
    assert {"j2_offset_deg", "j3_offset_deg", "sag_mm"} <= set(loose.inseparable)    # one plane cannot: it says so
    assert not set(loose.inseparable) & set(loose.std_errors)                        # and claims no uncertainty
    from mgtui.report import structure_note

    three = structure_note(export_profile(d, tmp_path / "three.toml", "hybrid"))    # what `fit` prints
    assert three.startswith("the arm's structure: J2 zero +") and "±" in three and "not told apart" not in three
    one = structure_note(export_profile(full_profile[0], tmp_path / "one.toml", "hybrid"))
    assert "not told apart by these points: J2 zero, J3 zero" in one and "gather several planes" in one
    assert structure_note(export_profile(full_profile[0], tmp_path / "b.toml", "bilinear")) == ""


def test_another_tool_moves_cartesian_lookups_to_the_flange_equivalent(profiles):
    p = profiles["trilinear"]
    pts = inside_points(p, seed=3)[:1]
    shifted = p.with_tool(Tool(p.tool.x_mm - 5.0, p.tool.y_mm, p.tool.z_mm))
    # the new tool's tip 5 mm closer along base x (r = 0): look up the map 5 mm further on
    expected = pts + p.model.evaluate(pts + np.array([5.0, 0.0, 0.0]))
    assert np.allclose(shifted.correct_many(pts), expected, atol=1e-12)


def test_bilinear_refuses_several_planes_and_trilinear_one(planes_session, tmp_path, small_session):
    from mgtui.errors import MgtuiError

    with pytest.raises(MgtuiError, match="span 3 planes"):
        export_profile(planes_session, tmp_path / "b.toml", "bilinear")
    assert export_profile(planes_session, tmp_path / "b.toml", "bilinear", plane=1).model.kind == "bilinear"
    with pytest.raises(MgtuiError, match="two or more planes"):
        export_profile(small_session[0].path, tmp_path / "t.toml", "trilinear")


def test_auto_picks_by_cross_validation_and_says_why(planes_session, tmp_path):
    p = export_profile(planes_session, tmp_path / "auto.toml", "auto")
    sel = p.meta["selection"]
    assert p.method == sel["chosen"] == min(sel["held_out_mean_mm"], key=sel["held_out_mean_mm"].get)
    assert "testing on the rows in between" in sel["by"]
    assert set(sel["held_out_mean_mm"]) == {"trilinear", "nn-cartesian", "nn-joint", "kinematic", "hybrid"}
    assert "from 4 starts" in sel["by"] and " of 4 splits, " in sel["certainty"]     # 7 × 5: all four


def test_every_registered_kind_resolves_its_fit_and_decodes_its_table(profiles, full_profile):
    import importlib

    for kind in KINDS.values():
        module, _, name = kind.fit.partition(":")
        assert callable(getattr(importlib.import_module(module), name))
    for p in [*profiles.values(), full_profile[2]]:
        assert type(load_profile(p.path).model) is KINDS[p.method].model


def test_only_methods_that_can_fit_the_planes_are_offered_and_auto_never_picks_the_uncorrected_reference():
    from mgtui.correction.compare import UNCORRECTED, Score, best
    from mgtui.correction.methods import for_planes

    one, several = for_planes(1), for_planes(3)
    assert "bilinear" in one and "trilinear" not in one and "trilinear" in several and "bilinear" not in several
    assert set(one) | set(several) == set(KINDS)
    class T:                                     # a table: best() compares total.mean only
        def __init__(self, mean):
            self.total = type("A", (), {"mean": mean})()
    scores = [Score(UNCORRECTED, T(0.001), 0.0, 10), Score("bilinear", T(0.02), 0.1, 10)]
    assert best(scores).method == "bilinear"


def test_auto_takes_the_arms_structure_when_too_few_dots_are_left_to_hold_out(tmp_path):
    """A 3 × 3 lattice trains the held-out split on 4 points: too few to identify the arm, so auto
    does not fall back on the grid the split could score; it says why, and the fit verdict says it
    was not judged on held-out points."""
    from mgtui.procedures import verdicts

    cell, session = sim_session(tmp_path / "s", GatherSettings(cols=3, rows=3, frame_approaches=1))
    with cell, session:
        gather_board(cell, session)
    profile = export_profile(tmp_path / "s", tmp_path / "p.toml", "auto")
    sel = profile.meta["selection"]
    assert profile.method == "kinematic" and "too few to score it" in sel["by"] and not sel["held_out_mean_mm"]
    v = verdicts.fit(profile, None)
    assert v.mark == verdicts.WARN and "too few dots to hold any out" in v.figure

