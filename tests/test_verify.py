"""End-to-end whole-body verification of real NLP solves (coarse grid), the output contract
(``wholebody.npz``, the URDF, ``report.json``), and ``optgait verify`` / ``optgait solve``.

Every number the verdict rests on is recomputed here from the saved arrays by another route
(forward kinematics, the Newton-Euler force balance, the CoP formula, Qhull), and the verdict
is checked against those recomputations.
"""

from __future__ import annotations

import dataclasses
import json
import shutil
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from conftest import PROBLEM_DIR, Solved
from scipy.spatial import Delaunay

from optgait.cli import main
from optgait.pipeline import run, write_outcome
from optgait.wholebody.models import model_for
from optgait.wholebody.verify import Tolerances, Verification, verify

KEYS = ("zmp_distance_max_m", "zmp_margin_min_m", "friction_usage_max",
        "sole_normal_force_min_N", "torque_max_Nm", "torque_limit_ratio_max",
        "joint_range_violation_max_rad", "ik_residual_max_m")


@pytest.fixture(scope="module")
def verified(bundled: dict[str, Solved]) -> dict[str, Verification]:
    """The seed 001 (section IV) and seed 002 walks verified once."""
    out = {}
    for name in ("seed001_human_like_sec4", "seed002_biped14_walk"):
        solved = bundled[name]
        out[name] = verify(solved.problem, solved.outcome.solution)
    return out


def _recomputed_verdict(v: Verification, solved: Solved) -> bool:
    """The verdict from the arrays alone: IK, friction, sole forces, ZMP, torques."""
    sol = solved.outcome.solution
    ok = bool(v.ik.converged.all())
    for side in ("left", "right"):
        contact = getattr(sol, f"contact_{side}")
        w = getattr(v.contact, side)[contact]
        ok &= bool(np.all(np.hypot(w[:, 0], w[:, 1]) <= sol.mu * w[:, 2] + 1e-9))
        ok &= bool(getattr(v.contact, f"sole_{side}")[contact].min() >= -1e-6)
    limit = v.model.model.effortLimit[6:]
    ok &= bool(np.all(np.abs(v.tau[:, 6:]) <= limit + 1e-9))
    ok &= bool(v.contact.split_ok.all())
    # ZMP inside the convex hull of the loaded soles (Qhull), sample by sample
    for k in range(len(sol.t)):
        corners = []
        for side in ("left", "right"):
            if getattr(sol, f"contact_{side}")[k]:
                corners.append(getattr(sol, f"ankle_{side}")[k, :2] + getattr(sol, f"sole_{side}"))
        inside = Delaunay(np.vstack(corners)).find_simplex(v.contact.zmp[k]) >= 0
        ok &= bool(inside)
    return ok


@pytest.mark.parametrize("name", ["seed001_human_like_sec4", "seed002_biped14_walk"])
def test_verdict_agrees_with_recomputed_checks(name: str, verified: dict[str, Verification],
                                               bundled: dict[str, Solved]) -> None:
    v = verified[name]
    assert set(KEYS) <= set(v.checks)
    assert v.verdict in ("verified", "not verified")
    assert v.ok == (v.verdict == "verified") == (not v.reasons)
    assert v.ok == _recomputed_verdict(v, bundled[name])
    for reason in v.reasons:
        assert "t = " in reason  # every failed check says when


