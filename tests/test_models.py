"""Whole-body models: seed tables, URDF round trips, standing poses, problem agreement, errors.

Oracles: the seed tables' numbers typed in here (not read from the code), URDF text parsed
with ElementTree, closed-form leg geometry, and two Pinocchio algorithms agreeing (the mass
matrix of ``crba`` against columns of ``rnea``).
"""

from __future__ import annotations

import importlib.metadata
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from optgait.cli import main
from optgait.errors import ProblemError
from optgait.problem import GaitProblem, RobotModel, Side, SolePoints, load_problem
from optgait.wholebody.base import WholeBodyModel
from optgait.wholebody.models import (
    model_for,
    model_from_urdf,
    seed000_wap2,
    seed001_biped12,
    seed002_biped14,
    sole_points,
    standing_pose,
)
from optgait.wholebody.urdf import build_model

ROOT = Path(__file__).resolve().parent.parent
PROBLEMS = {
    "seed000_wap2_exo": RobotModel.SEED000_WAP2,
    "seed001_human_like": RobotModel.SEED001_BIPED12,
    "seed001_human_like_sec4": RobotModel.SEED001_BIPED12,
    "seed002_biped14_walk": RobotModel.SEED002_BIPED14,
}
TIGHT = 1e-12
"""Reload tolerance: the URDF writes shortest round-trip decimals, so reloads are exact."""
POSE = 1e-8
"""Standing-pose tolerance [m, rad]: the IK stops at a residual of 1e-10."""
FILE_ROUNDING = 1e-4
"""Problem files carry the models' CoM heights and hip offsets to 0.1 mm [m]."""


def problem(name: str) -> GaitProblem:
    return load_problem(ROOT / "problems" / f"{name}.toml")


@pytest.fixture(scope="module")
def models() -> dict[str, WholeBodyModel]:
    return {name: model_for(problem(name)) for name in PROBLEMS}


def placements(wb: WholeBodyModel, q: np.ndarray | None = None) -> dict[str, pin.SE3]:
    model = wb.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, wb.q_neutral if q is None else q)
    return {f.name: data.oMf[i].copy() for i, f in enumerate(model.frames)}


def body_mass(wb: WholeBodyModel, joint: str) -> float:
    return float(wb.model.inertias[wb.model.getJointId(joint)].mass)


# --------------------------------------------------------------------------------------
# Masses and inertias from the tables


def test_seed002_masses_are_table3_rows() -> None:
    wb = seed002_biped14()
    rows = 15.367 + 5.004 + 5.367 + 2 * (5.459 + 3.714 + 2.014)
    assert rows == pytest.approx(48.112, abs=1e-12)
    assert wb.mass == pytest.approx(rows, abs=1e-12)
    assert abs(wb.mass - 46.124) > 1.9  # not the printed total
    expected = {"root_joint": 5.367, "balance_pitch": 5.004, "balance_roll": 15.367,
                "left_hip_pitch": 5.459, "right_hip_pitch": 5.459, "left_knee": 3.714,
                "right_knee": 3.714, "left_ankle_roll": 2.014, "right_ankle_roll": 2.014}
    for joint, mass in expected.items():
        assert body_mass(wb, joint) == pytest.approx(mass, abs=1e-12), joint
    # the intermediate links of the spherical hip and universal ankle are massless
    for joint in ("left_hip_yaw", "left_hip_roll", "left_ankle_pitch"):
        assert body_mass(wb, joint) == 0.0
    assert wb.model.nv == 6 + 14 and wb.balance_joints == ("balance_pitch", "balance_roll")
    assert "48.112" in wb.description and "46.124" in wb.description


def test_seed002_inertias_are_table3_except_the_upper_legs() -> None:
    wb = seed002_biped14()
    lower = wb.model.inertias[wb.model.getJointId("left_knee")].inertia
    np.testing.assert_allclose(np.diag(lower), [0.02120, 0.01930, 0.00772], atol=TIGHT)
    pendulum = wb.model.inertias[wb.model.getJointId("balance_roll")]
    np.testing.assert_allclose(np.diag(pendulum.inertia), [0.10236, 0.10466, 0.05210],
                               atol=TIGHT)
    # The table's Jxx = 1.386 kg m^2 would put the upper leg's mass 0.50 m from its centre
    # (radius of gyration), beyond the 0.30 m leg; a cylinder with the table's Jzz is used.
    upper = wb.model.inertias[wb.model.getJointId("left_hip_pitch")]
    assert math.sqrt(1.38603 / 5.459) > 0.30
    radius = math.sqrt(2 * 0.01523 / 5.459)
    cylinder = 5.459 * (3 * radius**2 + 0.15**2) / 12
    np.testing.assert_allclose(np.diag(upper.inertia), [cylinder, cylinder, 0.01523],
                               atol=TIGHT)
    assert cylinder == pytest.approx(0.01785, abs=5e-6)


