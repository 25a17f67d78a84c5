"""Seed 001 (Park and Kwon) swing ankle: heel-off, toe-off, swing and landing (eqs. 15-19).

One swing of one foot, in the time since the start of its step ``tau`` (0 <= tau < T):

=================  ======================================  =================================
``0 .. t_p``       flat on the ground                       phi = 0
``t_p .. t_d``     heel-off: the foot rolls about its toe   phi: 0 -> phi_take (cubic, eq. 17)
``t_d .. T - t_c`` swing (toe-off at t_d)                   phi: phi_take -> -phi_land
``T - t_c .. T-t_p`` landing: rolls about its heel          phi: -phi_land -> 0
``T - t_p .. T``   flat on the ground                       phi = 0
=================  ======================================  =================================

The paper's angle ``phi`` is positive with the heel up (toes down). The ankle sits ``l_n``
above the sole, ``l_f`` behind the toe and ``l_b`` ahead of the heel. Three readings of
eqs. 18 and 19 (:class:`AnkleVariant`):

- ``PUBLISHED``: as printed, with phi of eq. 17 in every piece and the swing ending at 2 B.
  The landing pieces do not meet the swing or the flat foot (measured by
  :func:`ankle_defects`), and 2 B is half the stride the footholds of eq. 1 need.
- ``FROM_HEEL_STRIKE``: as printed, but reading phi in the landing pieces as the rotation
  since heel strike, phi_land + phi(t) in [0, phi_land]; continuous, yet not a roll about the
  heel, so the heel leaves or enters the ground while it should rest on it.
- ``CONSISTENT``: rigid rolls about the toe (heel-off) and the heel (landing) and the stride of
  the footholds (4 B in the periodic walk); continuous in position and velocity, the sole
  never below the ground.

:func:`ankle_trajectory` gives the consistent trajectory of both feet of a
:class:`~optgait.problem.GaitProblem`, on the footholds and contact phases of
:func:`optgait.schedule.build_schedule`, for the whole-body IK.
"""

from __future__ import annotations

import enum
import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from optgait.patterns.human_like import HumanLikeParams, one_sided
from optgait.problem import GaitProblem, Side, ZmpReference
from optgait.schedule import Foothold, build_schedule

Array = NDArray[np.float64]

DEFAULT_ANGLE = math.radians(15.0)
"""Toe-off and landing foot rotation of section IV (phi_take = phi_land = 15 deg) [rad]."""


class AnkleVariant(str, enum.Enum):
    """Which reading of eqs. 18 and 19 to evaluate (see the module docstring)."""

    PUBLISHED = "published"
    """As printed: eq. 17's phi in every piece, the swing ends at 2 B."""
    FROM_HEEL_STRIKE = "from_heel_strike"
    """As printed, with the landing angle counted from heel strike (phi_land + phi)."""
    CONSISTENT = "consistent"
    """Rolls about toe and heel, the stride of the footholds."""


