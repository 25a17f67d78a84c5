"""Inverse dynamics and contact forces against independent references.

- Newton-Euler on the whole body: the total contact wrench from ``rnea`` equals the rate of
  change of the centroidal momentum (``pin.computeCentroidalMomentumTimeVariation``) minus
  gravity, to 1e-8.
- A standing pose: ``rnea`` equals ``pin.computeGeneralizedGravity``, the contact force is the
  weight and the ZMP is under the CoM.
- A planar two-link arm: the textbook closed-form torques.
- The double-support QP: the split adds up to the total, stays in the cones and soles; an
  impossible wrench is flagged.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial import Delaunay
from test_ik import simple_biped

from optgait.wholebody.dynamics import (
    ContactSettings,
    contact_forces,
    generalized_forces,
    joint_torques,
    shift_wrench,
    sole_normal_forces,
    split_double_support,
    total_contact_wrench,
)


def _random_motion(model: pin.Model, n: int, seed: int) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(seed)
    q = np.array([pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq))
                  for _ in range(n)])
    return q, rng.normal(size=(n, model.nv)), rng.normal(size=(n, model.nv))


def test_total_wrench_is_rate_of_centroidal_momentum_minus_gravity() -> None:
    wb = simple_biped()
    model = wb.model
    q, v, a = _random_motion(model, 20, 0)
    total = total_contact_wrench(q, generalized_forces(model, q, v, a))
    data = model.createData()
    mass = wb.mass
    g = -model.gravity.linear  # (0, 0, 9.81)
    for k in range(len(q)):
        pin.computeCentroidalMomentumTimeVariation(model, data, q[k], v[k], a[k])
        dh = data.dhg.vector  # about the CoM, world axes
        com = data.com[0]
        force = dh[:3] + mass * g
        moment_com = dh[3:]
        expected = np.concatenate([force, moment_com + np.cross(com, force)])
        np.testing.assert_allclose(total[k], expected, atol=1e-8, rtol=0)


def test_standing_pose_gives_generalized_gravity_and_zmp_under_com() -> None:
    wb = simple_biped()
    model = wb.model
    data = model.createData()
    q = wb.q_neutral[None, :]
    zero = np.zeros((1, model.nv))
    rnea = generalized_forces(model, q, zero, zero)
    np.testing.assert_allclose(rnea[0], pin.computeGeneralizedGravity(model, data, q[0]),
                               atol=1e-10)
    com = pin.centerOfMass(model, data, q[0])
    pin.framesForwardKinematics(model, data, q[0])
    ankles = [np.array([data.oMf[model.getFrameId(f)].translation]) for f in
              (wb.left_ankle, wb.right_ankle)]
    forces = contact_forces(wb, q, rnea, ankles[0], ankles[1], np.array([True]),
                            np.array([True]))
    weight = wb.mass * 9.81
    np.testing.assert_allclose(forces.total[0, :3], [0.0, 0.0, weight], atol=1e-9)
    np.testing.assert_allclose(forces.zmp[0], com[:2], atol=1e-12)
    assert forces.split_ok[0]
    # a symmetric stance shares the weight equally
    assert forces.left[0, 2] == pytest.approx(weight / 2, rel=1e-6)
    tau = joint_torques(wb, q, rnea, forces.left, forces.right)
    np.testing.assert_allclose(tau[0, :6], 0.0, atol=1e-7)


TWO_LINK = """<robot name="two_link">
  <link name="base"/>
  <link name="upper"><inertial><origin xyz="{lc1} 0 0"/><mass value="{m1}"/>
    <inertia ixx="0.01" iyy="{i1}" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="lower"><inertial><origin xyz="{lc2} 0 0"/><mass value="{m2}"/>
    <inertia ixx="0.01" iyy="{i2}" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="upper"/>
    <axis xyz="0 -1 0"/><limit lower="-3" upper="3" effort="100" velocity="10"/></joint>
  <joint name="j2" type="revolute"><parent link="upper"/><child link="lower"/>
    <origin xyz="{l1} 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="-3" upper="3" effort="100" velocity="10"/></joint>
