"""Batched kinematics against Pinocchio, configuration by configuration.

The oracle is Pinocchio itself (``forwardKinematics``, ``centerOfMass``,
``jacobianCenterOfMass``, ``getFrameJacobian`` in ``LOCAL_WORLD_ALIGNED``, ``log3``,
``integrate``), called once per configuration; the module under test shares no code with
it. Tolerances: 1e-11 on quantities of order 1 (round-off of a dozen joint products).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from test_ik import biped_urdf, simple_biped

from optgait.wholebody.base import WholeBodyModel
from optgait.wholebody.dynamics import joint_torques
from optgait.wholebody.kinematics import (
    _base_angular,
    _cross_columns,
    batch_kinematics,
    cross,
    integrate,
    log3,
)
from optgait.wholebody.models import seed000_wap2, seed001_biped12, seed002_biped14

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def _tilted_biped() -> WholeBodyModel:
    """The test biped with a knee about a skew axis and a hip-pitch frame turned by rpy:
    the general branches (Rodrigues, a joint frame not aligned with its parent's)."""
    base = simple_biped()
    urdf = biped_urdf().replace(
        '<joint name="left_knee" type="revolute"><parent link="left_hip_pitch_link"/>'
        '<child link="left_knee_link"/><origin xyz="0 0 -0.3"/><axis xyz="0 1 0"/>',
        '<joint name="left_knee" type="revolute"><parent link="left_hip_pitch_link"/>'
        '<child link="left_knee_link"/><origin xyz="0 0 -0.3" rpy="0.1 0.2 0.3"/>'
        '<axis xyz="0.1 0.6 0.8"/>').replace(
        '<joint name="right_knee" type="revolute"><parent link="right_hip_pitch_link"/>'
        '<child link="right_knee_link"/><origin xyz="0 0 -0.3"/>',
        '<joint name="right_knee" type="revolute"><parent link="right_hip_pitch_link"/>'
        '<child link="right_knee_link"/><origin xyz="0 0 -0.3" rpy="-0.2 0.1 0.4"/>')
    assert urdf.count('rpy="') == 2
    model = pin.buildModelFromXML(urdf, pin.JointModelFreeFlyer())
    for side in ("left", "right"):
        for name, joint in ((f"{side}_ankle", f"{side}_ankle_roll"),
                            (f"{side}_hip", f"{side}_hip_yaw")):
            model.addFrame(pin.Frame(name, model.getJointId(joint), pin.SE3.Identity(),
                                     pin.FrameType.OP_FRAME))
    return WholeBodyModel(name="tilted_biped", model=model, urdf=urdf,
                          left_ankle="left_ankle", right_ankle="right_ankle",
                          left_hip="left_hip", right_hip="right_hip", trunk="pelvis",
                          sole_left=base.sole_left, sole_right=base.sole_right,
                          sole_point_names=base.sole_point_names, q_neutral=base.q_neutral)


def _models() -> list[WholeBodyModel]:
    return [simple_biped(), _tilted_biped(), seed000_wap2(), seed001_biped12(),
            seed002_biped14()]


def _configurations(wb: WholeBodyModel, m: int, seed: int) -> np.ndarray:
    """``m`` configurations around the neutral pose: joints +-0.5 rad, any base pose."""
    rng = np.random.default_rng(seed)
    q = np.repeat(wb.q_neutral[None], m, axis=0)
    q[:, :3] += rng.normal(0.0, 0.3, (m, 3))
    quat = rng.normal(size=(m, 4))
    q[:, 3:7] = quat / np.linalg.norm(quat, axis=1)[:, None]
    q[:, 7:] += rng.uniform(-0.5, 0.5, (m, wb.model.nq - 7))
    return q


@pytest.mark.parametrize("wb", _models(), ids=lambda wb: wb.name)
def test_poses_com_and_jacobians_match_pinocchio(wb: WholeBodyModel) -> None:
    model = wb.model
    data = model.createData()
    frames = [model.getFrameId(name) for name in (wb.left_ankle, wb.right_ankle, wb.trunk,
                                                  wb.left_hip, wb.right_hip)]
    batch = batch_kinematics(model, frames)
    assert batch is not None
    if wb.name == "tilted_biped":  # the general branches are the ones under test here
        knee = model.getJointId("left_knee")
        assert batch.coordinate[knee] is None and not batch.aligned[knee]
        knee = model.getJointId("right_knee")  # about y, in a turned joint frame
        assert batch.coordinate[knee] is not None and not batch.aligned[knee]
    q = _configurations(wb, 12, seed=len(wb.name))
    poses = batch.poses(q)
    columns = list(range(model.nv))
    # a column subset (the IK's: base, then some joints) must be the same columns
    subset = [*range(6), *range(8, model.nv, 2)]
    com_jac = batch.com_jacobian(poses, columns)
    com_sub = batch.com_jacobian(poses, subset)
    # some configurations only: by index, and from a taken copy, the same rows
    some = np.array([1, 4, 5, 11])
    np.testing.assert_array_equal(batch.com_jacobian(poses, subset, some), com_sub[some])
    for f in frames:
        np.testing.assert_array_equal(batch.frame_jacobian(poses, f, subset, some),
                                      batch.frame_jacobian(poses.take(some), f, subset))
    for k, qk in enumerate(q):
        pin.forwardKinematics(model, data, qk)
        pin.computeJointJacobians(model, data, qk)
        np.testing.assert_allclose(poses.com[k], pin.centerOfMass(model, data, qk), atol=1e-11)
        expected = pin.jacobianCenterOfMass(model, data, qk)
        np.testing.assert_allclose(com_jac[k], expected, atol=1e-11)
        np.testing.assert_allclose(com_sub[k], expected[:, subset], atol=1e-11)
        for j in range(1, model.njoints):
            np.testing.assert_allclose(poses.rotation[j][k], data.oMi[j].rotation, atol=1e-11)
            np.testing.assert_allclose(poses.position[j][k], data.oMi[j].translation,
                                       atol=1e-11)
        for f in frames:
            placement = pin.updateFramePlacement(model, data, f)
            np.testing.assert_allclose(poses.frame_rotation[f][k], placement.rotation,
                                       atol=1e-11)
            np.testing.assert_allclose(poses.frame_position[f][k], placement.translation,
                                       atol=1e-11)
            expected = pin.getFrameJacobian(model, data, f, LWA)
            np.testing.assert_allclose(batch.frame_jacobian(poses, f, columns)[k], expected,
                                       atol=1e-11)
            np.testing.assert_allclose(batch.frame_jacobian(poses, f, subset)[k],
                                       expected[:, subset], atol=1e-11)


def test_log3_and_integrate_match_pinocchio() -> None:
    wb = seed002_biped14()
    model = wb.model
    rng = np.random.default_rng(7)
    # angles from 1e-12 rad (the series branch) to 3 rad
    angles = np.r_[1e-12, 1e-9, 1e-6, rng.uniform(1e-3, 3.0, 20)]
    axes = rng.normal(size=(len(angles), 3))
    vectors = axes / np.linalg.norm(axes, axis=1)[:, None] * angles[:, None]
    rotations = np.array([pin.exp3(w) for w in vectors])
    got, theta = log3(rotations)
    for k, r in enumerate(rotations):
        np.testing.assert_allclose(got[k], pin.log3(r), rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(theta, angles, rtol=1e-9)
    # integrate is a retraction: Pinocchio's exp to first order; exact on the joints
    q = _configurations(wb, 8, seed=3)
    for scale in (1e-3, 1e-4):
        dv = rng.normal(0.0, scale, (len(q), model.nv))
        moved = integrate(q, dv)
        for k in range(len(q)):
            gap = pin.difference(model, pin.integrate(model, q[k], dv[k]), moved[k])
            assert np.abs(gap).max() <= 10.0 * scale * scale  # second order
            np.testing.assert_array_equal(moved[k, 7:], q[k, 7:] + dv[k, 6:])
            assert np.linalg.norm(moved[k, 3:7]) == pytest.approx(1.0, abs=1e-15)


def test_joint_torques_match_pinocchio_jacobians() -> None:
    """``tau = rnea - J_L^T w_L - J_R^T w_R``, batched, against Pinocchio's Jacobians."""
    wb = seed002_biped14()
    model = wb.model
    data = model.createData()
    rng = np.random.default_rng(11)
    q = _configurations(wb, 10, seed=5)
    rnea = rng.normal(0.0, 50.0, (len(q), model.nv))
    left, right = rng.normal(0.0, 100.0, (2, len(q), 6))
    tau = joint_torques(wb, q, rnea, left, right)
    fl, fr = model.getFrameId(wb.left_ankle), model.getFrameId(wb.right_ankle)
    for k, qk in enumerate(q):
        pin.computeJointJacobians(model, data, qk)
        expected = (rnea[k] - pin.getFrameJacobian(model, data, fl, LWA).T @ left[k]
                    - pin.getFrameJacobian(model, data, fr, LWA).T @ right[k])
        np.testing.assert_allclose(tau[k], expected, atol=1e-9)  # 1e-11 of ~100 N m


def test_a_model_with_other_joints_is_left_to_pinocchio() -> None:
    """A continuous (unbounded, two-coordinate) hip yaw: no batched kinematics; the IK's
    per-sample path still solves it."""
    from test_ik import standing_targets

    from optgait.wholebody.ik import solve_ik

    urdf = biped_urdf().replace('<joint name="left_hip_yaw" type="revolute"',
                                '<joint name="left_hip_yaw" type="continuous"')
    model = pin.buildModelFromXML(urdf, pin.JointModelFreeFlyer())
    assert model.joints[model.getJointId("left_hip_yaw")].shortname() == "JointModelRUBZ"
    assert batch_kinematics(model, []) is None
    base = simple_biped()
    for side in ("left", "right"):
        for name, joint in ((f"{side}_ankle", f"{side}_ankle_roll"),
                            (f"{side}_hip", f"{side}_hip_yaw")):
            model.addFrame(pin.Frame(name, model.getJointId(joint), pin.SE3.Identity(),
                                     pin.FrameType.OP_FRAME))
    q = pin.neutral(model)  # the continuous yaw at (cos, sin) = (1, 0)
    q[:7] = base.q_neutral[:7]
    for j in range(2, model.njoints):  # the simple biped's bent knees, joint by joint
        if model.joints[j].nq == 1:
            src = base.model.joints[base.model.getJointId(model.names[j])]
            q[model.joints[j].idx_q] = base.q_neutral[src.idx_q]
    wb = WholeBodyModel(name="continuous_yaw", model=model, urdf=urdf,
                        left_ankle="left_ankle", right_ankle="right_ankle",
                        left_hip="left_hip", right_hip="right_hip", trunk="pelvis",
                        sole_left=base.sole_left, sole_right=base.sole_right,
                        sole_point_names=base.sole_point_names, q_neutral=q)
    t = np.arange(0.0, 0.5, 0.01)
    targets = standing_targets(wb, t)
    shifted = type(targets)(t=t, com=targets.com + np.column_stack([0.02 * t, 0 * t, 0 * t]),
                            ankle_left=targets.ankle_left, ankle_right=targets.ankle_right,
                            pitch_left=targets.pitch_left, pitch_right=targets.pitch_right)
    res = solve_ik(wb, shifted)
    assert res.ok and not res.batched.any()


def test_trajectory_helpers_across_blocks_match_pinocchio() -> None:
    """The CoM, hips and torques of 2,100 configurations, computed in blocks of
    ``kinematics.BLOCK`` (2,048): samples on both sides of the boundary against Pinocchio."""
    from optgait.wholebody.kinematics import BLOCK
    from optgait.wholebody.verify import com_trajectory, hip_trajectories

    wb = seed002_biped14()
    model = wb.model
    data = model.createData()
    q = _configurations(wb, BLOCK + 52, seed=13)
    rng = np.random.default_rng(17)
    rnea = rng.normal(0.0, 50.0, (len(q), model.nv))
    left, right = rng.normal(0.0, 100.0, (2, len(q), 6))
    com = com_trajectory(model, q)
    hip_l, hip_r = hip_trajectories(wb, q)
    tau = joint_torques(wb, q, rnea, left, right)
    frames = [model.getFrameId(n) for n in (wb.left_hip, wb.right_hip, wb.left_ankle,
                                            wb.right_ankle)]
    for k in (0, 1000, BLOCK - 1, BLOCK, BLOCK + 51):
        pin.forwardKinematics(model, data, q[k])
        pin.computeJointJacobians(model, data, q[k])
        np.testing.assert_allclose(com[k], pin.centerOfMass(model, data, q[k]), atol=1e-11)
        for got, f in ((hip_l, frames[0]), (hip_r, frames[1])):
            np.testing.assert_allclose(got[k], pin.updateFramePlacement(model, data, f)
                                       .translation, atol=1e-11)
        expected = (rnea[k] - pin.getFrameJacobian(model, data, frames[2], LWA).T @ left[k]
                    - pin.getFrameJacobian(model, data, frames[3], LWA).T @ right[k])
        np.testing.assert_allclose(tau[k], expected, atol=1e-9)


def test_shared_trajectory_poses_give_each_reader_its_own_numbers() -> None:
    """One ``trajectory_poses`` with every frame (as ``verify`` evaluates it) read by the
    torques, the CoM and the hips: bit for bit what each computes on its own, across a
    block boundary (the same arithmetic per frame, whichever other frames are placed)."""
    from optgait.wholebody.kinematics import BLOCK, trajectory_poses
    from optgait.wholebody.verify import com_trajectory, hip_trajectories

    wb = seed002_biped14()
    model = wb.model
    q = _configurations(wb, BLOCK + 52, seed=19)
    rng = np.random.default_rng(23)
    rnea = rng.normal(0.0, 50.0, (len(q), model.nv))
    left, right = rng.normal(0.0, 100.0, (2, len(q), 6))
    frames = [model.getFrameId(n) for n in (wb.left_ankle, wb.right_ankle, wb.left_hip,
                                            wb.right_hip)]
    poses = trajectory_poses(model, frames, q)
    assert poses is not None and len(poses.parts) == 2
    assert np.array_equal(joint_torques(wb, q, rnea, left, right, poses),
                          joint_torques(wb, q, rnea, left, right))
    assert np.array_equal(com_trajectory(model, q, poses), com_trajectory(model, q))
    hips = hip_trajectories(wb, q)
    assert np.array_equal(poses.frame_position(frames[2]), hips[0])
    assert np.array_equal(poses.frame_position(frames[3]), hips[1])


def test_the_batched_ik_across_blocks_agrees_with_the_per_sample_path() -> None:
    """2,100 samples (two blocks of the batched pass): the same configurations as the
    per-sample path, at the boundary too (1e-7: see test_ik's agreement test)."""
    from test_ik import standing_targets

    from optgait.wholebody.ik import IkSettings, IkTargets, solve_ik

    wb = simple_biped()
    t = np.arange(2100) * 0.01
    base = standing_targets(wb, t)
    sway = np.sin(2 * np.pi * t / 1.3)
    lift = np.column_stack([0.05 * np.sin(np.pi * t), 0 * t, 0.03 * (1 - np.cos(np.pi * t))])
    targets = IkTargets(t=t, com=base.com + np.column_stack([0.02 * sway, 0.01 * sway,
                                                             -0.01 * sway ** 2]),
                        ankle_left=base.ankle_left + lift, ankle_right=base.ankle_right,
                        pitch_left=0.1 * sway, pitch_right=np.zeros(len(t)))
    fast = solve_ik(wb, targets)
    slow = solve_ik(wb, targets, IkSettings(batch=False))
    assert fast.ok and slow.ok and fast.batched.all()
    np.testing.assert_allclose(fast.q, slow.q, atol=1e-7)


def test_cross_is_numpys_to_the_bit() -> None:
    """:func:`cross`'s component formulas against ``np.cross``: the same bits (sign of zero
    included), broadcast shapes too, so that the batched Jacobians did not move."""
    rng = np.random.default_rng(7)
    a = rng.normal(size=(50, 3)) * 10.0 ** rng.integers(-8, 8, (50, 1))
    b = rng.normal(size=(50, 3))
    a[::7] = 0.0
    b[3::5, 1] = -0.0
    for x, y in ((a, b), (a[:, None], b[None, :10]), (b, a), (a[:1], b)):
        got, want = cross(x, y), np.cross(x, y)
        assert got.shape == want.shape
        assert np.array_equal(got, want) and np.array_equal(np.signbit(got), np.signbit(want))
    # the Jacobians' forms: columns of (k, M, 3) pairs, and (R1 e_c) x lever
    a3, b3 = a[:48].reshape(4, 12, 3), b[:48].reshape(4, 12, 3)
    for cols in ([0, 2, 3, 5], slice(1, 5)):
        out = np.zeros((12, 3, 6))
        _cross_columns(a3, b3, out, cols)
        want = np.zeros((12, 3, 6))
        want[:, :, cols] = np.cross(a3, b3).transpose(1, 2, 0)
        assert np.array_equal(out, want) and np.array_equal(np.signbit(out), np.signbit(want))
    r1 = a[:36].reshape(12, 3, 3)
    out = np.empty((12, 3, 3))
    _base_angular(r1, b[:12], out)
    want = np.cross(r1.transpose(0, 2, 1), b[:12, None, :]).transpose(0, 2, 1)
    assert np.array_equal(out, want) and np.array_equal(np.signbit(out), np.signbit(want))


def test_jacobian_rows_and_out_are_the_full_jacobian() -> None:
    """``rows`` picks three rows of the full Jacobian, ``out`` fills a zeroed view with it,
    bit for bit; an unknown ``rows`` is refused."""
    wb = seed002_biped14()
    model = wb.model
    frames = [model.getFrameId(wb.left_ankle), model.getFrameId(wb.trunk)]
    batch = batch_kinematics(model, frames)
    assert batch is not None
    q = _configurations(wb, 9, seed=3)
    poses = batch.poses(q)
    columns = [0, 1, 2, 3, 4, 5, *range(8, model.nv, 2)]  # not consecutive: the scatter path
    some = np.array([0, 4, 5, 8])
    mask = np.isin(np.arange(len(q)), some)
    for f in frames:
        for cols in (columns, list(range(model.nv))):
            full = batch.frame_jacobian(poses, f, cols, some)
            np.testing.assert_array_equal(batch.frame_jacobian(poses, f, cols, mask), full)
            np.testing.assert_array_equal(batch.frame_jacobian(poses, f, cols, some, "linear"),
                                          full[:, :3])
            np.testing.assert_array_equal(batch.frame_jacobian(poses, f, cols, some, "angular"),
                                          full[:, 3:])
            stacked = np.zeros((len(some), 8, len(cols)))
            batch.frame_jacobian(poses, f, cols, some, out=stacked[:, 1:7])
            np.testing.assert_array_equal(stacked[:, 1:7], full)
            assert not stacked[:, [0, 7]].any()
    with pytest.raises(ValueError, match="rows must be"):
        batch.frame_jacobian(poses, frames[0], columns, rows="both rows")
