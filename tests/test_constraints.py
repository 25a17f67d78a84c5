"""Constraint families against independent NumPy oracles, and their derivatives.

Every family's per-node residual is built exactly as ``build_nlp`` builds it (``Symbols``
of the layout of a real, coarse NLP), evaluated at seeded, physically sensible inputs and
compared with :mod:`oracles`, which never calls ``optgait``. Node parameters come from the
real NLP's parameter vector, but the oracles read the physical inputs they stand for from
the problem and the schedule (robot, foot, timing), so the packing is checked too.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np
import oracles
import pytest
from scipy.interpolate import CubicSpline

from optgait.nlp.build import Nlp, build_nlp, families_of
from optgait.nlp.constraints.base import ConstraintFamily, Symbols
from optgait.nlp.derivatives import derivative_functions
from optgait.problem import BoundaryKind, Side, load_problem, total_duration

ROOT = Path(__file__).resolve().parent.parent
SEED000 = "seed000_wap2_exo"
SEED001 = "seed001_human_like"
SEED002 = "seed002_biped14_walk"
Overrides = tuple[tuple[str, Any], ...]

# Pointwise residual comparisons: every row is a dozen flops on O(1..10) numbers, so
# rounding stays below 1e-13; 1e-12 leaves margin and still catches any wrong term (>= 1e-6).
ATOL = 1e-12


@functools.cache
def small_nlp(name: str, overrides: Overrides = ()) -> Nlp:
    """A coarse (dt = 0.1 s) NLP of a bundled problem, built once per session."""
    problem = load_problem(ROOT / "problems" / f"{name}.toml",
                           {"discretisation.dt": 0.1, **dict(overrides)})
    return build_nlp(problem)


def family(nlp: Nlp, name: str, side: Side | None = None) -> ConstraintFamily:
    for fam in families_of(nlp.problem):
        if fam.name == name and (side is None or getattr(fam, "side", None) is side):
            return fam
    raise LookupError(name)


def node_function(nlp: Nlp, fam: ConstraintFamily) -> tuple[Symbols, Any, ca.Function]:
    """The family's residual as a Function (x, q, z, x_partner, q_partner) -> residual."""
    sym = Symbols.create(nlp.layout)
    rows = fam.rows(sym, nlp.problem)
    fun = ca.Function(fam.name, [sym.x, sym.q, sym.z, sym.x_partner, sym.q_partner],
                      [rows.residual])
    return sym, rows, fun


def node_params(nlp: Nlp, k: int) -> np.ndarray:
    return np.asarray(nlp.layout.node_param_matrix(nlp.p_value)[:, k], float).ravel()


def global_vector(nlp: Nlp, d_value: float | None = None) -> np.ndarray:
    """z = [global parameters, global variables]; the free D (if any) set to ``d_value``."""
    lay = nlp.layout
    params = nlp.p_value[lay.node_params.size * lay.n:]
    glob = np.zeros(lay.globals.size)
    if "D" in lay.globals:
        glob[lay.globals["D"]] = nlp.problem.gait.D if d_value is None else d_value
    return np.concatenate([params, glob])


def get(nlp: Nlp, x: np.ndarray, name: str) -> np.ndarray:
    return x[nlp.layout.stage[name]]


def random_state(nlp: Nlp, rng: np.random.Generator, com: np.ndarray | None = None
                 ) -> np.ndarray:
    """A node block with a CoM near standing height, velocities of a few dm/s,
    accelerations of a few m/s^2 (a_z > -g), the ZMP within 10 cm of the CoM."""
    lay = nlp.layout
    x = np.zeros(lay.stage.size)
    if com is None:
        com = np.array([0.0, 0.0, nlp.problem.robot.com_height])
        com = com + rng.uniform([-0.3, -0.1, -0.03], [0.3, 0.1, 0.03])
    x[lay.stage["com"]] = com
    x[lay.stage["com_vel"]] = rng.normal(0.0, 0.4, 3)
    x[lay.stage["com_acc"]] = rng.uniform(-3.0, 3.0, 3)
    x[lay.stage["zmp"]] = com[:2] + rng.uniform(-0.1, 0.1, 2)
    x[lay.stage["jerk"]] = rng.normal(0.0, 20.0, 3)
    if "zmp_slack" in lay.stage:
        x[lay.stage["zmp_slack"]] = rng.uniform(0.0, 0.02)
    return x