def test_seed001_and_wap2_masses() -> None:
    s1 = seed001_biped12()
    assert s1.mass == pytest.approx(10 + 2 * (4 + 3 + 1), abs=1e-12)
    for joint, mass in {"root_joint": 10.0, "left_hip_pitch": 4.0, "left_knee": 3.0,
                        "left_ankle_roll": 1.0}.items():
        assert body_mass(s1, joint) == pytest.approx(mass, abs=1e-12)
    assert s1.model.nv == 6 + 12
    w = seed000_wap2()
    assert w.mass == pytest.approx(75.0 + 20.0, abs=1e-9)
    # Winter's fractions for a 75 kg wearer plus the exoskeleton's links
    assert body_mass(w, "root_joint") == pytest.approx(0.678 * 75 + 10, abs=1e-9)
    assert body_mass(w, "left_hip_pitch") == pytest.approx(0.100 * 75 + 3, abs=1e-9)
    assert body_mass(w, "left_knee") == pytest.approx(0.0465 * 75 + 2, abs=1e-9)
    assert body_mass(w, "left_ankle_roll") == pytest.approx(0.0145 * 75, abs=1e-9)
    assert w.model.nv == 6 + 10


@pytest.mark.parametrize("build", [seed000_wap2, seed001_biped12, seed002_biped14])
def test_every_inertia_is_physical(build: object) -> None:
    wb = build()  # type: ignore[operator]
    for j, inertia in enumerate(wb.model.inertias):
        if inertia.mass == 0.0:
            continue
        moments = np.linalg.eigvalsh(inertia.inertia)
        assert moments.min() > 0.0, wb.model.names[j]
        a, b, c = moments
        assert a + b >= c - 1e-15, wb.model.names[j]  # triangle inequality


# --------------------------------------------------------------------------------------
# URDF text is the model


@pytest.mark.parametrize("build", [seed000_wap2, seed001_biped12, seed002_biped14])
def test_exported_urdf_reloads_to_the_same_model(build: object) -> None:
    wb = build()  # type: ignore[operator]
    again = build_model(wb.urdf)
    a, b = wb.model, again
    assert (a.nq, a.nv, a.njoints, a.nframes) == (b.nq, b.nv, b.njoints, b.nframes)
    assert list(a.names) == list(b.names)
    for j in range(a.njoints):
        assert a.inertias[j].mass == pytest.approx(b.inertias[j].mass, abs=TIGHT)
        np.testing.assert_allclose(a.inertias[j].lever, b.inertias[j].lever, atol=TIGHT)
        np.testing.assert_allclose(a.inertias[j].inertia, b.inertias[j].inertia, atol=TIGHT)
        np.testing.assert_allclose(a.jointPlacements[j].homogeneous,
                                   b.jointPlacements[j].homogeneous, atol=TIGHT)
    for fa, fb in zip(a.frames, b.frames, strict=True):
        assert fa.name == fb.name
        np.testing.assert_allclose(fa.placement.homogeneous, fb.placement.homogeneous,
                                   atol=TIGHT)
    np.testing.assert_array_equal(a.lowerPositionLimit, b.lowerPositionLimit)
    np.testing.assert_array_equal(a.upperPositionLimit, b.upperPositionLimit)
    np.testing.assert_array_equal(a.effortLimit, b.effortLimit)


