"""Seed 002 FFT trunk planning: the periodic solution against closed forms, the iteration
against an independent recomputation of eqs. 20 and 21."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from optgait.patterns.fft_trunk import (
    Seed002Masses,
    balance_height,
    fourier_coefficients,
    harmonic_gain,
    periodic_solve,
    plan_trunk,
    seed002_walk,
)
from optgait.problem import load_problem

ROOT = Path(__file__).resolve().parent.parent
G = 9.81
Z = 0.9255  # [m] the seed 002 balance weight's height with the pendulum upright
N, DT = 16000, 1e-3  # the paper's grid: 16 s at 1 ms
W = 2.0 * np.pi / (N * DT)
T = np.arange(N) * DT


def _band_limited(k_max: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """alpha as an explicit cosine/sine sum with harmonics 1..k_max, plus a constant."""
    rng = np.random.default_rng(seed)
    a = rng.normal(size=k_max + 1) / (1.0 + np.arange(k_max + 1))
    b = rng.normal(size=k_max + 1) / (1.0 + np.arange(k_max + 1))
    b[0] = 0.0
    ks = np.arange(1, k_max + 1)
    alpha = a[0] / 2 + np.cos(np.outer(T, ks * W)) @ a[1:] + np.sin(np.outer(T, ks * W)) @ b[1:]
    return alpha, a, b


def test_table3_masses_sum_to_48_112_kg() -> None:
    layout = Seed002Masses()
    assert layout.total == pytest.approx(48.112, abs=1e-12)
    assert layout.masses().sum() == pytest.approx(48.112, abs=1e-12)
    assert len(layout.names) == len(layout.masses())
    assert layout.names[-1] == "pendulum"


def test_single_harmonic_against_its_closed_form() -> None:
    # Z x'' - g x = a cos(k w t) + b sin(k w t) has the periodic solution
    # x = -(a cos + b sin) / (g + Z (k w)^2), which eq. 31 should give (ERRATA: sign).
    for k, a, b in ((1, 0.3, -0.2), (7, -1.1, 0.4), (1000, 0.05, 0.02)):
        alpha = a * np.cos(k * W * T) + b * np.sin(k * W * T)
        sol = periodic_solve(alpha, DT, Z, G, n_harmonics=1000)
        den = G + Z * (k * W) ** 2
        expected = -(a * np.cos(k * W * T) + b * np.sin(k * W * T)) / den
        np.testing.assert_allclose(sol.position, expected, atol=1e-12 * max(1, abs(a) + abs(b)))
        np.testing.assert_allclose(sol.acceleration, -(k * W) ** 2 * expected,
                                   atol=1e-12 * (k * W) ** 2)
        assert harmonic_gain(k, N * DT, Z, G) == pytest.approx(-1.0 / den, rel=1e-14)
    # The constant: A_0 = -a_0 / g.
    sol = periodic_solve(np.full(N, 2.0), DT, Z, G)
    np.testing.assert_allclose(sol.position, -2.0 / G, atol=1e-14)


def test_solution_satisfies_the_periodic_ode() -> None:
    # Spectral residual: exact to rounding (1e-10 of max |alpha|). Finite-difference residual
    # with the periodic central second difference: its truncation error is about
    # (k w dt)^2 / 12 of Z x'' for harmonic k; with k <= 40, (15.7e-3)^2 / 12 = 2.1e-5, so
    # 1e-4 of max |alpha| is the stated tolerance.
    alpha, _, _ = _band_limited(40, seed=3)
    sol = periodic_solve(alpha, DT, Z, G, n_harmonics=1000)
    scale = np.abs(alpha).max()
    spectral = Z * sol.acceleration - G * sol.position - alpha
    assert np.abs(spectral).max() < 1e-10 * scale
    x = sol.position
    fd_acc = (np.roll(x, -1) - 2 * x + np.roll(x, 1)) / DT**2
    fd = Z * fd_acc - G * x - alpha
    assert np.abs(fd).max() < 1e-4 * scale
    # Periodic: continuing the difference over the seam changes nothing.
    assert abs(fd[0]) < 1e-4 * scale and abs(fd[-1]) < 1e-4 * scale


def test_truncation_keeps_exactly_the_first_harmonics() -> None:
    # Oracle: coefficients by direct projection onto cos and sin (no FFT), then the closed
    # form of each harmonic.
    alpha, _, _ = _band_limited(60, seed=5)
    n_h = 25
    sol = periodic_solve(alpha, DT, Z, G, n_harmonics=n_h)
    ks = np.arange(n_h + 1)
    c = np.cos(np.outer(T, ks * W))
    s = np.sin(np.outer(T, ks * W))
    a_k = 2.0 / N * c.T @ alpha
    b_k = 2.0 / N * s.T @ alpha
    den = G + Z * (ks * W) ** 2
    expected = -a_k[0] / 2 / G + c[:, 1:] @ (-a_k[1:] / den[1:]) + s[:, 1:] @ (-b_k[1:] / den[1:])
    np.testing.assert_allclose(sol.position, expected, atol=1e-12)
    fa, fb = fourier_coefficients(alpha, n_h)
    np.testing.assert_allclose(fa, a_k, atol=1e-12)
    np.testing.assert_allclose(fb, b_k, atol=1e-12)


def test_bad_arguments_are_refused() -> None:
    with pytest.raises(ValueError, match="n_harmonics"):
        periodic_solve(np.zeros(100), DT, Z, G, n_harmonics=51)
    with pytest.raises(ValueError, match="height"):
        periodic_solve(np.zeros(100), DT, -1.0, G, n_harmonics=10)


def test_pendulum_height_acceleration_matches_finite_differences() -> None:
    layout = Seed002Masses()
    t = np.arange(4000) * 1e-3
    p = np.column_stack([0.1 * np.sin(t), 0.15 * np.cos(0.7 * t)])
    v = np.column_stack([0.1 * np.cos(t), -0.105 * np.sin(0.7 * t)])
    a = np.column_stack([-0.1 * np.sin(t), -0.0735 * np.cos(0.7 * t)])
    z, z_acc = balance_height(p, v, a, layout)
    np.testing.assert_allclose(np.sum(p**2, 1) + (z - layout.pivot_height) ** 2,
                               layout.pendulum_radius**2, atol=1e-14)
    fd = (z[2:] - 2 * z[1:-1] + z[:-2]) / 1e-6
    np.testing.assert_allclose(z_acc[1:-1], fd, atol=1e-6)
    with pytest.raises(ValueError, match="pendulum radius"):
        balance_height(np.array([[0.5, 0.0]]), np.zeros((1, 2)), np.zeros((1, 2)), layout)


@pytest.fixture(scope="module")
def walk():
    problem = load_problem(ROOT / "problems" / "seed002_biped14_walk.toml")
    return seed002_walk(problem, dt=0.002)


def _eq20_21(m: np.ndarray, c: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Eqs. 20, 21 term by term (masses restored), ground at z = 0."""
    den = np.sum(m * (a[..., 2] + G), axis=-1)
    out = [(np.sum(m * (a[..., 2] + G) * c[..., i], -1) - np.sum(m * a[..., i] * c[..., 2], -1))
           / den for i in (0, 1)]
    return np.stack(out, axis=-1)


