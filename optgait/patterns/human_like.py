"""Seed 001 (Park and Kwon): kinesiology-based human-like walking pattern.

This module holds the ZMP pattern of eqs. 1 and 2 with the constraints on K_x and K_y of
eqs. 8 and 12, used as the heel-to-toe reference of the NLP. Corrections from
``docs/seed_errata.md`` applied here: ``a_1`` of eq. 5 is the slope
``(l_f + l_b) / (T - t_d - t_c)`` (the printed factor ``(t - t_d)`` is a misprint).

Each step is laid out relative to its own footholds, so the pattern also covers steps whose
start and end mid-points differ (a first step from a parallel stance).

The paper's own periodic steady walk is here too, in its coordinates (``HumanLikeParams``,
``zmp_pattern``, ``com_pattern``): the CoM of eqs. 9, 13 and 14 as published, with only the
corrections of the errata (eq. 5's slope ``a_1``; eq. 11 is ``c_y`` with ``K_y / (omega t_d)``
in front of the sinh; eq. 14 is ``c_z(0) + D (1 - cos(2 pi t / T))``). ``defects`` measures
where that CoM is discontinuous or fails the pendulum equation 4.

``com_pattern_consistent`` is the consistent variant: the periodic exact solution of eq. 4
with the same heel-to-toe ZMP, continuous in position and velocity (``defects`` measures it
with ``variant=ComVariant.CONSISTENT``). The swing ankle of eqs. 15-19 is in
:mod:`optgait.patterns.ankle`.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from optgait.problem import GaitProblem, Side
from optgait.schedule import Foothold, Schedule, support_centre

if TYPE_CHECKING:
    pass

Array = NDArray[np.float64]


def k_x(b: float, l_f: float, l_b: float, period: float, t_d: float, t_c: float,
        omega: float) -> float:
    """K_x of seed 001 eq. 8 [m]: CoM advance over the first double support.

    Args:
        b: B, half the distance between the ankles along x at the step start [m].
        l_f: Ankle-to-toe length [m].
        l_b: Ankle-to-heel length [m].
        period: Step period T [s].
        t_d: Take-off time [s].
        t_c: Landing lead time [s].
        omega: Pendulum frequency sqrt(g / c_z) [1/s].

    """
    a1 = (l_f + l_b) / (period - t_d - t_c)
    a2 = b - l_b
    th = math.tanh(omega * (period - t_d - t_c) / 2.0)
    return (a2 * omega * t_d + a1 * t_d * th) / (omega * t_d + th)


def k_y(a: float, period: float, t_d: float, omega: float) -> float:
    """K_y of seed 001 eq. 12 [m]: lateral ZMP travel over the first double support.

    Args:
        a: A, half the lateral distance between the ankles [m].
        period: Step period T [s].
        t_d: Take-off time [s].
        omega: Pendulum frequency sqrt(g / c_z) [1/s].

    """
    th = math.tanh(omega * (period - 2.0 * t_d) / 2.0)
    return a * omega * t_d * th / (1.0 + omega * t_d * th)


def zmp_reference(problem: GaitProblem, schedule: Schedule) -> Array:
    """Human-like ZMP (N, 2): eqs. 1 and 2 within each step, the support centre while standing.

    In single support the ZMP moves at constant speed from the stance heel to the stance toe;
    in the double supports it moves linearly with the slopes K_x / t_d and K_y / t_d.
    """
    gait, foot = problem.gait, problem.foot
    period, t_d, t_c = gait.step_period, gait.takeoff, gait.landing
    omega = math.sqrt(problem.environment.gravity / problem.robot.com_height)
    ref = support_centre(schedule)
    if t_d <= 0.0:
        raise ValueError("the human-like ZMP pattern needs gait.takeoff > 0")
    holds = schedule.footholds
    for k in range(gait.n_steps):
        t_step = gait.standing_start + k * period
        mask = schedule.step_index == k
        tau = schedule.tau[mask]
        stance = _hold_at(holds, t_step + t_d + 1e-9, swing=False, first_swing=_swing_side(
            problem, k))
        before = _hold_at(holds, t_step + 1e-9, swing=True, first_swing=_swing_side(problem, k))
        after = _hold_at(holds, t_step + period - t_c + 1e-9, swing=True,
                         first_swing=_swing_side(problem, k))
        xs, ys = stance.position
        x_origin = 0.5 * (xs + before.position[0])
        x_end = 0.5 * (xs + after.position[0])
        y_mid = 0.5 * (ys + before.position[1])
        sign = 1.0 if ys >= y_mid else -1.0
        half_width = abs(ys - y_mid)
        kx = k_x(xs - x_origin, foot.toe, foot.heel, period, t_d, t_c, omega)
        ky = k_y(half_width, period, t_d, omega)
        a1 = (foot.toe + foot.heel) / (period - t_d - t_c)
        first = tau < t_d
        last = tau >= period - t_c
        single = ~first & ~last
        px = np.where(first, x_origin + kx * tau / t_d,
                      np.where(single, xs - foot.heel + a1 * (tau - t_d),
                               x_end - kx * t_c / t_d + kx / t_d * (tau - (period - t_c))))
        py = np.where(first, y_mid + sign * ky * tau / t_d,
                      np.where(single, ys,
                               y_mid + sign * (t_c / t_d * ky
                                               - ky / t_d * (tau - (period - t_c)))))
        ref[mask] = np.column_stack([px, py])
    return ref


def _swing_side(problem: GaitProblem, k: int) -> Side:
    side = problem.gait.first_swing
    return side if k % 2 == 0 else side.other()


def _hold_at(holds: tuple[Foothold, ...], t: float, swing: bool, first_swing: Side) -> Foothold:
    """The foothold a foot stands on at time ``t`` (the swing foot's or the stance foot's)."""
    side = first_swing if swing else first_swing.other()
    candidates = [fh for fh in holds if fh.side is side and fh.t_on <= t + 1e-9]
    return max(candidates, key=lambda fh: fh.t_on)


# --------------------------------------------------------------------------------------
# The paper's periodic steady walk (eqs. 1, 2, 6, 9, 11, 13, 14) in its own coordinates


@dataclass(frozen=True)
class HumanLikeParams:
    """Parameters of seed 001's walking pattern (paper symbols in brackets).

    Attributes:
        a: [A] half the lateral distance between the ankles [m].
        b: [B] half the distance between the ankles along x at the step start [m].
        l_f: [l_f] ankle-to-toe length [m].
        l_b: [l_b] ankle-to-heel length [m].
        period: [T] step period [s].
        t_d: [t_d] take-off time [s].
        t_c: [t_c] landing lead time [s].
        z_c: [c_z(0)] CoM height, also the pendulum length of eq. 4 [m].
        d: [D] amplitude of the vertical CoM sinusoid of eq. 14 [m].
        g: gravity [m/s^2].
        l_n: [l_n] ankle height above the sole (Table 1 foot height) [m].
        h_0: [h_0] largest ankle height above the ground in swing (section IV) [m].
        phi_take: [phi_take] foot rotation at toe-off, heel up (section IV: 15 deg) [rad].
        phi_land: [phi_land] foot rotation at heel strike, toes up (section IV: 15 deg) [rad].
        t_p: [t_p] heel-off time after the step start; the foot is flat again at T - t_p.
            Not given in the paper: 0.2 s is our choice (half of t_c) [s].

    The ankle fields are used by :mod:`optgait.patterns.ankle`; the paper gives the angles
    only for section IV, and the same 15 deg are used for the Fig. 7 set.

    """

    a: float = 0.2
    b: float = 0.1
    l_f: float = 0.18
    l_b: float = 0.115
    period: float = 2.0
    t_d: float = 0.5
    t_c: float = 0.4
    z_c: float = 0.935
    d: float = 0.025
    g: float = 9.81
    l_n: float = 0.1
    h_0: float = 0.15
    phi_take: float = math.radians(15.0)
    phi_land: float = math.radians(15.0)
    t_p: float = 0.2

    def __post_init__(self) -> None:
        if not (self.z_c > 0.0 and self.g > 0.0 and self.period > 0.0):
            raise ValueError("z_c, g and period must be positive")
        if not 0.0 < self.t_c <= self.t_d:
            raise ValueError("eq. 13 needs 0 < t_c <= t_d (its linear tail starts at T - t_d)")
        if not 2.0 * self.t_d < self.period:
            raise ValueError("eq. 11 needs 2 t_d < T")
        if not 0.0 <= self.t_p < self.t_c:
            raise ValueError("eq. 17 needs 0 <= t_p < t_c (heel-off before toe-off, landing "
                             "before foot-flat)")

    @classmethod
    def fig7(cls) -> HumanLikeParams:
        """The Fig. 7 set: A = 0.2, B = 0.1, D = 0.025 m, T = 2, t_d = 0.5, t_c = 0.4 s."""
        return cls()

    @classmethod
    def section4(cls) -> HumanLikeParams:
        """The section IV simulation set: B = 0.15 m, D = 0.2 cm, the others as Fig. 7."""
        return cls(b=0.15, d=0.002)

    @property
    def omega(self) -> float:
        """omega_n = sqrt(g / z_c) of eq. 4 [1/s]."""
        return math.sqrt(self.g / self.z_c)

    @property
    def a1(self) -> float:
        """a_1 of eq. 5 (corrected): the single-support ZMP speed [m/s]."""
        return (self.l_f + self.l_b) / (self.period - self.t_d - self.t_c)

    @property
    def a2(self) -> float:
        """a_2 = B - l_b of eq. 5: the ZMP at the stance heel [m]."""
        return self.b - self.l_b

    @property
    def k_x(self) -> float:
        """K_x of eq. 8 [m]."""
        return k_x(self.b, self.l_f, self.l_b, self.period, self.t_d, self.t_c, self.omega)

    @property
    def k_y(self) -> float:
        """K_y of eq. 12 [m]."""
        return k_y(self.a, self.period, self.t_d, self.omega)


def _split(params: HumanLikeParams, t: ArrayLike) -> tuple[Array, Array, Array]:
    """Step index n, time in the step tau and lateral sign (-1)^n of the times ``t``."""
    tt = np.asarray(t, dtype=float)
    n = np.floor(tt / params.period)
    tau = tt - n * params.period
    sign = np.where(np.mod(n, 2.0) == 0.0, 1.0, -1.0)
    return n, tau, sign


def zmp_pattern(params: HumanLikeParams, t: ArrayLike) -> tuple[Array, Array]:
    """ZMP (p_x, p_y) of eqs. 1 and 2 for the periodic walk, at the times ``t`` [s].

    t = 0 is the start of a double support with the origin between the feet; step n starts
    at p_x = 2 B n and moves the ZMP towards +y for even n, -y for odd n.
    """
    pr = params
    n, tau, sign = _split(pr, t)
    kx, ky = pr.k_x, pr.k_y
    first = tau < pr.t_d
    last = tau >= pr.period - pr.t_c
    x0 = 2.0 * pr.b * n
    px = x0 + np.where(first, kx * tau / pr.t_d,
                       np.where(last, 2.0 * pr.b - kx * pr.t_c / pr.t_d
                                + kx / pr.t_d * (tau - (pr.period - pr.t_c)),
                                pr.a2 + pr.a1 * (tau - pr.t_d)))
    py = sign * np.where(first, ky * tau / pr.t_d,
                         np.where(last, pr.t_c / pr.t_d * ky
                                  - ky / pr.t_d * (tau - (pr.period - pr.t_c)), pr.a))
    return px, py


def com_pattern(params: HumanLikeParams, t: ArrayLike) -> tuple[Array, Array, Array]:
    """CoM (c_x, c_y, c_z) of eqs. 9, 13 and 14 for the periodic walk, at the times ``t`` [s].

    x (eq. 9): equal to the ZMP in both double supports, eq. 6 in single support.
    y (eq. 13): equal to the ZMP in the first double support, eq. 11 (corrected) on
    t_d..T - t_d, then the straight line of slope -K_y / t_d through the rest of single
    support and the second double support (where it equals the ZMP). Odd steps are mirrored.
    z (eq. 14, corrected): z_c + D (1 - cos(2 pi t / T)).
    The pieces are half-open [start, end), so a discontinuity shows its right-hand value.
    """
    pr = params
    n, tau, sign = _split(pr, t)
    w, kx, ky = pr.omega, pr.k_x, pr.k_y
    first = tau < pr.t_d
    last_x = tau >= pr.period - pr.t_c
    s = tau - pr.t_d
    eq6 = (pr.a2 + pr.a1 * s + (kx - pr.a2) * np.cosh(w * s)
           + (kx / pr.t_d - pr.a1) / w * np.sinh(w * s))
    cx = 2.0 * pr.b * n + np.where(
        first, kx * tau / pr.t_d,
        np.where(last_x, 2.0 * pr.b - kx * pr.t_c / pr.t_d
                 + kx / pr.t_d * (tau - (pr.period - pr.t_c)), eq6))
    eq11 = pr.a + (ky - pr.a) * np.cosh(w * s) + ky / (w * pr.t_d) * np.sinh(w * s)
    tail_y = tau >= pr.period - pr.t_d
    cy = sign * np.where(first, ky * tau / pr.t_d,
                         np.where(tail_y, -ky / pr.t_d * (tau - pr.period), eq11))
    tt = np.asarray(t, dtype=float)
    cz = pr.z_c + pr.d * (1.0 - np.cos(2.0 * math.pi * tt / pr.period))
    return cx, cy, cz


class ComVariant(str, enum.Enum):
    """Which periodic CoM pattern ``defects`` measures."""

    PUBLISHED = "published"
    """Eqs. 9, 13 and 14 as printed (with the errata corrections): ``com_pattern``."""
    CONSISTENT = "consistent"
    """The periodic exact solution of eq. 4 for the same ZMP: ``com_pattern_consistent``."""


def _zmp_pieces(params: HumanLikeParams, axis: int) -> tuple[Array, Array, Array]:
    """Start times, start values and slopes of the three linear ZMP pieces of step 0.

    Eq. 1 (axis 0) or eq. 2 (axis 1, step 0 towards +y): first double support from 0,
    single support from t_d, second double support from T - t_c [s, m, m/s].
    """
    pr = params
    starts = np.array([0.0, pr.t_d, pr.period - pr.t_c])
    if axis == 0:
        values = np.array([0.0, pr.a2, 2.0 * pr.b - pr.k_x * pr.t_c / pr.t_d])
        slopes = np.array([pr.k_x / pr.t_d, pr.a1, pr.k_x / pr.t_d])
    else:
        values = np.array([0.0, pr.a, pr.k_y * pr.t_c / pr.t_d])
        slopes = np.array([pr.k_y / pr.t_d, 0.0, -pr.k_y / pr.t_d])
    return starts, values, slopes


def consistent_coefficients(params: HumanLikeParams, axis: int) -> Array:
    """(3, 2) coefficients (alpha_i, beta_i) of the consistent CoM on the ZMP pieces of step 0.

    On piece i (start b_i, ZMP p_i(t) = v_i + s_i (t - b_i)) the CoM is
    ``p_i(t) + alpha_i cosh(w (t - b_i)) + beta_i sinh(w (t - b_i))``, an exact solution of
    eq. 4 since p_i'' = 0. The six coefficients make position and velocity continuous at t_d
    and T - t_c and the walk periodic: c(T) = c(0) + 2 B, c'(T) = c'(0) along x;
    c(T) = -c(0), c'(T) = -c'(0) along y (the next step is the mirror image).
    """
    pr = params
    w = pr.omega
    starts, values, slopes = _zmp_pieces(pr, axis)
    ends = np.append(starts[1:], pr.period)
    lengths = ends - starts
    ch, sh = np.cosh(w * lengths), np.sinh(w * lengths)
    mirror, shift = (1.0, 2.0 * pr.b) if axis == 0 else (-1.0, 0.0)
    mat = np.zeros((6, 6))
    rhs = np.zeros(6)
    for i in range(3):
        j = (i + 1) % 3
        m = mirror if j == 0 else 1.0
        s = shift if j == 0 else 0.0
        p_end = values[i] + slopes[i] * lengths[i]
        # Position: p_i(end) + alpha_i ch + beta_i sh = m (v_j + alpha_j) + s.
        mat[2 * i, 2 * i:2 * i + 2] = (ch[i], sh[i])
        mat[2 * i, 2 * j] -= m
        rhs[2 * i] = m * values[j] + s - p_end
        # Velocity: s_i + w (alpha_i sh + beta_i ch) = m (s_j + w beta_j).
        mat[2 * i + 1, 2 * i:2 * i + 2] = (w * sh[i], w * ch[i])
        mat[2 * i + 1, 2 * j + 1] -= m * w
        rhs[2 * i + 1] = m * slopes[j] - slopes[i]
    return np.asarray(np.linalg.solve(mat, rhs), dtype=float).reshape(3, 2)


def com_pattern_consistent(params: HumanLikeParams,
                           t: ArrayLike) -> tuple[Array, Array, Array]:
    """CoM (c_x, c_y, c_z) of the consistent variant for the periodic walk, at ``t`` [s].

    x and y are the periodic exact solution of eq. 4 for the ZMP of eqs. 1 and 2 (same K_x,
    K_y, same heel-to-toe single support), continuous in position and velocity; the
    acceleration jumps only where the ZMP itself jumps (t_d and T - t_c), by
    -omega^2 times the ZMP jump. It is the unique bounded solution, the convolution
    (omega / 2) int exp(-omega |t - s|) p(s) ds. z is eq. 14 (corrected), as in
    ``com_pattern``.
    """
    pr = params
    n, tau, sign = _split(pr, t)
    w = pr.omega
    out = []
    for axis in (0, 1):
        starts, values, slopes = _zmp_pieces(pr, axis)
        coef = consistent_coefficients(pr, axis)
        i = np.clip(np.searchsorted(starts, tau, side="right") - 1, 0, 2)
        s = tau - starts[i]
        c = values[i] + slopes[i] * s + coef[i, 0] * np.cosh(w * s) + coef[i, 1] * np.sinh(w * s)
        out.append(2.0 * pr.b * n + c if axis == 0 else sign * c)
    tt = np.asarray(t, dtype=float)
    cz = pr.z_c + pr.d * (1.0 - np.cos(2.0 * math.pi * tt / pr.period))
    return out[0], out[1], cz


ComFunction = Callable[[HumanLikeParams, ArrayLike], tuple[Array, Array, Array]]

_COM = {ComVariant.PUBLISHED: com_pattern, ComVariant.CONSISTENT: com_pattern_consistent}


def one_sided(f: Callable[[Array], Array], b: float, side: float,
              dt: float) -> tuple[float, float, float]:
    """Limit of (value, first, second derivative) of ``f`` at ``b`` from one side.

    A cubic through the samples b + side k dt, k = 1..4 (all strictly inside the piece),
    extrapolated to b: errors O(dt^4), O(dt^3), O(dt^2) for the three.
    """
    k = side * np.arange(1.0, 5.0)
    coef = np.polyfit(k, f(b + k * dt), 3)
    return (float(np.polyval(coef, 0.0)), float(np.polyval(np.polyder(coef), 0.0)) / dt,
            float(np.polyval(np.polyder(coef, 2), 0.0)) / dt**2)


_one_sided = one_sided


def _lip_residual(params: HumanLikeParams, axis: int, start: float, end: float,
                  dt: float, com_fn: ComFunction = com_pattern) -> float:
    """Largest |c'' - omega^2 (c - p)| on the piece [start, end).

    Central differences (step ``dt``) on a grid of step ``dt`` inside the piece, plus the
    one-sided limits at both ends (the ZMP is linear in each piece, so its extrapolation is
    exact).
    """
    w2 = params.omega**2
    t = np.arange(start + 2.0 * dt, end - 1.5 * dt, dt)
    c = com_fn(params, np.concatenate([t - dt, t, t + dt]))[axis].reshape(3, -1)
    p = zmp_pattern(params, t)[axis]
    acc = (c[0] - 2.0 * c[1] + c[2]) / dt**2
    worst = float(np.max(np.abs(acc - w2 * (c[1] - p))))

    def com(tt: Array) -> Array:
        return com_fn(params, tt)[axis]

    def zmp(tt: Array) -> Array:
        return zmp_pattern(params, tt)[axis]

    for b, side in ((start, 1.0), (end, -1.0)):
        cb, _, ab = one_sided(com, b, side, dt)
        pb = one_sided(zmp, b, side, dt)[0]
        worst = max(worst, abs(ab - w2 * (cb - pb)))
    return worst


def defects(params: HumanLikeParams, dt: float = 1e-4,
            variant: ComVariant = ComVariant.PUBLISHED) -> dict[str, float]:
    """Measure a periodic CoM pattern's defects on the first two steps.

    ``variant`` picks the published CoM (eqs. 9, 13, 14) or the consistent one
    (``com_pattern_consistent``); both are measured against the same ZMP of eqs. 1 and 2.
    Jumps (right limit minus left limit, by one-sided cubic extrapolation with sample step
    ``dt``) of position, velocity and acceleration at every piece boundary of step 0 and at
    the seam t = T between steps; and the largest |c'' - omega^2 (c - p)| of eq. 4 (central
    differences, step ``dt``) in every piece. Keys carry the axis, the place and the unit;
    boundaries are named t_d, T_minus_t_d, T_minus_t_c and T.
    """
    pr = params
    com_fn = _COM[ComVariant(variant)]
    out: dict[str, float] = {"omega_1_per_s": pr.omega, "k_x_m": pr.k_x, "k_y_m": pr.k_y}
    period, t_d, t_c = pr.period, pr.t_d, pr.t_c
    bounds = {
        0: {"t_d": t_d, "T_minus_t_c": period - t_c, "T": period},
        1: {"t_d": t_d, "T_minus_t_d": period - t_d, "T_minus_t_c": period - t_c, "T": period},
    }
    for axis, name in ((0, "x"), (1, "y")):
        def f(t: Array, axis: int = axis) -> Array:
            return com_fn(pr, t)[axis]

        for label, b in bounds[axis].items():
            left = one_sided(f, b, -1.0, dt)
            right = one_sided(f, b, 1.0, dt)
            out[f"{name}_pos_jump_at_{label}_m"] = right[0] - left[0]
            out[f"{name}_vel_jump_at_{label}_m_per_s"] = right[1] - left[1]
            out[f"{name}_acc_jump_at_{label}_m_per_s2"] = right[2] - left[2]
    out["x_jump_end_ssp_m"] = out["x_pos_jump_at_T_minus_t_c_m"]
    pieces = {
        "x": (0, {"dsp1": (0.0, t_d), "ssp_eq6": (t_d, period - t_c),
                  "dsp2": (period - t_c, period)}),
        "y": (1, {"dsp1": (0.0, t_d), "ssp_eq11": (t_d, period - t_d),
                  "ssp_tail": (period - t_d, period - t_c), "dsp2": (period - t_c, period)}),
    }
    for name, (axis, spans) in pieces.items():
        for label, (start, end) in spans.items():
            out[f"{name}_lip_residual_{label}_m_per_s2"] = _lip_residual(pr, axis, start, end,
                                                                         dt, com_fn)
    # In the y tail of the published pattern c'' = 0, so the residual is omega^2 (p - c): the
    # ZMP the CoM implies (c) differs from the reference (A) by residual / omega^2.
    out["y_zmp_offset_ssp_tail_max_m"] = out["y_lip_residual_ssp_tail_m_per_s2"] / pr.omega**2
    return out


DEFECT_ROWS: tuple[tuple[str, str], ...] = (
    ("x_pos_jump_at_T_minus_t_c_m", "x position jump at T - t_c [m]"),
    ("x_vel_jump_at_T_minus_t_c_m_per_s", "x velocity jump at T - t_c [m/s]"),
    ("x_acc_jump_at_t_d_m_per_s2", "x acceleration jump at t_d [m/s^2]"),
    ("x_acc_jump_at_T_minus_t_c_m_per_s2", "x acceleration jump at T - t_c [m/s^2]"),
    ("y_pos_jump_at_T_minus_t_d_m", "y position jump at T - t_d [m]"),
    ("y_acc_jump_at_t_d_m_per_s2", "y acceleration jump at t_d [m/s^2]"),
    ("y_acc_jump_at_T_minus_t_d_m_per_s2", "y acceleration jump at T - t_d [m/s^2]"),
    ("y_acc_jump_at_T_minus_t_c_m_per_s2", "y acceleration jump at T - t_c [m/s^2]"),
    ("x_lip_residual_ssp_eq6_m_per_s2", "x eq. 4 residual, single support [m/s^2]"),
    ("x_lip_residual_dsp1_m_per_s2", "x eq. 4 residual, first double support [m/s^2]"),
    ("y_lip_residual_ssp_tail_m_per_s2", "y eq. 4 residual, T - t_d .. T - t_c [m/s^2]"),
    ("y_lip_residual_dsp2_m_per_s2", "y eq. 4 residual, second double support [m/s^2]"),
)
"""The rows of the published-versus-consistent defect table: (key of ``defects``, label)."""


def defect_table(params: HumanLikeParams, dt: float = 1e-4) -> list[tuple[str, float, float]]:
    """(label, published, consistent) for each row of ``DEFECT_ROWS``."""
    pub = defects(params, dt, ComVariant.PUBLISHED)
    con = defects(params, dt, ComVariant.CONSISTENT)
    return [(label, pub[key], con[key]) for key, label in DEFECT_ROWS]