def hip_shift(nlp: Nlp, side: Side) -> np.ndarray:
    """Hip minus CoM for an upright trunk: half the hip width sideways, l_h down."""
    robot = nlp.problem.robot
    lateral = 0.5 * robot.hip_width * (1.0 if side is Side.LEFT else -1.0)
    return np.array([0.0, lateral, -robot.hip_offset])


def reach(nlp: Nlp) -> tuple[float, float]:
    """Annulus of the stability circle with its margin, by forward kinematics."""
    robot = nlp.problem.robot
    margin = nlp.problem.constraints.stability_circle.margin
    r_min = oracles.leg_reach(robot.thigh_length, robot.shank_length, robot.knee_flexion_max)
    r_max = oracles.leg_reach(robot.thigh_length, robot.shank_length, robot.knee_flexion_min)
    return r_min + margin, r_max - margin


def com_for_hip(nlp: Nlp, side: Side, ankle: np.ndarray, rng: np.random.Generator,
                lateral: bool) -> np.ndarray:
    """A CoM whose hip lies inside the reach of ``ankle``, 2 cm clear of both circles,
    thigh-to-vertical angle of the leg axis within +-0.6 rad; zero lateral offset unless
    ``lateral``."""
    r_min, r_max = reach(nlp)
    d = rng.uniform(r_min + 0.02, r_max - 0.02)
    psi = rng.uniform(-0.6, 0.6)
    roll = rng.uniform(-0.2, 0.2) if lateral else 0.0
    # Leg axis v = ankle - hip, downward, tilted forward by psi and sideways by roll.
    v = d * np.array([math.sin(psi), math.cos(psi) * math.sin(roll),
                      -math.cos(psi) * math.cos(roll)])
    hip = ankle - v
    return hip - hip_shift(nlp, side)


def sample(nlp: Nlp, fam: ConstraintFamily, rng: np.random.Generator, which: int = 0
           ) -> tuple[int, int, np.ndarray, np.ndarray]:
    """Node, partner and sensible node blocks (x, x_partner) for a family."""
    nodes = fam.nodes(nlp.problem, nlp.schedule)
    partners = fam.partners(nlp.problem, nlp.schedule)
    i = which % len(nodes)
    k, kp = int(nodes[i]), int(partners[i])
    if fam.name == "stability_circle":
        side = fam.side  # type: ignore[attr-defined]
        com = com_for_hip(nlp, side, nlp.schedule.ankle(side)[k], rng, lateral=True)
        x = random_state(nlp, rng, com)
    else:
        x = random_state(nlp, rng)
    return k, kp, x, random_state(nlp, rng)


# --------------------------------------------------------------------------------------
# Layout


def test_stage_layout_is_the_documented_order() -> None:
    lay = small_nlp(SEED001, (("objective.zmp_margin", 0.5),)).layout
    expected = [("com", 3), ("com_vel", 3), ("com_acc", 3), ("zmp", 2), ("jerk", 3),
                ("zmp_slack", 1)]
    start = 0
    for name, size in expected:
        assert lay.stage[name] == slice(start, start + size), name
        start += size
    assert lay.stage.size == start


# --------------------------------------------------------------------------------------
# Residuals against the oracles


