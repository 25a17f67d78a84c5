"""The two-link leg, its stability circle and the pre-step check of seed 000 (Fig. 4)."""

from __future__ import annotations

import dataclasses
import math
import warnings
from pathlib import Path

import numpy as np
import pytest

from optgait.check import hip_flexion
from optgait.cli import main
from optgait.leg import (
    KNEE_BACKWARD,
    KNEE_FORWARD,
    annulus_margin,
    forward,
    inverse,
    inverse_rom,
    precheck,
    pure_annulus,
    stability_circle,
    stable_velocities,
    symmetric_velocity,
)
from optgait.patterns.lip import free_motion
from optgait.problem import Robot, load_problem

ROOT = Path(__file__).resolve().parent.parent
SEED000 = ROOT / "problems" / "seed000_wap2_exo.toml"
L1, L2 = 0.38, 0.465  # seed 000 Table 1
STEP = 0.58  # seed 000 Table 1: tf
PAPER_LH = {"robot.hip_offset": 0.1}  # CoM 0.10 m above the hip: assumed, the paper has no l_h


@pytest.fixture(scope="module")
def wap2() -> Robot:
    """The bundled seed 000 robot (knee 5 to 120 deg, hip -20 to 110 deg) with l_h = 0.10 m
    (our Fig. 4 value: the paper gives none); the problem file carries its whole-body model's
    0.0535 m."""
    return load_problem(SEED000, PAPER_LH).robot


def _random_reachable(rng: np.random.Generator, n: int, l1: float, l2: float) -> np.ndarray:
    """Points strictly inside the pure annulus, in every direction (some below the foot)."""
    r1, r2 = pure_annulus(l1, l2)
    r = rng.uniform(r1, r2, n)
    a = rng.uniform(-math.pi, math.pi, n)
    return np.column_stack([r * np.sin(a), r * np.cos(a)])


# --------------------------------------------------------------------------------------
# Kinematics


def test_forward_conventions() -> None:
    # straight leg hanging down: the hip l1 + l2 above the foot
    assert forward(0.0, 0.0, L1, L2) == pytest.approx((0.0, L1 + L2), abs=1e-15)
    # hip flexed forward, knee straight: the foot ahead of the hip, so the hip is behind it
    x, z = forward(math.radians(30.0), 0.0, L1, L2)
    assert x == pytest.approx(-(L1 + L2) * 0.5) and z > 0.0
    # thigh vertical, knee flexed 90 deg: the shank points backwards, so the hip is ahead
    assert forward(0.0, math.pi / 2, L1, L2) == pytest.approx((L2, L1), abs=1e-15)
    # arrays broadcast
    xs, zs = forward(np.zeros(3), np.array([0.0, 0.1, 0.2]), L1, L2)
    assert isinstance(xs, np.ndarray) and np.shape(zs) == (3,)


@pytest.mark.parametrize(("l1", "l2"), [(L1, L2), (0.4, 0.4), (0.5, 0.3)])
def test_ik_then_fk_returns_the_hip(l1: float, l2: float) -> None:
    rng = np.random.default_rng(0)
    points = _random_reachable(rng, 2000, l1, l2)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for x, z in points:
            ik = inverse(x, z, l1, l2)
            assert ik.reachable and ik.reason == ""
            assert [p.branch for p in ik.branches] == [KNEE_FORWARD, KNEE_BACKWARD]
            fwd, bwd = ik.branches
            assert fwd.theta_knee >= 0.0 >= bwd.theta_knee
            assert fwd.theta_knee == pytest.approx(-bwd.theta_knee, abs=1e-15)
            for pose in ik.branches:
                assert isinstance(pose.theta_hip, float) and isinstance(pose.theta_knee, float)
                assert -math.pi < pose.theta_hip <= math.pi
                fx, fz = forward(pose.theta_hip, pose.theta_knee, l1, l2)
                assert abs(fx - x) < 1e-9 and abs(fz - z) < 1e-9