@dataclass(frozen=True)
class SwingShape:
    """Geometry and timing of one swing (paper symbols in brackets).

    Attributes:
        period: [T] step period [s].
        t_p: [t_p] heel-off time after the step start [s].
        t_d: [t_d] toe-off time [s].
        t_c: [t_c] heel strike comes t_c before the step end [s].
        l_n: [l_n] ankle height above the sole [m].
        l_f: [l_f] ankle to toe [m].
        l_b: [l_b] ankle to heel [m].
        h_0: [h_0] largest ankle height above the ground, at t_m = (T + t_d - t_c) / 2 [m].
        phi_take: [phi_take] rotation at toe-off, heel up [rad].
        phi_land: [phi_land] rotation at heel strike, toes up (a positive number) [rad].
        stride: horizontal ankle travel of the swing [m]: 2 B as printed, 4 B (twice the
            step length) for the footholds of eq. 1.

    """

    period: float
    t_p: float
    t_d: float
    t_c: float
    l_n: float
    l_f: float
    l_b: float
    h_0: float
    phi_take: float
    phi_land: float
    stride: float

    def __post_init__(self) -> None:
        if not 0.0 <= self.t_p < min(self.t_d, self.t_c):
            raise ValueError(f"heel-off t_p = {self.t_p:g} s must be in [0, min(t_d, t_c)) = "
                             f"[0, {min(self.t_d, self.t_c):g}) s")
        if not self.t_d + self.t_c < self.period:
            raise ValueError("the swing needs t_d + t_c < T")

    @property
    def omega_r(self) -> float:
        """omega_r = pi / (T - t_d - t_c) of eqs. 18 and 19 [rad/s]."""
        return math.pi / (self.period - self.t_d - self.t_c)

    @property
    def x_take(self) -> float:
        """Ankle advance at toe-off, l_n sin phi_take + l_f (1 - cos phi_take) [m]."""
        return self.l_n * math.sin(self.phi_take) + self.l_f * (1.0 - math.cos(self.phi_take))

    @property
    def z_take(self) -> float:
        """Ankle height at toe-off, l_n cos phi_take + l_f sin phi_take [m]."""
        return self.l_n * math.cos(self.phi_take) + self.l_f * math.sin(self.phi_take)

    @property
    def x_land(self) -> float:
        """Ankle distance behind its foothold at heel strike [m]."""
        return self.l_n * math.sin(self.phi_land) + self.l_b * (1.0 - math.cos(self.phi_land))

    @property
    def z_land(self) -> float:
        """Ankle height at heel strike, l_n cos phi_land + l_b sin phi_land [m]."""
        return self.l_n * math.cos(self.phi_land) + self.l_b * math.sin(self.phi_land)

    def boundaries(self) -> dict[str, float]:
        """Phase changes of eqs. 17-19 in the step's time [s]."""
        t_m = 0.5 * (self.period + self.t_d - self.t_c)
        return {"t_p": self.t_p, "t_d": self.t_d, "t_m": t_m,
                "T_minus_t_c": self.period - self.t_c, "T_minus_t_p": self.period - self.t_p}


def shape_from_params(params: HumanLikeParams, variant: AnkleVariant) -> SwingShape:
    """The swing of the paper's periodic walk: stride 2 B as printed, 4 B when consistent."""
    stride = (4.0 if variant is AnkleVariant.CONSISTENT else 2.0) * params.b
    return SwingShape(period=params.period, t_p=params.t_p, t_d=params.t_d, t_c=params.t_c,
                      l_n=params.l_n, l_f=params.l_f, l_b=params.l_b, h_0=params.h_0,
                      phi_take=params.phi_take, phi_land=params.phi_land, stride=stride)


def _cubic(s: Array, length: float, start: float, end: float) -> tuple[Array, Array]:
    """Eq. 16: value and rate of the rest-to-rest cubic from ``start`` to ``end``."""
    u = s / length
    d = end - start
    return start + d * (3.0 * u**2 - 2.0 * u**3), d * 6.0 * u * (1.0 - u) / length


def pitch(shape: SwingShape, tau: ArrayLike) -> tuple[Array, Array]:
    """Eq. 17: the paper's phi (heel up positive) and its rate [rad, rad/s] at ``tau`` [s]."""
    return _pitch(shape, np.asarray(tau, dtype=float))


def _pitch(shape: SwingShape, tau: Array) -> tuple[Array, Array]:
    sh = shape
    t_land, t_flat = sh.period - sh.t_c, sh.period - sh.t_p
    phi = np.zeros_like(tau)
    rate = np.zeros_like(tau)
    for lo, hi, a, b in ((sh.t_p, sh.t_d, 0.0, sh.phi_take),
                         (sh.t_d, t_land, sh.phi_take, -sh.phi_land),
                         (t_land, t_flat, -sh.phi_land, 0.0)):
        m = (tau >= lo) & (tau < hi)
        phi[m], rate[m] = _cubic(tau[m] - lo, hi - lo, a, b)
    return phi, rate


