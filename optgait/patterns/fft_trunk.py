"""Seed 002 (Park and Kim): balance-weight planning by FFT and the ZMP iteration (section 4.1).

The robot of seed 002 walks with its legs on prescribed paths (body 1 and both feet, Figs. 6
and 7) and keeps the ZMP on a planned path by moving a balance weight (bodies 8 and 9, a
2-DOF pendulum on top of body 1). Here:

* **The balance weight** is the pendulum, body 9 (15.367 kg), a point mass at
  ``(x_T, y_T, z_T)`` relative to body 1 (the moving frame of Fig. 4). Its pivot is fixed on
  body 1 and it keeps its distance r from the pivot, so
  ``z_T = pivot + sqrt(r^2 - x_T^2 - y_T^2)``. The unknowns are ``x_T(t)`` and ``y_T(t)``.
* **Held fixed**: body 1's height (0.40 m, Fig. 6) and, in the linear equations only, the
  balance weight's height at its upright value (eq. 24: ``z_T + z_q`` constant, ``z_T'' = 0``).
  The pendulum base (body 8) moves with body 1 (its CoM taken on its roll axis).
* **Linear equations** (eqs. 25, 26, with the masses of eqs. 20, 21 restored): for each axis
  a in (x, y), with q body 1's position, P the ZMP and Z = z_q + z_T the constant height,

      Z a_T'' - g a_T = alpha'(t)
        = g (q_a - P_a) - Z q_a'' + (1/m_T) sum_{i != T} m_i [(z_i'' + g)(a_i - P_a) - a_i'' z_i]

  which is the ZMP definition (eqs. 20, 21) solved for the balance weight's terms.
* **Periodic solution** (eqs. 31, 32): the whole motion is one period T; with
  ``alpha' = a_0/2 + sum a_k cos(k w t) + b_k sin(k w t)`` the periodic solution is
  ``A_0 = -a_0 / g``, ``A_k = -a_k / (g + Z (k w)^2)``, ``B_k = -b_k / (g + Z (k w)^2)``.
  The printed eq. 31 has ``+a_k`` and ``z_T`` alone in the denominator; see
  ``docs/seed_errata.md`` for the residuals that show both are misprints.
* **Iteration** (section 4.1, Fig. 9): the multi-mass ZMP (:func:`optgait.zmp.multimass_zmp`)
  of the resulting motion, with the pendulum's true height and acceleration, differs from
  the plan; its error is subtracted from the ZMP used in alpha' and the equations are solved
  again until the largest error is within the tolerance.

World frame x forward, y left, z up; the ground is z = 0.
"""

from __future__ import annotations

import itertools
import time
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from optgait import leg
from optgait.contact import abc_points, point_wrench
from optgait.problem import Foot, Gait, GaitProblem, Side
from optgait.schedule import Foothold, build_schedule
from optgait.zmp import multimass_zmp, point_mass_wrench

Array = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


# --------------------------------------------------------------------------------------
# The robot's masses