def test_planned_zmp_follows_section_6(walk) -> None:
    w = walk
    assert w.t[-1] + w.dt == pytest.approx(16.0)
    assert w.advance == pytest.approx(0.56, abs=1e-12)
    # Single support (mode 2): the ZMP sits at the stance foot's point, inside its region.
    swing = w.mode == 2
    for k in np.flatnonzero(swing)[::50]:
        stance_left = w.swing_side[k].value == "right"
        ankle = w.ground_ankle_left[k] if stance_left else w.ground_ankle_right[k]
        point = w.zmp_point_left[k] if stance_left else w.zmp_point_right[k]
        np.testing.assert_allclose(w.zmp_plan[k], point, atol=1e-12)
        rel = w.zmp_plan[k] - ankle[:2]
        inward = -rel[1] if stance_left else rel[1]
        assert -0.0575 <= rel[0] <= 0.1025 and -0.0575 <= -inward and inward <= 0.0225
    # Periodic up to the walk's advance: the start and the end configurations agree.
    np.testing.assert_allclose(w.zmp_plan[0, 0] + w.advance, w.zmp_plan[-1, 0], atol=1e-6)
    np.testing.assert_allclose(w.body1[0, 0] + w.advance, w.body1[-1, 0], atol=1e-12)


def test_iteration_reduces_the_zmp_error_monotonically(walk) -> None:
    tol = 1e-4
    res = plan_trunk(walk, n_harmonics=1000, tolerance=tol, max_iterations=20)
    assert res.converged and res.iterations >= 2
    assert np.all(np.diff(res.max_error) < 0.0), res.max_error
    assert np.all(np.diff(res.rms_error) < 0.0), res.rms_error
    assert res.max_error[-1] <= tol < res.max_error[0]
    # Independent recomputation of the final ZMP from the saved point masses.
    masses = walk.layout.masses()
    zmp = _eq20_21(masses, res.positions, res.accelerations)
    np.testing.assert_allclose(zmp, res.zmp, atol=1e-12)
    assert np.abs(zmp - walk.zmp_plan).max() <= tol
    # The balance weight stays on its sphere about the pivot.
    lay = walk.layout
    rel = res.balance_world - walk.body1
    np.testing.assert_allclose(rel[:, :2], res.balance, atol=1e-15)
    np.testing.assert_allclose(np.sum(res.balance**2, 1) + (rel[:, 2] - lay.pivot_height) ** 2,
                               lay.pendulum_radius**2, atol=1e-12)