def test_ik_on_and_near_the_circles() -> None:
    for theta_hip in np.linspace(-1.5, 1.5, 31):
        for theta_knee in (0.0, 1e-9, 1e-6, math.pi - 1e-6, math.pi):
            x, z = forward(theta_hip, theta_knee, L1, L2)
            ik = inverse(x, z, L1, L2)
            assert ik.reachable, (theta_hip, theta_knee)
            for pose in ik.branches:
                fx, fz = forward(pose.theta_hip, pose.theta_knee, L1, L2)
                assert abs(fx - x) < 1e-9 and abs(fz - z) < 1e-9


def test_ik_hip_angle_matches_the_constraint_check() -> None:
    """Same convention as optgait.check.hip_flexion (and the NLP's stability circle)."""
    points = _random_reachable(np.random.default_rng(1), 200, L1, L2)
    points = points[points[:, 1] > 0.0]
    hips = np.column_stack([points[:, 0], np.zeros(len(points)), points[:, 1]])
    expected = hip_flexion(hips, np.zeros_like(hips), L1, L2)
    got = [inverse(x, z, L1, L2).knee_forward for x, z in points]
    assert np.allclose([p.theta_hip for p in got if p is not None], np.arctan2(
        np.sin(expected), np.cos(expected)), atol=1e-9)


@pytest.mark.parametrize(("x", "z"), [(0.0, 0.9), (0.6, 0.6), (-0.5, -0.7), (0.0, 0.05),
                                      (0.03, -0.04), (0.0, 0.0), (1e6, 1e6)])
def test_unreachable_points_are_explicit(x: float, z: float) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ik = inverse(x, z, L1, L2)
        rom = inverse_rom(x, z, Robot(thigh_length=L1, shank_length=L2))
    assert ik.reachable is False
    assert ik.knee_forward is None and ik.knee_backward is None and ik.branches == ()
    assert ik.distance == pytest.approx(math.hypot(x, z))
    assert ("outer" in ik.reason) != ("inner" in ik.reason)
    assert not rom.ok and rom.pose is None
    assert {b for b, _ in rom.rejected} == {KNEE_FORWARD, KNEE_BACKWARD}


def test_equal_links_reach_the_foot() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ik = inverse(0.0, 0.0, 0.4, 0.4)
    assert ik.reachable
    for pose in ik.branches:
        assert abs(pose.theta_knee) == pytest.approx(math.pi)
        assert forward(pose.theta_hip, pose.theta_knee, 0.4, 0.4) == pytest.approx((0, 0),
                                                                                 abs=1e-12)


def test_bad_ik_input_raises() -> None:
    with pytest.raises(ValueError, match="finite"):
        inverse(math.nan, 0.5, L1, L2)
    with pytest.raises(ValueError, match="positive"):
        inverse(0.0, 0.5, 0.0, L2)


def test_inverse_rom_picks_the_human_knee(wap2: Robot) -> None:
    rom = inverse_rom(-0.2, 0.5, wap2)
    assert rom.ok and rom.pose is not None and rom.pose.branch == KNEE_FORWARD
    assert wap2.knee_flexion_min <= rom.pose.knee_deg <= wap2.knee_flexion_max
    assert wap2.hip_flexion_min <= rom.pose.hip_deg <= wap2.hip_flexion_max
    assert [b for b, _ in rom.rejected] == [KNEE_BACKWARD]
    assert "knee flexion" in rom.rejected[0][1] and "< min 5 deg" in rom.rejected[0][1]