@dataclass(frozen=True)
class Seed002Masses:
    """Point masses of the seed 002 biped and where they sit.

    Source: seed 002 Table 3 (masses, link lengths; the rows sum to 48.112 kg, not the
    printed 46.124 kg) and Fig. 6 (body 1 at 0.40 m). Table 3 gives no centres of mass: the
    positions below are our reading, stated per field. Bodies are stacked as Table 3's
    total length says (0.9835 m = foot + lower + upper leg + hip + base + pendulum).
    """

    pendulum: float = 15.367
    """Body 9, the balance weight [kg]."""
    pendulum_base: float = 5.004
    """Body 8, moves with body 1 [kg]."""
    hip: float = 5.367
    """Body 1, the main body [kg]."""
    upper_leg: float = 5.459
    """Bodies 2 and 5, each [kg]; CoM at mid-thigh."""
    lower_leg: float = 3.714
    """Bodies 3 and 6, each [kg]; CoM at mid-shank."""
    foot: float = 2.014
    """Bodies 4 and 7, each [kg]; CoM at half the ankle height, above the sole's centre."""
    body1_height: float = 0.40
    """Height of body 1's CoM, the moving frame's origin, above the ground [m] (Fig. 6)."""
    hip_drop: float = 0.05
    """Hip joints below body 1's origin [m]: hips at 0.35 m, as ``seed002_biped14_walk``."""
    hip_width: float = 0.16
    """Lateral distance between the hip joints [m] (equal to the step width)."""
    thigh_length: float = 0.150
    """Upper leg length [m] (Table 3)."""
    shank_length: float = 0.150
    """Lower leg length [m] (Table 3)."""
    ankle_height: float = 0.0885
    """Foot length of Table 3, the ankle-to-sole height [m]."""
    foot_com_forward: float = 0.0225
    """Foot CoM ahead of the ankle [m]: the centre of the 16 x 8 cm sole (as the whole-body
    model ``seed002_biped14``)."""
    foot_com_outward: float = 0.0175
    """Foot CoM outward of the ankle [m]: the centre of the sole."""
    base_height: float = 0.1075
    """Body 8's CoM above body 1's origin [m]: half of body 1 (0.139 / 2) plus half of the
    base (0.076 / 2)."""
    pivot_height: float = 0.1455
    """Pendulum pivot above body 1's origin [m]: the top of the base (0.0695 + 0.076)."""
    pendulum_radius: float = 0.38
    """Distance of the balance weight from its pivot [m]: the full pendulum length of
    Table 3, the weight lumped at the tip (our reading). The section 6 walk needs horizontal
    excursions up to about 0.27 m forward-backward and 0.22 m sideways (notebook 02), which a
    weight at mid-length (0.19 m) could not reach."""

    @property
    def total(self) -> float:
        """Total mass [kg] (48.112 kg with Table 3's rows)."""
        return (self.pendulum + self.pendulum_base + self.hip
                + 2.0 * (self.upper_leg + self.lower_leg + self.foot))

    @property
    def names(self) -> tuple[str, ...]:
        """Names of the point masses, in the order of :meth:`masses` (balance weight last)."""
        return ("hip", "pendulum_base", "upper_leg_left", "lower_leg_left", "foot_left",
                "upper_leg_right", "lower_leg_right", "foot_right", "pendulum")

    def masses(self) -> Array:
        """(9,) masses [kg] in the order of :attr:`names`."""
        legs = [self.upper_leg, self.lower_leg, self.foot]
        return np.array([self.hip, self.pendulum_base, *legs, *legs, self.pendulum])

    @property
    def upright_height(self) -> float:
        """Balance-weight height above body 1 with the pendulum upright [m]."""
        return self.pivot_height + self.pendulum_radius


# --------------------------------------------------------------------------------------
# The planned motion (section 6)


@dataclass(frozen=True, eq=False)
class Seed002Walk:
    """The prescribed motion and planned ZMP of seed 002 section 6 on a periodic grid.

    N samples ``t = k dt``, k = 0..N-1, one period ``N dt`` (the sample at the period's end
    equals the first, shifted by the walk's advance). Every array is per sample.
    """

    t: Array
    """(N,) times [s]."""
    dt: float
    """Sampling time [s]."""
    body1: Array
    """(N, 3) body 1 position q [m] (Fig. 6)."""
    body1_acc: Array
    """(N, 3) body 1 acceleration q'' [m/s^2]."""
    ankle_left: Array
    """(N, 3) left ankle [m] (Fig. 7(a)), raised by the kick and landing rotations."""
    ankle_right: Array
    """(N, 3) right ankle [m]."""
    pitch_left: Array
    """(N,) left foot pitch about y [rad], positive toe down (heel raised) (Fig. 7(b))."""
    pitch_right: Array
    """(N,) right foot pitch [rad]."""
    ground_ankle_left: Array
    """(N, 3) where the left ankle would be with the foot flat on its foothold [m]: the
    reference of the contact wrench and of the sole points (the touching points of a
    rotated foot stay where the flat foot has them)."""
    ground_ankle_right: Array
    """(N, 3) the same for the right foot [m]."""
    knee_left: Array
    """(N, 3) left knee from the two-link IK [m]."""
    knee_right: Array
    """(N, 3) right knee [m]."""
    contact_left: BoolArray
    """(N,) left foot on the ground."""
    contact_right: BoolArray
    """(N,) right foot on the ground."""
    mode: NDArray[np.int_]
    """(N,) 0 standing, 1 kick (double support), 2 swing, 3 landing (Fig. 2)."""
    swing_side: tuple[Side | None, ...]
    """Per sample, the foot that kicks, swings or lands (None while standing)."""
    zmp_plan: Array
    """(N, 2) planned ZMP [m] (Fig. 8)."""
    zmp_point_left: Array
    """(N, 2) the left foot's planned ZMP point (its foothold, held while it swings) [m]."""
    zmp_point_right: Array
    """(N, 2) the right foot's planned ZMP point [m]."""
    others: Array
    """(N, 8, 3) positions of every mass but the balance weight [m] (order of
    :attr:`Seed002Masses.names`)."""
    others_acc: Array
    """(N, 8, 3) their accelerations [m/s^2] (central second differences)."""
    sole_left: Array
    """(3, 2) left sole points A, B, C in the ankle frame [m] (Fig. 5, from the problem's
    ``[foot]``, :func:`optgait.contact.abc_points`)."""
    sole_right: Array
    """(3, 2) right sole points A, B, C [m]."""
    advance: float
    """Forward displacement of the whole robot over the period [m]."""
    layout: Seed002Masses
    """The masses used."""