def test_seed001_walk_is_tracked_and_balanced(verified: dict[str, Verification],
                                              bundled: dict[str, Solved]) -> None:
    v = verified["seed001_human_like_sec4"]
    sol = bundled["seed001_human_like_sec4"].outcome.solution
    model = v.model.model
    data = model.createData()
    assert v.ik.ok and v.checks["ik_residual_max_m"] <= 1e-6
    # forward kinematics of the saved q puts the CoM and the ankles on the plan
    for k in range(0, len(sol.t), 9):
        com = pin.centerOfMass(model, data, v.q[k])
        pin.framesForwardKinematics(model, data, v.q[k])
        np.testing.assert_allclose(com, sol.com[k], atol=1e-8)
        for side in ("left", "right"):
            frame = model.getFrameId(getattr(v.model, f"{side}_ankle"))
            np.testing.assert_allclose(data.oMf[frame].translation,
                                       getattr(sol, f"ankle_{side}")[k], atol=1e-8)
    # Newton-Euler on the saved (q, v, a): the total wrench is the rate of change of the
    # centroidal momentum minus gravity (another Pinocchio algorithm), to 1e-8
    weight = v.model.mass * sol.gravity
    for k in range(1, len(sol.t) - 1, 11):
        pin.computeCentroidalMomentumTimeVariation(model, data, v.q[k], v.ik.v[k], v.ik.a[k])
        force = data.dhg.linear + np.array([0.0, 0.0, weight])
        moment = data.dhg.angular + np.cross(data.com[0], force)
        np.testing.assert_allclose(v.contact.total[k], np.concatenate([force, moment]),
                                   atol=1e-8)
    # ... and, to the accuracy of second differences on the 50 ms grid, the planned CoM
    # acceleration: the IK's CoM follows the plan. Second differences across a node where
    # the jerk jumps err by (j_k - j_{k-1}) h / 6, so the worst sample is looser.
    planned = v.model.mass * (sol.com_acc + np.array([0.0, 0.0, sol.gravity]))
    error = np.abs(v.contact.total[1:-1, :3] - planned[1:-1]).max(axis=1)
    assert np.median(error) <= 0.002 * weight and np.percentile(error, 90) <= 0.01 * weight
    assert error.max() <= 0.03 * weight
    # the feet's wrenches add up to the total, and the base rows of tau vanish
    back = (v.contact.left[:, :3] + v.contact.right[:, :3])
    np.testing.assert_allclose(back, v.contact.total[:, :3], atol=1e-6)
    assert np.abs(v.tau[:, :6]).max() <= 1e-6
    # the whole-body ZMP, recomputed from the total wrench
    f, m = v.contact.total[:, :3], v.contact.total[:, 3:]
    np.testing.assert_allclose(v.contact.zmp, np.column_stack([-m[:, 1], m[:, 0]]) / f[:, 2:],
                               atol=1e-12)
    dist = np.linalg.norm(v.contact.zmp - sol.zmp, axis=1).max()
    assert v.checks["zmp_distance_max_m"] == pytest.approx(dist)


def test_seed002_model_and_balance_weight(verified: dict[str, Verification]) -> None:
    v = verified["seed002_biped14_walk"]
    assert v.model.balance_joints
    names = v.torque_names()
    assert all(j in names for j in v.model.balance_joints)
    assert len(v.model.sole_point_names) == 3  # A, B, C
    if not v.ik.ok:  # the failure names its time and task
        err = v.ik.failure()
        assert err is not None and "t = " in str(err) and err.task in str(err)


def test_seed002_walk_verifies_with_the_hips_where_the_nlp_puts_them(
        verified: dict[str, Verification], bundled: dict[str, Solved]) -> None:
    """Issue 4: the seed 002 walk is verified; forward kinematics of the IK's configurations
    puts the hip centre at the NLP's hips (CoM - hip_offset, to the 0.1 mm the model and the
    problem agree on) and the CoM horizontally on the plan, its height within 1 cm."""
    v = verified["seed002_biped14_walk"]
    sol = bundled["seed002_biped14_walk"].outcome.solution
    assert v.ok, v.reasons
    model = v.model.model
    data = model.createData()
    hips = [model.getFrameId(v.model.left_hip), model.getFrameId(v.model.right_hip)]
    for k in range(0, len(v.t), 5):
        pin.framesForwardKinematics(model, data, v.q[k])
        com = pin.centerOfMass(model, data, v.q[k])
        centre = 0.5 * (data.oMf[hips[0]].translation + data.oMf[hips[1]].translation)
        np.testing.assert_allclose(centre, 0.5 * (sol.hip_left[k] + sol.hip_right[k]), atol=1e-4)
        np.testing.assert_allclose(com[:2], sol.com[k, :2], atol=1e-9)
        assert abs(com[2] - sol.com[k, 2]) < 0.01
        assert v.ik.com_height_error[k] == pytest.approx(sol.com[k, 2] - com[2], abs=1e-9)