def test_inverse_rom_names_the_limit(wap2: Robot) -> None:
    # reachable by the links, but the knee would fold past 120 deg
    rom = inverse_rom(0.0, 0.3, wap2)
    assert rom.ik.reachable and not rom.ok
    reasons = dict(rom.rejected)
    assert "knee flexion" in reasons[KNEE_FORWARD] and "> max 120 deg" in reasons[KNEE_FORWARD]
    # knee inside its range, hip flexed past 110 deg (the hip far behind the foot, crouched)
    robot = dataclasses.replace(wap2, knee_flexion_max=140.0)
    rom = inverse_rom(-0.2, 0.3, robot)
    assert not rom.ok
    assert "hip flexion 111.4 deg > max 110 deg" in dict(rom.rejected)[KNEE_FORWARD]
    # a knee range that allows hyperextension lets the backward branch through
    bent_back = Robot(thigh_length=L1, shank_length=L2, knee_flexion_min=0.0,
                      knee_flexion_max=140.0, hip_flexion_min=-90.0, hip_flexion_max=150.0)
    x, z = forward(0.1, 0.0, L1, L2)
    rom = inverse_rom(x, z, bent_back)
    assert rom.ok and rom.pose is not None and rom.pose.branch == KNEE_FORWARD


# --------------------------------------------------------------------------------------
# The stability circle


@pytest.mark.parametrize(("knee_max", "r_min"), [(140.0, 0.30), (120.0, 0.43)])
def test_rom_aware_inner_radius(knee_max: float, r_min: float) -> None:
    """ERRATA 000: 0.30 m at 140 deg, 0.43 m at 120 deg for l1 = 0.38 m, l2 = 0.465 m."""
    robot = Robot(thigh_length=L1, shank_length=L2, knee_flexion_min=5.0,
                  knee_flexion_max=knee_max)
    inner, outer = stability_circle(robot)
    assert inner == pytest.approx(r_min, abs=5e-3)
    # outer radius from the most extended knee (5 deg): just inside l1 + l2
    assert outer == pytest.approx(0.8442, abs=1e-4) and outer < L1 + L2
    # the radii are the reach of the leg with the knee at its limits
    for radius, knee in ((inner, knee_max), (outer, 5.0)):
        x, z = forward(0.3, math.radians(knee), L1, L2)
        assert math.hypot(x, z) == pytest.approx(radius, abs=1e-12)


def test_pure_annulus() -> None:
    r1, r2 = pure_annulus(L1, L2)
    assert r1 == pytest.approx(0.085, abs=1e-12) and r2 == pytest.approx(0.845, abs=1e-12)
    unlimited = Robot(thigh_length=L1, shank_length=L2, knee_flexion_min=0.0,
                      knee_flexion_max=180.0)
    assert stability_circle(unlimited) == pytest.approx((r1, r2), abs=1e-7)


def test_annulus_classification_agrees_with_the_distance(wap2: Robot) -> None:
    r_min, r_max = stability_circle(wap2)
    rng = np.random.default_rng(2)
    pts = rng.uniform([-1.0, -0.2], [1.0, 1.0], (5000, 2))
    d = np.sqrt(pts[:, 0] ** 2 + pts[:, 1] ** 2)
    margin = np.asarray(annulus_margin(d, r_min, r_max))
    assert np.array_equal(margin >= 0.0, (d >= r_min) & (d <= r_max))
    # signed distance to the nearer circle
    assert np.allclose(np.abs(margin), np.minimum(np.abs(d - r_min), np.abs(d - r_max)))
    # inside the annulus the knee of the forward branch is inside its range, and vice versa
    for (x, z), m in zip(pts[:500], margin[:500], strict=True):
        if abs(m) < 1e-9:
            continue
        fwd = inverse(x, z, L1, L2).knee_forward
        knee_ok = fwd is not None and wap2.knee_flexion_min <= fwd.knee_deg \
            <= wap2.knee_flexion_max
        assert knee_ok == (m > 0.0)
    assert annulus_margin(0.5, 0.43, 0.84) == pytest.approx(0.07)
    assert annulus_margin(0.3, 0.43, 0.84) == pytest.approx(-0.13)
    assert annulus_margin(0.9, 0.43, 0.84) == pytest.approx(-0.06)


# --------------------------------------------------------------------------------------
# The pre-step check