def swing(shape: SwingShape, times: ArrayLike,
          variant: AnkleVariant = AnkleVariant.CONSISTENT) -> dict[str, Array]:
    """Eqs. 17-19: ankle position, angle and their rates at the step times ``times`` [s].

    Returns ``x`` (horizontal travel from the lift-off foothold), ``z`` (height above the
    ground), ``phi`` (paper sign, heel up positive) [m, rad] and ``vx``, ``vz``, ``rate``
    [m/s, rad/s]. Times outside [0, T) are clipped: before the step the foot stands at
    x = 0, after it at the stride.
    """
    sh = shape
    variant = AnkleVariant(variant)
    tau: Array = np.clip(np.asarray(times, dtype=np.float64), 0.0, sh.period)
    phi, rate = _pitch(sh, tau)
    x = np.zeros_like(tau)
    z = np.full_like(tau, sh.l_n)
    vx = np.zeros_like(tau)
    vz = np.zeros_like(tau)
    t_land, t_flat = sh.period - sh.t_c, sh.period - sh.t_p
    t_m = 0.5 * (sh.period + sh.t_d - sh.t_c)
    w = sh.omega_r
    c, s = np.cos(phi), np.sin(phi)
    # Heel-off: roll about the toe tip (eqs. 18, 19, second rows).
    m = (tau >= sh.t_p) & (tau < sh.t_d)
    x[m] = sh.l_n * s[m] + sh.l_f * (1.0 - c[m])
    z[m] = sh.l_n * c[m] + sh.l_f * s[m]
    vx[m] = (sh.l_n * c[m] + sh.l_f * s[m]) * rate[m]
    vz[m] = (-sh.l_n * s[m] + sh.l_f * c[m]) * rate[m]
    # Swing: cosine blends with zero end velocities; the height peaks at t_m.
    stride = sh.stride
    big_m = 0.5 * (stride - sh.x_take - sh.x_land)
    n_up, q_down = 0.5 * (sh.h_0 - sh.z_take), 0.5 * (sh.h_0 - sh.z_land)
    m = (tau >= sh.t_d) & (tau < t_land)
    u = tau[m] - sh.t_d
    x[m] = sh.x_take + big_m * (1.0 - np.cos(w * u))
    vx[m] = big_m * w * np.sin(w * u)
    up = tau[m] < t_m
    base = np.where(up, sh.z_take, sh.z_land)
    amp = np.where(up, n_up, q_down)
    z[m] = base + amp * (1.0 - np.cos(2.0 * w * u))
    vz[m] = amp * 2.0 * w * np.sin(2.0 * w * u)
    # Landing (eqs. 18, 19, fourth rows).
    m = (tau >= t_land) & (tau < t_flat)
    if variant is AnkleVariant.CONSISTENT:
        # Roll about the heel: phi <= 0 here, the ankle is l_b ahead of and l_n above it.
        x[m] = stride + sh.l_n * s[m] - sh.l_b * (1.0 - c[m])
        z[m] = sh.l_n * c[m] - sh.l_b * s[m]
        vx[m] = (sh.l_n * c[m] - sh.l_b * s[m]) * rate[m]
        vz[m] = (-sh.l_n * s[m] - sh.l_b * c[m]) * rate[m]
    else:
        ang = phi[m] + sh.phi_land if variant is AnkleVariant.FROM_HEEL_STRIKE else phi[m]
        ca, sa = np.cos(ang), np.sin(ang)
        x[m] = stride - sh.x_land + sh.l_n * sa + sh.l_b * (1.0 - ca)
        z[m] = sh.z_land - (sh.l_n * (ca - 1.0) + sh.l_b * sa)
        vx[m] = (sh.l_n * ca + sh.l_b * sa) * rate[m]
        vz[m] = (sh.l_n * sa - sh.l_b * ca) * rate[m]
    m = tau >= t_flat
    x[m] = stride
    return {"x": x, "z": z, "phi": phi, "vx": vx, "vz": vz, "rate": rate}


def sole_heights(shape: SwingShape, z: ArrayLike, phi: ArrayLike) -> tuple[Array, Array]:
    """Heights of the toe tip and the heel above the ground [m].

    For ankle height ``z`` [m] and paper angle ``phi`` [rad] (heel up positive):
    z - l_f sin phi - l_n cos phi and z + l_b sin phi - l_n cos phi.
    """
    zz, pp = np.asarray(z, dtype=float), np.asarray(phi, dtype=float)
    c, s = np.cos(pp), np.sin(pp)
    return zz - shape.l_f * s - shape.l_n * c, zz + shape.l_b * s - shape.l_n * c


