"""Support-polygon geometry and the closed-form patterns against independent oracles.

Geometry is checked against Qhull (``scipy.spatial.ConvexHull``) and brute-force distances;
the LIP closed forms against finite differences, the matrix exponential and the analytic
response to sines; K_x and K_y of seed 001 against the conditions they are derived from,
solved here by root finding.
"""

from __future__ import annotations

import functools
import math
from pathlib import Path

import casadi as ca
import numpy as np
import oracles
import pytest
from scipy.linalg import expm
from scipy.optimize import brentq
from scipy.spatial import ConvexHull

from optgait import geometry
from optgait.nlp.build import build_nlp, families_of
from optgait.nlp.constraints.base import Symbols
from optgait.patterns import human_like, lip
from optgait.problem import GaitProblem, Side, load_problem
from optgait.schedule import Schedule, build_schedule

ROOT = Path(__file__).resolve().parent.parent
EPS = np.finfo(float).eps


@functools.cache
def problem_of(name: str) -> GaitProblem:
    return load_problem(ROOT / "problems" / f"{name}.toml", {"discretisation.dt": 0.1})


# --------------------------------------------------------------------------------------
# Convex hull and half-planes


def _same_cycle(a: np.ndarray, b: np.ndarray) -> bool:
    """``a`` is ``b`` up to a cyclic rotation (same points in the same order)."""
    if a.shape != b.shape:
        return False
    matches = np.flatnonzero(np.all(a == b[0], axis=1))
    return len(matches) == 1 and np.array_equal(np.roll(a, -int(matches[0]), axis=0), b)


@pytest.mark.parametrize("seed", range(25))
def test_convex_hull_matches_qhull(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 60))
    points = rng.normal(0.0, 0.2, (n, 2)) if seed % 2 else rng.uniform(-0.3, 0.3, (n, 2))
    hull = geometry.convex_hull(points)
    ref, _, _ = oracles.hull_halfplanes(points)
    # Hull vertices are input points, so the comparison is exact.
    assert sorted(map(tuple, hull)) == sorted(map(tuple, ref))
    assert oracles.signed_area(hull) > 0.0  # counter-clockwise
    assert _same_cycle(hull, ref)  # Qhull's 2-D vertices are counter-clockwise too


def test_convex_hull_drops_collinear_points() -> None:
    grid = np.array([(x, y) for x in (0.0, 0.1, 0.2) for y in (0.0, 0.05, 0.1)])
    hull = geometry.convex_hull(grid)
    assert sorted(map(tuple, hull)) == [(0.0, 0.0), (0.0, 0.1), (0.2, 0.0), (0.2, 0.1)]
    # Two soles side by side: the inner corners lie on the toe and heel edges of the hull.
    left = oracles.sole_corners(np.array([0.0, 0.1]), 0.06, 0.12, 0.04, 0.06, left=True)
    right = oracles.sole_corners(np.array([0.0, -0.1]), 0.06, 0.12, 0.04, 0.06, left=False)
    both = geometry.convex_hull(np.vstack([left, right]))
    assert sorted(map(tuple, both)) == sorted(map(tuple, oracles.hull_halfplanes(
        np.vstack([left, right]))[0]))
    assert len(both) == 4