def test_symmetric_velocity_carries_the_hip_over_the_foot() -> None:
    for x0, height in ((-0.2, 0.6), (-0.2, 0.945), (0.1, 0.3), (0.0, 0.7)):
        v0 = symmetric_velocity(x0, height, STEP, 9.81)
        x, _ = free_motion(x0, v0, np.array([0.0, STEP / 2, STEP]), height, 9.81)
        assert x == pytest.approx([x0, 0.0, -x0], abs=1e-12)
    # Fig. 4(a): CoM 0.6 m (hip 0.5 m + l_h 0.1 m), T_c = 0.2473 s
    assert symmetric_velocity(-0.2, 0.6, STEP, 9.81) == pytest.approx(0.9801, abs=1e-4)


def test_fig4a_stable(wap2: Robot) -> None:
    res = precheck(wap2, -0.2, 0.5, step_time=STEP)
    assert res.stable and res.verdict == "stable"
    assert res.failure is None and res.failure_time is None and res.reason is None
    assert res.height_change is None and res.position_change is None
    # closest to the inner circle over the foot, at mid-step; farthest at the ends
    assert res.min_margin == pytest.approx(0.5 - res.r_min, abs=1e-9)
    assert res.min_margin_time == pytest.approx(STEP / 2, abs=1e-9)
    assert res.distance.max() == pytest.approx(math.hypot(0.2, 0.5), abs=1e-9)
    assert res.distance.max() < res.r_max  # the caution: r_max = 0.8442 m, d <= 0.539 m
    assert res.com_height == pytest.approx(0.6)
    assert res.t[0] == 0.0 and res.t[-1] == pytest.approx(STEP) and len(res.t) == 59
    assert res.sample_stable.all()


def test_fig4b_too_high(wap2: Robot) -> None:
    res = precheck(wap2, -0.2, L1 + L2, step_time=STEP)
    assert not res.stable and res.failure == "outer"
    assert res.failure_time == 0.0 and res.reason is not None and "too high" in res.reason
    assert res.min_margin == pytest.approx(res.r_max - math.hypot(0.2, 0.845), abs=1e-9)
    assert res.height_change is not None and res.height_change < 0.0
    # the hip must come down until the ends of the step, 0.2 m off the foot, are in reach
    assert L1 + L2 + res.height_change == pytest.approx(math.sqrt(res.r_max**2 - 0.04),
                                                        abs=2e-4)
    assert res.position_change is None  # at 0.845 m no position is in reach
    # the pure annulus fails too: the hip touches r2 = 0.845 m only over the foot
    pure = precheck(wap2, -0.2, L1 + L2, step_time=STEP, rom=False)
    assert not pure.stable and pure.failure == "outer"
    assert pure.margin.max() == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("knee_max", [120.0, 140.0])
def test_fig4c_too_low_with_the_knee_range(wap2: Robot, knee_max: float) -> None:
    robot = dataclasses.replace(wap2, knee_flexion_max=knee_max)
    res = precheck(robot, -0.2, 0.2, step_time=STEP)
    assert not res.stable and res.failure == "inner"
    assert res.reason is not None and "too low" in res.reason
    assert res.min_margin == pytest.approx(0.2 - res.r_min, abs=1e-9)
    assert res.height_change is not None and res.height_change > 0.0
    # the hip passes over the foot, so it must rise at least to the inner circle
    assert 0.2 + res.height_change >= res.r_min


def test_fig4c_never_enters_the_pure_inner_circle(wap2: Robot) -> None:
    """ERRATA 000: with r1 = 0.085 m the hip at 0.2 m stays out of the inner circle."""
    pure = precheck(wap2, -0.2, 0.2, step_time=STEP, rom=False)
    assert pure.stable
    assert pure.r_min == pytest.approx(0.085)
    assert pure.distance.min() == pytest.approx(0.2, abs=1e-12)
    assert pure.min_margin == pytest.approx(0.2 - 0.085, abs=1e-9)


