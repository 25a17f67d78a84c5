"""Seed 001 (Park and Kwon): kinesiology-based human-like walking pattern.

This module holds the ZMP pattern of eqs. 1 and 2 with the constraints on K_x and K_y of
eqs. 8 and 12, used as the heel-to-toe reference of the NLP. Corrections from
``docs/seed_errata.md`` applied here: ``a_1`` of eq. 5 is the slope
``(l_f + l_b) / (T - t_d - t_c)`` (the printed factor ``(t - t_d)`` is a misprint).

Each step is laid out relative to its own footholds, so the pattern also covers steps whose
start and end mid-points differ (a first step from a parallel stance).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from optgait.problem import GaitProblem, Side
from optgait.schedule import Foothold, Schedule, support_centre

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
