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
  :func:`optgait.patterns.ankle.ankle_defects`), and 2 B is half the stride the footholds
  of eq. 1 need.
- ``FROM_HEEL_STRIKE``: as printed, but reading phi in the landing pieces as the rotation
  since heel strike, phi_land + phi(t) in [0, phi_land]; continuous, yet not a roll about the
  heel, so the heel leaves or enters the ground while it should rest on it.
- ``CONSISTENT``: rigid rolls about the toe (heel-off) and the heel (landing) and the stride of
  the footholds (4 B in the periodic walk); continuous in position and velocity, the sole
  never below the ground.

:func:`foot_path` strings the swings of one foot between its footholds together: the
rolling contacts and swings of :func:`optgait.schedule.build_schedule` with
``gait.heel_toe``, and of :func:`optgait.patterns.ankle.ankle_trajectory` for the IK.
"""

from __future__ import annotations

import dataclasses
import enum
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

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


def lateral(shape: SwingShape, tau: Array, dy: float) -> tuple[Array, Array]:
    """Y offset and rate: 0 until toe-off, ``dy`` from heel strike, cosine blend between."""
    u = np.clip(tau - shape.t_d, 0.0, shape.period - shape.t_d - shape.t_c)
    w = shape.omega_r
    inside = (tau >= shape.t_d) & (tau < shape.period - shape.t_c)
    return 0.5 * dy * (1.0 - np.cos(w * u)), np.where(inside, 0.5 * dy * w * np.sin(w * u), 0.0)


class Hold(Protocol):
    """One period of contact of a foot: where it stands and when it lifts off."""

    @property
    def position(self) -> tuple[float, float]:
        """Ankle position on the ground plane (x, y) [m]."""
        ...

    @property
    def t_off(self) -> float:
        """Lift-off time [s]."""
        ...


def foot_path(holds: Sequence[Hold], times: Array, shape: SwingShape,
              ankle_height: float) -> tuple[Array, Array, Array, Array]:
    """Ankle position, velocity, pitch and pitch rate of one foot at ``times``.

    ``holds`` are the foot's footholds in time order. Each swing from one to the next is
    ``shape`` (consistent variant) with its ``stride`` replaced by the footholds' x distance;
    it starts ``shape.t_d`` before the lift-off (the step's start) so that the toe-off
    falls on the lift-off and the heel strike ``shape.t_c`` before the step's end. Lateral
    motion between footholds follows the cosine blend of :func:`lateral`. Before the first
    swing the foot stands flat at its first foothold, ``ankle_height`` above the ground.
    Returns (N, 3) [m], (N, 3) [m/s], (N,) [rad] (the paper's phi: heel up positive) and
    (N,) [rad/s].
    """
    pos = np.empty((len(times), 3))
    vel = np.zeros((len(times), 3))
    phi = np.zeros(len(times))
    rate = np.zeros(len(times))
    first = holds[0]
    pos[:] = (first.position[0], first.position[1], ankle_height)
    for before, after in itertools.pairwise(holds):
        t_step = before.t_off - shape.t_d
        one = dataclasses.replace(shape, stride=after.position[0] - before.position[0])
        m = times >= t_step + one.t_p
        if not m.any():
            continue
        path = swing(one, times[m] - t_step, AnkleVariant.CONSISTENT)
        y, vy = lateral(one, times[m] - t_step, after.position[1] - before.position[1])
        pos[m] = np.column_stack([before.position[0] + path["x"], before.position[1] + y,
                                  path["z"]])
        vel[m] = np.column_stack([path["vx"], vy, path["vz"]])
        phi[m], rate[m] = path["phi"], path["rate"]
    return pos, vel, phi, rate