def test_urdf_text_is_read_independently() -> None:
    """ElementTree reads the same masses and limits that Pinocchio loaded."""
    wb = seed002_biped14()
    tree = ET.fromstring(wb.urdf)
    masses = [float(m.get("value", "nan")) for m in tree.iter("mass")]
    assert sum(masses) == pytest.approx(48.112, abs=1e-12)
    joints = {j.get("name"): j for j in tree.iter("joint")}
    knee = joints["left_knee"].find("limit")
    assert knee is not None
    assert float(knee.get("lower", "nan")) == pytest.approx(math.radians(5.0), abs=1e-15)
    assert float(knee.get("upper", "nan")) == pytest.approx(math.radians(150.0), abs=1e-15)
    revolute = [j for j in joints.values() if j.get("type") == "revolute"]
    assert len(revolute) == 14


def test_mass_matrix_agrees_with_rnea_columns() -> None:
    """crba's M(q) equals the columns rnea(q, 0, e_i) - rnea(q, 0, 0)."""
    wb = seed002_biped14()
    model, data = wb.model, wb.model.createData()
    rng = np.random.default_rng(7)
    q = pin.randomConfiguration(model, np.r_[-np.ones(7), model.lowerPositionLimit[7:]],
                                np.r_[np.ones(7), model.upperPositionLimit[7:]])
    q[:3] = rng.uniform(-1, 1, 3)
    mass = pin.crba(model, data, q)
    mass = np.triu(mass) + np.triu(mass, 1).T
    zero = np.zeros(model.nv)
    bias = pin.rnea(model, data, q, zero, zero).copy()
    columns = np.column_stack([pin.rnea(model, data, q, zero, e) - bias
                               for e in np.eye(model.nv)])
    np.testing.assert_allclose(mass, columns, atol=1e-10)
    assert mass[0, 0] == pytest.approx(48.112, abs=1e-10)  # translational block: total mass


# --------------------------------------------------------------------------------------
# Standing pose against the problem files


@pytest.mark.parametrize("name", sorted(PROBLEMS))
def test_bundled_problem_names_its_model(name: str, models: dict[str, WholeBodyModel]) -> None:
    pr = problem(name)
    assert pr.robot.model is PROBLEMS[name]
    wb = models[name]
    assert wb.name == PROBLEMS[name].value
    assert wb.notes == ()  # no disagreement with the problem's robot numbers


@pytest.mark.parametrize("name", sorted(PROBLEMS))
def test_standing_pose_agrees_with_the_problem(name: str,
                                               models: dict[str, WholeBodyModel]) -> None:
    pr, wb = problem(name), models[name]
    robot, foot = pr.robot, pr.foot
    assert wb.mass == pytest.approx(robot.mass, abs=1e-9)
    model, data = wb.model, wb.model.createData()
    com = pin.centerOfMass(model, data, wb.q_neutral)
    frames = placements(wb)
    assert com[2] == pytest.approx(robot.com_height, abs=FILE_ROUNDING)
    hip_z = robot.com_height - robot.hip_offset
    for side, sign in (("left", 1.0), ("right", -1.0)):
        hip = frames[f"{side}_hip"].translation
        ankle = frames[f"{side}_ankle"].translation
        assert hip[2] == pytest.approx(hip_z, abs=POSE)
        assert hip[1] == pytest.approx(sign * robot.hip_width / 2, abs=POSE)
        assert ankle[2] == pytest.approx(foot.ankle_height, abs=POSE)
        assert ankle[1] == pytest.approx(sign * robot.hip_width / 2, abs=POSE)
        assert ankle[0] == pytest.approx(0.0, abs=POSE)
        # the knee joint sits l1 below the hip and l2 above the ankle
        knee = data.oMi[model.getJointId(f"{side}_knee")].translation
        assert np.linalg.norm(knee - hip) == pytest.approx(robot.thigh_length, abs=POSE)
        assert np.linalg.norm(ankle - knee) == pytest.approx(robot.shank_length, abs=POSE)
    # the CoM stands over the middle of the ankles, and the hips and CoM heights agree
    np.testing.assert_allclose(com[:2], [0.0, 0.0], atol=POSE)
    assert com[2] - hip_z == pytest.approx(robot.hip_offset, abs=FILE_ROUNDING)