def ankle_defects(shape: SwingShape, variant: AnkleVariant = AnkleVariant.CONSISTENT,
                  dt: float = 1e-4) -> dict[str, float]:
    """Measure one swing: jumps at the phase changes, ground penetration and contact gaps.

    Jumps (right minus left limits, one-sided cubic extrapolation of samples ``dt`` apart)
    of x, z, phi and their rates at t_p, t_d, t_m, T - t_c and T - t_p; the lowest toe and
    heel heights over the step (negative: below the ground); the largest height of the
    rolling point while it should rest on the ground (the toe during heel-off, the heel
    during landing, the sole while flat); and the final x (the ankle's travel) [m].
    """
    sh = shape
    variant = AnkleVariant(variant)
    out: dict[str, float] = {}
    for label, b in sh.boundaries().items():
        for key, unit in (("x", "m"), ("z", "m"), ("phi", "rad")):
            def f(tt: NDArray[np.float64], key: str = key) -> NDArray[np.float64]:
                return swing(sh, tt, variant)[key]

            left, right = one_sided(f, b, -1.0, dt), one_sided(f, b, 1.0, dt)
            out[f"{key}_jump_at_{label}_{unit}"] = right[0] - left[0]
            out[f"{key}_rate_jump_at_{label}_{unit}_per_s"] = right[1] - left[1]
    tau = np.arange(0.0, sh.period, dt)
    path = swing(sh, tau, variant)
    toe, heel = sole_heights(sh, path["z"], path["phi"])
    out["toe_min_height_m"] = float(toe.min())
    out["heel_min_height_m"] = float(heel.min())
    heel_off = (tau >= sh.t_p) & (tau < sh.t_d)
    landing = (tau >= sh.period - sh.t_c) & (tau < sh.period - sh.t_p)
    flat = (tau < sh.t_p) | (tau >= sh.period - sh.t_p)
    out["toe_gap_heel_off_max_m"] = float(np.max(np.abs(toe[heel_off]))) if heel_off.any() \
        else 0.0
    out["heel_gap_landing_max_m"] = float(np.max(np.abs(heel[landing])))
    out["sole_gap_flat_max_m"] = float(np.max(np.abs(np.minimum(toe, heel)[flat])))
    out["final_x_m"] = float(swing(sh, np.array([sh.period]), variant)["x"][0])
    return out


# --------------------------------------------------------------------------------------
# Both feet of a gait problem


@dataclass(frozen=True)
class AnkleTrajectory:
    """Ankle positions and pitch of both feet on a time grid (N samples).

    Pitch convention: the right-handed rotation of the foot about the world y axis (left),
    so **positive pitch puts the toes down** (heel up; the foot's x axis tilted towards -z).
    It is the paper's phi, and the convention of ``optgait.wholebody.ik.rotation_y`` and of
    Pinocchio: the ankle frame's orientation in the world is ``R_y(pitch)`` (see
    :meth:`rotation`). Toe-off therefore has positive pitch, heel strike negative pitch.
    """

    t: Array
    """(N,) sample times [s]."""
    position_left: Array
    """(N, 3) left ankle joint centre [m] (z = foot.ankle_height when flat on the ground)."""
    position_right: Array
    """(N, 3) right ankle joint centre [m]."""
    pitch_left: Array
    """(N,) left foot pitch about +y, toes down positive [rad]."""
    pitch_right: Array
    """(N,) right foot pitch about +y, toes down positive [rad]."""
    velocity_left: Array
    """(N, 3) left ankle velocity [m/s]."""
    velocity_right: Array
    """(N, 3) right ankle velocity [m/s]."""
    pitch_rate_left: Array
    """(N,) left pitch rate [rad/s]."""
    pitch_rate_right: Array
    """(N,) right pitch rate [rad/s]."""

    def position(self, side: Side) -> Array:
        """Ankle positions of one foot (N, 3) [m]."""
        return self.position_left if side is Side.LEFT else self.position_right

    def pitch(self, side: Side) -> Array:
        """Pitch of one foot (N,), toes down positive [rad]."""
        return self.pitch_left if side is Side.LEFT else self.pitch_right

    def velocity(self, side: Side) -> Array:
        """Ankle velocities of one foot (N, 3) [m/s]."""
        return self.velocity_left if side is Side.LEFT else self.velocity_right

    def pitch_rate(self, side: Side) -> Array:
        """Pitch rate of one foot (N,) [rad/s]."""
        return self.pitch_rate_left if side is Side.LEFT else self.pitch_rate_right

    def rotation(self, side: Side) -> Array:
        """(N, 3, 3) orientation of the ankle frame in the world: R_y(pitch)."""
        p = self.pitch(side)
        c, s = np.cos(p), np.sin(p)
        rot = np.zeros((len(p), 3, 3))
        rot[:, 0, 0], rot[:, 0, 2] = c, s
        rot[:, 1, 1] = 1.0
        rot[:, 2, 0], rot[:, 2, 2] = -s, c
        return rot


