"""Seed 001's periodic CoM pattern (eqs. 9, 13, 14) and its measured defects.

The ZMP of eqs. 1 and 2 and the pieces of eqs. 6 and 11 are re-typed here from the paper (with
the ERRATA corrections), so the checks do not read the library's own ZMP back.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy import integrate

from optgait.patterns.human_like import (
    DEFECT_ROWS,
    ComVariant,
    HumanLikeParams,
    com_pattern,
    com_pattern_consistent,
    defect_table,
    defects,
)
from optgait.plot.seed001 import com_figure, zmp_figure

PARAMS = [HumanLikeParams.fig7(), HumanLikeParams.section4()]
IDS = ["fig7", "section4"]
H = 1e-4
# Central second differences with step H = 1e-4 of functions of size |c| < 0.5 m:
# truncation H^2 / 12 |c''''| with |c''''| = omega^4 |c - p| < 110 x 0.2 m, i.e. < 2e-8;
# rounding about 4 eps |c| / H^2 < 5e-8 (plus cancellation between cosh and sinh terms of
# size < 0.2 m). 1e-6 m/s^2 bounds both with margin, and is 1e-6 of the residual a wrong ZMP
# gives (omega^2 x 1 cm ~ 0.1 m/s^2).
LIP_TOL = 1e-6
# defects() adds one-sided cubic limits at the piece ends: rounding there is about
# 12 eps |terms| / H^2, and the cosh and sinh terms of eq. 6 grow to ~1 m before cancelling,
# so up to ~3e-7 m/s^2; 2e-6 bounds it, still 1e-5 of a real defect.
DEFECT_TOL = 2e-6
# Central first differences: truncation H^2 / 6 |c'''| < 1e-9 m/s, rounding eps |c| / H ~ 1e-12.
VEL_TOL = 1e-7


def _omega(p: HumanLikeParams) -> float:
    return math.sqrt(p.g / p.z_c)


def _paper_zmp_x_ssp(p: HumanLikeParams, tau: np.ndarray) -> np.ndarray:
    """Eq. 1, single support of step 0: heel (B - l_b) to toe at the corrected slope a_1."""
    return (p.l_f + p.l_b) / (p.period - p.t_d - p.t_c) * (tau - p.t_d) + p.b - p.l_b


def _second_diff(f, t: np.ndarray) -> np.ndarray:  # type: ignore[no-untyped-def]
    return (f(t - H) - 2.0 * f(t) + f(t + H)) / H**2


def _first_diff(f, t: np.ndarray) -> np.ndarray:  # type: ignore[no-untyped-def]
    return (f(t + H) - f(t - H)) / (2.0 * H)


def _cx(p: HumanLikeParams):  # type: ignore[no-untyped-def]
    return lambda t: com_pattern(p, t)[0]


def _cy(p: HumanLikeParams):  # type: ignore[no-untyped-def]
    return lambda t: com_pattern(p, t)[1]


@pytest.mark.parametrize("p", PARAMS, ids=IDS)
def test_eq6_with_k_x_solves_the_pendulum_equation(p: HumanLikeParams) -> None:
    w = _omega(p)
    t = np.linspace(p.t_d + 2 * H, p.period - p.t_c - 2 * H, 401)
    residual = _second_diff(_cx(p), t) - w**2 * (_cx(p)(t) - _paper_zmp_x_ssp(p, t))
    assert np.max(np.abs(residual)) < LIP_TOL
    # Initial conditions from the first double support, c(t_d) = K_x, c'(t_d) = K_x / t_d,
    # and the paper's terminal velocity c'(T - t_c) = K_x / t_d.
    kx = p.k_x
    assert float(_cx(p)(np.array(p.t_d))) == pytest.approx(kx, abs=1e-15)
    # Velocity 2H inside the piece: K_x / t_d + 2H c''(t_d) with c''(t_d) = w^2 (K_x - a_2),
    # up to (2H)^2 / 2 |c'''| < 1e-6.
    acc0 = w**2 * (kx - (p.b - p.l_b))
    assert float(_first_diff(_cx(p), np.array(p.t_d + 2 * H))) == pytest.approx(
        kx / p.t_d + 2 * H * acc0, abs=1e-6)
    # Eq. 7: the inflection at mid single support.
    t_mid = np.array((p.period + p.t_d - p.t_c) / 2.0)
    assert abs(float(_second_diff(_cx(p), t_mid))) < LIP_TOL


@pytest.mark.parametrize("p", PARAMS, ids=IDS)
def test_eq11_with_k_y_solves_the_pendulum_equation(p: HumanLikeParams) -> None:
    w = _omega(p)
    t = np.linspace(p.t_d + 2 * H, p.period - p.t_d - 2 * H, 401)
    residual = _second_diff(_cy(p), t) - w**2 * (_cy(p)(t) - p.a)
    assert np.max(np.abs(residual)) < LIP_TOL
    # Boundary conditions of the text: K_y and +-K_y / t_d at t_d and T - t_d.
    ky = p.k_y
    ends = np.array([p.t_d + H, p.period - p.t_d - H])
    # One step H inside the piece, by Taylor: c = K_y + H K_y / t_d (+ O(H^2 c'') < 1e-8),
    # c' = +-(K_y / t_d + H w^2 (K_y - A)) (+ O(H^2 c''') < 1e-7).
    np.testing.assert_allclose(_cy(p)(ends), ky + H * ky / p.t_d, atol=1e-8)
    dv = H * w**2 * (ky - p.a)
    np.testing.assert_allclose(_first_diff(_cy(p), ends),
                               [ky / p.t_d + dv, -(ky / p.t_d + dv)], atol=VEL_TOL)
    # Odd steps are the mirror image.
    np.testing.assert_allclose(_cy(p)(t + p.period), -_cy(p)(t), atol=1e-12)


@pytest.mark.parametrize("p", PARAMS, ids=IDS)
def test_double_support_pieces_equal_the_zmp(p: HumanLikeParams) -> None:
    kx, ky, t_d, t_c, period = p.k_x, p.k_y, p.t_d, p.t_c, p.period
    for n in range(3):
        t0 = n * period
        # Strictly inside the pieces: n T + (T - t_c) rounds to either side of the jump.
        first = np.linspace(0.0, t_d, 52)[1:-1]
        last = np.linspace(period - t_c, period, 52)[1:-1]
        sign = 1.0 if n % 2 == 0 else -1.0
        cx, cy, _ = com_pattern(p, t0 + first)
        np.testing.assert_allclose(cx, 2 * p.b * n + kx / t_d * first, atol=1e-12)
        np.testing.assert_allclose(cy, sign * ky / t_d * first, atol=1e-12)
        cx, cy, _ = com_pattern(p, t0 + last)
        px = 2 * p.b * n + 2 * p.b - kx * t_c / t_d + kx / t_d * (last - (period - t_c))
        py = sign * (t_c / t_d * ky - ky / t_d * (last - (period - t_c)))
        np.testing.assert_allclose(cx, px, atol=1e-12)
        np.testing.assert_allclose(cy, py, atol=1e-12)


@pytest.mark.parametrize("p", PARAMS, ids=IDS)
def test_measured_x_jump_matches_the_errata_formulas(p: HumanLikeParams) -> None:
    w = math.sqrt(p.g / p.z_c)
    a1 = (p.l_f + p.l_b) / (p.period - p.t_d - p.t_c)
    a2 = p.b - p.l_b
    th = math.tanh(w * (p.period - p.t_d - p.t_c) / 2.0)
    kx = (a2 * w * p.t_d + a1 * p.t_d * th) / (w * p.t_d + th)  # eq. 8, re-typed
    end_ssp = 2 * a2 + a1 * (p.period - p.t_d - p.t_c) - kx
    start_dsp = 2 * p.b - kx * p.t_c / p.t_d
    d = defects(p)
    assert d["x_jump_end_ssp_m"] == pytest.approx(start_dsp - end_ssp, abs=1e-9)
    # The velocity matches there (antisymmetry of eq. 6), the acceleration does not.
    assert abs(d["x_vel_jump_at_T_minus_t_c_m_per_s"]) < 1e-8
    assert d["x_acc_jump_at_T_minus_t_c_m_per_s2"] == pytest.approx(w**2 * (kx - a2), rel=1e-6)


def test_fig7_defect_numbers() -> None:
    d = defects(HumanLikeParams.fig7())
    assert d["k_x_m"] == pytest.approx(0.0399, abs=1e-4)
    assert d["k_y_m"] == pytest.approx(0.1199, abs=1e-4)
    assert d["x_jump_end_ssp_m"] == pytest.approx(-0.0570, abs=1e-4)  # ERRATA: about 5.7 cm
    for key in ("x_lip_residual_ssp_eq6_m_per_s2", "y_lip_residual_ssp_eq11_m_per_s2",
                "x_lip_residual_dsp1_m_per_s2", "y_lip_residual_dsp2_m_per_s2"):
        assert d[key] < DEFECT_TOL, key
    # In the y tail (T - t_d .. T - t_c) c'' = 0 while the ZMP stays at A: residual
    # omega^2 (A - c), largest at T - t_c where c = K_y t_c / t_d.
    p = HumanLikeParams.fig7()
    w2 = p.g / p.z_c
    expected = w2 * (p.a - p.k_y * p.t_c / p.t_d)
    assert d["y_lip_residual_ssp_tail_m_per_s2"] == pytest.approx(expected, rel=1e-6)
    assert d["y_lip_residual_ssp_tail_m_per_s2"] == pytest.approx(1.091, abs=1e-3)


@pytest.mark.parametrize("p", PARAMS, ids=IDS)
def test_vertical_sinusoid_amplitude_and_period(p: HumanLikeParams) -> None:
    t = np.linspace(0.0, 3 * p.period, 6001)
    cz = com_pattern(p, t)[2]
    assert float(cz.max() - cz.min()) == pytest.approx(2 * p.d, abs=1e-12)
    assert float(cz.min()) == pytest.approx(p.z_c, abs=1e-12)
    assert float(com_pattern(p, p.period / 2)[2]) == pytest.approx(p.z_c + 2 * p.d, abs=1e-12)
    np.testing.assert_allclose(com_pattern(p, t + p.period)[2], cz, atol=1e-12)
    # T is the smallest period: half a period moves the CoM by the full 2 D.
    assert float(np.max(np.abs(com_pattern(p, t + p.period / 2)[2] - cz))) == pytest.approx(
        2 * p.d, abs=1e-9)


def test_parameter_sets_and_validation() -> None:
    f7, s4 = HumanLikeParams.fig7(), HumanLikeParams.section4()
    assert (f7.a, f7.b, f7.d, f7.l_f, f7.l_b) == (0.2, 0.1, 0.025, 0.18, 0.115)
    assert (f7.period, f7.t_d, f7.t_c, f7.z_c, f7.g) == (2.0, 0.5, 0.4, 0.935, 9.81)
    assert (s4.b, s4.d) == (0.15, 0.002)
    assert (s4.a, s4.l_f, s4.l_b, s4.period, s4.t_d, s4.t_c) == (0.2, 0.18, 0.115, 2.0, 0.5, 0.4)
    with pytest.raises(ValueError, match="t_c"):
        HumanLikeParams(t_c=0.6)
    with pytest.raises(ValueError, match="2 t_d"):
        HumanLikeParams(t_d=1.0, t_c=0.4)


# --------------------------------------------------------------------------------------
# The consistent variant: the periodic exact solution of eq. 4 for the same ZMP


def _paper_zmp(p: HumanLikeParams, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eqs. 1 and 2 re-typed for any step n (mirrored y for odd n), corrected a_1."""
    n = np.floor(t / p.period)
    tau = t - n * p.period
    sign = np.where(n % 2 == 0, 1.0, -1.0)
    kx, ky = p.k_x, p.k_y
    a1 = (p.l_f + p.l_b) / (p.period - p.t_d - p.t_c)
    px = np.select([tau < p.t_d, tau < p.period - p.t_c],
                   [kx / p.t_d * tau, a1 * (tau - p.t_d) + p.b - p.l_b],
                   2 * p.b - kx * p.t_c / p.t_d + kx / p.t_d * (tau - (p.period - p.t_c)))
    py = np.select([tau < p.t_d, tau < p.period - p.t_c],
                   [ky / p.t_d * tau, np.full_like(tau, p.a)],
                   p.t_c / p.t_d * ky - ky / p.t_d * (tau - (p.period - p.t_c)))
    return 2 * p.b * n + px, sign * py