@pytest.mark.parametrize(("knee_max", "x0", "z", "vx"), [
    (120.0, -0.2, 0.845, None), (120.0, -0.2, 0.2, None), (140.0, -0.2, 0.2, None),
    (140.0, -0.2, 0.3, None), (120.0, -0.2, 0.5, 0.2), (120.0, 0.1, 0.9, None),
    (120.0, -0.2, 0.02, None)])
def test_suggested_corrections_are_stable(wap2: Robot, knee_max: float, x0: float, z: float,
                                          vx: float | None) -> None:
    robot = dataclasses.replace(wap2, knee_flexion_max=knee_max)
    res = precheck(robot, x0, z, vx, step_time=STEP)
    assert not res.stable
    assert res.height_change is not None or res.position_change is not None
    if res.height_change is not None:
        again = precheck(robot, x0, z + res.height_change, vx, step_time=STEP)
        assert again.stable, again.reason
        # smallest: 0.2 mm less is not enough
        less = res.height_change - math.copysign(2e-4, res.height_change)
        assert not precheck(robot, x0, z + less, vx, step_time=STEP).stable
    if res.position_change is not None:
        assert precheck(robot, x0 + res.position_change, z, vx, step_time=STEP).stable


def test_hip_range_failure_inside_the_annulus(wap2: Robot) -> None:
    robot = dataclasses.replace(wap2, knee_flexion_max=140.0)
    res = precheck(robot, -0.2, 0.3, step_time=STEP)
    assert not res.stable and res.failure == "hip_range" and res.min_margin > 0.0
    assert res.reason is not None and "hip flexion" in res.reason


def test_precheck_is_deterministic_and_validates(wap2: Robot) -> None:
    a = precheck(wap2, -0.2, 0.2)
    b = precheck(wap2, -0.2, 0.2)
    assert a == b and np.array_equal(a.margin, b.margin)
    for kwargs in ({"hip_z": -0.1}, {"hip_z": math.nan}, {"step_time": 0.0},
                   {"dt": -1.0}, {"hip_vx": math.inf}):
        args = {"hip_x0": -0.2, "hip_z": 0.5, **kwargs}
        with pytest.raises(ValueError):
            precheck(wap2, **args)  # type: ignore[arg-type]


def test_margin_is_exact_between_samples(wap2: Robot) -> None:
    """The closest approach to the foot is sampled even when it falls between grid points."""
    v0 = symmetric_velocity(-0.2, 0.6, STEP, 9.81) * 1.013
    res = precheck(wap2, -0.2, 0.5, v0, step_time=STEP)
    assert res.distance.min() == pytest.approx(0.5, abs=1e-12)


def _lip_end(x0: float, v0: float, com_height: float) -> float:
    """x(T) of seed 000 eq. 5, typed afresh (the oracle of the tests below)."""
    tc = math.sqrt(com_height / 9.81)
    return x0 * math.cosh(STEP / tc) + tc * v0 * math.sinh(STEP / tc)


@pytest.mark.parametrize("l_h", [0.1, 0.0535])
def test_fig4_from_rest_is_unstable(wap2: Robot, l_h: float) -> None:
    """With v0 = 0 the hip falls back, away from the foot: every Fig. 4 case fails.

    Oracle: on the LIP |x(t)| is largest at an end of the step, here x(T) = x0 cosh(T / T_c),
    so the smallest margin is r_max - |(x(T), z)|.
    """
    robot = dataclasses.replace(wap2, hip_offset=l_h)
    for z in (0.5, L1 + L2, 0.2):
        res = precheck(robot, -0.2, z, 0.0, step_time=STEP, search=False)
        assert not res.stable
        end = _lip_end(-0.2, 0.0, z + l_h)
        assert res.hip_x[-1] == pytest.approx(end, abs=1e-12)
        assert res.min_margin == pytest.approx(res.r_max - math.hypot(end, z), abs=1e-12)
    # Fig. 4(a): -0.32 m with l_h = 0.10 m, -0.42 m with the problem file's 0.0535 m
    res = precheck(robot, -0.2, 0.5, 0.0, step_time=STEP, search=False)
    assert res.failure == "outer" and res.failure_time is not None and res.failure_time > 0.0
    assert res.min_margin == pytest.approx(-0.3216 if l_h == 0.1 else -0.4172, abs=1e-4)