def problem_shape(problem: GaitProblem, stride: float, heel_off: float | None = None,
                  takeoff_angle: float = DEFAULT_ANGLE,
                  landing_angle: float = DEFAULT_ANGLE) -> SwingShape:
    """The swing of a problem's step: foot, timing and ``stride`` [m] from the problem.

    ``h_0`` is ``foot.ankle_height + gait.swing_height``; the heel-off time t_p defaults to
    half of min(t_d, t_c) (seed 001 does not give it).
    """
    gait, foot = problem.gait, problem.foot
    t_p = 0.5 * min(gait.takeoff, gait.landing) if heel_off is None else heel_off
    return SwingShape(period=gait.step_period, t_p=t_p, t_d=gait.takeoff, t_c=gait.landing,
                      l_n=foot.ankle_height, l_f=foot.toe, l_b=foot.heel,
                      h_0=foot.ankle_height + gait.swing_height, phi_take=takeoff_angle,
                      phi_land=landing_angle, stride=stride)


def ankle_trajectory(problem: GaitProblem, t: ArrayLike, *, heel_off: float | None = None,
                     takeoff_angle: float = DEFAULT_ANGLE,
                     landing_angle: float = DEFAULT_ANGLE) -> AnkleTrajectory:
    """Seed 001 swing ankles (consistent variant of eqs. 17-19) of both feet at times ``t``.

    Footholds and contact phases are those of :func:`optgait.schedule.build_schedule`: a foot
    leaves its foothold at the schedule's lift-off (toe-off, t_d into the step) and lands on
    the next one at the schedule's touchdown (heel strike, t_c before the step end). In
    contact it may be pitched: from ``heel_off`` [s after the step start, default
    min(t_d, t_c) / 2] until toe-off it rolls about its toe tip, from heel strike until
    ``heel_off`` before the step end about its heel. Elsewhere in contact it is flat at
    z = ``foot.ankle_height``. Lateral motion between footholds (none in straight walks)
    follows the cosine blend of the x swing. Angles [rad] are positive magnitudes: toe-off
    reaches pitch +``takeoff_angle`` (toes down), heel strike -``landing_angle`` (toes up);
    the pitch convention is that of :class:`AnkleTrajectory`.

    Raises:
        ValueError: the problem's ``objective.zmp_reference`` is not ``human_like``, the
            landing time is 0, or ``heel_off`` is not in [0, min(t_d, t_c)).

    """
    if problem.objective.zmp_reference is not ZmpReference.HUMAN_LIKE:
        raise ValueError(f"objective.zmp_reference is "
                         f"{problem.objective.zmp_reference.value!r}: the seed 001 ankle "
                         f"trajectory needs 'human_like'")
    if problem.gait.landing <= 0.0:
        raise ValueError("gait.landing must be > 0 s for the seed 001 landing roll")
    times = np.atleast_1d(np.asarray(t, dtype=float))
    schedule = build_schedule(problem)
    gait, foot = problem.gait, problem.foot
    out: dict[Side, tuple[Array, Array, Array, Array]] = {}
    for side in Side:
        holds = [fh for fh in schedule.footholds if fh.side is side]
        pos = np.empty((len(times), 3))
        vel = np.zeros((len(times), 3))
        ptc = np.zeros(len(times))
        rate = np.zeros(len(times))
        first = holds[0]
        pos[:] = (first.position[0], first.position[1], foot.ankle_height)
        for before, after in itertools.pairwise(holds):
            t_step = before.t_off - gait.takeoff
            shape = problem_shape(problem, after.position[0] - before.position[0], heel_off,
                                  takeoff_angle, landing_angle)
            m = times >= t_step + shape.t_p
            if not m.any():
                continue
            path = swing(shape, times[m] - t_step, AnkleVariant.CONSISTENT)
            dy = after.position[1] - before.position[1]
            y, vy = _lateral(shape, times[m] - t_step, dy)
            pos[m] = np.column_stack([before.position[0] + path["x"],
                                      before.position[1] + y, path["z"]])
            vel[m] = np.column_stack([path["vx"], vy, path["vz"]])
            ptc[m], rate[m] = path["phi"], path["rate"]
        out[side] = (pos, vel, ptc, rate)
    left, right = out[Side.LEFT], out[Side.RIGHT]
    return AnkleTrajectory(t=times, position_left=left[0], position_right=right[0],
                           pitch_left=left[2], pitch_right=right[2], velocity_left=left[1],
                           velocity_right=right[1], pitch_rate_left=left[3],
                           pitch_rate_right=right[3])