def test_save_writes_the_contract(verified: dict[str, Verification], tmp_path: Path) -> None:
    v = verified["seed001_human_like_sec4"]
    path = v.save(tmp_path)
    with np.load(path, allow_pickle=False) as d:
        n = len(v.t)
        model = v.model.model
        assert d["q"].shape == (n, model.nq) and d["tau"].shape == (n, model.nv)
        assert d["wrench_left"].shape == d["wrench_right"].shape == (n, 6)
        assert d["zmp_wholebody"].shape == (n, 2)
        urdf = tmp_path / str(d["urdf"])
        q = d["q"]
    loaded = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    assert (loaded.nq, loaded.nv) == (model.nq, model.nv)
    data = loaded.createData()
    # the exported model puts the CoM where the verification's model does
    ref = model.createData()
    np.testing.assert_allclose(pin.centerOfMass(loaded, data, q[5]),
                               pin.centerOfMass(model, ref, q[5]), atol=1e-9)


def test_friction_and_torque_limits_gate_the_verdict(bundled: dict[str, Solved]) -> None:
    solved = bundled["seed001_human_like_sec4"]
    sol = solved.outcome.solution
    slippery = dataclasses.replace(sol, mu=0.01)
    v = verify(solved.problem, slippery)
    assert not v.ok
    assert any("friction usage" in r for r in v.reasons)
    base = verify(solved.problem, sol)
    assert v.checks["friction_usage_max"] > 1.0
    weak = model_for(solved.problem)
    limit = weak.model.effortLimit.copy()
    limit[6:] = 1.0  # 1 N m everywhere
    weak.model.effortLimit = limit
    v = verify(solved.problem, sol, weak)
    assert any("x its limit" in r for r in v.reasons)
    assert v.checks["torque_limit_ratio_max"] == pytest.approx(base.checks["torque_max_Nm"],
                                                               rel=1e-6)
    strict = verify(solved.problem, sol, tolerances=Tolerances(zmp_distance_m=1e-4))
    assert any("from the planned ZMP" in r for r in strict.reasons)


def test_cli_verify_exit_codes_and_atomic_report(bundled: dict[str, Solved],
                                                 tmp_path: Path) -> None:
    solved = bundled["seed001_human_like_sec4"]
    out = tmp_path / "run"
    write_outcome(solved.outcome, out, figures=False)
    assert not (out / "wholebody.npz").exists()
    assert main(["verify", str(out), "--quiet"]) == 0
    report = json.loads((out / "report.json").read_text(encoding="utf-8"))
    section = report["verification"]
    assert section["verdict"] == "verified" and set(KEYS) <= set(section["checks"])
    assert (out / section["urdf"]).is_file()
    for rel in section["figures"].values():
        assert (out / rel).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert report["status"] == "solved"  # the rest of the report is kept
    # a not-verified gait exits 1 (friction coefficient tampered to 0.01 in solution.npz)
    bad = tmp_path / "bad"
    shutil.copytree(out, bad)
    with np.load(bad / "solution.npz", allow_pickle=False) as d:
        arrays = {k: d[k] for k in d.files}
    arrays["mu"] = np.array(0.01)
    np.savez_compressed(bad / "solution.npz", **arrays)  # type: ignore[arg-type]
    assert main(["verify", str(bad), "--no-figures"]) == 1
    assert json.loads((bad / "report.json").read_text())["verification"]["ok"] is False
    # bad input: 2, nothing written
    assert main(["verify", str(tmp_path / "missing")]) == 2
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["verify", str(empty)]) == 2
    assert list(empty.iterdir()) == []


def test_pipeline_run_verifies_and_writes(tmp_path: Path) -> None:
    from conftest import coarse_problem

    problem = coarse_problem("seed001_human_like_sec4")
    outcome = run(problem, verify=True)
    assert outcome.verification is not None
    assert outcome.report()["verification"]["verdict"] == outcome.verification.verdict
    assert "whole body" in outcome.summary()
    write_outcome(outcome, tmp_path / "o", figures=False)
    assert (tmp_path / "o" / "wholebody.npz").is_file()
    assert run(problem).verification is None  # existing callers: no verification
    assert (PROBLEM_DIR / "seed001_human_like_sec4.toml").is_file()
