"""Whole-body IK: targets reached to tolerance, limits kept, unreachable targets named.

The biped here is written as URDF text (6 DOF per leg: hip yaw, roll, pitch, knee, ankle
pitch, roll), so the IK is tested independently of the seed models; other whole-body test
modules import :func:`simple_biped` from this one.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from optgait.wholebody.base import WholeBodyModel
from optgait.wholebody.ik import TASKS, IkSettings, IkTargets, joint_derivatives, solve_ik

THIGH, SHANK, ANKLE_H, HIP_W = 0.30, 0.30, 0.06, 0.16


def _inertial(mass: float, z: float, size: float) -> str:
    i = mass * size * size / 6.0
    return (f'<inertial><origin xyz="0 0 {z}"/><mass value="{mass}"/>'
            f'<inertia ixx="{i}" iyy="{i}" izz="{i}" ixy="0" ixz="0" iyz="0"/></inertial>')


def biped_urdf(knee_max: float = 2.5, effort: float = 200.0) -> str:
    """A 12-joint biped: pelvis, 6-DOF legs, ankle frames at the ankle joints."""
    links = [f'<link name="pelvis">{_inertial(10.0, 0.10, 0.2)}</link>']
    joints = []
    for side, sign in (("left", 1.0), ("right", -1.0)):
        chain = [("hip_yaw", "0 0 1", f"0 {sign * HIP_W / 2} 0", -0.5, 0.5, 0.01),
                 ("hip_roll", "1 0 0", "0 0 0", -0.5, 0.5, 0.01),
                 ("hip_pitch", "0 1 0", "0 0 0", -1.5, 1.0, 3.0),
                 ("knee", "0 1 0", f"0 0 {-THIGH}", 0.0, knee_max, 2.0),
                 ("ankle_pitch", "0 1 0", f"0 0 {-SHANK}", -1.0, 1.0, 0.01),
                 ("ankle_roll", "1 0 0", "0 0 0", -0.5, 0.5, 1.0)]
        parent = "pelvis"
        for name, axis, xyz, lo, hi, mass in chain:
            link = f"{side}_{name}_link"
            com_z = {"hip_pitch": -THIGH / 2, "knee": -SHANK / 2, "ankle_roll": -ANKLE_H / 2}
            links.append(f'<link name="{link}">{_inertial(mass, com_z.get(name, 0.0), 0.05)}'
                         "</link>")
            joints.append(f'<joint name="{side}_{name}" type="revolute"><parent link="{parent}"/>'
                          f'<child link="{link}"/><origin xyz="{xyz}"/><axis xyz="{axis}"/>'
                          f'<limit lower="{lo}" upper="{hi}" effort="{effort}" velocity="10"/>'
                          "</joint>")
            parent = link
    return f'<robot name="test_biped">{"".join(links)}{"".join(joints)}</robot>'


def simple_biped(knee_max: float = 2.5, effort: float = 200.0) -> WholeBodyModel:
    """The URDF biped as a :class:`WholeBodyModel`, standing with knees bent by 0.4 rad."""
    urdf = biped_urdf(knee_max, effort)
    model = pin.buildModelFromXML(urdf, pin.JointModelFreeFlyer())
    for side in ("left", "right"):
        parent = model.getJointId(f"{side}_ankle_roll")
        model.addFrame(pin.Frame(f"{side}_ankle", parent, pin.SE3.Identity(),
                                 pin.FrameType.OP_FRAME))
        model.addFrame(pin.Frame(f"{side}_hip", model.getJointId(f"{side}_hip_yaw"),
                                 pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    q = pin.neutral(model)
    bend = 0.4
    for side in ("left", "right"):
        q[model.joints[model.getJointId(f"{side}_hip_pitch")].idx_q] = -bend / 2
        q[model.joints[model.getJointId(f"{side}_knee")].idx_q] = bend
        q[model.joints[model.getJointId(f"{side}_ankle_pitch")].idx_q] = -bend / 2
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    q[2] -= data.oMf[model.getFrameId("left_ankle")].translation[2] - ANKLE_H
    sole = np.array([[-0.05, -0.04, -ANKLE_H], [0.10, -0.04, -ANKLE_H],
                     [0.10, 0.04, -ANKLE_H], [-0.05, 0.04, -ANKLE_H]])
    return WholeBodyModel(name="test_biped", model=model, urdf=urdf, left_ankle="left_ankle",
                          right_ankle="right_ankle", left_hip="left_hip",
                          right_hip="right_hip", trunk="pelvis", sole_left=sole,
                          sole_right=sole.copy(), sole_point_names=("1", "2", "3", "4"),
                          q_neutral=q)


def standing_targets(wb: WholeBodyModel, t: np.ndarray) -> IkTargets:
    """Targets of the neutral pose held over ``t``."""
    data = wb.model.createData()
    pin.framesForwardKinematics(wb.model, data, wb.q_neutral)
    pin.centerOfMass(wb.model, data, wb.q_neutral)
    n = len(t)

    def frame(name: str) -> np.ndarray:
        return np.tile(data.oMf[wb.model.getFrameId(name)].translation, (n, 1))

    return IkTargets(t=t, com=np.tile(data.com[0], (n, 1)), ankle_left=frame(wb.left_ankle),
                     ankle_right=frame(wb.right_ankle), pitch_left=np.zeros(n),
                     pitch_right=np.zeros(n))


def _fk(wb: WholeBodyModel, q: np.ndarray) -> tuple[np.ndarray, pin.Data]:
    data = wb.model.createData()
    pin.framesForwardKinematics(wb.model, data, q)
    return pin.centerOfMass(wb.model, data, q), data


def test_moving_targets_are_reached_to_tolerance() -> None:
    wb = simple_biped()
    t = np.arange(0.0, 1.0, 0.01)
    base = standing_targets(wb, t)
    com = base.com + np.column_stack([0.04 * np.sin(2 * np.pi * t), 0.03 * np.sin(np.pi * t),
                                      -0.02 * t])
    left = base.ankle_left + np.column_stack([0.1 * t, 0 * t, 0.03 * np.sin(np.pi * t)])
    pitch = 0.2 * np.sin(np.pi * t)
    targets = IkTargets(t=t, com=com, ankle_left=left, ankle_right=base.ankle_right,
                        pitch_left=pitch, pitch_right=np.zeros(len(t)))
    res = solve_ik(wb, targets)
    assert res.ok
    # Independent check: forward kinematics of the returned configurations.
    for k in range(0, len(t), 7):
        c, data = _fk(wb, res.q[k])
        np.testing.assert_allclose(c, com[k], atol=1e-9)
        ml = data.oMf[wb.model.getFrameId("left_ankle")]
        np.testing.assert_allclose(ml.translation, left[k], atol=1e-9)
        c_, s_ = math.cos(pitch[k]), math.sin(pitch[k])
        np.testing.assert_allclose(ml.rotation, [[c_, 0, s_], [0, 1, 0], [-s_, 0, c_]],
                                   atol=1e-9)
        np.testing.assert_allclose(data.oMf[wb.model.getFrameId("pelvis")].rotation, np.eye(3),
                                   atol=1e-9)
    assert res.position_residual.max() <= np.sqrt(3) * 1e-10  # per-axis tolerance
    # warm starts (extrapolated from two samples): two or three iterations at 10 ms
    assert res.iterations[2:].max() <= 3


def test_joint_limits_are_respected() -> None:
    wb = simple_biped(knee_max=0.6)
    t = np.arange(0.0, 0.5, 0.01)
    base = standing_targets(wb, t)
    com = base.com - np.column_stack([0 * t, 0 * t, 0.2 * t])  # crouch: the knee limit binds
    targets = IkTargets(t=t, com=com, ankle_left=base.ankle_left,
                        ankle_right=base.ankle_right, pitch_left=np.zeros(len(t)),
                        pitch_right=np.zeros(len(t)))
    res = solve_ik(wb, targets, IkSettings(max_iter=15))
    model = wb.model
    lo = model.lowerPositionLimit[7:]
    hi = model.upperPositionLimit[7:]
    assert np.all(res.q[:, 7:] >= lo - 1e-12) and np.all(res.q[:, 7:] <= hi + 1e-12)
    assert not res.ok
    err = res.failure()
    assert err is not None
    assert err.task in TASKS and err.t > 0.0
    knee = model.joints[model.getJointId("left_knee")].idx_q
    assert res.q[-1, knee] == pytest.approx(0.6, abs=1e-9)


def test_unreachable_ankle_fails_with_time_and_task() -> None:
    wb = simple_biped()
    t = np.arange(0.0, 1.0, 0.01)
    base = standing_targets(wb, t)
    left = base.ankle_left.copy()
    left[t >= 0.5, 2] += 0.4  # ankle above the hip line at t = 0.5 s: the CoM cannot follow
    left[t >= 0.5, 0] += 0.9
    targets = IkTargets(t=t, com=base.com, ankle_left=left, ankle_right=base.ankle_right,
                        pitch_left=np.zeros(len(t)), pitch_right=np.zeros(len(t)))
    res = solve_ik(wb, targets, IkSettings(max_iter=20))
    assert res.converged[t < 0.5].all()
    err = res.failure()
    assert err is not None
    assert err.t == pytest.approx(0.5)
    # the ankle cannot get there with the CoM held: one of the two is named
    assert err.task in ("left ankle position", "CoM position")
    assert err.task in str(err) and "t = 0.500 s" in str(err)


def test_finite_differences_are_exact_for_quadratic_motion() -> None:
    wb = simple_biped()
    model = wb.model
    t = np.arange(0.0, 0.2, 0.01)
    v0 = np.zeros(model.nv)
    v0[[0, 1, 8, 10]] = [0.3, -0.1, 0.5, -0.2]
    acc = np.zeros(model.nv)
    acc[[0, 2, 9]] = [1.0, -0.5, 2.0]
    # along a joint axis and a base translation the configuration is q0 + v0 t + acc t^2 / 2
    q = np.array([pin.integrate(model, wb.q_neutral, v0 * tk + 0.5 * acc * tk * tk)
                  for tk in t])
    v, a = joint_derivatives(model, q, t)
    np.testing.assert_allclose(a[1:-1], np.tile(acc, (len(t) - 2, 1)), atol=1e-8)
    np.testing.assert_allclose(v[1:-1], v0 + np.outer(t[1:-1], acc), atol=1e-8)


def test_balance_weight_moves_the_com_with_the_hips_over_it() -> None:
    """Seed 002: the hips stay where the NLP puts them (the planned CoM shifted down by the
    standing CoM-to-hip height, in 3-D) and the weight shifts the CoM horizontally; the CoM
    height is free and its error is the one forward kinematics gives."""
    from optgait.wholebody.models import seed002_biped14

    wb = seed002_biped14()
    t = np.arange(0.0, 0.5, 0.01)
    base = standing_targets(wb, t)
    c0, data0 = _fk(wb, wb.q_neutral)
    model = wb.model
    hip_ids = (model.getFrameId(wb.left_hip), model.getFrameId(wb.right_hip))
    drop = c0[2] - 0.5 * sum(data0.oMf[i].translation[2] for i in hip_ids)
    shift = np.column_stack([0.01 * np.sin(np.pi * t), 0.015 * np.sin(np.pi * t), 0 * t])
    com = base.com + shift
    targets = IkTargets(t=t, com=com, ankle_left=base.ankle_left, ankle_right=base.ankle_right,
                        pitch_left=np.zeros(len(t)), pitch_right=np.zeros(len(t)))
    res = solve_ik(wb, targets)
    assert res.ok
    weight = [model.joints[model.getJointId(n)].idx_q for n in wb.balance_joints]
    for k in range(0, len(t), 7):
        c, data = _fk(wb, res.q[k])
        np.testing.assert_allclose(c[:2], com[k, :2], atol=1e-9)
        hips = 0.5 * (data.oMf[hip_ids[0]].translation + data.oMf[hip_ids[1]].translation)
        np.testing.assert_allclose(hips, com[k] - [0.0, 0.0, drop], atol=1e-9)
        assert res.com_height_error[k] == pytest.approx(com[k, 2] - c[2], abs=1e-12)
    # At the largest shift the CoM moved 1.8 cm sideways with the hips: the weight did it,
    # and tilting it changed the CoM height (by less than the tolerance).
    k = int(np.argmax(shift[:, 1]))
    assert np.abs(res.q[k, weight]).max() > np.radians(1.0)
    assert 1e-6 < np.abs(res.com_height_error).max() < IkSettings().com_height_tolerance
    assert res.task_residual.shape == (len(t), len(TASKS))


def test_com_height_beyond_its_tolerance_fails_the_sample() -> None:
    """A balance-weight model's relaxed CoM height still bounds the verdict."""
    from optgait.wholebody.models import seed002_biped14

    wb = seed002_biped14()
    t = np.arange(0.0, 0.2, 0.01)
    base = standing_targets(wb, t)
    shift = np.column_stack([0 * t, 0.015 * np.sin(np.pi * t / 0.2), 0 * t])
    targets = IkTargets(t=t, com=base.com + shift, ankle_left=base.ankle_left,
                        ankle_right=base.ankle_right, pitch_left=np.zeros(len(t)),
                        pitch_right=np.zeros(len(t)))
    loose = solve_ik(wb, targets)
    tight = solve_ik(wb, targets, IkSettings(com_height_tolerance=1e-7))
    assert loose.ok and not tight.ok
    np.testing.assert_allclose(tight.q, loose.q, atol=1e-9)  # same motion, another verdict
    assert np.array_equal(~tight.converged, np.abs(tight.com_height_error) > 1e-7)