def _lateral(shape: SwingShape, tau: Array, dy: float) -> tuple[Array, Array]:
    """Y offset and rate: 0 until toe-off, ``dy`` from heel strike, cosine blend between."""
    u = np.clip(tau - shape.t_d, 0.0, shape.period - shape.t_d - shape.t_c)
    w = shape.omega_r
    inside = (tau >= shape.t_d) & (tau < shape.period - shape.t_c)
    return 0.5 * dy * (1.0 - np.cos(w * u)), np.where(inside, 0.5 * dy * w * np.sin(w * u), 0.0)


def phase_times(problem: GaitProblem, heel_off: float | None = None) -> dict[str, list[float]]:
    """Times [s] of heel-off, toe-off, mid-swing, heel strike and foot-flat of every swing.

    Toe-off and heel strike are the schedule's lift-off and touchdown times.
    """
    gait = problem.gait
    t_p = 0.5 * min(gait.takeoff, gait.landing) if heel_off is None else heel_off
    out: dict[str, list[float]] = {"heel_off": [], "toe_off": [], "mid_swing": [],
                                   "heel_strike": [], "foot_flat": []}
    holds = build_schedule(problem).footholds
    for side in Side:
        own = [fh for fh in holds if fh.side is side]
        for before, after in itertools.pairwise(own):
            _add_phase(out, before, after, gait.takeoff, gait.landing, t_p)
    return {k: sorted(v) for k, v in out.items()}


def _add_phase(out: dict[str, list[float]], before: Foothold, after: Foothold, t_d: float,
               t_c: float, t_p: float) -> None:
    out["heel_off"].append(before.t_off - t_d + t_p)
    out["toe_off"].append(before.t_off)
    out["mid_swing"].append(0.5 * (before.t_off + after.t_on))
    out["heel_strike"].append(after.t_on)
    out["foot_flat"].append(after.t_on + t_c - t_p)