def _min_jerk(s: Array) -> Array:
    """``10 s^3 - 15 s^4 + 6 s^5`` for s clipped to [0, 1]."""
    s = np.clip(s, 0.0, 1.0)
    return s**3 * (10.0 - 15.0 * s + 6.0 * s * s)


def _second_difference(p: Array, dt: float) -> Array:
    """Central second difference along axis 0; the end samples copy their neighbours."""
    acc = np.empty_like(p)
    acc[1:-1] = (p[2:] - 2.0 * p[1:-1] + p[:-2]) / (dt * dt)
    acc[0], acc[-1] = acc[1], acc[-2]
    return acc


def _knees(hip: Array, ankle: Array, thigh: float, shank: float) -> Array:
    """Knee positions (N, 3) of a leg in its sagittal plane, knee-forward IK branch."""
    knee = np.empty_like(hip)
    for k in range(len(hip)):
        rel = hip[k] - ankle[k]
        ik = leg.inverse(rel[0], rel[2], thigh, shank)
        if ik.knee_forward is None:
            raise ValueError(f"the hip is out of the leg's reach at sample {k}: {ik.reason}")
        th = ik.knee_forward.theta_hip
        knee[k] = hip[k] + (thigh * np.sin(th), 0.0, -thigh * np.cos(th))
    return knee


def _pitch_rotate(v: Array, theta: Array) -> Array:
    """Rotate vectors v ((N, 3) or (1, 3)) about y by theta (N,) [rad] (toe down positive)."""
    c, sn = np.cos(theta), np.sin(theta)
    v = np.broadcast_to(v, (len(theta), 3))
    return np.column_stack([c * v[:, 0] + sn * v[:, 2], v[:, 1], -sn * v[:, 0] + c * v[:, 2]])


def _foot_motion(t: Array, gait: Gait, foot: Foot, side: Side, ground: Array,
                 kick: float, footholds: tuple[Foothold, ...]) -> tuple[Array, Array]:
    """Pitch (N,) [rad] and ankle path (N, 3) [m] of one foot with the kick of Fig. 7(b).

    Each swing of the schedule (lift-off at ``t_off``, landing at ``t_on``) gets a kick of
    ``takeoff`` seconds before it, rotating the foot about its toe line (B, C) from 0 to
    ``+kick`` (heel up), and a landing of ``landing`` seconds after it, rotating about the
    heel point A from ``-kick`` (toe up) to 0; minimum-jerk angle profiles, and during the
    swing the pitch goes from ``+kick`` to ``-kick`` while the schedule's ankle path is
    shifted by a minimum-jerk blend of the rotated end poses' offsets (C^2 at the joins).
    """
    pitch = np.zeros(len(t))
    ankle = ground.copy()
    toe = np.array([foot.toe, 0.0, -foot.ankle_height])    # ankle to toe line, flat
    heel = np.array([-foot.heel, 0.0, -foot.ankle_height])  # ankle to A, flat
    holds = [fh for fh in footholds if fh.side is side]
    for before, after in itertools.pairwise(holds):
        lift, land = before.t_off, after.t_on
        up = np.array([[*before.position, foot.ankle_height]])
        down = np.array([[*after.position, foot.ankle_height]])
        # Mode 1: rotate about the toe line of the foothold being left.
        k1 = (t >= lift - gait.takeoff) & (t <= lift)
        th = kick * _min_jerk((t[k1] - (lift - gait.takeoff)) / gait.takeoff)
        pitch[k1] = th
        ankle[k1] = up + toe - _pitch_rotate(toe[None, :], th)
        # Mode 3: rotate about the heel point A of the new foothold.
        k3 = (t >= land) & (t <= land + gait.landing)
        th = -kick * (1.0 - _min_jerk((t[k3] - land) / gait.landing))
        pitch[k3] = th
        ankle[k3] = down + heel - _pitch_rotate(heel[None, :], th)
        # Mode 2: the schedule's swing path plus the blended offsets of the rotated poses.
        k2 = (t > lift) & (t < land)
        b = _min_jerk((t[k2] - lift) / (land - lift))
        pitch[k2] = kick * (1.0 - 2.0 * b)
        off_up = toe - _pitch_rotate(toe[None, :], np.array([kick]))[0]
        off_down = heel - _pitch_rotate(heel[None, :], np.array([-kick]))[0]
        ankle[k2] = ground[k2] + (1.0 - b)[:, None] * off_up + b[:, None] * off_down
    return pitch, ankle


