"""Three-point sole forces (seed 002 Fig. 5) and the contact and friction conditions
(eqs. 27, 28) against hand computations."""

from __future__ import annotations

import numpy as np
import pytest

from optgait.contact import abc_points, check_contact, point_wrench, three_point_forces

# Seed 002 left sole: 5.75 cm heel, 10.25 cm toe, 2.25 cm inward, 5.75 cm outward.
POINTS = abc_points(0.0575, 0.1025, 0.0225, 0.0575, left=True)


def test_abc_points_of_both_feet() -> None:
    np.testing.assert_allclose(POINTS, [[-0.0575, 0.0175], [0.1025, -0.0225], [0.1025, 0.0575]])
    right = abc_points(0.0575, 0.1025, 0.0225, 0.0575, left=False)
    np.testing.assert_allclose(right, POINTS * [1.0, -1.0])


def test_forces_reproduce_the_wrench() -> None:
    rng = np.random.default_rng(0)
    n = 200
    ankle = np.column_stack([rng.uniform(-1, 1, n), rng.uniform(-1, 1, n),
                             rng.uniform(0.05, 0.1, n)])
    force = np.column_stack([rng.normal(0, 30, n), rng.normal(0, 30, n),
                             rng.uniform(50, 500, n)])
    moment = rng.normal(0, 10, (n, 3))
    h = 0.003
    fn = three_point_forces(POINTS, ankle, force, moment, ground_height=h)
    # Independent oracle: sum the point forces' moments about the ankle by hand.
    share = fn / fn.sum(axis=1, keepdims=True)
    total_f = np.zeros((n, 3))
    total_m = np.zeros((n, 3))
    for j in range(3):
        r = np.column_stack([np.full(n, POINTS[j, 0]), np.full(n, POINTS[j, 1]),
                             h - ankle[:, 2]])
        fj = np.column_stack([share[:, j] * force[:, 0], share[:, j] * force[:, 1], fn[:, j]])
        total_f += fj
        total_m += np.column_stack([r[:, 1] * fj[:, 2] - r[:, 2] * fj[:, 1],
                                    r[:, 2] * fj[:, 0] - r[:, 0] * fj[:, 2],
                                    r[:, 0] * fj[:, 1] - r[:, 1] * fj[:, 0]])
    np.testing.assert_allclose(total_f, force, atol=1e-9)
    np.testing.assert_allclose(total_m[:, :2], moment[:, :2], atol=1e-9)
    f2, m2 = point_wrench(POINTS, ankle, fn, force[:, :2], ground_height=h)
    np.testing.assert_allclose(f2, force, atol=1e-9)
    np.testing.assert_allclose(m2[:, :2], moment[:, :2], atol=1e-9)


def _wrench_with_cop(cop_rel: np.ndarray, fz: float, ankle_z: float = 0.0885):
    """A purely vertical force fz acting at cop_rel (x, y) from the ankle, on the ground."""
    force = np.array([[0.0, 0.0, fz]])
    r = np.array([cop_rel[0], cop_rel[1], -ankle_z])
    moment = np.cross(r, force[0])[None, :]
    return np.array([[0.0, 0.0, ankle_z]]), force, moment


def test_forces_are_the_barycentric_shares_of_the_centre_of_pressure() -> None:
    # A vertical force at the CoP splits by the CoP's barycentric coordinates in A, B, C.
    lam = np.array([0.2, 0.5, 0.3])
    cop = lam @ POINTS
    ankle, force, moment = _wrench_with_cop(cop, 100.0)
    np.testing.assert_allclose(three_point_forces(POINTS, ankle, force, moment)[0],
                               100.0 * lam, atol=1e-9)


def test_a_wrench_outside_the_triangle_needs_a_pulling_point() -> None:
    # The CoP at the heel corner of the rectangle (-5.75 cm, outer edge): inside the 16 x 8 cm
    # stable region of seed 002 but behind the line A-C, so point B would have to pull.
    ankle, force, moment = _wrench_with_cop(np.array([-0.0575, 0.0575]), 200.0)
    fn = three_point_forces(POINTS, ankle, force, moment)[0]
    assert fn[1] < 0.0 and fn[0] > 0.0 and fn[2] > 0.0
    chk = check_contact([0.0], POINTS, ankle, force, moment, mu=0.7)
    assert not chk.ok and chk.first_contact_failure() == (0.0, "B")


def test_friction_usage_by_hand() -> None:
    # |F_t| = hypot(30, 40) = 50 N against mu F_n = 0.7 * 100 N = 70 N: usage 5/7.
    t = np.array([0.0, 0.1, 0.2, 0.3])
    force = np.array([[30.0, 40.0, 100.0], [60.0, 80.0, 100.0], [0.0, 0.0, 0.0],
                      [1.0, 0.0, 50.0]])
    ankle = np.tile([0.0, 0.0, 0.0885], (4, 1))
    # Moment that puts the CoP at the triangle's centroid (all forces positive).
    centroid = POINTS.mean(axis=0)
    r = np.column_stack([np.full(4, centroid[0]), np.full(4, centroid[1]), np.full(4, -0.0885)])
    moment = np.cross(r, force)
    chk = check_contact(t, POINTS, ankle, force, moment, mu=0.7,
                        in_contact=[True, True, False, True])
    np.testing.assert_allclose(chk.friction_usage, [50 / 70, 100 / 70, 0.0, 1 / 35], rtol=1e-12)
    assert chk.friction_ok.tolist() == [True, False, True, True]
    assert chk.first_friction_failure() == pytest.approx(0.1)
    assert chk.contact_ok.all() and chk.first_contact_failure() is None
    np.testing.assert_allclose(chk.normal_forces[2], 0.0)
    np.testing.assert_allclose(chk.normal_forces[0], 100.0 / 3, atol=1e-9)
    assert chk.max_friction_usage == pytest.approx(100 / 70)


def test_collinear_points_and_bad_shapes_are_refused() -> None:
    with pytest.raises(ValueError, match="collinear"):
        three_point_forces([[0, 0], [0.1, 0], [0.2, 0]], np.zeros((1, 3)), np.ones((1, 3)),
                           np.zeros((1, 3)))
    with pytest.raises(ValueError, match=r"\(3, 2\)"):
        three_point_forces(np.zeros((4, 2)), np.zeros((1, 3)), np.ones((1, 3)), np.zeros((1, 3)))
    with pytest.raises(ValueError, match="mu"):
        check_contact([0.0], POINTS, np.zeros((1, 3)), np.ones((1, 3)), np.zeros((1, 3)), mu=0.0)