def trajectory_defects(problem: GaitProblem, dt: float = 1e-4, **kwargs: float) -> dict[str, float]:
    """Defects of :func:`ankle_trajectory` over the whole motion of ``problem``.

    Largest position jump [m], velocity jump [m/s], pitch jump [rad] and pitch-rate jump
    [rad/s] over all phase changes of both feet (one-sided cubic limits of samples ``dt``
    apart); the lowest toe and heel heights above the ground [m] (negative: penetration,
    sole corners from ``problem.foot``); the largest height of the lowest sole point while
    the schedule has the foot in contact [m]; and the largest distance between the analytic
    velocity and a central difference of the position on a grid of step ``dt`` [m/s], away
    from the phase changes (where the acceleration jumps).
    ``kwargs`` go to :func:`ankle_trajectory` (``heel_off``, angles).
    """
    foot = problem.foot
    schedule = build_schedule(problem)
    worst = {"pos": 0.0, "vel": 0.0, "pitch": 0.0, "rate": 0.0}
    times = phase_times(problem, kwargs.get("heel_off"))
    for side in Side:
        for when in (v for vals in times.values() for v in vals):
            def f(tt: Array, side: Side = side) -> Array:
                tr = ankle_trajectory(problem, tt, **kwargs)
                return np.column_stack([tr.position(side), tr.pitch(side)])

            left = _limits(f, when, -1.0, dt)
            right = _limits(f, when, 1.0, dt)
            jump_v, jump_d = right[0] - left[0], right[1] - left[1]
            worst["pos"] = max(worst["pos"], float(np.max(np.abs(jump_v[:3]))))
            worst["vel"] = max(worst["vel"], float(np.max(np.abs(jump_d[:3]))))
            worst["pitch"] = max(worst["pitch"], abs(float(jump_v[3])))
            worst["rate"] = max(worst["rate"], abs(float(jump_d[3])))
    grid = np.arange(schedule.t[0], schedule.t[-1] + 0.5 * dt, dt)
    traj = ankle_trajectory(problem, grid, **kwargs)
    contact_grid = _contact_on(schedule.footholds, grid)
    out = {"pos_jump_max_m": worst["pos"], "vel_jump_max_m_per_s": worst["vel"],
           "pitch_jump_max_rad": worst["pitch"], "pitch_rate_jump_max_rad_per_s": worst["rate"]}
    toe_min = heel_min = math.inf
    gap = 0.0
    fd_err = 0.0
    changes = np.array(sorted(v for vals in times.values() for v in vals))
    idx = np.clip(np.searchsorted(changes, grid), 1, len(changes) - 1)
    near = np.minimum(np.abs(grid - changes[idx - 1]), np.abs(grid - changes[idx])) < 2.0 * dt
    smooth = ~(near[:-2] | near[1:-1] | near[2:])
    for side in Side:
        z, p = traj.position(side)[:, 2], traj.pitch(side)
        toe = z - foot.toe * np.sin(p) - foot.ankle_height * np.cos(p)
        heel = z + foot.heel * np.sin(p) - foot.ankle_height * np.cos(p)
        toe_min, heel_min = min(toe_min, float(toe.min())), min(heel_min, float(heel.min()))
        on = contact_grid[side]
        gap = max(gap, float(np.max(np.abs(np.minimum(toe, heel)[on]))))
        pos = traj.position(side)
        fd = (pos[2:] - pos[:-2]) / (2.0 * dt)
        err = np.abs(fd - traj.velocity(side)[1:-1])[smooth]
        fd_err = max(fd_err, float(np.max(err)))
    out.update({"toe_min_height_m": toe_min, "heel_min_height_m": heel_min,
                "contact_gap_max_m": gap, "velocity_fd_error_max_m_per_s": fd_err})
    return out


def _limits(f: Callable[[Array], Array], b: float, side: float,
            dt: float) -> tuple[Array, Array]:
    """One-sided value and derivative limits of every column of ``f`` at ``b``.

    The same cubic extrapolation as :func:`optgait.patterns.human_like.one_sided`, for
    (k, m) samples.
    """
    k = side * np.arange(1.0, 5.0)
    coef = np.polyfit(k, f(b + k * dt), 3)
    return coef[3], coef[2] / dt


def _contact_on(holds: tuple[Foothold, ...], t: Array) -> dict[Side, NDArray[np.bool_]]:
    """Contact flags of the schedule's footholds at arbitrary times ``t``."""
    out = {side: np.zeros(len(t), dtype=bool) for side in Side}
    for fh in holds:
        out[fh.side] |= (t >= fh.t_on) & (t <= fh.t_off)
    return out