def test_all_harmonics_converge_below_the_truncation_floor(walk) -> None:
    # With every harmonic (N / 2) only the pendulum's nonlinearity is left, and the iteration
    # drives it far below what 1,000 harmonics can reach.
    n_all = len(walk.t) // 2
    res = plan_trunk(walk, n_harmonics=n_all, tolerance=1e-8, max_iterations=20)
    assert res.converged
    truncated = plan_trunk(walk, n_harmonics=50, tolerance=1e-8, max_iterations=6)
    assert not truncated.converged
    assert truncated.max_error[-1] > 100 * res.max_error[-1]


def test_sole_wrenches_carry_the_total_wrench(walk) -> None:
    from optgait.contact import three_point_forces
    from optgait.patterns.fft_trunk import sole_wrenches
    from optgait.zmp import point_mass_wrench

    res = plan_trunk(walk)
    sw = sole_wrenches(res, G)
    force, moment = point_mass_wrench(walk.layout.masses(), res.positions, res.accelerations, G)
    np.testing.assert_allclose(sw.force_left + sw.force_right, force, atol=1e-9)
    about_origin = (sw.moment_left + np.cross(walk.ground_ankle_left, sw.force_left)
                    + sw.moment_right + np.cross(walk.ground_ankle_right, sw.force_right))
    np.testing.assert_allclose(about_origin[:, :2], moment[:, :2], atol=1e-9)
    # The swinging foot carries nothing; the kicking foot touches with B and C only.
    swing = walk.mode == 2
    left_swings = swing & np.array([s is not None and s.value == "left" for s in walk.swing_side])
    np.testing.assert_allclose(sw.force_left[left_swings], 0.0, atol=1e-9)
    kick = (walk.mode == 1) & np.array([s is not None and s.value == "left"
                                        for s in walk.swing_side])
    fn = three_point_forces(walk.sole_left, walk.ground_ankle_left[kick], sw.force_left[kick],
                            sw.moment_left[kick])
    np.testing.assert_allclose(fn[:, 0], 0.0, atol=1e-7)
    assert np.all(fn[:, 1:].sum(axis=1) > 0.0)