@pytest.mark.parametrize("name", sorted(PROBLEMS))
def test_ankle_frames_aligned_and_soles_on_the_ground(
        name: str, models: dict[str, WholeBodyModel]) -> None:
    wb = models[name]
    frames = placements(wb)
    for side, sole in (("left", wb.sole_left), ("right", wb.sole_right)):
        placement = frames[f"{side}_ankle"]
        np.testing.assert_allclose(placement.rotation, np.eye(3), atol=POSE)
        world = (placement.rotation @ sole.T).T + placement.translation
        np.testing.assert_allclose(world[:, 2], 0.0, atol=POSE)
    np.testing.assert_allclose(frames["trunk"].rotation, np.eye(3), atol=POSE)
    # the ankle frame is at the ankle joint (the last joint of the leg)
    data = wb.model.createData()
    pin.forwardKinematics(wb.model, data, wb.q_neutral)
    joint = data.oMi[wb.model.getJointId("left_ankle_roll")].translation
    np.testing.assert_allclose(frames["left_ankle"].translation, joint, atol=TIGHT)


@pytest.mark.parametrize("name", sorted(PROBLEMS))
def test_limits_are_set_and_match_the_problem_ranges(
        name: str, models: dict[str, WholeBodyModel]) -> None:
    pr, wb = problem(name), models[name]
    model = wb.model
    lo, hi, effort = model.lowerPositionLimit, model.upperPositionLimit, model.effortLimit
    for j in range(2, model.njoints):  # every joint after the free flyer
        joint = model.joints[j]
        i, v = joint.idx_q, joint.idx_v
        assert math.isfinite(lo[i]) and math.isfinite(hi[i]) and lo[i] < hi[i], model.names[j]
        assert 0.0 < effort[v] < 1e4, model.names[j]
        assert lo[i] <= wb.q_neutral[i] <= hi[i], model.names[j]
    robot = pr.robot
    for side in ("left", "right"):
        knee = model.joints[model.getJointId(f"{side}_knee")].idx_q
        hip = model.joints[model.getJointId(f"{side}_hip_pitch")].idx_q
        assert (lo[knee], hi[knee]) == pytest.approx(
            (math.radians(robot.knee_flexion_min), math.radians(robot.knee_flexion_max)))
        assert (lo[hip], hi[hip]) == pytest.approx(
            (math.radians(robot.hip_flexion_min), math.radians(robot.hip_flexion_max)))


def test_joint_signs_flexion_is_positive() -> None:
    """Positive hip_pitch swings the knee forward; positive knee swings the ankle back."""
    wb = seed001_biped12()
    model = wb.model
    q = pin.neutral(model)
    data = model.createData()
    hip_q = model.joints[model.getJointId("left_hip_pitch")].idx_q
    knee_q = model.joints[model.getJointId("left_knee")].idx_q
    q[hip_q] = math.radians(30)
    pin.forwardKinematics(model, data, q)
    knee = data.oMi[model.getJointId("left_knee")].translation
    assert knee[0] == pytest.approx(0.5 * math.sin(math.radians(30)), abs=1e-12)
    q[hip_q], q[knee_q] = 0.0, math.radians(40)
    pin.forwardKinematics(model, data, q)
    ankle = data.oMi[model.getJointId("left_ankle_pitch")].translation
    assert ankle[0] == pytest.approx(-0.5 * math.sin(math.radians(40)), abs=1e-12)


def test_standing_pose_closed_form_leg_angles() -> None:
    """Equal links l: r^2 = 2 l^2 (1 + cos knee); hip = lean + knee / 2; ankle = knee - hip."""
    wb = seed002_biped14(hip_height=0.35)
    model = wb.model
    frames = placements(wb)
    for side in ("left", "right"):
        hip, ankle = frames[f"{side}_hip"].translation, frames[f"{side}_ankle"].translation
        r = float(np.linalg.norm(hip - ankle))
        knee = math.acos(r * r / (2 * 0.15**2) - 1.0)
        lean = math.atan2(ankle[0] - hip[0], hip[2] - ankle[2])  # ankle ahead: positive
        expected = {"knee": knee, "hip_pitch": lean + knee / 2, "ankle_pitch": knee / 2 - lean,
                    "hip_yaw": 0.0, "hip_roll": 0.0, "ankle_roll": 0.0}
        for joint, angle in expected.items():
            i = model.joints[model.getJointId(f"{side}_{joint}")].idx_q
            assert wb.q_neutral[i] == pytest.approx(angle, abs=POSE), joint
    # the CoM over the ankles puts body 1 (the root) 2.1 cm behind them, as in Fig. 6
    assert wb.q_neutral[0] == pytest.approx(-0.021, abs=1e-3)
    for joint in wb.balance_joints:
        assert wb.q_neutral[model.joints[model.getJointId(joint)].idx_q] == 0.0