@pytest.mark.parametrize(("name", "overrides"), [
    (SEED001, ()), (SEED002, ()),
    (SEED002, (("constraints.com_height.enabled", False),)),  # the vertical gaps too
])
def test_integrator_is_the_exact_triple_integrator_flow(name: str, overrides: Overrides) -> None:
    nlp = small_nlp(name, overrides)
    fam = family(nlp, "integrator")
    _, rows, fun = node_function(nlp, fam)
    problem = nlp.problem
    h = total_duration(problem) / (nlp.layout.n - 1)  # uniform grid spanning the motion
    z = global_vector(nlp)
    rng = np.random.default_rng(101)
    assert np.array_equal(fam.nodes(problem, nlp.schedule), np.arange(nlp.layout.n - 1))
    assert np.array_equal(fam.partners(problem, nlp.schedule), np.arange(1, nlp.layout.n))
    for _ in range(20):
        k = int(rng.integers(0, nlp.layout.n - 1))
        x, xp = random_state(nlp, rng), random_state(nlp, rng)
        c1, v1, a1 = oracles.triple_integrator_flow(get(nlp, x, "com"), get(nlp, x, "com_vel"),
                                                    get(nlp, x, "com_acc"),
                                                    get(nlp, x, "jerk"), h)
        # Rows documented as gaps scaled to m/s: position / h, velocity, acceleration * h;
        # with com_height on, the vertical position and velocity gaps are that family's.
        gaps = {"pos": (get(nlp, xp, "com") - c1) / h, "vel": get(nlp, xp, "com_vel") - v1,
                "acc": h * (get(nlp, xp, "com_acc") - a1)}
        implied = ({"pos_z", "vel_z"} if problem.constraints.com_height.enabled else set())
        labels = [f"{q}_{ax}" for q in gaps for ax in "xyz" if f"{q}_{ax}" not in implied]
        assert list(rows.labels) == labels
        expected = np.array([gaps[label[:3]]["xyz".index(label[-1])] for label in labels])
        got = np.asarray(fun(x, node_params(nlp, k), z, xp, node_params(nlp, k + 1))).ravel()
        np.testing.assert_allclose(got, expected, rtol=0, atol=ATOL)
        # Landing exactly on the flow closes the gap (expm is exact to rounding here).
        exact = xp.copy()
        exact[nlp.layout.stage["com"]] = c1
        exact[nlp.layout.stage["com_vel"]] = v1
        exact[nlp.layout.stage["com_acc"]] = a1
        gap = np.asarray(fun(x, node_params(nlp, k), z, exact, node_params(nlp, k + 1)))
        np.testing.assert_allclose(gap.ravel(), 0.0, atol=ATOL)
    np.testing.assert_array_equal(rows.lb, 0.0)
    np.testing.assert_array_equal(rows.ub, 0.0)


@pytest.mark.parametrize("name", [SEED001, SEED002])
def test_dynamics_is_the_point_mass_zmp_relation(name: str) -> None:
    nlp = small_nlp(name)
    _, rows, fun = node_function(nlp, family(nlp, "dynamics"))
    g = nlp.problem.environment.gravity
    z = global_vector(nlp)
    rng = np.random.default_rng(102)
    for _ in range(20):
        k = int(rng.integers(0, nlp.layout.n))
        x = random_state(nlp, rng)
        q = node_params(nlp, k)
        c, a, p = get(nlp, x, "com"), get(nlp, x, "com_acc"), get(nlp, x, "zmp")
        got = np.asarray(fun(x, q, z, x, q)).ravel()
        np.testing.assert_allclose(got, oracles.dynamics_rows(c, a, p, g), rtol=0, atol=ATOL)
        # At the physical ZMP the relation holds exactly.
        at_zmp = x.copy()
        at_zmp[nlp.layout.stage["zmp"]] = oracles.point_mass_zmp(c, a, g)
        np.testing.assert_allclose(np.asarray(fun(at_zmp, q, z, at_zmp, q)).ravel(), 0.0,
                                   atol=ATOL)
    np.testing.assert_array_equal(rows.lb, 0.0)
    np.testing.assert_array_equal(rows.ub, 0.0)


def _support_corners(nlp: Nlp, k: int) -> np.ndarray:
    """Sole corners of the feet in contact at node k, from the problem's foot and ankles."""
    foot, sch = nlp.problem.foot, nlp.schedule
    corners = []
    for side in Side:
        if not sch.contact(side)[k]:
            continue
        if foot.vertices is not None:  # the left sole as given, the right one mirrored
            sole = np.array(foot.vertices) * ([1.0, 1.0] if side is Side.LEFT else [1.0, -1.0])
            corners.append(sch.ankle(side)[k, :2] + sole)
        else:
            corners.append(oracles.sole_corners(sch.ankle(side)[k, :2], foot.heel, foot.toe,
                                                foot.inner, foot.outer,
                                                left=side is Side.LEFT))
    return np.vstack(corners)


