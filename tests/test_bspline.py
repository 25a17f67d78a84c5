"""The uniform cubic B-spline of the spline form: the NLP's triple integrator, exactly."""

import numpy as np
import pytest
from scipy.interpolate import CubicSpline
from scipy.optimize import minimize

from optgait.nlp import bspline
from tests.oracles import triple_integrator_flow

H = 0.02


def test_node_states_follow_the_exact_triple_integrator_flow() -> None:
    """State k flowed over h with jerk k (matrix exponential) lands on state k+1."""
    rng = np.random.default_rng(0)
    points = rng.standard_normal((23, 3))
    c, v, a, j = bspline.node_states(points, H)
    assert c.shape == (20, 3)
    for k in range(19):
        c1, v1, a1 = triple_integrator_flow(c[k], v[k], a[k], j[k], H)
        np.testing.assert_allclose(c1, c[k + 1], atol=1e-12)
        np.testing.assert_allclose(v1, v[k + 1], atol=1e-9)
        np.testing.assert_allclose(a1, a[k + 1], atol=1e-6)


def test_fit_interpolates_positions_and_end_velocities() -> None:
    t = np.arange(40) * H
    position = np.column_stack([np.sin(t), t**2])
    velocity = np.column_stack([np.cos(t), 2 * t])
    points = bspline.fit(position, velocity, H)
    c, v, _, j = bspline.node_states(points, H)
    np.testing.assert_allclose(c, position, atol=1e-12)
    np.testing.assert_allclose(v[[0, -1]], velocity[[0, -1]], atol=1e-10)
    np.testing.assert_allclose(j[-1], 0.0, atol=1e-6)


def test_periodic_interpolation_is_scipys_periodic_cubic_spline() -> None:
    """Another construction of the same spline: scipy's periodic CubicSpline."""
    n = 30
    t = np.arange(n) * H
    values = 0.8 + 0.03 * (1 - np.cos(2 * np.pi * t / t[-1]))
    c, v, a, _ = bspline.node_states(bspline.interpolate_heights(values, H, "periodic"), H)
    ref = CubicSpline(t, values, bc_type="periodic")
    np.testing.assert_allclose(c, values, atol=1e-12)
    np.testing.assert_allclose(v, ref(t, 1), atol=1e-9)
    np.testing.assert_allclose(a, ref(t, 2), atol=1e-6)


def test_min_jerk_interpolation_is_the_least_jerk_spline() -> None:
    """A general optimiser over the two free end conditions finds no smaller jerk."""
    n = 12
    rng = np.random.default_rng(4)
    values = rng.standard_normal(n)
    points = bspline.interpolate_heights(values, H, "min_jerk")
    c, _, _, j = bspline.node_states(points, H)
    np.testing.assert_allclose(c, values, atol=1e-10)

    def jerk_cost(ends: np.ndarray) -> float:
        trial = bspline.fit(values[:, None], np.array([[ends[0]]] + [[0.0]] * (n - 2)
                                                      + [[ends[1]]]), H)
        return float(np.sum(bspline.node_states(trial, H)[3][:-1] ** 2))

    _, v, _, _ = bspline.node_states(points, H)
    best = minimize(jerk_cost, x0=[0.0, 0.0], method="Nelder-Mead",
                    options={"xatol": 1e-10, "fatol": 1e-14, "maxiter": 4000})
    assert np.sum(j[:-1] ** 2) == pytest.approx(best.fun, rel=1e-6)
    np.testing.assert_allclose([v[0], v[-1]], best.x, rtol=1e-4)


def test_rest_to_rest_interpolation_is_scipys_clamped_cubic_spline() -> None:
    """Another construction of the same spline: scipy's CubicSpline with zero end velocity."""
    n = 30
    t = np.arange(n) * H
    rng = np.random.default_rng(4)
    values = 0.8 + 0.01 * rng.standard_normal(n)
    c, v, a, j = bspline.node_states(bspline.interpolate_heights(values, H, "rest"), H)
    ref = CubicSpline(t, values, bc_type="clamped")
    np.testing.assert_allclose(c, values, atol=1e-12)
    np.testing.assert_allclose([v[0], v[-1]], 0.0, atol=1e-9)
    np.testing.assert_allclose(v, ref(t, 1), atol=1e-9)
    np.testing.assert_allclose(a, ref(t, 2), atol=1e-6)
    assert j[-1] == pytest.approx(0.0, abs=1e-6)


def test_unknown_end_conditions_are_refused() -> None:
    with pytest.raises(ValueError, match="rest, periodic, min_jerk"):
        bspline.interpolate_heights(np.zeros(5), H, "natural")


@pytest.mark.parametrize("ends", bspline.HEIGHT_ENDS)
def test_constant_heights_give_the_constant_spline(ends: str) -> None:
    """The shortcut for a constant height (D = 0) is the general construction's answer."""
    values = np.full(20, 0.77)
    points = bspline.interpolate_heights(values, H, ends)
    c, v, a, j = bspline.node_states(points, H)
    np.testing.assert_allclose(c, values, atol=1e-15)
    for derivative in (v, a, j):
        np.testing.assert_allclose(derivative, 0.0, atol=1e-8)  # rounding / h^3
    general = bspline.interpolate_heights(values + np.linspace(0, 1e-9, 20), H, ends)
    np.testing.assert_allclose(general, points, atol=1e-8)


def test_refine_keeps_the_spline_and_evaluate_matches_the_nodes() -> None:
    """A spline refined by an integer factor is the same function (checked between the coarse
    knots against ``evaluate``), and ``evaluate`` at the knots is ``node_states``."""
    rng = np.random.default_rng(5)
    points = rng.standard_normal((23, 2))
    c, v, _, _ = bspline.node_states(points, H)
    knots = np.arange(20) * H
    at_knots = bspline.evaluate(points, H, knots)
    np.testing.assert_allclose(at_knots[0], c, atol=1e-12)
    np.testing.assert_allclose(at_knots[1], v, atol=1e-9)
    fine = bspline.refine(points, H, 5)
    assert fine.shape == (19 * 5 + 4, 2)
    fc, fv, fa, _ = bspline.node_states(fine, H / 5)
    t = np.arange(19 * 5 + 1) * H / 5
    between = bspline.evaluate(points, H, t)
    np.testing.assert_allclose(fc, between[0], atol=1e-11)
    np.testing.assert_allclose(fv, between[1], atol=1e-8)
    # The acceleration too, from the second derivatives of the uniform cubic basis.
    k = np.minimum(np.arange(len(t)) // 5, 18)
    u = t / H - k
    second = np.stack([1 - u, 3 * u - 2, 1 - 3 * u, u], axis=1) / H**2
    ref_a = np.einsum("mi,mid->md", second, np.stack([points[k + i] for i in range(4)], axis=1))
    np.testing.assert_allclose(fa, ref_a, atol=1e-6 * np.abs(ref_a).max())