def test_seed002_sole_points_are_fig5() -> None:
    wb = model_for(problem("seed002_biped14_walk"))
    assert wb.sole_point_names == ("A", "B", "C")
    # left foot: outward is +y; region 5.75 cm behind, 10.25 cm ahead, 2.25 in, 5.75 out
    np.testing.assert_allclose(wb.sole_left, [[-0.0575, 0.0175, -0.0885],
                                              [0.1025, -0.0225, -0.0885],
                                              [0.1025, 0.0575, -0.0885]], atol=1e-15)
    np.testing.assert_allclose(wb.sole_right, wb.sole_left * [1, -1, 1], atol=1e-15)


def test_corner_sole_points_match_the_problem_sole() -> None:
    pr = problem("seed001_human_like")
    wb = model_for(pr)
    from optgait.problem import sole_polygon

    for side, points in ((Side.LEFT, wb.sole_left), (Side.RIGHT, wb.sole_right)):
        assert {tuple(p) for p in np.round(points[:, :2], 12)} == \
            {tuple(np.round(v, 12)) for v in sole_polygon(pr.foot, side)}
    corners, names = sole_points(pr.foot, Side.LEFT, SolePoints.CORNERS)
    assert names == ("heel_inner", "toe_inner", "toe_outer", "heel_outer")
    assert corners.shape == (4, 3)


# --------------------------------------------------------------------------------------
# A URDF biped from a file


def write_urdf_problem(tmp: Path, urdf_text: str, frames: str = "") -> Path:
    """seed002's problem file pointing at a URDF beside it (a relative path)."""
    (tmp / "models").mkdir(exist_ok=True)
    (tmp / "models" / "robot.urdf").write_text(urdf_text, encoding="utf-8")
    text = (ROOT / "problems" / "seed002_biped14_walk.toml").read_text(encoding="utf-8")
    text = text.replace('model = "seed002_biped14"', 'model = "urdf"\nurdf = "models/robot.urdf"')
    if frames:
        text = text.replace("\n[foot]", f"\n[robot.frames]\n{frames}\n\n[foot]", 1)
    path = tmp / "walk.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_urdf_file_gives_the_same_dynamics(tmp_path: Path) -> None:
    programmatic = seed002_biped14()
    path = write_urdf_problem(tmp_path, programmatic.urdf)
    pr = load_problem(path)
    assert pr.robot.model is RobotModel.URDF
    assert Path(pr.robot.urdf or "") == tmp_path / "models" / "robot.urdf"
    loaded = model_for(pr)
    assert loaded.name == "robot" and loaded.mass == pytest.approx(48.112, abs=1e-12)
    a, b = programmatic.model, loaded.model
    da, db = a.createData(), b.createData()
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = pin.randomConfiguration(a, np.r_[-np.ones(7), a.lowerPositionLimit[7:]],
                                    np.r_[np.ones(7), a.upperPositionLimit[7:]])
        v, acc = rng.normal(size=a.nv), rng.normal(size=a.nv)
        np.testing.assert_allclose(pin.crba(a, da, q), pin.crba(b, db, q), atol=1e-12)
        np.testing.assert_allclose(pin.rnea(a, da, q, v, acc), pin.rnea(b, db, q, v, acc),
                                   atol=1e-10)
    # its own standing IK (balance joints free) still stands it on the problem's feet
    frames = placements(loaded)
    com = pin.centerOfMass(b, db, loaded.q_neutral)
    np.testing.assert_allclose(com[:2], 0.0, atol=1e-7)
    assert frames["left_hip"].translation[2] == pytest.approx(0.35, abs=1e-7)
    np.testing.assert_allclose(frames["right_ankle"].rotation, np.eye(3), atol=1e-7)
    assert loaded.sole_point_names == ("heel_inner", "toe_inner", "toe_outer", "heel_outer")


def test_urdf_sole_points_and_given_q() -> None:
    wb = seed002_biped14()
    text = wb.urdf
    from optgait.problem import RobotFrames

    again = model_from_urdf(text, RobotFrames(sole_points=SolePoints.ABC),
                            q_neutral=wb.q_neutral)
    np.testing.assert_array_equal(again.q_neutral, wb.q_neutral)
    assert again.sole_point_names == ("A", "B", "C")
    with pytest.raises(ValueError, match="shape"):
        model_from_urdf(text, q_neutral=np.zeros(3))