</robot>"""


def test_two_link_arm_gives_textbook_torques() -> None:
    m1, m2, l1, lc1, lc2, i1, i2, g = 2.0, 1.5, 0.4, 0.2, 0.15, 0.03, 0.02, 9.81
    urdf = TWO_LINK.format(m1=m1, m2=m2, l1=l1, lc1=lc1, lc2=lc2, i1=i1, i2=i2)
    model = pin.buildModelFromXML(urdf, pin.JointModelFreeFlyer())
    rng = np.random.default_rng(3)
    n = 10
    q = np.tile(pin.neutral(model), (n, 1))
    v = np.zeros((n, model.nv))
    a = np.zeros((n, model.nv))
    q[:, 7:] = rng.uniform(-2, 2, size=(n, 2))
    v[:, 6:] = rng.normal(size=(n, 2))
    a[:, 6:] = rng.normal(size=(n, 2))
    tau = generalized_forces(model, q, v, a)
    for k in range(n):
        q1, q2 = q[k, 7:]
        d1, d2 = v[k, 6:]
        a1, a2 = a[k, 6:]
        c2, s2 = math.cos(q2), math.sin(q2)
        m11 = m1 * lc1**2 + i1 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * c2) + i2
        m12 = m2 * (lc2**2 + l1 * lc2 * c2) + i2
        m22 = m2 * lc2**2 + i2
        h = m2 * l1 * lc2 * s2
        g1 = (m1 * lc1 + m2 * l1) * g * math.cos(q1) + m2 * lc2 * g * math.cos(q1 + q2)
        g2 = m2 * lc2 * g * math.cos(q1 + q2)
        tau1 = m11 * a1 + m12 * a2 - h * (2 * d1 * d2 + d2 * d2) + g1
        tau2 = m12 * a1 + m22 * a2 + h * d1 * d1 + g2
        np.testing.assert_allclose(tau[k, 6:], [tau1, tau2], atol=1e-10)


def _cop(wrench: np.ndarray, h: float) -> np.ndarray:
    f, n = wrench[:, :3], wrench[:, 3:]
    return np.column_stack([-(n[:, 1] + h * f[:, 0]) / f[:, 2], (n[:, 0] - h * f[:, 1]) / f[:, 2]])


def test_double_support_split_adds_up_and_respects_cone_and_sole() -> None:
    wb = simple_biped()
    rng = np.random.default_rng(1)
    n = 50
    ankle_l = np.tile([0.05, 0.08, 0.06], (n, 1))
    ankle_r = np.tile([-0.05, -0.08, 0.06], (n, 1))
    weight = 300.0
    zmp = np.column_stack([rng.uniform(-0.05, 0.1, n), rng.uniform(-0.1, 0.1, n)])
    force = np.column_stack([rng.uniform(-40, 40, (n, 2)), rng.uniform(0.8, 1.2, n) * weight])
    # a wrench whose ZMP on z = 0 is ``zmp``, with a small yaw moment
    point = np.column_stack([zmp, np.zeros(n)])
    moment = np.cross(point, force) + np.column_stack([np.zeros((n, 2)), rng.normal(0, 2, n)])
    total = np.hstack([force, moment])
    mu = 0.6
    left, right, ok = split_double_support(total, ankle_l, ankle_r, wb.sole_left,
                                           wb.sole_right, ContactSettings(mu=mu))
    # feasible exactly where the ZMP is inside the hull of both soles (Qhull's Delaunay)
    corners = np.vstack([ankle_l[0, :2] + wb.sole_left[:, :2],
                         ankle_r[0, :2] + wb.sole_right[:, :2]])
    inside = Delaunay(corners).find_simplex(zmp) >= 0
    assert 10 < inside.sum() < n
    np.testing.assert_array_equal(ok, inside)
    left, right = left[inside], right[inside]
    ankle_l, ankle_r, total = ankle_l[inside], ankle_r[inside], total[inside]
    back = shift_wrench(left, -ankle_l) + shift_wrench(right, -ankle_r)
    np.testing.assert_allclose(back, total, atol=1e-6)
    h = 0.06
    for w in (left, right):
        assert np.all(np.hypot(w[:, 0], w[:, 1]) <= mu * w[:, 2] + 1e-6)
        cop = _cop(w, h)
        assert np.all(cop[:, 0] >= -0.05 - 1e-6) and np.all(cop[:, 0] <= 0.10 + 1e-6)
        assert np.all(np.abs(cop[:, 1]) <= 0.04 + 1e-6)


def test_impossible_split_is_flagged() -> None:
    wb = simple_biped()
    ankle_l = np.array([[0.0, 0.08, 0.06]])
    ankle_r = np.array([[0.0, -0.08, 0.06]])
    force = np.array([0.0, 0.0, 300.0])
    outside = np.array([0.5, 0.0, 0.0])  # ZMP half a metre ahead of both feet
    total = np.concatenate([force, np.cross(outside, force)])[None, :]
    left, right, ok = split_double_support(total, ankle_l, ankle_r, wb.sole_left,
                                           wb.sole_right)
    assert not ok[0]
    back = shift_wrench(left, -ankle_l) + shift_wrench(right, -ankle_r)
    np.testing.assert_allclose(back, total, atol=1e-8)  # the fallback still adds up


def _force_at_cop(cop: np.ndarray, ft: np.ndarray, fz: np.ndarray,
                  h: float) -> tuple[np.ndarray, np.ndarray]:
    """Forces (N, 3) at centres of pressure ``cop`` (N, 2) on the sole plane ``h`` below the
    ankle, and their wrenches (N, 6) about the ankle."""
    f = np.column_stack([ft, fz])
    r = np.column_stack([cop, -h * np.ones(len(cop))])
    return f, np.hstack([f, np.cross(r, f)])


def test_sole_point_forces_carry_the_wrench_and_are_non_negative() -> None:
    wb = simple_biped()
    pts = wb.sole_left
    h = 0.06
    rng = np.random.default_rng(2)
    n = 40
    fz = rng.uniform(50, 300, n)
    cop = np.column_stack([rng.uniform(-0.05, 0.10, n), rng.uniform(-0.04, 0.04, n)])
    _, wrench = _force_at_cop(cop, rng.uniform(-20, 20, (n, 2)), fz, h)
    forces = sole_normal_forces(pts, wrench)
    assert forces.min() >= -1e-9
    np.testing.assert_allclose(forces.sum(axis=1), fz, rtol=1e-9)
    np.testing.assert_allclose((forces * pts[:, 0]).sum(axis=1) / fz, cop[:, 0], atol=1e-8)
    np.testing.assert_allclose((forces * pts[:, 1]).sum(axis=1) / fz, cop[:, 1], atol=1e-8)
    # three points: exactly determined
    tri = pts[:3]
    three = sole_normal_forces(tri, wrench)
    np.testing.assert_allclose(three.sum(axis=1), fz, rtol=1e-9)
    np.testing.assert_allclose((three * tri[:, 0]).sum(axis=1) / fz, cop[:, 0], atol=1e-8)


def test_four_sole_points_give_the_least_norm_non_negative_forces() -> None:
    """Centres of pressure all over the sole, near its edges too (where the minimum-norm
    set has a negative entry): the forces are the least-norm non-negative exact ones, which
    a brute force over the points' subsets finds (on each subset, the exact minimum-norm
    solution; the smallest non-negative one wins); a centre of pressure outside the sole
    keeps the minimum-norm set and its pull."""
    import itertools

    wb = simple_biped()
    pts = wb.sole_left
    h = 0.06
    rng = np.random.default_rng(8)
    n = 60
    fz = rng.uniform(50, 300, n)
    cop = np.column_stack([rng.uniform(-0.05, 0.10, n), rng.uniform(-0.04, 0.04, n)])
    cop[-1] = [0.2, 0.0]  # outside the sole: no non-negative set
    f, wrench = _force_at_cop(cop, rng.uniform(-20, 20, (n, 2)), fz, h)
    forces = sole_normal_forces(pts, wrench)
    g = np.vstack([np.ones(4), pts[:, 1], -pts[:, 0]])
    rhs = np.column_stack([f[:, 2], wrench[:, 3] - h * f[:, 1], wrench[:, 4] + h * f[:, 0]])
    minimum_norm = rhs @ np.linalg.pinv(g).T
    assert (minimum_norm[:-1].min(axis=1) < 0).sum() >= 10  # the case under test occurs
    for k in range(n - 1):
        best = None
        for size in (3, 4):
            for subset in itertools.combinations(range(4), size):
                x = np.zeros(4)
                x[list(subset)] = np.linalg.lstsq(g[:, list(subset)], rhs[k], rcond=None)[0]
                if np.abs(g @ x - rhs[k]).max() < 1e-9 * fz[k] and x.min() >= -1e-9:
                    if best is None or np.linalg.norm(x) < np.linalg.norm(best):
                        best = x
        assert best is not None
        np.testing.assert_allclose(forces[k], best, atol=1e-9 * fz[k])
    np.testing.assert_allclose(forces[-1], minimum_norm[-1], atol=1e-9)
    assert forces[-1].min() < 0.0
