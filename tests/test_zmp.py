import numpy as np
import pytest

from optgait.zmp import multimass_zmp, point_mass_wrench, zmp_from_wrench

G = 9.81


def _eq20_21(m, c, a, h=0.0):
    """Seed 002 eqs. 20 and 21 term by term, with the masses restored in the second sums."""
    den = np.sum(m * (a[..., 2] + G), axis=-1)
    x = (np.sum(m * (a[..., 2] + G) * c[..., 0], axis=-1)
         - np.sum(m * a[..., 0] * (c[..., 2] - h), axis=-1)) / den
    y = (np.sum(m * (a[..., 2] + G) * c[..., 1], axis=-1)
         - np.sum(m * a[..., 1] * (c[..., 2] - h), axis=-1)) / den
    return np.stack([x, y], axis=-1)


def test_multimass_matches_eqs_20_21() -> None:
    rng = np.random.default_rng(0)
    m = rng.uniform(0.5, 5.0, 7)
    c = rng.uniform(-0.3, 0.6, (50, 7, 3))
    a = rng.uniform(-2.0, 2.0, (50, 7, 3))
    np.testing.assert_allclose(multimass_zmp(m, c, a, G), _eq20_21(m, c, a), atol=1e-12)
    np.testing.assert_allclose(multimass_zmp(m, c, a, G, ground_height=0.05),
                               _eq20_21(m, c, a, h=0.05), atol=1e-12)


def test_static_zmp_is_the_ground_projection_of_the_com() -> None:
    m = np.array([1.0, 3.0])
    c = np.array([[[0.1, 0.2, 0.5], [0.3, -0.1, 0.9]]])
    zmp = multimass_zmp(m, c, np.zeros_like(c), G)
    np.testing.assert_allclose(zmp[0], (m @ c[0])[:2] / m.sum(), atol=1e-15)


def test_zero_moment_about_the_zmp() -> None:
    rng = np.random.default_rng(1)
    f = np.column_stack([rng.normal(size=20), rng.normal(size=20), rng.uniform(5, 50, 20)])
    n = rng.normal(size=(20, 3))
    h = 0.02
    p = zmp_from_wrench(f, n, h)
    point = np.column_stack([p, np.full(20, h)])
    about_p = n - np.cross(point, f)
    np.testing.assert_allclose(about_p[:, :2], 0.0, atol=1e-12)


def test_spin_shifts_the_zmp() -> None:
    # A pure pitch spin rate L_y' moves the ZMP backwards by L_y' / f_z.
    m = np.array([10.0])
    c = np.zeros((1, 1, 3))
    force, moment = point_mass_wrench(m, c, np.zeros_like(c), G, spin_rate=[[0.0, 4.905, 0.0]])
    np.testing.assert_allclose(zmp_from_wrench(force, moment)[0], [-0.05, 0.0], atol=1e-15)


def test_unloaded_feet_have_no_zmp() -> None:
    with pytest.raises(ValueError, match="sample 1"):
        zmp_from_wrench([[0, 0, 5.0], [0, 0, 0.0]], np.zeros((2, 3)))
    with pytest.raises(ValueError, match="shape"):
        zmp_from_wrench(np.zeros((2, 3)), np.zeros((3, 3)))