def test_standing_pose_default_height_keeps_the_start_flexion() -> None:
    """Without a height, the hips stay as high as in the start pose (knee 10 % into its
    range, thigh vertical): 0.5 + 0.5 cos(18.5 deg) above the ankles."""
    wb = seed001_biped12()
    model = wb.model
    from optgait.problem import RobotFrames

    q, residual = standing_pose(model, RobotFrames(), ankle_height=0.1)
    assert residual < 1e-10
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    hip = data.oMf[model.getFrameId("left_hip")].translation
    assert hip[2] == pytest.approx(0.1 + 0.5 + 0.5 * math.cos(math.radians(18.5)), abs=POSE)


# --------------------------------------------------------------------------------------
# Errors name the field


def test_model_none_is_refused() -> None:
    pr = problem("seed002_biped14_walk").replace({"robot.model": "none"})
    with pytest.raises(ProblemError) as info:
        model_for(pr)
    assert info.value.field == "robot.model" and "'seed002_biped14'" in info.value.message


def test_urdf_model_needs_a_path_and_a_path_needs_the_urdf_model() -> None:
    base = problem("seed002_biped14_walk")
    with pytest.raises(ProblemError) as info:
        base.replace({"robot.model": "urdf"})
    assert info.value.field == "robot.urdf" and "required" in info.value.message
    with pytest.raises(ProblemError) as info:
        base.replace({"robot.urdf": "x.urdf"})
    assert info.value.field == "robot.urdf" and "seed002_biped14" in info.value.message
    with pytest.raises(ProblemError) as info:
        base.replace({"robot.frames.trunk": " "})
    assert info.value.field == "robot.frames.trunk"
    with pytest.raises(ProblemError) as info:
        base.replace({"robot.model": "talos"})
    assert info.value.field == "robot.model" and "'urdf'" in info.value.message


def test_missing_and_unreadable_urdf(tmp_path: Path) -> None:
    path = write_urdf_problem(tmp_path, "not xml at all <")
    with pytest.raises(ProblemError) as info:
        model_for(load_problem(path))
    assert info.value.field == "robot.urdf" and "URDF" in info.value.message
    (tmp_path / "models" / "robot.urdf").unlink()
    with pytest.raises(ProblemError) as info:
        model_for(load_problem(path))
    assert info.value.field == "robot.urdf" and "no such file" in info.value.message


def test_unknown_frame_lists_the_frames(tmp_path: Path) -> None:
    path = write_urdf_problem(tmp_path, seed002_biped14().urdf, 'left_ankle = "left_heel"')
    with pytest.raises(ProblemError) as info:
        model_for(load_problem(path))
    assert info.value.field == "robot.frames.left_ankle"
    assert "'left_heel'" in info.value.message and "left_ankle, " in info.value.message


def test_unreachable_hip_height_names_com_height() -> None:
    pr = problem("seed002_biped14_walk")
    with pytest.raises(ProblemError) as info:
        seed002_biped14(hip_height=0.6)
    assert info.value.field == "robot.com_height"
    with pytest.raises(ProblemError) as info:
        model_from_urdf(seed002_biped14().urdf, foot=pr.foot, hip_height=0.6)
    assert info.value.field == "robot.com_height"


def test_problem_numbers_that_disagree_become_notes() -> None:
    pr = problem("seed002_biped14_walk").replace({"robot.mass": 46.124})
    wb = model_for(pr)
    assert len(wb.notes) == 1 and "robot.mass = 46.124 kg" in wb.notes[0]


# --------------------------------------------------------------------------------------
# optgait export-urdf