@pytest.mark.parametrize(("name", "overrides"), [
    (SEED002, ()),
    (SEED001, (("objective.zmp_margin", 0.5),)),  # adds the zmp_slack variable
])
def test_zmp_rows_are_qhull_halfplanes_with_margin(name: str, overrides: Overrides) -> None:
    nlp = small_nlp(name, overrides)
    fam = family(nlp, "zmp")
    _, rows, fun = node_function(nlp, fam)
    margin = nlp.problem.constraints.zmp.margin
    z = global_vector(nlp)
    rng = np.random.default_rng(103)
    k_max = rows.residual.shape[0]
    seen_inside = seen_outside = 0
    for _ in range(40):
        k = int(rng.integers(0, nlp.layout.n))
        vertices, a, b = oracles.hull_halfplanes(_support_corners(nlp, k))
        x = random_state(nlp, rng)
        p = vertices.mean(axis=0) + rng.uniform(-0.25, 0.25, 2)
        x[nlp.layout.stage["zmp"]] = p
        slack = float(x[nlp.layout.stage["zmp_slack"]][0]) if "zmp_slack" in nlp.layout.stage \
            else 0.0
        q = node_params(nlp, k)
        got = np.sort(np.asarray(fun(x, q, z, x, q)).ravel())
        # Each edge of the hull gives a p - b + margin (+ slack); the padding rows are the
        # always-true 0 p <= 1 of geometry.padded_halfplanes.
        expected = np.concatenate([a @ p - b, np.full(k_max - len(b), -1.0)]) + margin + slack
        np.testing.assert_allclose(got, np.sort(expected), rtol=0, atol=ATOL)
        # Feasible (residual <= 0) exactly when p is inside the polygon and at least
        # margin + slack from every edge, by brute-force distance to the boundary.
        feasible = oracles.inside_convex(p, vertices) and \
            oracles.boundary_distance(p, vertices) >= margin + slack
        assert (got.max() <= 0.0) == feasible
        seen_inside += feasible
        seen_outside += not feasible
    assert seen_inside and seen_outside, "the samples must cover both cases"
    assert np.all(rows.lb == -np.inf) and np.all(rows.ub == 0.0)


@pytest.mark.parametrize(("name", "overrides"), [
    (SEED001, ()),
    (SEED000, (("constraints.friction.margin", 0.1),)),  # the cone uses mu - margin
])
def test_friction_rows_are_the_cone_on_the_ground_force(name: str, overrides: Overrides) -> None:
    nlp = small_nlp(name, overrides)
    _, rows, fun = node_function(nlp, family(nlp, "friction"))
    pr = nlp.problem
    mu = pr.constraints.friction.mu - pr.constraints.friction.margin
    z = global_vector(nlp)
    rng = np.random.default_rng(104)
    for _ in range(20):
        k = int(rng.integers(0, nlp.layout.n))
        x = random_state(nlp, rng)
        q = node_params(nlp, k)
        expected = oracles.friction_rows(get(nlp, x, "com_acc"), pr.environment.gravity, mu,
                                         pr.robot.mass, pr.constraints.friction.min_normal_force)
        np.testing.assert_allclose(np.asarray(fun(x, q, z, x, q)).ravel(), expected, rtol=0,
                                   atol=ATOL)
    np.testing.assert_array_equal(rows.lb, [-np.inf, 0.0])
    np.testing.assert_array_equal(rows.ub, [0.0, np.inf])