def seed002_walk(problem: GaitProblem, dt: float = 0.001,
                 layout: Seed002Masses | None = None, zmp_forward: float = 0.07,
                 zmp_inward: float = 0.01, transfer_time: float = 0.2,
                 kick_angle: float = 10.0) -> Seed002Walk:
    """The section 6 walk: body 1 and feet paths, leg masses and the planned ZMP.

    Parameters
    ----------
    problem
        The walk (``problems/seed002_biped14_walk.toml``): footholds, step timing, swing
        height and the sole come from :func:`optgait.schedule.build_schedule`.
    dt
        Sampling time [s]; the paper uses 1 ms (16,000 samples for 16 s).
    layout
        Masses and their positions; default :class:`Seed002Masses`.
    zmp_forward, zmp_inward
        The one point of each foot's stable region where the ZMP stays during single
        support, ahead of and inward of the ankle [m]. The defaults put it inside the sole
        triangle A, B, C, 4 mm from its inner edge A-B, near the inner toe corner B: inward
        for little lateral balance-weight motion, inside the triangle so that every point
        presses in single support. (2.25 cm ahead of the ankle, the middle of the 16 x 8 cm
        region along x, the triangle's inner edge is only 0.25 cm inward of the ankle.)
    transfer_time
        Duration [s] of the ZMP's move to the next foot, centred on the switch from mode 3
        to mode 1 (the "short moment" of section 6).
    kick_angle
        Foot rotation of the kick (mode 1, about B and C) and of the landing (mode 3, about
        A) [deg]; section 6: 10 deg in 0.5 s.

    Notes
    -----
    Body 1 stays at the height of ``layout``, midway laterally, and advances one step
    length during each step with a minimum-jerk profile, starting 2 cm behind the first
    stance ankle (the right one in section 6). While standing the ZMP moves over the whole
    standing time, slowly, between the midpoint of the feet's points and the stance foot's
    point. The kicking foot turns about its toe line B-C, the landing foot about its heel
    point A (Fig. 7(b)), which moves its ankle and its CoM. ``layout.hip_width`` must equal
    the step width (planar legs).

    """
    layout = layout or Seed002Masses()
    gait = problem.gait
    if not (0.0 < transfer_time <= min(gait.takeoff, gait.landing) * 2.0):
        raise ValueError(f"transfer_time must be in (0, {2 * min(gait.takeoff, gait.landing):g}]"
                         f" s (within the double supports); got {transfer_time!r}")
    if abs(layout.hip_width - gait.step_width) > 1e-9:
        raise ValueError(f"the legs are planar only with the hips above the feet: "
                         f"layout.hip_width = {layout.hip_width:g} m must equal "
                         f"gait.step_width = {gait.step_width:g} m")
    kick = np.radians(kick_angle)
    fine = problem.replace({"discretisation.dt": dt})
    sched = build_schedule(fine)
    n = sched.n - 1  # periodic: the last node is the first one of the next period
    t = sched.t[:n]
    h = sched.h
    ground = {Side.LEFT: sched.ankle_left, Side.RIGHT: sched.ankle_right}
    tt = sched.t

    # Modes (Fig. 2) and the swinging foot.
    mode = np.zeros(len(tt), dtype=int)
    swing: list[Side | None] = [None] * len(tt)
    side = gait.first_swing
    eps = 1e-9
    for k in range(gait.n_steps):
        t0 = gait.standing_start + k * gait.step_period
        tau = tt - t0
        inside = (tau >= -eps) & (tau < gait.step_period - eps)
        if k == gait.n_steps - 1:
            inside |= np.abs(tau - gait.step_period) <= eps
        mode[inside & (tau < gait.takeoff - eps)] = 1
        mode[inside & (tau >= gait.takeoff - eps) & (tau <= gait.step_period - gait.landing
                                                     + eps)] = 2
        mode[inside & (tau > gait.step_period - gait.landing + eps)] = 3
        for i in np.flatnonzero(inside):
            swing[i] = side
        side = side.other()

    # Feet (Fig. 7): the kick rotation about B-C (mode 1), the swing, the landing about A.
    pitch, ankle = {}, {}
    for s in Side:
        pitch[s], ankle[s] = _foot_motion(tt, gait, fine.foot, s, ground[s], kick,
                                          sched.footholds)

    # Body 1 (Fig. 6): 2 cm behind the first stance ankle (at x = 0), one step per step.
    x = np.full(len(tt), -0.02)
    for k in range(gait.n_steps):
        t0 = gait.standing_start + k * gait.step_period
        x += gait.step_length * _min_jerk((tt - t0) / gait.step_period)
    body = np.column_stack([x, np.zeros_like(x), np.full_like(x, layout.body1_height)])

    # Legs from the feet paths and the two-link IK.
    hips = {side: body + np.array([0.0, (0.5 if side is Side.LEFT else -0.5)
                                   * layout.hip_width, -layout.hip_drop]) for side in Side}
    knees = {side: _knees(hips[side], ankle[side], layout.thigh_length, layout.shank_length)
             for side in Side}
    parts = [body, body + np.array([0.0, 0.0, layout.base_height])]
    for side in (Side.LEFT, Side.RIGHT):
        outward = layout.foot_com_outward if side is Side.LEFT else -layout.foot_com_outward
        offset = np.array([layout.foot_com_forward, outward, -0.5 * layout.ankle_height])
        foot = ankle[side] + _pitch_rotate(offset[None, :], pitch[side])
        parts += [0.5 * (hips[side] + knees[side]), 0.5 * (knees[side] + ankle[side]), foot]
    others_full = np.stack(parts, axis=1)
    others_acc = _second_difference(others_full, h)[:n]
    body_acc = _second_difference(body, h)[:n]

    # Planned ZMP (Fig. 8): one point per foothold, moved between feet at the mode switches.
    point = {}
    for s in Side:
        inward = -zmp_inward if s is Side.LEFT else zmp_inward
        anchor = _held_anchor(sched.ankle(s)[:, :2], sched.contact(s))
        point[s] = anchor + np.array([zmp_forward, inward])
    mid = 0.5 * (point[Side.LEFT] + point[Side.RIGHT])
    stance_first = gait.first_swing.other()
    # Stance foot of each step; the ZMP is on it from its step's start to its end.
    stance = [stance_first if k % 2 == 0 else gait.first_swing for k in range(gait.n_steps)]
    t_walk1 = gait.standing_start + gait.n_steps * gait.step_period
    # Standing at the start: midpoint -> first stance foot over the standing time.
    if gait.standing_start > 0.0:
        w = _min_jerk(tt / gait.standing_start)[:, None]
        zmp = (1.0 - w) * mid + w * point[stance[0]]
    else:
        zmp = np.array(point[stance[0]])
    for k in range(1, gait.n_steps):
        t_switch = gait.standing_start + k * gait.step_period
        w = _min_jerk((tt - (t_switch - 0.5 * transfer_time)) / transfer_time)[:, None]
        zmp = zmp + w * (point[stance[k]] - point[stance[k - 1]])
    if gait.standing_end > 0.0:
        w = _min_jerk((tt - t_walk1) / gait.standing_end)[:, None]
        zmp = zmp + w * (mid - point[stance[-1]])

    advance = float(body[-1, 0] - body[0, 0])
    return Seed002Walk(t=t, dt=h, body1=body[:n], body1_acc=body_acc,
                       ankle_left=ankle[Side.LEFT][:n], ankle_right=ankle[Side.RIGHT][:n],
                       pitch_left=pitch[Side.LEFT][:n], pitch_right=pitch[Side.RIGHT][:n],
                       ground_ankle_left=ground[Side.LEFT][:n],
                       ground_ankle_right=ground[Side.RIGHT][:n],
                       knee_left=knees[Side.LEFT][:n], knee_right=knees[Side.RIGHT][:n],
                       contact_left=sched.contact_left[:n], contact_right=sched.contact_right[:n],
                       mode=mode[:n], swing_side=tuple(swing[:n]), zmp_plan=zmp[:n],
                       zmp_point_left=point[Side.LEFT][:n], zmp_point_right=point[Side.RIGHT][:n],
                       others=others_full[:n], others_acc=others_acc,
                       sole_left=abc_points(fine.foot.heel, fine.foot.toe, fine.foot.inner,
                                            fine.foot.outer, left=True),
                       sole_right=abc_points(fine.foot.heel, fine.foot.toe, fine.foot.inner,
                                             fine.foot.outer, left=False),
                       advance=advance, layout=layout)