@pytest.mark.parametrize(("x0", "z", "l_h"), [(-0.2, 0.5, 0.1), (-0.2, 0.5, 0.0535),
                                              (-0.2, 0.2, 0.1), (0.1, 0.7, 0.1),
                                              (-0.3, 0.6, 0.0)])
def test_stable_velocities_match_the_closed_form(wap2: Robot, x0: float, z: float,
                                                 l_h: float) -> None:
    """Pure annulus, hip above the inner circle: stable exactly when |x(T)| <= X.

    X = sqrt(r2^2 - z^2); x(T) is linear in v0, so the stable velocities are one interval
    whose ends solve x(T) = -X and x(T) = +X. The search bisects to 1e-6 m/s and each
    end it returns is a stable velocity, so it lies inside the exact interval by at most that.
    """
    robot = dataclasses.replace(wap2, hip_offset=l_h)
    (lo, hi), = stable_velocities(robot, x0, z, STEP, rom=False)
    reach = math.sqrt((L1 + L2) ** 2 - z * z)
    tc = math.sqrt((z + l_h) / 9.81)
    c, s = math.cosh(STEP / tc), math.sinh(STEP / tc)
    assert lo == pytest.approx((-reach - x0 * c) / (tc * s), abs=2e-6)
    assert hi == pytest.approx((reach - x0 * c) / (tc * s), abs=2e-6)
    assert abs(_lip_end(x0, lo, z + l_h)) <= reach + 1e-9
    assert abs(_lip_end(x0, hi, z + l_h)) <= reach + 1e-9


def test_stable_velocities_of_fig4(wap2: Robot) -> None:
    """(a) holds the symmetric velocity and not 0; (b) and (c) fail at t = 0 for any v0."""
    (lo, hi), = stable_velocities(wap2, -0.2, 0.5, STEP)
    assert 0.0 < lo < symmetric_velocity(-0.2, 0.6, STEP, 9.81) < hi
    # the lower end is the outer circle's (closed form as above with r_max of the knee range)
    reach = math.sqrt(stability_circle(wap2)[1] ** 2 - 0.25)
    tc = math.sqrt(0.6 / 9.81)
    assert lo == pytest.approx((-reach + 0.2 * math.cosh(STEP / tc))
                               / (tc * math.sinh(STEP / tc)), abs=2e-6)
    # the upper end is the hip's -20 deg extension, inside the outer circle's bound
    assert not precheck(wap2, -0.2, 0.5, hi + 1e-4, step_time=STEP, search=False).stable
    assert precheck(wap2, -0.2, 0.5, hi + 1e-4, step_time=STEP,
                    search=False).failure == "hip_range"
    assert stable_velocities(wap2, -0.2, L1 + L2, STEP) == ()
    assert stable_velocities(wap2, -0.2, 0.2, STEP) == ()


@pytest.mark.parametrize(("x0", "z"), [(-0.2, L1 + L2), (-0.5, 0.7), (0.48, 0.7)])
def test_no_velocity_is_stable_from_out_of_reach(wap2: Robot, x0: float, z: float) -> None:
    """Pure annulus: |x(0)| > X = sqrt(r2^2 - z^2) fails at t = 0 whatever the velocity.

    The condition on x(T) alone would hold one interval of velocities (at z = l1 + l2 the
    one velocity that ends at x(T) = 0); the step from x(0) fails for every one of them.
    """
    reach = math.sqrt(max((L1 + L2) ** 2 - z * z, 0.0))
    assert abs(x0) > reach
    assert stable_velocities(wap2, x0, z, STEP, rom=False) == ()
    tc = math.sqrt((z + wap2.hip_offset) / 9.81)
    v_end = -x0 * math.cosh(STEP / tc) / (tc * math.sinh(STEP / tc))  # x(T) = 0
    assert _lip_end(x0, v_end, z + wap2.hip_offset) == pytest.approx(0.0, abs=1e-12)
    res = precheck(wap2, x0, z, v_end, step_time=STEP, rom=False, search=False)
    assert res.failure == "outer" and res.failure_time == 0.0