@pytest.mark.parametrize(("name", "overrides"), [
    (SEED000, ()),  # rest to rest, standing phases and D = 5 mm as a parameter
    (SEED001, (("constraints.com_height.D_free", True),)),  # periodic, D a global variable
])
def test_com_height_follows_the_corrected_sinusoid(name: str, overrides: Overrides) -> None:
    """The height rows against the sinusoid; the vertical velocity and acceleration rows
    against scipy's cubic spline through it, clamped (rest to rest) or periodic."""
    nlp = small_nlp(name, overrides)
    _, rows, fun = node_function(nlp, family(nlp, "com_height"))
    pr = nlp.problem
    h = total_duration(pr) / (nlp.layout.n - 1)
    d_free = "D" in nlp.layout.globals
    rng = np.random.default_rng(105)
    walking = 0
    times = np.arange(nlp.layout.n) * h
    shapes = [oracles.com_height_shape(t, pr.gait.standing_start, pr.gait.n_steps,
                                       pr.gait.step_period) for t in times]
    rest = pr.constraints.boundary.kind is BoundaryKind.REST_TO_REST
    spline = CubicSpline(times, shapes, bc_type="clamped" if rest else "periodic")
    for k in range(nlp.layout.n):
        d_value = rng.uniform(pr.constraints.com_height.D_min,
                              pr.constraints.com_height.D_max) if d_free else pr.gait.D
        z = global_vector(nlp, d_value)
        x = random_state(nlp, rng)
        q = node_params(nlp, k)
        shape = oracles.com_height_shape(k * h, pr.gait.standing_start, pr.gait.n_steps,
                                         pr.gait.step_period)
        walking += shape > 1e-9
        expected = [get(nlp, x, "com")[2] - pr.robot.com_height - d_value * shape,
                    get(nlp, x, "com_vel")[2] - d_value * spline(times[k], 1),
                    get(nlp, x, "com_acc")[2] - d_value * spline(times[k], 2)]
        got = np.asarray(fun(x, q, z, x, q)).ravel()
        # scipy solves its own (tridiagonal) system: the two agree to 1e-12 per metre of D;
        # 1e-10 m/s and 1e-9 m/s^2 leave room for rounding and still catch other end
        # conditions (scipy's natural spline: 1e-8 m/s off on seed 000, 1e-3 on seed 001).
        for value, want, tol in zip(got, expected, (ATOL, 1e-10, 1e-9), strict=True):
            assert value == pytest.approx(want, abs=tol), k
    assert 0 < walking < nlp.layout.n
    assert rows.labels == ("z", "vel_z", "acc_z")
    np.testing.assert_array_equal(rows.lb, 0.0)
    np.testing.assert_array_equal(rows.ub, 0.0)


@pytest.mark.parametrize("name", [SEED000, SEED001])
@pytest.mark.parametrize("side", list(Side))
def test_stability_circle_distance_rows(name: str, side: Side) -> None:
    """3-D hip-to-ankle distance against the annulus from forward kinematics."""
    nlp = small_nlp(name)
    fam = family(nlp, "stability_circle", side)
    _, rows, fun = node_function(nlp, fam)
    nodes = fam.nodes(nlp.problem, nlp.schedule)
    np.testing.assert_array_equal(nodes, np.flatnonzero(nlp.schedule.contact(side)))
    r_min, r_max = reach(nlp)
    z = global_vector(nlp)
    rng = np.random.default_rng(106)
    for _ in range(20):
        k = int(rng.choice(nodes))
        ankle = nlp.schedule.ankle(side)[k]
        assert ankle[2] == pytest.approx(nlp.problem.foot.ankle_height)
        x = random_state(nlp, rng, com_for_hip(nlp, side, ankle, rng, lateral=True))
        q = node_params(nlp, k)
        d = float(np.linalg.norm(ankle - (get(nlp, x, "com") + hip_shift(nlp, side))))
        got = np.asarray(fun(x, q, z, x, q)).ravel()
        # The library regularises the norm, sqrt(|v|^2 + 1e-12): a shift of 1e-12/(2 d)
        # < 2e-12 m for d > 0.25 m, hence 1e-11.
        np.testing.assert_allclose(got[:2], [d - r_min, r_max - d], rtol=0, atol=1e-11)
    assert rows.labels[:2] == (f"{side.value}_inner", f"{side.value}_outer")
    np.testing.assert_array_equal(rows.lb, 0.0)
    np.testing.assert_array_equal(rows.ub, np.inf)