def _boundaries(p: HumanLikeParams, steps: int = 2) -> list[float]:
    inner = [n * p.period + b for n in range(steps)
             for b in (0.0, p.t_d, p.period - p.t_d, p.period - p.t_c)]
    return [*inner[1:], steps * p.period]


@pytest.mark.parametrize("p", PARAMS, ids=IDS)
def test_consistent_variant_solves_eq4_everywhere(p: HumanLikeParams) -> None:
    w2 = p.g / p.z_c
    bounds = [0.0, *_boundaries(p)]
    for a, b in itertools.pairwise(bounds):
        t = np.linspace(a + 2 * H, b - 2 * H, 301)
        for axis in (0, 1):
            def c(tt: np.ndarray, axis: int = axis) -> np.ndarray:
                return com_pattern_consistent(p, tt)[axis]

            residual = _second_diff(c, t) - w2 * (c(t) - _paper_zmp(p, t)[axis])
            assert np.max(np.abs(residual)) < LIP_TOL, (axis, a, b)


@pytest.mark.parametrize("p", PARAMS, ids=IDS)
def test_consistent_variant_is_continuous_and_periodic(p: HumanLikeParams) -> None:
    eps = 1e-9
    for b in _boundaries(p, steps=3):
        lo, hi = com_pattern_consistent(p, np.array([b - eps, b + eps]))[:2]
        # |c'| < 0.5 m/s, so 2 eps |c'| < 1e-9 m for a continuous CoM.
        assert abs(float(lo[1] - lo[0])) < 1e-8 and abs(float(hi[1] - hi[0])) < 1e-8, b
        # Velocity limits from each side: the central difference 2H inside, carried to b by
        # its second difference (Taylor; error (2H)^2 / 2 |c^(3)| + rounding, both < 1e-6 m/s
        # for |c^(3)| < 5 m/s^3). A C1 CoM gives equal limits.
        for axis in (0, 1):
            def c(tt: np.ndarray, axis: int = axis) -> np.ndarray:
                return com_pattern_consistent(p, tt)[axis]

            tl, tr = np.array(b - 2 * H), np.array(b + 2 * H)
            left = float(_first_diff(c, tl) + 2 * H * _second_diff(c, tl))
            right = float(_first_diff(c, tr) - 2 * H * _second_diff(c, tr))
            assert abs(right - left) < 1e-5, (axis, b)
    t = np.linspace(0.0, p.period, 777)
    cx, cy, _ = com_pattern_consistent(p, t)
    cx2, cy2, _ = com_pattern_consistent(p, t + p.period)
    np.testing.assert_allclose(cx2, cx + 2 * p.b, atol=1e-12)
    np.testing.assert_allclose(cy2, -cy, atol=1e-12)