def test_export_urdf_command(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "s2.urdf"
    code = main(["export-urdf", str(ROOT / "problems" / "seed002_biped14_walk.toml"),
                 "--out", str(out)])
    assert code == 0 and "48.112 kg" in capsys.readouterr().out
    model = build_model(out.read_text(encoding="utf-8"))
    assert sum(i.mass for i in model.inertias) == pytest.approx(48.112, abs=1e-12)
    assert main(["export-urdf", "--model", "seed000_wap2"]) == 0
    printed = capsys.readouterr().out
    assert printed.startswith("<?xml") and 'name="seed000_wap2"' in printed
    assert main(["export-urdf"]) == 2
    assert "either a problem file or --model" in capsys.readouterr().err
    assert main(["export-urdf", "--model", "seed001_biped12", "--out", str(tmp_path)]) == 2
    assert "is a directory" in capsys.readouterr().err
    none = tmp_path / "none.toml"
    none.write_text('name = "x"\n', encoding="utf-8")
    assert main(["export-urdf", str(none)]) == 2
    assert "robot.model" in capsys.readouterr().err


# --------------------------------------------------------------------------------------
# A real humanoid from a PyPI package (optional: make test-talos)


def _talos_urdf() -> Path | None:
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        return None
    path = Path(str(dist.locate_file(
        "cmeel.prefix/share/example-robot-data/robots/talos_data/robots/talos_reduced.urdf")))
    return path if path.is_file() else None


@pytest.mark.talos
@pytest.mark.skipif(_talos_urdf() is None, reason="example-robot-data is not installed "
                    "(make test-talos installs it)")
def test_talos_stands_from_its_urdf(tmp_path: Path) -> None:
    urdf = _talos_urdf()
    assert urdf is not None
    toml = f"""name = "talos"
[robot]
model = "urdf"
urdf = "{urdf}"
mass = 90.27
com_height = 0.78
hip_offset = 0.0
hip_width = 0.17
thigh_length = 0.38
shank_length = 0.325
knee_flexion_max = 150.0
[robot.frames]
left_ankle = "leg_left_6_joint"
right_ankle = "leg_right_6_joint"
left_hip = "leg_left_1_joint"
right_hip = "leg_right_1_joint"
trunk = "base_link"
[foot]
heel = 0.1
toe = 0.1
inner = 0.065
outer = 0.065
ankle_height = 0.107
[gait]
step_width = 0.17
"""
    path = tmp_path / "talos.toml"
    path.write_text(toml, encoding="utf-8")
    wb = model_for(load_problem(path))
    # the problem's CoM height (0.78 m, the hips') is not Talos': a note says so
    assert len(wb.notes) == 2 and "robot.com_height = 0.78 m" in wb.notes[0]
    assert "robot.hip_offset" in wb.notes[1]
    masses = [float(m.get("value", "nan")) for m in ET.parse(urdf).getroot().iter("mass")]
    assert wb.mass == pytest.approx(sum(masses), abs=1e-9)
    frames = placements(wb)
    for side in ("left", "right"):
        ankle = frames[f"leg_{side}_6_joint"]
        np.testing.assert_allclose(ankle.rotation, np.eye(3), atol=1e-7)
        assert ankle.translation[2] == pytest.approx(0.107, abs=1e-7)
        # the package's own sole frame lies on the ground
        assert frames[f"{side}_sole_link"].translation[2] == pytest.approx(0.0, abs=1e-6)
        assert frames[f"leg_{side}_1_joint"].translation[2] == pytest.approx(0.78, abs=1e-7)
    com = pin.centerOfMass(wb.model, wb.model.createData(), wb.q_neutral)
    np.testing.assert_allclose(com[:2], 0.0, atol=1e-7)
    model = wb.model
    lo, hi = model.lowerPositionLimit[7:], model.upperPositionLimit[7:]
    assert np.all(wb.q_neutral[7:] >= lo - 1e-12) and np.all(wb.q_neutral[7:] <= hi + 1e-12)


def test_sole_points_choice_applies_to_seed_models() -> None:
    corners = model_for(problem("seed002_biped14_walk").replace(
        {"robot.frames.sole_points": "corners"}))
    assert corners.sole_left.shape == (4, 3) and corners.sole_point_names[0] == "heel_inner"
    abc = model_for(problem("seed001_human_like").replace({"robot.frames.sole_points": "abc"}))
    assert abc.sole_point_names == ("A", "B", "C")
    # A at the heel edge midway across the sole, B and C at the toe corners (seed 001 foot)
    np.testing.assert_allclose(abc.sole_right, [[-0.115, 0.0, -0.1], [0.18, 0.1, -0.1],
                                                [0.18, -0.1, -0.1]], atol=1e-15)