@pytest.mark.parametrize("name", [SEED000, SEED001])
@pytest.mark.parametrize("side", list(Side))
def test_stability_circle_hip_angle_by_circle_intersection(name: str, side: Side) -> None:
    """Hip flexion against explicit two-link IK: knee = intersection of the circle of radius
    l1 about the hip and of radius l2 about the ankle, the knee in front.

    Assumption: the oracle's thigh angle is measured in the leg plane, which is the sagittal
    plane only when hip and ankle share their lateral coordinate; the library combines the 3-D
    distance with the sagittal angle of the leg axis, which agree with it in that case only.
    So the test points have zero lateral offset.
    """
    nlp = small_nlp(name)
    fam = family(nlp, "stability_circle", side)
    _, rows, fun = node_function(nlp, fam)
    robot = nlp.problem.robot
    assert fam.hip_angle and len(rows.labels) == 4  # type: ignore[attr-defined]
    hip_min, hip_max = math.radians(robot.hip_flexion_min), math.radians(robot.hip_flexion_max)
    nodes = fam.nodes(nlp.problem, nlp.schedule)
    z = global_vector(nlp)
    rng = np.random.default_rng(107)
    for _ in range(20):
        k = int(rng.choice(nodes))
        ankle = nlp.schedule.ankle(side)[k]
        x = random_state(nlp, rng, com_for_hip(nlp, side, ankle, rng, lateral=False))
        hip = get(nlp, x, "com") + hip_shift(nlp, side)
        theta = oracles.hip_flexion(hip, ankle, robot.thigh_length, robot.shank_length)
        q = node_params(nlp, k)
        got = np.asarray(fun(x, q, z, x, q)).ravel()
        # The oracle is exact to rounding; the library's norm regularisation moves d by
        # < 2e-12 m and beta by < 1e-10 rad at legs 2 cm short of straight, hence 1e-9 rad.
        np.testing.assert_allclose(got[2:], [theta - hip_min, hip_max - theta], rtol=0,
                                   atol=1e-9)
    assert rows.labels[2:] == (f"{side.value}_hip_extension", f"{side.value}_hip_flexion")


def boundary_oracle(nlp: Nlp, x0: np.ndarray, xn: np.ndarray) -> dict[str, float]:
    """The boundary rows as documented in ``optgait.nlp.constraints.boundary``."""
    pr = nlp.problem
    cons = pr.constraints
    axes = {"x": 0, "y": 1, "z": 2}
    # Rows that other families imply are omitted: the vertical state under com_height (which
    # prescribes it at every node), the periodic ZMP under dynamics.
    height_axes = "xy" if cons.com_height.enabled else "xyz"
    out: dict[str, float] = {}
    if cons.boundary.kind is BoundaryKind.REST_TO_REST:
        for end, state in (("start", x0), ("end", xn)):
            for q, block in (("vel", "com_vel"), ("acc", "com_acc")):
                for ax in height_axes:
                    out[f"{end}_{q}_{ax}"] = float(get(nlp, state, block)[axes[ax]])
        return out
    mirror = np.array([1.0, -1.0 if pr.gait.n_steps % 2 else 1.0, 1.0])
    shift = np.array([pr.gait.n_steps * pr.gait.step_length, 0.0, 0.0])
    wanted = [("pos", "com", height_axes, shift), ("vel", "com_vel", height_axes, 0.0 * shift),
              ("acc", "com_acc", height_axes, 0.0 * shift)]
    if not cons.dynamics.enabled:
        wanted.append(("zmp", "zmp", "xy", shift))
    for q, block, ax_names, offset in wanted:
        start, end = get(nlp, x0, block), get(nlp, xn, block)
        for ax in ax_names:
            i = axes[ax]
            out[f"{q}_{ax}"] = float(end[i] - (mirror[i] * start[i] + offset[i]))
    return out


PERIODIC_ODD = (("gait.n_steps", 3),)
REST = (("constraints.boundary.kind", "rest_to_rest"),)
NO_HEIGHT = (("constraints.com_height.enabled", False),)
NO_DYNAMICS = (("constraints.dynamics.enabled", False),)