def _held_anchor(xy: Array, on: BoolArray) -> Array:
    """Ankle xy of a foot, held at its last foothold while it swings (the next one before)."""
    idx = np.arange(len(on))
    last_on = np.maximum.accumulate(np.where(on, idx, -1))
    next_on = np.minimum.accumulate(np.where(on, idx, len(on))[::-1])[::-1]
    return xy[np.where(last_on >= 0, last_on, next_on)]


# --------------------------------------------------------------------------------------
# The periodic linear solution (eqs. 25, 26, 31, 32)


@dataclass(frozen=True, eq=False)
class PeriodicSolution:
    """Periodic solution of ``Z a'' - g a = alpha`` on one period (arrays (N,) or (N, M))."""

    position: Array
    """a(t) [m]."""
    velocity: Array
    """a'(t) [m/s] (spectral derivative)."""
    acceleration: Array
    """a''(t) [m/s^2] (spectral derivative)."""
    n_harmonics: int
    """Harmonics kept (k = 0..n_harmonics)."""


def harmonic_gain(k: ArrayLike, period: float, height: float, gravity: float = 9.81) -> Array:
    """Eq. 31 corrected: ``A_k / a_k = -1 / (g + Z (k w)^2)``, ``w = 2 pi / T`` [m per m/s^2]."""
    w = 2.0 * np.pi / period
    kw = np.asarray(k, dtype=float) * w
    return np.asarray(-1.0 / (gravity + height * kw * kw), dtype=float)