def test_walk_refuses_legs_off_their_plane() -> None:
    problem = load_problem(ROOT / "problems" / "seed002_biped14_walk.toml",
                           {"gait.step_width": 0.2})
    with pytest.raises(ValueError, match="hip_width"):
        seed002_walk(problem, dt=0.01)


def test_figures_draw_the_result_data(walk) -> None:
    from optgait.contact import check_contact
    from optgait.patterns.fft_trunk import sole_wrenches
    from optgait.plot import seed002 as figs

    res = plan_trunk(walk)
    fig = figs.balance_figure(res)
    lines = fig.axes[2].get_lines()
    np.testing.assert_allclose(lines[0].get_ydata(), res.balance[:, 0])
    np.testing.assert_allclose(fig.axes[0].get_lines()[0].get_ydata(), walk.zmp_plan[:, 0])
    # the support polygon's extent is shaded in both ZMP panels; the multi-mass ZMP stays in
    for ax in fig.axes[:2]:
        assert [c.get_label() for c in ax.collections] == ["support polygon: min to max"]
        assert not any("outside" in str(line.get_label()) for line in ax.get_lines())
    conv = figs.convergence_figure(res)
    np.testing.assert_allclose(conv.axes[0].get_lines()[0].get_ydata(), res.max_error)
    sw = sole_wrenches(res, G)
    chk = check_contact(walk.t, walk.sole_left, walk.ground_ankle_left, sw.force_left,
                        sw.moment_left, 0.7, in_contact=walk.contact_left)
    sole = figs.sole_forces_figure({"left": chk})
    drawn = sole.axes[0].get_lines()[0].get_ydata()
    np.testing.assert_allclose(drawn[walk.contact_left], chk.normal_forces[walk.contact_left, 0])
    assert np.all(np.isnan(drawn[~walk.contact_left]))
    assert len(figs.body_figure(walk).axes) == 3 and len(figs.feet_figure(walk).axes) == 3


def test_kick_rotates_the_foot_about_its_toe_line_and_lands_on_its_heel(walk) -> None:
    # Mode 1: the toe line B-C stays on the ground, the ankle stays at its distance from it;
    # mode 3: the heel point A stays put. Pitch and ankle paths are continuous (C^1 at 2 ms).
    w = walk
    toe, heel, h = 0.1025, 0.0575, 0.0885
    for side in ("left", "right"):
        ankle, ground = getattr(w, f"ankle_{side}"), getattr(w, f"ground_ankle_{side}")
        pitch = getattr(w, f"pitch_{side}")
        mine = np.array([s is not None and s.value == side for s in w.swing_side])
        kick, land = mine & (w.mode == 1), mine & (w.mode == 3)
        c, s_ = np.cos(pitch), np.sin(pitch)
        toe_world = ankle[:, [0, 2]] + np.column_stack([toe * c - h * s_, -toe * s_ - h * c])
        np.testing.assert_allclose(toe_world[kick][:, 0], ground[kick, 0] + toe, atol=1e-12)
        np.testing.assert_allclose(toe_world[kick][:, 1], 0.0, atol=1e-12)
        heel_world = ankle[:, [0, 2]] + np.column_stack([-heel * c - h * s_, heel * s_ - h * c])
        np.testing.assert_allclose(heel_world[land][:, 0], ground[land, 0] - heel, atol=1e-12)
        np.testing.assert_allclose(heel_world[land][:, 1], 0.0, atol=1e-12)
        assert np.degrees(pitch.max()) == pytest.approx(10.0, abs=1e-6)
        assert np.degrees(pitch.min()) == pytest.approx(-10.0, abs=1e-6)
        # Largest pitch rate: the 10 deg kick in 0.5 s, min-jerk peak 1.875 x 0.349 rad/s, so
        # 1.31e-3 rad per 2 ms sample; a jump between modes would be ~0.17 rad.
        assert np.abs(np.diff(pitch)).max() < 1.4e-3
        assert np.abs(np.diff(ankle, axis=0)).max() < 1e-3