@pytest.mark.parametrize("seed", range(10))
def test_halfplanes_and_distance_inside_against_brute_force(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    vertices, _, _ = oracles.hull_halfplanes(rng.uniform(-0.2, 0.2, (int(rng.integers(3, 12)),
                                                                       2)))
    a, b = geometry.halfplanes(vertices)
    # Unit outward normals: each edge's end points lie on its line, the centroid inside.
    # The tolerances here are a few roundings of O(0.1) numbers.
    np.testing.assert_allclose(np.linalg.norm(a, axis=1), 1.0, atol=1e-15)
    np.testing.assert_allclose(np.einsum("ij,ij->i", a, vertices), b, atol=1e-15)
    np.testing.assert_allclose(np.einsum("ij,ij->i", a, np.roll(vertices, -1, axis=0)), b,
                               atol=1e-15)
    assert np.all(a @ vertices.mean(axis=0) < b)

    # Half the points are convex combinations of the vertices (inside, or on the boundary
    # in a degenerate draw), half uniform around the polygon (mostly outside).
    weights = rng.dirichlet(np.ones(len(vertices)), 200)
    lo, hi = vertices.min(axis=0) - 0.1, vertices.max(axis=0) + 0.1
    points = np.vstack([weights @ vertices, rng.uniform(lo, hi, (200, 2))])
    signed = geometry.distance_inside(points, a, b)
    n_in = 0
    for p, s in zip(points, signed, strict=True):
        brute = oracles.boundary_distance(p, vertices)
        if oracles.inside_convex(p, vertices):
            n_in += 1
            # Inside a convex polygon the nearest edge line is met on its segment: equal up
            # to rounding of dot products of O(0.1) numbers (1e-12).
            assert s == pytest.approx(brute, abs=1e-12)
        else:
            # Outside: negative, and the largest half-plane violation is at most the
            # Euclidean distance to the polygon.
            assert s < 0.0
            assert -s <= brute + 1e-12
    assert 0 < n_in < len(points)


@pytest.mark.parametrize("name", ["seed001_human_like", "seed002_biped14_walk"])
def test_double_support_polygon_is_the_hull_of_both_soles(name: str) -> None:
    problem = problem_of(name)
    sch: Schedule = build_schedule(problem)
    foot = problem.foot
    both = sch.contact_left & sch.contact_right
    stagger = np.abs(sch.ankle_left[:, 0] - sch.ankle_right[:, 0])
    candidates = np.flatnonzero(both & (stagger > 0.05))
    assert len(candidates), "the schedule must have a staggered double support"
    k = int(candidates[0])
    if foot.vertices is not None:  # an explicit sole: the left as given, the right mirrored
        sole = np.array(foot.vertices)
        corners = np.vstack([sch.ankle_left[k, :2] + sole,
                             sch.ankle_right[k, :2] + sole * [1.0, -1.0]])
    else:
        corners = np.vstack([
            oracles.sole_corners(sch.ankle_left[k, :2], foot.heel, foot.toe, foot.inner,
                                 foot.outer, left=True),
            oracles.sole_corners(sch.ankle_right[k, :2], foot.heel, foot.toe, foot.inner,
                                 foot.outer, left=False)])
    vertices, a_ref, b_ref = oracles.hull_halfplanes(corners)
    a, b = sch.polygon_a[k], sch.polygon_b[k]
    real = np.linalg.norm(a, axis=1) > 0.0
    assert real.sum() == len(b_ref) > 4  # staggered feet: more edges than a box
    # Padding rows are the always-true 0 p <= 1.
    np.testing.assert_array_equal(a[~real], 0.0)
    np.testing.assert_array_equal(b[~real], 1.0)
    # Every Qhull facet is one of the schedule's half-planes (normals and offsets to 1e-12:
    # both are a normalisation and a dot product of O(0.3) numbers).
    for ai, bi in zip(a_ref, b_ref, strict=True):
        match = np.flatnonzero(np.all(np.abs(a[real] - ai) < 1e-12, axis=1)
                               & (np.abs(b[real] - bi) < 1e-12))
        assert len(match) == 1, (ai, bi)

    # Not the bounding box: a corner region of the box is outside the hull and rejected.
    lo, hi = corners.min(axis=0), corners.max(axis=0)
    assert ConvexHull(corners).volume < np.prod(hi - lo) - 1e-3
    box_points = [np.array([x, y]) for x in (lo[0] + 0.005, hi[0] - 0.005)
                  for y in (lo[1] + 0.005, hi[1] - 0.005)]
    outside = [p for p in box_points if not oracles.inside_convex(p, vertices)]
    assert outside, "some inset corner of the bounding box must be outside the hull"
    inside_pt = vertices.mean(axis=0)
    for p in outside:
        assert geometry.distance_inside(p, a, b) < 0.0
    assert geometry.distance_inside(inside_pt, a, b) > 0.0

    # And the NLP's ZMP rows at this node reject the same point.
    nlp = build_nlp(problem)
    zmp = next(f for f in families_of(problem) if f.name == "zmp")
    sym = Symbols.create(nlp.layout)
    fun = ca.Function("zmp_rows", [sym.x, sym.q, sym.z], [zmp.rows(sym, problem).residual])
    q = np.asarray(nlp.layout.node_param_matrix(nlp.p_value)[:, k], float).ravel()
    z = np.concatenate([nlp.p_value[nlp.layout.node_params.size * nlp.layout.n:],
                        np.zeros(nlp.layout.globals.size)])
    for p, rejected in [(outside[0], True), (inside_pt, False)]:
        x = np.zeros(nlp.layout.stage.size)
        x[nlp.layout.stage["zmp"]] = p
        assert (float(np.max(np.asarray(fun(x, q, z)))) > 0.0) == rejected


# --------------------------------------------------------------------------------------
# Linear inverted pendulum

OMEGA = math.sqrt(9.81 / 0.8)
SINES = [(0.10, 2 * math.pi * 0.4, 0.0), (0.04, 2 * math.pi * 1.1, 0.3),
         (0.02, 2 * math.pi * 0.15, 1.2)]  # amplitude [m], angular frequency [1/s], phase


def _sum_of_sines(t: np.ndarray) -> np.ndarray:
    return sum(amp * np.sin(nu * t + phase) for amp, nu, phase in SINES)


def _ode_residual(h: float) -> tuple[float, float]:
    """Largest interior |c'' - omega^2 (c - p)| by central differences, and max |c - p|."""
    t = np.arange(0.0, 12.0 + h / 2, h)
    p = _sum_of_sines(t)
    c = lip.bounded_solution(p, h, OMEGA)
    acc = (c[2:] - 2.0 * c[1:-1] + c[:-2]) / h**2
    return float(np.abs(acc - OMEGA**2 * (c[1:-1] - p[1:-1])).max()), float(
        np.abs(c - p).max())


def test_bounded_solution_satisfies_the_pendulum_equation() -> None:
    h = 0.01
    res, gap = _ode_residual(h)
    # A second-order consistent discretisation: the central-difference residual is
    # omega^2 |c - p| (omega h)^2 / 12 to leading order (~1e-5 here); twice that, plus
    # rounding 4 eps |c| / h^2 (~1e-12), bounds it, while a wrong omega or kernel would
    # leave O(omega^2 |c - p|) ~ 1.
    tol = 2.0 * OMEGA**2 * gap * (OMEGA * h) ** 2 / 12.0 + 4 * EPS * 0.2 / h**2
    assert res < tol, (res, tol)
    # ... and the residual is O(h^2): halving h divides it by about 4.
    res_half, _ = _ode_residual(h / 2)
    assert 3.5 < res / res_half < 4.5, res / res_half


def test_bounded_solution_is_the_bounded_response_to_sines() -> None:
    """Far from the ends, c = sum A omega^2 / (omega^2 + nu^2) sin(nu t + phi)."""
    h = 0.01
    t = np.arange(0.0, 12.0 + h / 2, h)
    c = lip.bounded_solution(_sum_of_sines(t), h, OMEGA)
    exact = sum(amp * OMEGA**2 / (OMEGA**2 + nu**2) * np.sin(nu * t + phase)
                for amp, nu, phase in SINES)
    middle = (t > 4.0) & (t < 8.0)
    # Discrete transfer function error: O((omega^2 + nu^2) h^2 / 12) per sine (twice it
    # as the bound), plus the effect of holding p constant beyond the ends, damped by
    # exp(-omega 4 s) < 1e-6.
    tol = sum(2.0 * amp * (OMEGA**2 + nu**2) * h**2 / 12.0 for amp, nu, _ in SINES) + 1e-6
    assert np.abs(c[middle] - exact[middle]).max() < tol


@pytest.mark.parametrize("value", [0.0, 0.1, -0.3, 1.7, 1234.5678])
def test_bounded_solution_of_a_constant_is_the_constant(value: float) -> None:
    p = np.full(300, value)
    c = lip.bounded_solution(p, 0.01, OMEGA)
    # Exact in exact arithmetic; the kernel normalisation (1 - d)/(1 + d) and the filter
    # sums are rounded, so allow 4 ulp of the value (observed: at most 1 ulp).
    np.testing.assert_array_less(np.abs(c - p), 4 * np.spacing(abs(value)) + 1e-300)
    two = lip.bounded_solution(np.tile([value, -2.0 * value], (50, 1)), 0.1, OMEGA)
    np.testing.assert_array_less(np.abs(two - [value, -2.0 * value]),
                                 8 * np.spacing(abs(value)) + 1e-300)


def test_bounded_solution_of_a_step() -> None:
    h = 0.01
    t = np.arange(801) * h
    t_step = 4.005  # halfway between samples 400 and 401
    p0, p1 = 0.02, 0.32
    c = lip.bounded_solution(np.where(t < t_step, p0, p1), h, OMEGA)
    mid = 0.5 * (p0 + p1)
    # Monotone (up to rounding of O(0.3) values).
    assert np.all(np.diff(c) >= -1e-15)
    assert p0 < c[0] and c[-1] < p1
    # Crosses the midpoint at the step: p is held constant beyond both ends, so it is an
    # exact step on the whole line and c is antisymmetric about (t_step, mid).
    k = int(np.argmax(c > mid))
    assert k == 401
    t_cross = t[k - 1] + h * (mid - c[k - 1]) / (c[k] - c[k - 1])
    assert t_cross == pytest.approx(t_step, abs=1e-9)
    np.testing.assert_allclose(c[401:] + c[400::-1][:400], 2 * mid, rtol=0, atol=1e-12)


def test_free_motion_is_the_lip_flow() -> None:
    height, g = 0.8, 9.81
    x0, v0 = 0.05, 0.3
    h = 1e-3
    t = np.arange(0.0, 0.6 + h / 2, h)
    x, v = lip.free_motion(x0, v0, t, height, g)
    # Seed 000 eqs. 5-6 at t = 0: the initial state itself (cosh 0 = 1, sinh 0 = 0).
    assert x[0] == x0 and v[0] == v0
    # x'' = (g / z) x by central differences: error h^2/12 max|x''''| = h^2/12 (g/z)^2
    # max|x| (twice it as the bound) plus rounding 4 eps max|x| / h^2.
    acc = (x[2:] - 2 * x[1:-1] + x[:-2]) / h**2
    tol = 2 * h**2 / 12 * (g / height) ** 2 * np.abs(x).max() + 4 * EPS * np.abs(x).max() / h**2
    assert np.abs(acc - g / height * x[1:-1]).max() < tol
    # v = x' by central differences: error h^2/6 max|x'''| = h^2/6 (g/z) max|v|.
    vel = (x[2:] - x[:-2]) / (2 * h)
    tol_v = 2 * h**2 / 6 * (g / height) * np.abs(v).max() + 2 * EPS * np.abs(x).max() / h
    assert np.abs(vel - v[1:-1]).max() < tol_v
    # The exact flow of (x, v)' = [[0, 1], [g/z, 0]] (x, v); expm is accurate to ~1e-15
    # relative, the closed form to a few ulp: 1e-12.
    for ti, xi, vi in zip(t[::100], x[::100], v[::100], strict=True):
        flow = expm(np.array([[0.0, 1.0], [g / height, 0.0]]) * ti) @ np.array([x0, v0])
        np.testing.assert_allclose([xi, vi], flow, rtol=1e-12, atol=1e-15)


# --------------------------------------------------------------------------------------
# Seed 001 K_x and K_y (Fig. 7 parameters)

A, B, L_F, L_B = 0.2, 0.1, 0.18, 0.115
T, T_D, T_C = 2.0, 0.5, 0.4
W = math.sqrt(9.81 / 0.935)
A1 = (L_F + L_B) / (T - T_D - T_C)  # the slope of eq. 5 as corrected in the errata
A2 = B - L_B
STEP = 1e-4
# Central differences of the closed forms with step 1e-4: truncation step^2/12 |c''''|
# <= 1e-9 (omega^4 ~ 110, |c| < 0.3) and rounding eps |c| / step^2 ~ 1e-8, so 1e-6 is a
# safe bound, against a condition value of order omega^2 |K| ~ 0.5 when K is wrong by 10 %.
FD_TOL = 1e-6


def _cx_acc(t: float, k_x: float) -> float:
    c = oracles.seed001_cx(np.array([t - STEP, t, t + STEP]), k_x, A1, A2, T_D, W)
    return float((c[0] - 2 * c[1] + c[2]) / STEP**2)


def _cy_vel(t: float, k_y: float) -> float:
    c = oracles.seed001_cy(np.array([t - STEP, t + STEP]), k_y, A, T_D, W)
    return float((c[1] - c[0]) / (2 * STEP))


def test_k_x_gives_an_inflection_at_mid_single_support() -> None:
    k_x = human_like.k_x(B, L_F, L_B, T, T_D, T_C, W)
    t_mid = (T + T_D - T_C) / 2.0  # eq. 7
    assert abs(_cx_acc(t_mid, k_x)) < FD_TOL
    # Eq. 6 starts from the double-support line: c(t_d) = K_x, c'(t_d) = K_x / t_d.
    c = oracles.seed001_cx(np.array([T_D - STEP, T_D, T_D + STEP]), k_x, A1, A2, T_D, W)
    assert c[1] == pytest.approx(k_x, abs=1e-15)
    assert (c[2] - c[0]) / (2 * STEP) == pytest.approx(k_x / T_D, abs=FD_TOL)
    # Independently: the K that zeroes c''(t_mid), by root finding.
    k_root = brentq(lambda k: _cx_acc(t_mid, k), -1.0, 1.0, xtol=1e-14)
    msg = f"K_x: library {k_x:.6f} m, root of eq. 7 {k_root:.6f} m, team 0.0399 m"
    # The condition is linear in K with slope ~ omega^2 cosh, so the FD noise (1e-8)
    # moves the root by < 1e-8 m.
    assert k_x == pytest.approx(k_root, abs=1e-7), msg
    assert k_x == pytest.approx(0.0399, abs=1e-4), msg


def test_k_y_makes_the_lateral_com_symmetric() -> None:
    k_y = human_like.k_y(A, T, T_D, W)
    # Zero lateral velocity at the middle of the step (eq. 11 corrected, from t_d).
    assert abs(_cy_vel(T / 2.0, k_y)) < FD_TOL
    # Hence symmetric about T/2: the terminal conditions c(T - t_d) = K_y and
    # c'(T - t_d) = -K_y / t_d of the paper hold too.
    c_end = float(oracles.seed001_cy(np.array([T - T_D]), k_y, A, T_D, W)[0])
    assert c_end == pytest.approx(k_y, abs=1e-12)
    assert _cy_vel(T - T_D, k_y) == pytest.approx(-k_y / T_D, abs=FD_TOL)
    assert _cy_vel(T_D, k_y) == pytest.approx(k_y / T_D, abs=FD_TOL)
    k_root = brentq(lambda k: _cy_vel(T / 2.0, k), -1.0, 1.0, xtol=1e-14)
    msg = f"K_y: library {k_y:.6f} m, root of c_y'(T/2) = 0 {k_root:.6f} m, team 0.1199 m"
    assert k_y == pytest.approx(k_root, abs=1e-7), msg
    assert k_y == pytest.approx(0.1199, abs=1e-4), msg


def test_seed001_problem_uses_the_fig7_parameters() -> None:
    """The bundled problem feeds K_x, K_y the same numbers as above."""
    pr = problem_of("seed001_human_like")
    assert (pr.gait.step_width / 2, pr.gait.step_length / 2) == (A, B)
    assert (pr.foot.toe, pr.foot.heel) == (L_F, L_B)
    assert (pr.gait.step_period, pr.gait.takeoff, pr.gait.landing) == (T, T_D, T_C)
    # The CoM height is the 12-DOF model's (0.7885 m, docs/problems.md), not Fig. 7's 0.935 m,
    # which Table 1's legs cannot reach.
    assert pr.robot.com_height < 0.935
    assert Side.LEFT is pr.gait.first_swing


@pytest.mark.parametrize("shape", [(1601,), (16001, 2)])
def test_bounded_solution_recursions_are_scipys_filters(shape: tuple[int, ...]) -> None:
    """The two first-order recursions equal ``scipy.signal.lfilter`` with the steady state
    of the held ends as its initial condition (the form the function had before)."""
    from scipy.signal import lfilter

    p = np.random.default_rng(8).standard_normal(shape)
    h = 0.001 if shape[0] > 2000 else 0.01
    d = float(np.exp(-OMEGA * h))
    forward = lfilter([1.0], [1.0, -d], p, axis=0, zi=(d / (1.0 - d) * p[:1]))[0]
    backward = lfilter([1.0], [1.0, -d], p[::-1], axis=0, zi=(d / (1.0 - d) * p[-1:]))[0][::-1]
    expected = (1.0 - d) / (1.0 + d) * (forward + backward - p)
    np.testing.assert_allclose(lip.bounded_solution(p, h, OMEGA), expected, rtol=1e-10,
                               atol=1e-12)