def test_stable_velocities_cut_by_the_search_range(wap2: Robot) -> None:
    """Ends at v_min, v_max are the range's, not the verdict's: widening it moves them out.

    Closed form as in test_stable_velocities_match_the_closed_form (pure annulus).
    """
    robot = dataclasses.replace(wap2, hip_offset=0.1)
    (lo, hi), = stable_velocities(robot, -0.2, 0.5, STEP, rom=False)
    inside = (lo + 0.3 * (hi - lo), lo + 0.6 * (hi - lo))
    assert stable_velocities(robot, -0.2, 0.5, STEP, rom=False, v_min=inside[0],
                             v_max=inside[1]) == (inside,)
    (lo_cut, hi_cut), = stable_velocities(robot, -0.2, 0.5, STEP, rom=False, v_min=inside[0])
    assert lo_cut == inside[0] and hi_cut == pytest.approx(hi, abs=2e-6)


def test_stable_velocities_validates(wap2: Robot) -> None:
    for kwargs in ({"v_min": 1.0, "v_max": 1.0}, {"v_max": math.inf}, {"tolerance": 0.0}):
        with pytest.raises(ValueError):
            stable_velocities(wap2, -0.2, 0.5, **kwargs)  # type: ignore[arg-type]


# --------------------------------------------------------------------------------------
# Command line


def _cli(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    code = main(["precheck", str(SEED000), "--set", "robot.hip_offset=0.1", *args])
    out, err = capsys.readouterr()
    return code, out, err


def test_cli_stable(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = _cli(capsys, "--hip-height", "0.5", "--hip-x", "-0.2")
    assert code == 0 and err == ""
    assert "verdict     stable" in out and "+0.0711 m" in out
    assert "0.58 s step" in out and "+0.9801 m/s" in out


@pytest.mark.parametrize(("height", "verb"), [("0.845", "lower"), ("0.2", "raise")])
def test_cli_unstable(capsys: pytest.CaptureFixture[str], height: str, verb: str) -> None:
    code, out, err = _cli(capsys, "--hip-height", height, "--hip-x", "-0.2")
    assert code == 1 and err == ""
    assert "verdict     unstable" in out and f"correction  {verb} the CoM by" in out


def test_cli_options(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _cli(capsys, "--hip-height", "0.5", "--hip-x", "-0.2", "--hip-vx", "0.2",
                        "--step-time", "0.4", "--set", "robot.knee_flexion_max=140")
    assert code == 0 and "verdict     stable" in out
    assert "0.4 s step" in out and "(given)" in out and "knee 5 to 140 deg" in out


@pytest.mark.parametrize("args", [
    ["--hip-height", "-0.5", "--hip-x", "-0.2"],
    ["--hip-height", "nan", "--hip-x", "-0.2"],
    ["--hip-height", "0.5", "--hip-x", "inf"],
    ["--hip-height", "0.5", "--hip-x", "-0.2", "--step-time", "0"],
    ["--hip-height", "0.5", "--hip-x", "-0.2", "--set", "robot.knee_flexion_maxx=140"],
])
def test_cli_bad_input(capsys: pytest.CaptureFixture[str], args: list[str]) -> None:
    code, out, err = _cli(capsys, *args)
    assert code == 2 and out == ""
    assert err.startswith("optgait: error: ") and len(err.splitlines()) == 1


def test_cli_missing_file(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    code = main(["precheck", str(tmp_path / "none.toml"), "--hip-height", "0.5",
                 "--hip-x", "-0.2"])
    _, err = capsys.readouterr()
    assert code == 2 and "no such file" in err