@pytest.mark.parametrize(("name", "overrides"), [
    (SEED002, ()),                      # rest to rest, with com_height
    (SEED002, NO_HEIGHT),               # rest to rest, vertical rows too
    (SEED001, REST),
    (SEED001, ()),                      # periodic, 4 steps: no mirror
    (SEED001, PERIODIC_ODD),            # periodic, 3 steps: y mirrored
    (SEED001, NO_HEIGHT + PERIODIC_ODD),
    (SEED001, NO_DYNAMICS),             # periodic ZMP rows appear
])
def test_boundary_rows(name: str, overrides: Overrides) -> None:
    nlp = small_nlp(name, overrides)
    fam = family(nlp, "boundary")
    _, rows, fun = node_function(nlp, fam)
    n = nlp.layout.n
    assert list(fam.nodes(nlp.problem, nlp.schedule)) == [0]
    assert list(fam.partners(nlp.problem, nlp.schedule)) == [n - 1]
    z = global_vector(nlp)
    rng = np.random.default_rng(108)
    for _ in range(10):
        x0, xn = random_state(nlp, rng), random_state(nlp, rng)
        expected = boundary_oracle(nlp, x0, xn)
        assert set(rows.labels) == set(expected), (rows.labels, sorted(expected))
        assert len(rows.labels) == len(expected)
        got = np.asarray(fun(x0, node_params(nlp, 0), z, xn, node_params(nlp, n - 1))).ravel()
        for label, value in zip(rows.labels, got, strict=True):
            assert value == pytest.approx(expected[label], abs=ATOL), label
    np.testing.assert_array_equal(rows.lb, 0.0)
    np.testing.assert_array_equal(rows.ub, 0.0)


# --------------------------------------------------------------------------------------
# Per-node Jacobians against finite differences

JACOBIAN_CASES = [
    (SEED001, (), "integrator", None),
    (SEED001, (), "dynamics", None),
    (SEED001, (("objective.zmp_margin", 0.5),), "zmp", None),
    (SEED000, (), "stability_circle", Side.LEFT),
    (SEED001, (), "stability_circle", Side.RIGHT),
    (SEED001, (), "friction", None),
    (SEED001, (("constraints.com_height.D_free", True),), "com_height", None),
    (SEED001, PERIODIC_ODD, "boundary", None),
    (SEED002, (), "boundary", None),
]


def central_differences(f: Callable[[np.ndarray], np.ndarray], v: np.ndarray,
                        step: float) -> np.ndarray:
    cols = []
    for j in range(len(v)):
        e = np.zeros_like(v)
        e[j] = step
        cols.append((f(v + e) - f(v - e)) / (2.0 * step))
    return np.column_stack(cols)


@pytest.mark.parametrize(("name", "overrides", "fam_name", "side"), JACOBIAN_CASES)
def test_node_jacobian_matches_central_differences(name: str, overrides: Overrides,
                                                   fam_name: str, side: Side | None) -> None:
    """d residual / d (x, x_partner, z) by CasADi AD against central differences."""
    nlp = small_nlp(name, overrides)
    fam = family(nlp, fam_name, side)
    sym, rows, _ = node_function(nlp, fam)
    ns, nz = nlp.layout.stage.size, sym.z.shape[0]
    v_sym = ca.vertcat(sym.x, sym.x_partner, sym.z)
    jac = ca.Function("node_jacobian", [v_sym, sym.q, sym.q_partner],
                      [rows.residual, ca.jacobian(rows.residual, v_sym)])
    rng = np.random.default_rng(109)
    for which in range(3):
        k, kp, x, xp = sample(nlp, fam, rng, which)
        q, qp = node_params(nlp, k), node_params(nlp, kp)
        v = np.concatenate([x, xp, global_vector(nlp, 0.02 if "D" in nlp.layout.globals
                                                 else None)])
        assert len(v) == 2 * ns + nz

        def residual(vv: np.ndarray, q: np.ndarray = q, qp: np.ndarray = qp) -> np.ndarray:
            return np.asarray(jac(vv, q, qp)[0]).ravel()

        j_ad = np.asarray(jac(v, q, qp)[1])
        j_fd = central_differences(residual, v, 1e-6)
        # Central differences with step 1e-6: truncation step^2 |f'''| / 6 ~ 1e-12 and
        # rounding eps |f| / step ~ 2e-9 for |f| <= 10, so 1e-6 relative (to max(1, |J|))
        # is far above the noise and far below any wrong term (>= 1e-3 here).
        scale = np.maximum(1.0, np.abs(j_ad))
        err = np.abs(j_fd - j_ad) / scale
        assert err.max() < 1e-6, (fam_name, np.unravel_index(err.argmax(), err.shape))