@pytest.mark.parametrize("p", PARAMS, ids=IDS)
def test_consistent_variant_equals_the_convolution_integral(p: HumanLikeParams) -> None:
    """The bounded solution of c'' = w^2 (c - p) is (w / 2) int exp(-w |t - s|) p(s) ds.

    Quadrature (scipy's adaptive quad, breakpoints at the ZMP jumps) over 14 s on either
    side: the kernel's tail exp(-w 14) ~ 2e-20 times |p| < 3 m is negligible.
    """
    w = math.sqrt(p.g / p.z_c)
    span = 14.0
    jumps = [n * p.period + b for n in range(-8, 12) for b in (0.0, p.t_d, p.period - p.t_c)]
    for t0 in (0.13, 0.5 + 1e-3, 0.97, 1.55, 1.8, 2.31, 3.95):
        expected = []
        for axis in (0, 1):
            def integrand(s: float, axis: int = axis, t0: float = t0) -> float:
                return float(_paper_zmp(p, np.array([s]))[axis][0]) * math.exp(-w * abs(t0 - s))

            pts = sorted(j for j in [*jumps, t0] if t0 - span < j < t0 + span)
            total = 0.0
            for a, b in itertools.pairwise([t0 - span, *pts, t0 + span]):
                total += integrate.quad(integrand, a, b, epsabs=1e-13, epsrel=1e-12)[0]
            expected.append(0.5 * w * total)
        got = com_pattern_consistent(p, np.array([t0]))
        assert float(got[0][0]) == pytest.approx(expected[0], abs=1e-9), t0
        assert float(got[1][0]) == pytest.approx(expected[1], abs=1e-9), t0