def _walking_targets(wb: WholeBodyModel, t: np.ndarray, reach: float) -> IkTargets:
    """Both ankles moving and pitching (rolling feet), the CoM swaying, over ``t``."""
    base = standing_targets(wb, t)
    com = base.com + np.column_stack([0.04 * np.sin(2 * np.pi * t), 0.01 * np.sin(np.pi * t),
                                      -0.02 * t])
    left = base.ankle_left + reach * np.column_stack([0.1 * t, 0 * t,
                                                      0.03 * np.sin(np.pi * t)])
    right = base.ankle_right + reach * np.column_stack([-0.05 * t, 0 * t,
                                                        0.02 * np.sin(np.pi * t) ** 2])
    return IkTargets(t=t, com=com, ankle_left=left, ankle_right=right,
                     pitch_left=0.2 * np.sin(np.pi * t), pitch_right=-0.1 * t)


@pytest.mark.parametrize("balance", [False, True], ids=["biped", "balance weight"])
def test_batched_pass_agrees_with_the_per_sample_path(balance: bool) -> None:
    """The batched pass (every sample here) and the per-sample path (``batch=False``) meet
    the same tolerances, so they find the same configurations: the IK system is square, its
    solution near the guess unique. 1e-7 rad or m: the task errors are below 1.7e-10 and the
    Jacobians' smallest singular values above 0.019 here, so each solution is within 1e-8 of
    the exact one. Both with and without a guess."""
    from optgait.wholebody.models import seed002_biped14

    wb = seed002_biped14() if balance else simple_biped()
    t = np.arange(0.0, 1.0, 0.01)
    targets = _walking_targets(wb, t, 0.3 if balance else 1.0)
    fast = solve_ik(wb, targets)
    slow = solve_ik(wb, targets, IkSettings(batch=False))
    assert fast.ok and slow.ok
    assert fast.batched.all() and not slow.batched.any()
    np.testing.assert_allclose(fast.q, slow.q, atol=1e-7)
    assert fast.position_residual.max() <= np.sqrt(3) * 1e-10
    assert fast.rotation_residual.max() <= np.sqrt(3) * 1e-10
    # the correction loop's case: a slightly different plan, the last joints as the guess
    moved = IkTargets(t=t, com=targets.com + 0.002 * np.sin(3 * t)[:, None],
                      ankle_left=targets.ankle_left, ankle_right=targets.ankle_right,
                      pitch_left=targets.pitch_left, pitch_right=targets.pitch_right)
    fast = solve_ik(wb, moved, q_guess=fast.q)
    slow = solve_ik(wb, moved, IkSettings(batch=False), q_guess=slow.q)
    assert fast.ok and slow.ok and fast.batched.all()
    np.testing.assert_allclose(fast.q, slow.q, atol=1e-7)
    # and forward kinematics of the batched result hits the targets, pitch included
    for k in range(0, len(t), 9):
        c, data = _fk(wb, fast.q[k])
        np.testing.assert_allclose(c[:2], moved.com[k, :2], atol=1e-9)
        for frame, ankle, pitch in ((wb.left_ankle, moved.ankle_left, moved.pitch_left),
                                    (wb.right_ankle, moved.ankle_right, moved.pitch_right)):
            placement = data.oMf[wb.model.getFrameId(frame)]
            np.testing.assert_allclose(placement.translation, ankle[k], atol=1e-9)
            c_, s_ = math.cos(pitch[k]), math.sin(pitch[k])
            np.testing.assert_allclose(placement.rotation,
                                       [[c_, 0, s_], [0, 1, 0], [-s_, 0, c_]], atol=1e-9)


def test_samples_at_a_limit_are_left_to_the_per_sample_path() -> None:
    """The crouch of :func:`test_joint_limits_are_respected`: where the knee limit binds,
    the batched pass hands the samples on, and the result is the per-sample path's."""
    wb = simple_biped(knee_max=0.6)
    t = np.arange(0.0, 0.5, 0.01)
    base = standing_targets(wb, t)
    targets = IkTargets(t=t, com=base.com - np.column_stack([0 * t, 0 * t, 0.2 * t]),
                        ankle_left=base.ankle_left, ankle_right=base.ankle_right,
                        pitch_left=np.zeros(len(t)), pitch_right=np.zeros(len(t)))
    fast = solve_ik(wb, targets, IkSettings(max_iter=15))
    slow = solve_ik(wb, targets, IkSettings(max_iter=15, batch=False))
    assert fast.batched[:5].all() and not fast.batched[~fast.converged].any()
    np.testing.assert_array_equal(fast.converged, slow.converged)
    np.testing.assert_allclose(fast.q, slow.q, atol=1e-7)