# --------------------------------------------------------------------------------------
# Assembled derivatives against CasADi's AD of the whole NLP

ASSEMBLED_CASES = [
    (SEED002, ()),   # rest to rest
    (SEED001, ()),   # periodic
    # global variable D, slack variable, ankle-torque and margin terms of the cost
    (SEED001, (("constraints.com_height.D_free", True), ("objective.ankle_torque", 1e-4),
               ("objective.zmp_margin", 0.5))),
]


@pytest.mark.parametrize(("name", "overrides"), ASSEMBLED_CASES)
def test_assembled_derivatives_match_casadi(name: str, overrides: Overrides) -> None:
    nlp = small_nlp(name, overrides)
    derivs = derivative_functions(nlp.layout, list(nlp.blocks), nlp.w, nlp.p, nlp.g)
    lam_f_sym = ca.MX.sym("lam_f")
    lam_g_sym = ca.MX.sym("lam_g", nlp.g.shape[0])
    ref_jac = ca.Function("ref_jac", [nlp.w, nlp.p], [nlp.g, ca.jacobian(nlp.g, nlp.w)])
    lagrangian = lam_f_sym * nlp.f + ca.dot(lam_g_sym, nlp.g)
    ref_hess = ca.Function("ref_hess", [nlp.w, nlp.p, lam_f_sym, lam_g_sym],
                           [ca.triu(ca.hessian(lagrangian, nlp.w)[0])])

    rng = np.random.default_rng(110)
    w = nlp.w0 + 1e-2 * rng.standard_normal(nlp.layout.nw)
    lam_f = rng.uniform(0.5, 2.0)
    lam_g = rng.standard_normal(nlp.g.shape[0])
    g, jac = derivs["jac_g"](w, nlp.p_value)
    g_ref, jac_ref = ref_jac(w, nlp.p_value)
    hess = derivs["hess_lag"](w, nlp.p_value, lam_f, lam_g)
    hess_ref = ref_hess(w, nlp.p_value, lam_f, lam_g)

    np.testing.assert_array_equal(np.asarray(g), np.asarray(g_ref))
    # Entrywise over the union of both patterns (scipy sparse difference; equivalent to a
    # dense comparison, without 10^7-entry dense copies). Same per-node arithmetic summed
    # in another order: rounding only. 1e-9 absolute, plus 1e-14 of the largest entry
    # (~50 ulp) because legs close to straight put Hessian entries at 1e5..1e6 in seed 002.
    for got, ref in ((jac, jac_ref), (hess, hess_ref)):
        got_sp, ref_sp = got.sparse(), ref.sparse()
        assert got_sp.shape == ref_sp.shape
        diff = abs(got_sp - ref_sp).max()
        tol = 1e-9 + 1e-14 * abs(ref_sp).max()
        assert diff < tol, (diff, tol)

    # Sparsity: the assembled pattern must hold every CasADi nonzero (else Ipopt never sees
    # them), and here it is exactly CasADi's (no wasted structural entries).
    assert jac.sparsity().shape == jac_ref.sparsity().shape
    assert jac_ref.sparsity().is_subset(jac.sparsity())
    assert hess_ref.sparsity().is_subset(hess.sparsity())
    assert hess.sparsity().is_triu()
    assert jac.sparsity() == jac_ref.sparsity()
    assert hess.sparsity() == hess_ref.sparsity()