@pytest.mark.parametrize("p", PARAMS, ids=IDS)
def test_consistent_defects(p: HumanLikeParams) -> None:
    d = defects(p, variant=ComVariant.CONSISTENT)
    for key, value in d.items():
        if "_pos_jump_" in key or key == "x_jump_end_ssp_m":
            assert abs(value) < 1e-10, key
        elif "_vel_jump_" in key:
            assert abs(value) < 1e-8, key
        elif "_lip_residual_" in key:
            assert value < DEFECT_TOL, key
    # The acceleration jumps only where the ZMP jumps: c'' = w^2 (c - p) with c continuous,
    # so the jump is -w^2 times the ZMP jump. Eq. 1: at t_d from K_x to B - l_b; at T - t_c
    # from the toe B + l_f back to 2 B - K_x t_c / t_d. Eq. 2: at t_d from K_y to A, at
    # T - t_c from A to K_y t_c / t_d.
    w2 = p.g / p.z_c
    kx, ky = p.k_x, p.k_y
    assert d["x_acc_jump_at_t_d_m_per_s2"] == pytest.approx(-w2 * (p.b - p.l_b - kx), rel=1e-5)
    zmp_jump = 2 * p.b - kx * p.t_c / p.t_d - (p.b + p.l_f)
    assert d["x_acc_jump_at_T_minus_t_c_m_per_s2"] == pytest.approx(-w2 * zmp_jump, rel=1e-5)
    assert d["y_acc_jump_at_t_d_m_per_s2"] == pytest.approx(-w2 * (p.a - ky), rel=1e-5)
    assert abs(d["y_acc_jump_at_T_minus_t_d_m_per_s2"]) < 1e-6  # no ZMP change there
    assert d["y_acc_jump_at_T_minus_t_c_m_per_s2"] == pytest.approx(
        -w2 * (ky * p.t_c / p.t_d - p.a), rel=1e-5)
    # The published pattern's defects are real where the consistent one has none.
    pub = defects(p)
    assert abs(pub["x_jump_end_ssp_m"]) > 0.05
    assert pub["y_lip_residual_ssp_tail_m_per_s2"] > 0.8