def periodic_solve(alpha: ArrayLike, dt: float, height: float, gravity: float = 9.81,
                   n_harmonics: int = 1000) -> PeriodicSolution:
    """The periodic solution of ``Z a'' - g a = alpha(t)`` by FFT (seed 002 eqs. 31, 32).

    Parameters
    ----------
    alpha
        (N,) or (N, M) right-hand side sampled at ``k dt`` over one period ``T = N dt``
        [m^2/s^2].
    dt
        Sampling time [s].
    height
        Z, the constant height of the balance weight above the ground [m] (> 0).
    gravity
        g [m/s^2].
    n_harmonics
        N of eqs. 31 and 32: harmonics above it are dropped (at most N // 2).

    Returns
    -------
    The solution and its spectral first and second derivatives. With every harmonic kept
    it satisfies the sampled equation to rounding; with fewer it satisfies it for the
    band-limited ``alpha`` (harmonics 0..n_harmonics).

    """
    a = np.asarray(alpha, dtype=float)
    n = a.shape[0]
    if n < 2:
        raise ValueError(f"alpha needs at least 2 samples; got {n}")
    if not (height > 0.0 and dt > 0.0 and gravity > 0.0):
        raise ValueError(f"height, dt and gravity must be > 0; got {height!r}, {dt!r}, "
                         f"{gravity!r}")
    if not (1 <= n_harmonics <= n // 2):
        raise ValueError(f"n_harmonics must be in [1, {n // 2}] for {n} samples; got "
                         f"{n_harmonics!r}")
    period = n * dt
    spectrum = np.fft.rfft(a, axis=0)
    k = np.arange(spectrum.shape[0])
    gain = harmonic_gain(k, period, height, gravity)
    gain[k > n_harmonics] = 0.0
    shape = (-1,) + (1,) * (a.ndim - 1)
    coeff = spectrum * gain.reshape(shape)
    iw = (1j * 2.0 * np.pi / period * k).reshape(shape)
    pos = np.fft.irfft(coeff, n=n, axis=0)
    vel = np.fft.irfft(coeff * iw, n=n, axis=0)
    acc = np.fft.irfft(coeff * iw * iw, n=n, axis=0)
    return PeriodicSolution(position=pos, velocity=vel, acceleration=acc,
                            n_harmonics=int(n_harmonics))


def fourier_coefficients(alpha: ArrayLike, n_harmonics: int) -> tuple[Array, Array]:
    """``(a_k, b_k)``, k = 0..n_harmonics, of eq. 32 for one period of samples ``alpha``.

    ``alpha(t) = a_0 / 2 + sum a_k cos(k w t) + b_k sin(k w t)``.
    """
    a = np.asarray(alpha, dtype=float)
    n = len(a)
    c = np.fft.rfft(a)[: n_harmonics + 1]
    return 2.0 * c.real / n, -2.0 * c.imag / n


# --------------------------------------------------------------------------------------
# The iteration (section 4.1, Fig. 9)


@dataclass(frozen=True, eq=False)
class FftTrunkResult:
    """Balance-weight motion from the FFT iteration and its convergence."""

    walk: Seed002Walk
    """The prescribed motion and plan."""
    balance: Array
    """(N, 2) balance weight (x_T, y_T) relative to body 1 [m] (Fig. 8)."""
    balance_height: Array
    """(N,) z_T relative to body 1 [m]: pivot + sqrt(r^2 - x_T^2 - y_T^2)."""
    balance_world: Array
    """(N, 3) balance weight in the world [m]."""
    balance_acc: Array
    """(N, 3) its acceleration in the world [m/s^2]."""
    zmp: Array
    """(N, 2) multi-mass ZMP (eqs. 20, 21) of the final motion [m]."""
    zmp_used: Array
    """(N, 2) ZMP put into alpha', beta' in the last solve (plan minus summed errors) [m]."""
    max_error: Array
    """(iterations,) largest |ZMP - plan| over both axes after each solve [m] (Fig. 9)."""
    rms_error: Array
    """(iterations,) RMS over samples of the ZMP error's length after each solve [m]."""
    n_harmonics: int
    """Harmonics kept."""
    tolerance: float
    """Tolerance epsilon on the largest ZMP error [m]."""
    linear_height: float
    """Z, the balance weight's height above the ground held in eqs. 25, 26 [m]."""
    elapsed_s: float
    """Wall time of the iteration [s]."""
    positions: Array = field(repr=False)
    """(N, 9, 3) every point mass, balance weight last [m]."""
    accelerations: Array = field(repr=False)
    """(N, 9, 3) their accelerations [m/s^2]."""

    @property
    def iterations(self) -> int:
        """Number of solves."""
        return len(self.max_error)

    @property
    def converged(self) -> bool:
        """The last largest error is within the tolerance."""
        return bool(self.max_error[-1] <= self.tolerance)


def _alpha(walk: Seed002Walk, zmp: Array, height: float, gravity: float) -> Array:
    """alpha', beta' (N, 2) of eqs. 25, 26 for the ZMP ``zmp`` (N, 2)."""
    masses = walk.layout.masses()
    m_others, m_t = masses[:-1], masses[-1]
    p, a = walk.others, walk.others_acc
    vert = (a[..., 2] + gravity)[..., None]  # (N, 8, 1)
    moment = (m_others[None, :, None] * (vert * (p[..., :2] - zmp[:, None, :])
                                         - a[..., :2] * p[..., 2:3])).sum(axis=1)
    q, qa = walk.body1[:, :2], walk.body1_acc[:, :2]
    return np.asarray(gravity * (q - zmp) - height * qa + moment / m_t, dtype=float)


def balance_height(balance: Array, velocity: Array, acceleration: Array,
                   layout: Seed002Masses) -> tuple[Array, Array]:
    """Height of the balance weight above body 1 and its second derivative.

    ``z = pivot + s``, ``s = sqrt(r^2 - x^2 - y^2)``;
    ``z'' = -(|v|^2 + p . a) / s - (p . v)^2 / s^3`` with p, v, a the (x, y) position,
    velocity and acceleration (N, 2). Raises ``ValueError`` where the pendulum cannot reach.
    """
    r = layout.pendulum_radius
    rho2 = np.sum(balance**2, axis=1)
    if np.any(rho2 >= r * r):
        k = int(np.argmax(rho2))
        raise ValueError(f"the balance weight needs a horizontal excursion of "
                         f"{np.sqrt(rho2[k]):.3f} m at sample {k}, beyond the pendulum radius "
                         f"{r:.3f} m")
    s = np.sqrt(r * r - rho2)
    pv = np.sum(balance * velocity, axis=1)
    acc = -(np.sum(velocity**2, axis=1) + np.sum(balance * acceleration, axis=1)) / s \
        - pv**2 / s**3
    return layout.pivot_height + s, acc


def plan_trunk(walk: Seed002Walk, n_harmonics: int = 1000, tolerance: float = 1e-4,
               max_iterations: int = 20, gravity: float = 9.81) -> FftTrunkResult:
    """Balance-weight trajectory by the FFT iteration of section 4.1 (Fig. 9).

    Parameters
    ----------
    walk
        The prescribed motion and plan, from :func:`seed002_walk`.
    n_harmonics
        Harmonics of eqs. 31, 32 (the paper: 1,000 or more).
    tolerance
        epsilon: stop when the largest multi-mass ZMP error is at most this [m].
    max_iterations
        Give up after this many solves (the result then has ``converged`` False).
    gravity
        g [m/s^2].

    """
    if not (tolerance > 0.0 and max_iterations >= 1):
        raise ValueError(f"tolerance must be > 0 and max_iterations >= 1; got {tolerance!r}, "
                         f"{max_iterations!r}")
    start = time.perf_counter()
    layout = walk.layout
    z_lin = layout.body1_height + layout.upright_height
    masses = layout.masses()
    used = walk.zmp_plan.copy()
    max_err: list[float] = []
    rms_err: list[float] = []
    for _ in range(max_iterations):
        last_used = used
        sol = periodic_solve(_alpha(walk, used, z_lin, gravity), walk.dt, z_lin, gravity,
                             n_harmonics)
        zb, zb_acc = balance_height(sol.position, sol.velocity, sol.acceleration, layout)
        world = np.column_stack([walk.body1[:, :2] + sol.position,
                                 walk.body1[:, 2] + zb])
        world_acc = np.column_stack([walk.body1_acc[:, :2] + sol.acceleration,
                                     walk.body1_acc[:, 2] + zb_acc])
        positions = np.concatenate([walk.others, world[:, None, :]], axis=1)
        accelerations = np.concatenate([walk.others_acc, world_acc[:, None, :]], axis=1)
        zmp = multimass_zmp(masses, positions, accelerations, gravity)
        error = zmp - walk.zmp_plan
        max_err.append(float(np.abs(error).max()))
        rms_err.append(float(np.sqrt(np.mean(np.sum(error**2, axis=1)))))
        if max_err[-1] <= tolerance:
            break
        used = used - error
    return FftTrunkResult(walk=walk, balance=sol.position, balance_height=zb,
                          balance_world=world, balance_acc=world_acc, zmp=zmp, zmp_used=last_used,
                          max_error=np.array(max_err), rms_error=np.array(rms_err),
                          n_harmonics=int(n_harmonics), tolerance=float(tolerance),
                          linear_height=float(z_lin), elapsed_s=time.perf_counter() - start,
                          positions=positions, accelerations=accelerations)


# --------------------------------------------------------------------------------------
# The feet's contact wrenches (input of eqs. 27, 28)


@dataclass(frozen=True, eq=False)
class SoleWrenches:
    """Each foot's contact wrench (ground on foot) over the planned motion.

    Moments are about the ``ground_ankle_*`` points of the walk (the ankle of the foot flat
    on its foothold), where :func:`optgait.contact.three_point_forces` expects them.
    """

    force_left: Array
    """(N, 3) force on the left foot [N]."""
    moment_left: Array
    """(N, 3) moment on the left foot about its ground ankle point [N m]."""
    force_right: Array
    """(N, 3) force on the right foot [N]."""
    moment_right: Array
    """(N, 3) moment on the right foot about its ankle [N m]."""
    active_left: BoolArray
    """(N, 3) which of the left points A, B, C touch the ground."""
    active_right: BoolArray
    """(N, 3) which of the right points touch."""


def sole_wrenches(result: FftTrunkResult, gravity: float = 9.81) -> SoleWrenches:
    """The feet's contact wrenches of the planned motion.

    :func:`split_wrench` of the total wrench of all its point masses.
    """
    force, moment = point_mass_wrench(result.walk.layout.masses(), result.positions,
                                      result.accelerations, gravity)
    return split_wrench(result.walk, force, moment)


def split_wrench(walk: Seed002Walk, force: Array, moment: Array) -> SoleWrenches:
    """Split a total contact wrench between the feet's sole points.

    ``force`` and ``moment`` (N, 3) are the ground's total force on the robot [N] and its
    moment about the world origin [N m], per sample of ``walk``.

    The points touching the ground follow the modes of Fig. 2 and section 5: a flat foot
    touches with A, B and C; the kicking foot (mode 1) with B and C only, rotating about them;
    the landing foot (mode 3) with A only; the swinging foot (mode 2) not at all. The normal
    forces are the minimum-norm split of the total normal force and horizontal moments
    (eqs. 20, 21's wrench, :func:`optgait.zmp.point_mass_wrench`) among the touching points;
    the tangential force is shared in proportion to the feet's normal forces. In single
    support the split is exact (three points, three equations); in double support the
    minimum-norm rule stands in for the rigid-ground reactions of the paper's DADS model and
    can ask a point to pull where another split would not.
    """
    n = len(walk.t)
    if np.shape(force) != (n, 3) or np.shape(moment) != (n, 3):
        raise ValueError(f"force and moment must be ({n}, 3) for this walk; got "
                         f"{np.shape(force)} and {np.shape(moment)}")
    b, c = Side.LEFT, Side.RIGHT
    active = {side: np.zeros((n, 3), dtype=bool) for side in Side}
    flat = {b: walk.contact_left, c: walk.contact_right}
    swinging = np.array([s is not None for s in walk.swing_side])
    for side in Side:
        is_swing = swinging & np.array([s is side for s in walk.swing_side])
        active[side][:] = flat[side][:, None]
        active[side][is_swing & (walk.mode == 1), 0] = False       # kick: B, C
        active[side][is_swing & (walk.mode == 3), 1:] = False      # landing: A
        active[side][is_swing & (walk.mode == 2)] = False
    ankles = {b: walk.ground_ankle_left, c: walk.ground_ankle_right}
    soles = {b: walk.sole_left, c: walk.sole_right}
    world = np.concatenate([ankles[s][:, None, :2] + soles[s][None, :, :] for s in Side], axis=1)
    mask = np.concatenate([active[b], active[c]], axis=1).astype(float)  # (N, 6)
    rows = np.stack([np.ones((n, 6)), world[..., 1], -world[..., 0]], axis=1) * mask[:, None, :]
    rhs = np.column_stack([force[:, 2], moment[:, 0], moment[:, 1]])
    gram = rows @ np.transpose(rows, (0, 2, 1))
    normal = np.einsum("nij,ni->nj", rows, np.linalg.solve(gram, rhs[..., None])[..., 0])
    out = {}
    total = normal.sum(axis=1)
    for i, side in enumerate(Side):
        fn = normal[:, 3 * i: 3 * i + 3]
        share = np.divide(fn.sum(axis=1), total, out=np.zeros(n), where=total != 0.0)
        out[side] = point_wrench(soles[side], ankles[side], fn, share[:, None] * force[:, :2])
    return SoleWrenches(force_left=out[b][0], moment_left=out[b][1], force_right=out[c][0],
                        moment_right=out[c][1], active_left=active[b], active_right=active[c])