def test_defect_table_rows() -> None:
    rows = defect_table(HumanLikeParams.fig7())
    assert [r[0] for r in rows] == [label for _, label in DEFECT_ROWS]
    jump = dict((r[0], r[1:]) for r in rows)["x position jump at T - t_c [m]"]
    assert jump[0] == pytest.approx(-0.0570, abs=1e-4) and abs(jump[1]) < 1e-10


def test_pattern_figures_draw_the_data() -> None:
    p = HumanLikeParams.fig7()
    t = np.linspace(0.0, 2 * p.period, 801)
    px, py = _paper_zmp(p, t)
    ssp = [(p.t_d, p.period - p.t_c), (p.period + p.t_d, 2 * p.period - p.t_c)]
    fig = zmp_figure(t, px, py, ssp)
    axes = fig.get_axes()
    assert len(axes) == 2
    np.testing.assert_array_equal(axes[0].get_lines()[0].get_ydata(), px)
    np.testing.assert_array_equal(axes[1].get_lines()[0].get_ydata(), py)
    com = {"published": com_pattern(p, t), "consistent": com_pattern_consistent(p, t)}
    fig = com_figure(t, com, zmp=(px, py), single_support=ssp)
    axes = fig.get_axes()
    assert len(axes) == 3
    # x axis: the ZMP, then the two CoM patterns in order; z axis: the two CoM heights.
    lines = axes[0].get_lines()
    np.testing.assert_array_equal(lines[1].get_ydata(), com["published"][0])
    np.testing.assert_array_equal(lines[2].get_ydata(), com["consistent"][0])
    np.testing.assert_array_equal(axes[2].get_lines()[0].get_ydata(), com["published"][2])
    fig.canvas.draw()  # type: ignore[no-untyped-call]
