"""The two-link sagittal leg and its stability circle (seed 000).

Seed 000 (Hwang et al.) judges a step of a lower-limb exoskeleton before it starts: the CoM
follows a linear inverted pendulum (LIP) over the stance foot, the hip rides with it, and the
step is stable when the two-link inverse kinematics (IK) from the foot to the hip has a real
solution inside the joint ranges of motion at every instant. The set of hip positions with a
real IK is the annulus ``|l1 - l2| <= |hip - foot| <= l1 + l2`` (eqs. 26-27), the
"stability circle".

Conventions (sagittal plane; lengths in metres, angles in radians unless a name ends in
``_deg``):

* Positions are of the hip joint relative to the stance foot (the end of the shank, where the
  leg meets the ground or the ankle): ``x`` forward, ``z`` up.
* ``theta_hip``: hip flexion, the angle of the thigh (hip to knee) from the downward vertical,
  positive when the knee is ahead of the hip.
* ``theta_knee``: knee flexion, the angle of the shank relative to the thigh, 0 for the
  straight leg, positive when the shank folds backwards (a human knee). The "knee forward"
  IK branch has ``theta_knee >= 0`` (the knee points forward, ahead of the hip-foot line);
  the "knee backward" branch is its mirror image about that line, ``theta_knee <= 0``.

These are the conventions of :func:`optgait.check.hip_flexion` and of
:mod:`optgait.nlp.constraints.stability_circle`, and of the ranges of motion in
:class:`optgait.problem.Robot` (which are in degrees).

Forward kinematics (seed 000 eqs. 9-12, with the signs made consistent: as printed, eq. 9
drops the sign of ``cos(-pi/2 + theta_h) = +sin(theta_h)``, eq. 11 turns
``sin(theta_h - theta_k)`` into ``sin(theta_k - theta_h)``, and eqs. 10 and 12 put the knee
above the hip for ``y`` up): with ``u(a) = (sin a, -cos a)`` the unit vector at angle ``a``
from the downward vertical,

    knee - hip = l1 u(theta_hip),  foot - knee = l2 u(theta_hip - theta_knee),

so the hip relative to the foot is

    x = -l1 sin(theta_hip) - l2 sin(theta_hip - theta_knee),
    z =  l1 cos(theta_hip) + l2 cos(theta_hip - theta_knee).

Squaring and adding gives the law of cosines (the corrected eq. 15)
``d^2 = x^2 + z^2 = l1^2 + l2^2 + 2 l1 l2 cos(theta_knee)``; eq. 16-17 solve it for the knee.
(The paper's eq. 15 reads ``cos(2 theta_h - theta_k)``: its ``theta_k`` is not the relative
knee angle.) The hip angle replaces the garbled eqs. 18-25 by the angle of the foot seen from
the hip plus the angle the thigh makes with the hip-foot line (derived here, checked by
forward kinematics in ``tests/test_leg.py``). Eq. 25 takes an arcsine and so cannot return a
hip flexion beyond 90 degrees, which the crouched poses of Fig. 4(c) need (132.8 degrees at
the hip position (-0.2, 0.2) m); the ``atan2`` form here covers every quadrant.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from optgait.patterns.lip import free_motion
from optgait.problem import Robot, annulus

Array = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

KNEE_FORWARD = "knee_forward"
"""Name of the IK branch with ``theta_knee >= 0`` (a human knee)."""
KNEE_BACKWARD = "knee_backward"
"""Name of the IK branch with ``theta_knee <= 0`` (the knee bent the wrong way)."""

REACH_TOL = 1e-12
"""Slack [m] on the annulus in :func:`inverse`: rounding on the circles counts as reachable."""
ANGLE_TOL = 1e-9
"""Slack [rad] on the ranges of motion: a pose at a limit counts as inside."""

SEARCH_STEP = 1e-3
"""Scan step [m] of the correction search in :func:`precheck`."""
SEARCH_RESOLUTION = 1e-4
"""Corrections are rounded away from zero to a multiple of this [m] (0.1 mm)."""


# --------------------------------------------------------------------------------------
# Kinematics


def forward(theta_hip: float | Array, theta_knee: float | Array, l1: float,
            l2: float) -> tuple[float | Array, float | Array]:
    """Hip position relative to the foot ``(x, z)`` [m] (seed 000 eqs. 9-12, corrected).

    Args:
        theta_hip: Hip flexion [rad] from the downward vertical, positive forward.
        theta_knee: Knee flexion [rad], 0 = straight, positive for a human knee.
        l1: Thigh length, hip to knee [m].
        l2: Shank length, knee to foot [m].

    Returns:
        ``x = -l1 sin(theta_hip) - l2 sin(theta_hip - theta_knee)`` (forward) and
        ``z = l1 cos(theta_hip) + l2 cos(theta_hip - theta_knee)`` (up) [m]; arrays broadcast.

    """
    shank = np.subtract(theta_hip, theta_knee)
    x = -l1 * np.sin(theta_hip) - l2 * np.sin(shank)
    z = l1 * np.cos(theta_hip) + l2 * np.cos(shank)
    if np.ndim(x) == 0:
        return float(x), float(z)
    return x, z


def _knee_flexion(d: Array, l1: float, l2: float) -> Array:
    """Knee flexion [rad] in [0, pi] of the knee-forward branch at hip-foot distance ``d``.

    Eqs. 16-17 give ``cos(theta_knee) = S = (d^2 - l1^2 - l2^2) / (2 l1 l2)``; the half-angle
    form ``tan^2(theta_knee / 2) = (1 - S) / (1 + S)
    = ((l1 + l2)^2 - d^2) / (d^2 - (l1 - l2)^2)`` is used because ``arccos`` loses half the
    digits near the straight and the folded leg. ``d`` is clipped onto the annulus.
    """
    reach_sq = np.maximum((l1 + l2 - d) * (l1 + l2 + d), 0.0)
    gap = abs(l1 - l2)
    fold_sq = np.maximum((d - gap) * (d + gap), 0.0)
    return np.asarray(2.0 * np.arctan2(np.sqrt(reach_sq), np.sqrt(fold_sq)), dtype=float)


def _wrap(angle: Array) -> Array:
    """Angle [rad] wrapped into (-pi, pi]."""
    return np.asarray(np.arctan2(np.sin(angle), np.cos(angle)), dtype=float)


def _branches(x: Array, z: Array, l1: float, l2: float) -> tuple[Array, Array, Array]:
    """Hip flexion of both branches and the (non-negative) knee flexion [rad], vectorised.

    The foot seen from the hip lies at ``phi = atan2(-x, z)`` from the downward vertical; the
    thigh makes the angle ``delta = atan2(l2 sin(theta_knee), l1 + l2 cos(theta_knee))`` with
    the hip-foot line (the triangle hip-knee-foot, law of sines and cosines). The knee-forward
    branch is ``(phi + delta, theta_knee)``, the knee-backward one ``(phi - delta,
    -theta_knee)``. Only valid where the point is reachable.
    """
    d = np.hypot(x, z)
    knee = _knee_flexion(d, l1, l2)
    phi = np.arctan2(-x, z)
    delta = np.arctan2(l2 * np.sin(knee), l1 + l2 * np.cos(knee))
    return _wrap(phi + delta), _wrap(phi - delta), knee


@dataclass(frozen=True)
class Pose:
    """Joint angles of one IK branch [rad]."""

    branch: str
    """:data:`KNEE_FORWARD` or :data:`KNEE_BACKWARD`."""
    theta_hip: float
    """Hip flexion [rad] from the downward vertical, positive forward."""
    theta_knee: float
    """Knee flexion [rad], 0 = straight, positive for a human knee."""

    @property
    def hip_deg(self) -> float:
        """Hip flexion [deg]."""
        return math.degrees(self.theta_hip)

    @property
    def knee_deg(self) -> float:
        """Knee flexion [deg]."""
        return math.degrees(self.theta_knee)


@dataclass(frozen=True)
class InverseResult:
    """Both IK branches of a hip position, or why there is none."""

    x: float
    """Hip position forward of the foot [m]."""
    z: float
    """Hip position above the foot [m]."""
    distance: float
    """Hip-to-foot distance d [m]."""
    reachable: bool
    """``|l1 - l2| <= d <= l1 + l2`` (eq. 26-27, within :data:`REACH_TOL`)."""
    knee_forward: Pose | None
    """The branch with ``theta_knee >= 0``; None when unreachable."""
    knee_backward: Pose | None
    """The branch with ``theta_knee <= 0``; None when unreachable."""
    reason: str
    """Empty when reachable, else which circle the hip is beyond, with the numbers."""

    @property
    def branches(self) -> tuple[Pose, ...]:
        """The IK branches (knee forward first); empty when unreachable."""
        return tuple(p for p in (self.knee_forward, self.knee_backward) if p is not None)


def inverse(x: float, z: float, l1: float, l2: float) -> InverseResult:
    """Two-link IK: the joint angles that put the hip at ``(x, z)`` over the foot.

    The knee follows from the law of cosines (eqs. 15-17, in the well-conditioned half-angle
    form), the hip from the direction of the foot plus the thigh's angle to the hip-foot line
    (replacing the garbled eqs. 18-25). Outside the annulus of eqs. 26-27 the result is an
    explicit ``reachable=False`` with no angles: no NaN, no complex numbers, no warnings.

    Args:
        x: Hip position forward of the foot [m].
        z: Hip position above the foot [m].
        l1: Thigh length [m].
        l2: Shank length [m].

    """
    x, z = float(x), float(z)
    if not (math.isfinite(x) and math.isfinite(z)):
        raise ValueError(f"hip position must be finite, got ({x}, {z})")
    if not (l1 > 0.0 and l2 > 0.0):
        raise ValueError(f"link lengths must be positive, got l1 = {l1}, l2 = {l2}")
    d = math.hypot(x, z)
    r1, r2 = pure_annulus(l1, l2)
    if d > r2 + REACH_TOL:
        return InverseResult(x, z, d, False, None, None,
                             f"d = {d:.4f} m > l1 + l2 = {r2:.4f} m: beyond the outer circle")
    if d < r1 - REACH_TOL:
        return InverseResult(x, z, d, False, None, None,
                             f"d = {d:.4f} m < |l1 - l2| = {r1:.4f} m: inside the inner circle")
    hip_f, hip_b, knee = _branches(np.array([x]), np.array([z]), l1, l2)
    k = float(knee[0])
    return InverseResult(x, z, d, True, Pose(KNEE_FORWARD, float(hip_f[0]), k),
                         Pose(KNEE_BACKWARD, float(hip_b[0]), -k), "")


@dataclass(frozen=True)
class RomResult:
    """The IK branch inside the joint ranges of motion, or what rules each branch out."""

    ik: InverseResult
    """Both geometric branches."""
    pose: Pose | None
    """The chosen branch (knee forward when both qualify); None when neither does."""
    rejected: tuple[tuple[str, str], ...]
    """``(branch, reason)`` for every branch outside the ranges (or unreachable)."""

    @property
    def ok(self) -> bool:
        """A branch inside the ranges of motion exists."""
        return self.pose is not None


def _limit_reasons(theta_hip: float, theta_knee: float, robot: Robot) -> list[str]:
    """Which ranges of motion of ``robot`` [deg] the pose [rad] violates."""
    reasons = []
    checks = (("knee flexion", theta_knee, robot.knee_flexion_min, robot.knee_flexion_max),
              ("hip flexion", theta_hip, robot.hip_flexion_min, robot.hip_flexion_max))
    for name, value, lo, hi in checks:
        if value < math.radians(lo) - ANGLE_TOL:
            reasons.append(f"{name} {math.degrees(value):.1f} deg < min {lo:g} deg")
        elif value > math.radians(hi) + ANGLE_TOL:
            reasons.append(f"{name} {math.degrees(value):.1f} deg > max {hi:g} deg")
    return reasons


def inverse_rom(x: float, z: float, robot: Robot) -> RomResult:
    """IK restricted to the robot's hip and knee ranges of motion (seed 000 section 3).

    The paper keeps the IK solution whose angles stay inside the human joint ranges. A branch
    qualifies when ``knee_flexion_min <= theta_knee <= knee_flexion_max`` and
    ``hip_flexion_min <= theta_hip <= hip_flexion_max`` (degrees in ``robot``, within
    :data:`ANGLE_TOL`); the knee-forward branch is preferred when both do.

    Args:
        x: Hip position forward of the foot [m].
        z: Hip position above the foot [m].
        robot: Link lengths and ranges of motion.

    """
    ik = inverse(x, z, robot.thigh_length, robot.shank_length)
    if not ik.reachable:
        return RomResult(ik, None, ((KNEE_FORWARD, ik.reason), (KNEE_BACKWARD, ik.reason)))
    chosen = None
    rejected = []
    for pose in ik.branches:
        reasons = _limit_reasons(pose.theta_hip, pose.theta_knee, robot)
        if reasons:
            rejected.append((pose.branch, "; ".join(reasons)))
        elif chosen is None:
            chosen = pose
    return RomResult(ik, chosen, tuple(rejected))


# --------------------------------------------------------------------------------------
# The stability circle


def pure_annulus(l1: float, l2: float) -> tuple[float, float]:
    """``(r1, r2) = (|l1 - l2|, l1 + l2)`` [m]: the annulus of seed 000 eq. 27.

    The hip positions with a real IK for an unlimited knee (0 to 180 degrees).
    """
    return abs(l1 - l2), l1 + l2


def stability_circle(robot: Robot) -> tuple[float, float]:
    """``(r_min, r_max)`` [m]: the annulus aware of the knee's range of motion.

    The inner radius is the reach with the knee at its most flexed, ``knee_flexion_max``,
    the outer one with the knee at its most extended, ``knee_flexion_min`` (law of cosines,
    :func:`optgait.problem.annulus`; see ERRATA 000: 0.30 m at 140 deg, 0.43 m at 120 deg for
    l1 = 0.38 m, l2 = 0.465 m).
    """
    return annulus(robot)


def annulus_margin(distance: float | Array, r_min: float, r_max: float) -> float | Array:
    """Signed distance [m] of a point at ``distance`` from the centre to the annulus boundary.

    ``min(d - r_min, r_max - d)``: positive inside the annulus, negative outside (inside the
    inner circle or beyond the outer one), zero on either circle.
    """
    margin = np.minimum(np.subtract(distance, r_min), np.subtract(r_max, distance))
    return float(margin) if np.ndim(margin) == 0 else margin


# --------------------------------------------------------------------------------------
# The pre-step check (seed 000 section 1, steps (1)-(6))


def time_constant(com_height: float, gravity: float) -> float:
    """``T_c = sqrt(y / g)`` [s] (seed 000 eq. 7), y the CoM height [m]."""
    return math.sqrt(com_height / gravity)


def symmetric_velocity(x0: float, com_height: float, step_time: float,
                       gravity: float) -> float:
    """Initial CoM velocity [m/s] that carries the CoM from ``x0`` to ``-x0`` in the step.

    Setting ``x(T) = -x(0)`` in eq. 5, ``-x0 = x0 cosh(T / T_c) + T_c v0 sinh(T / T_c)``,
    gives ``v0 = -(x0 / T_c) (1 + cosh(T / T_c)) / sinh(T / T_c)
    = -(x0 / T_c) coth(T / (2 T_c))``. The path is then symmetric about mid-step, where the
    CoM passes over the foot.
    """
    tc = time_constant(com_height, gravity)
    return -x0 / tc / math.tanh(step_time / (2.0 * tc))


@dataclass(frozen=True)
class PrecheckResult:
    """Verdict of the pre-step check of one LIP step over the stance foot."""

    stable: bool
    """Every sample has the hip inside the annulus with an IK branch inside the ranges."""
    failure: str | None
    """First failure: ``"outer"`` (beyond r_max: the hip too high or too far from the foot),
    ``"inner"`` (inside r_min: too low, the knee would fold beyond its range),
    ``"hip_range"`` (inside the annulus, but no branch inside the hip range); None when
    stable."""
    failure_time: float | None
    """Time of the first failing sample [s]; None when stable."""
    reason: str | None
    """The first failure in words, with the numbers; None when stable."""
    min_margin: float
    """Smallest signed distance of the hip to the annulus boundary over the step [m],
    negative when it leaves the annulus."""
    min_margin_time: float
    """When the smallest margin occurs [s]."""
    r_min: float
    """Inner radius of the annulus used [m]."""
    r_max: float
    """Outer radius of the annulus used [m]."""
    rom: bool
    """True: ROM-aware annulus and joint ranges; False: the pure annulus of eq. 27 only."""
    hip_x0: float
    """Initial hip (= CoM) position forward of the foot [m]."""
    hip_z: float
    """Hip height above the foot [m], constant over the step."""
    hip_vx: float
    """Initial hip (= CoM) velocity used [m/s]."""
    velocity_given: bool
    """False when ``hip_vx`` is the symmetric default (:func:`symmetric_velocity`)."""
    com_height: float
    """Pendulum height: ``hip_z + robot.hip_offset`` [m] (eq. 8)."""
    step_time: float
    """Duration of the step [s]."""
    time_constant: float
    """T_c [s] (eq. 7)."""
    height_change: float | None
    """When unstable: the smallest change [m] of the initial CoM height (the hip moves by the
    same) that makes the step stable, negative to lower; None when stable or when no height
    between the ground and ``l1 + l2`` works."""
    position_change: float | None
    """When unstable: the smallest change [m] of the initial position ``hip_x0`` that makes the
    step stable at the same height; None when stable or when none works."""
    t: Array = field(compare=False, repr=False)
    """Sample times [s]."""
    hip_x: Array = field(compare=False, repr=False)
    """Hip x at the samples [m]."""
    distance: Array = field(compare=False, repr=False)
    """Hip-to-foot distance at the samples [m]."""
    margin: Array = field(compare=False, repr=False)
    """Signed annulus margin at the samples [m]."""
    sample_stable: BoolArray = field(compare=False, repr=False)
    """Per-sample verdict (bool)."""
    theta_hip: Array = field(compare=False, repr=False)
    """Hip flexion of the knee-forward branch at the samples [rad] (meaningful where
    reachable)."""
    theta_knee: Array = field(compare=False, repr=False)
    """Knee flexion of the knee-forward branch at the samples [rad] (clipped onto the pure
    annulus where unreachable)."""

    @property
    def verdict(self) -> str:
        """``"stable"`` or ``"unstable"``."""
        return "stable" if self.stable else "unstable"


@dataclass(frozen=True)
class _Core:
    """One evaluation of the step, without the correction search."""

    stable: bool
    failure: str | None
    failure_time: float | None
    reason: str | None
    min_margin: float
    min_margin_time: float
    r_min: float
    r_max: float
    hip_vx: float
    com_height: float
    time_constant: float
    t: Array
    hip_x: Array
    distance: Array
    margin: Array
    sample_stable: BoolArray
    theta_hip: Array
    theta_knee: Array


def _sample_times(x0: float, v0: float, tc: float, step_time: float, dt: float) -> Array:
    """Samples every <= ``dt`` from 0 to the step time, plus the extrema of |x|.

    The hip-to-foot distance is extreme at the ends of the step, where x = 0 (eq. 5:
    ``tanh(t / T_c) = -x0 / (T_c v0)``) and where v = 0 (eq. 6:
    ``tanh(t / T_c) = -T_c v0 / x0``); adding those instants makes the annulus margin exact
    over the continuous step, not only at the samples.
    """
    n = max(1, math.ceil(step_time / dt - 1e-9))
    times = [np.linspace(0.0, step_time, n + 1)]
    for num, den in ((-x0, tc * v0), (-tc * v0, x0)):
        if den != 0.0:
            ratio = num / den
            if 0.0 < ratio < 1.0:
                s = tc * math.atanh(ratio)
                if s < step_time:
                    times.append(np.array([s]))
    return np.unique(np.concatenate(times))


def _evaluate(robot: Robot, hip_x0: float, hip_z: float, hip_vx: float | None,
              step_time: float, gravity: float, dt: float, rom: bool) -> _Core:
    """Simulate the step (eqs. 5-8) and classify every sample (eqs. 16, 26-27, ROM)."""
    l1, l2 = robot.thigh_length, robot.shank_length
    com_height = hip_z + robot.hip_offset
    tc = time_constant(com_height, gravity)
    v0 = symmetric_velocity(hip_x0, com_height, step_time, gravity) if hip_vx is None \
        else float(hip_vx)
    t = _sample_times(hip_x0, v0, tc, step_time, dt)
    x, _ = free_motion(hip_x0, v0, t, com_height, gravity)
    x = np.asarray(x, dtype=float)
    z = np.full_like(x, hip_z)
    d = np.hypot(x, z)
    r_min, r_max = stability_circle(robot) if rom else pure_annulus(l1, l2)
    margin = np.asarray(annulus_margin(d, r_min, r_max), dtype=float)
    inside = margin >= 0.0
    hip_f, hip_b, knee = _branches(x, z, l1, l2)
    if rom:
        k_lo, k_hi = math.radians(robot.knee_flexion_min), math.radians(robot.knee_flexion_max)
        h_lo, h_hi = math.radians(robot.hip_flexion_min), math.radians(robot.hip_flexion_max)

        def in_range(hip: Array, kn: Array) -> BoolArray:
            return np.asarray((kn >= k_lo - ANGLE_TOL) & (kn <= k_hi + ANGLE_TOL)
                              & (hip >= h_lo - ANGLE_TOL) & (hip <= h_hi + ANGLE_TOL))

        joint_ok = in_range(hip_f, knee) | in_range(hip_b, -knee)
    else:
        joint_ok = np.ones_like(inside)
    ok = inside & joint_ok
    i_min = int(np.argmin(margin))
    failure = failure_time = reason = None
    if not ok.all():
        k = int(np.argmin(ok))
        failure_time = float(t[k])
        where = f"at t = {t[k]:.3f} s the hip at ({x[k]:+.3f}, {hip_z:.3f}) m is {d[k]:.4f} m " \
            "from the foot"
        if d[k] > r_max:
            failure = "outer"
            why = "too high" if hip_z > r_max else "too far from the foot"
            reason = f"{where}, beyond the outer circle r_max = {r_max:.4f} m ({why})"
        elif d[k] < r_min:
            failure = "inner"
            reason = f"{where}, inside the inner circle r_min = {r_min:.4f} m (too low)"
        else:
            failure = "hip_range"
            rom_ik = inverse_rom(float(x[k]), hip_z, robot)
            why = "; ".join(f"{b}: {r}" for b, r in rom_ik.rejected)
            reason = f"{where}, inside the annulus but outside the joint ranges ({why})"
    return _Core(bool(ok.all()), failure, failure_time, reason, float(margin[i_min]),
                 float(t[i_min]), float(r_min), float(r_max), v0, com_height, tc, t, x, d,
                 margin, ok, hip_f, knee)


def _nearest_change(is_stable: Callable[[float], bool], start: float, lo: float,
                    hi: float) -> float | None:
    """Smallest change ``delta`` with ``is_stable(start + delta)`` and start + delta in [lo, hi].

    Scans outwards in both directions from ``start`` (or from the nearest end of [lo, hi]
    when ``start`` lies outside it) in steps of :data:`SEARCH_STEP`; at the first scan point
    that is stable, bisects on the verdict between it and the unstable point before it (to
    1e-7 m), rounds the change away from zero to a multiple of :data:`SEARCH_RESOLUTION` and
    returns it once ``is_stable(start + delta)`` has been evaluated true. A stable interval
    narrower than the scan step can be missed. None when nothing in [lo, hi] is stable.
    """
    origin = min(max(start, lo), hi)

    def settle(point: float) -> float | None:
        """The rounded change towards a stable ``point``, verified."""
        delta = point - start
        size = math.ceil(abs(delta) / SEARCH_RESOLUTION - 1e-9) * SEARCH_RESOLUTION
        for extra in range(8):
            candidate = math.copysign(round(size + extra * SEARCH_RESOLUTION, 10), delta)
            if lo <= start + candidate <= hi and is_stable(start + candidate):
                return candidate
        return delta if is_stable(start + delta) else None

    if origin != start and is_stable(origin):
        return settle(origin)
    n = math.ceil(max(origin - lo, hi - origin) / SEARCH_STEP)
    for k in range(1, n + 1):
        found: list[float] = []
        for sign in (-1.0, 1.0):
            bound = (origin - lo) if sign < 0 else (hi - origin)
            prev = (k - 1) * SEARCH_STEP
            if prev >= bound:
                continue
            step = min(k * SEARCH_STEP, bound)
            if not is_stable(origin + sign * step):
                continue
            bad, good = prev, step
            while good - bad > 1e-7:
                mid = 0.5 * (bad + good)
                if is_stable(origin + sign * mid):
                    good = mid
                else:
                    bad = mid
            change = settle(origin + sign * good)
            if change is not None:
                found.append(change)
        if found:
            return min(found, key=lambda c: (abs(c), c))
    return None


def precheck(robot: Robot, hip_x0: float, hip_z: float, hip_vx: float | None = None,
             step_time: float = 0.58, gravity: float = 9.81, dt: float = 0.01, *,
             rom: bool = True, search: bool = True) -> PrecheckResult:
    """Judge a step before it starts (seed 000 section 1, steps (1)-(6)).

    (1)-(2) The CoM follows the LIP over the stance foot (eqs. 4-7) at the constant height
    ``y = hip_z + robot.hip_offset`` (eq. 8: the hip is ``l_h`` below the CoM and moves with
    it, so ``x_hip(t) = x(t)`` of eq. 5). (3)-(4) At every sample the hip must lie in the
    stability circle and the two-link IK must have a branch inside the ranges of motion.
    (5) The verdict is stable when every sample passes. (6) When it is not, the smallest
    change of the initial CoM height (and, separately, of the initial position) that makes
    the step stable is searched for.

    Samples are every ``dt`` (at most) from 0 to ``step_time`` inclusive (Table 1: 0.01 s
    over 0.58 s) plus the instants where ``|x|`` is extreme, so the annulus margin is exact
    over the continuous step; the joint ranges are checked at the samples.

    The correction search (:func:`_nearest_change`) re-runs the check at other initial
    heights (hip between ``max(0, -l_h)`` and ``l1 + l2``) or positions (``|x0| <= l1 +
    l2``): a scan in 1 mm steps outwards from the given value, then bisection on the
    verdict between the last unstable and the first stable scan point, rounded away from zero
    to 0.1 mm and verified. It is a search on the verdict, not on the margin, because the hip
    range can fail inside the annulus. With the default velocity the new start keeps the
    symmetric rule (the velocity is recomputed for the new height or position); a given
    ``hip_vx`` is kept. Everything is deterministic.

    Args:
        robot: Link lengths, hip offset and ranges of motion.
        hip_x0: Initial hip (= CoM) position forward of the stance foot [m].
        hip_z: Hip height above the stance foot [m], > 0.
        hip_vx: Initial CoM velocity [m/s]; None: :func:`symmetric_velocity`, which carries
            the CoM from ``x0`` to ``-x0`` over the foot in the step time.
        step_time: Duration of the single-support step [s].
        gravity: Gravitational acceleration [m/s^2].
        dt: Largest sample spacing [s].
        rom: True: the annulus of the knee range (:func:`stability_circle`) and both joint
            ranges; False: the pure annulus of eq. 27 and no joint limits (the paper's
            real-IK criterion of eq. 26).
        search: Search for corrections when unstable.

    Raises:
        ValueError: Non-finite input, a hip at or below the foot, a non-positive pendulum
            height, step time, gravity or sample spacing.

    """
    values = {"hip_x0": hip_x0, "hip_z": hip_z, "step_time": step_time, "gravity": gravity,
              "dt": dt}
    if hip_vx is not None:
        values["hip_vx"] = hip_vx
    for name, value in values.items():
        if not math.isfinite(value):
            raise ValueError(f"{name} must be finite, got {value}")
    for name in ("hip_z", "step_time", "gravity", "dt"):
        if values[name] <= 0.0:
            raise ValueError(f"{name} must be > 0, got {values[name]:g}")
    if hip_z + robot.hip_offset <= 0.0:
        raise ValueError(f"the CoM height hip_z + hip_offset = {hip_z + robot.hip_offset:g} m "
                         "must be > 0")

    def run(x0: float, z: float) -> _Core:
        return _evaluate(robot, x0, z, hip_vx, step_time, gravity, dt, rom)

    core = run(hip_x0, hip_z)
    height_change = position_change = None
    if not core.stable and search:
        l_sum = robot.thigh_length + robot.shank_length
        z_lo = max(0.0, -robot.hip_offset) + SEARCH_RESOLUTION
        if z_lo < l_sum:
            height_change = _nearest_change(lambda z: run(hip_x0, z).stable, hip_z, z_lo,
                                            l_sum)
        position_change = _nearest_change(lambda x0: run(x0, hip_z).stable, hip_x0, -l_sum,
                                          l_sum)
    return PrecheckResult(
        stable=core.stable, failure=core.failure, failure_time=core.failure_time,
        reason=core.reason, min_margin=core.min_margin, min_margin_time=core.min_margin_time,
        r_min=core.r_min, r_max=core.r_max, rom=rom, hip_x0=float(hip_x0), hip_z=float(hip_z),
        hip_vx=core.hip_vx, velocity_given=hip_vx is not None, com_height=core.com_height,
        step_time=float(step_time), time_constant=core.time_constant,
        height_change=height_change, position_change=position_change, t=core.t,
        hip_x=core.hip_x, distance=core.distance, margin=core.margin,
        sample_stable=core.sample_stable, theta_hip=core.theta_hip, theta_knee=core.theta_knee)


VELOCITY_SCAN_STEP = 1e-2
"""Scan step [m/s] of :func:`stable_velocities`."""


def stable_velocities(robot: Robot, hip_x0: float, hip_z: float, step_time: float = 0.58,
                      gravity: float = 9.81, dt: float = 0.01, *, rom: bool = True,
                      v_min: float = -5.0, v_max: float = 5.0,
                      tolerance: float = 1e-6) -> tuple[tuple[float, float], ...]:
    """The initial velocities [m/s] with which the step of :func:`precheck` is stable.

    Seed 000 gives no initial velocity for its Fig. 4 cases, and the verdict depends on it:
    this returns every interval ``(lo, hi)`` of ``hip_vx`` in ``[v_min, v_max]`` whose steps
    are stable, so a verdict can be stated with the velocities it holds for. The verdict is
    scanned every :data:`VELOCITY_SCAN_STEP` and each interval's ends are bisected on it to
    ``tolerance`` (both ends are stable velocities); an interval narrower than the scan step
    can be missed. Empty when no velocity in the range is stable.

    An end equal to ``v_min`` or ``v_max`` is where the search range cuts the interval, not
    necessarily where the verdict changes: the returned ends cannot tell the two apart, so
    widen the range to find such an interval's real end.

    For the pure annulus (``rom=False``) and a hip at or above the inner circle the answer
    has a closed form, which the tests compare with: on the LIP ``|x(t)|`` is largest at an
    end of the step, so with ``X = sqrt(r2^2 - z^2)`` the step is stable exactly when
    ``|x(0)| <= X`` and ``|x(T)| <= X``. The first does not depend on the velocity: with
    ``|x(0)| > X`` (a hip out of reach at the start) no velocity is stable.

    Args:
        robot: Link lengths, hip offset and ranges of motion.
        hip_x0: Initial hip (= CoM) position forward of the stance foot [m].
        hip_z: Hip height above the stance foot [m].
        step_time: Duration of the single-support step [s].
        gravity: Gravitational acceleration [m/s^2].
        dt: Largest sample spacing of each check [s].
        rom: As :func:`precheck`.
        v_min: Smallest velocity considered [m/s].
        v_max: Largest velocity considered [m/s], > ``v_min``.
        tolerance: Bisection tolerance on the interval ends [m/s], > 0.

    Raises:
        ValueError: ``v_max <= v_min``, a non-positive tolerance, or what :func:`precheck`
            refuses.

    """
    if not (math.isfinite(v_min) and math.isfinite(v_max) and v_max > v_min):
        raise ValueError(f"need finite v_min < v_max, got v_min = {v_min}, v_max = {v_max}")
    if not tolerance > 0.0:
        raise ValueError(f"tolerance must be > 0, got {tolerance}")

    def stable(v: float) -> bool:
        return precheck(robot, hip_x0, hip_z, v, step_time, gravity, dt, rom=rom,
                        search=False).stable

    def edge(bad: float, good: float) -> float:
        """The stable end of the verdict's change between ``bad`` and ``good``."""
        while abs(good - bad) > tolerance:
            mid = 0.5 * (bad + good)
            if stable(mid):
                good = mid
            else:
                bad = mid
        return good

    n = max(1, math.ceil((v_max - v_min) / VELOCITY_SCAN_STEP))
    grid = np.linspace(v_min, v_max, n + 1)
    ok = [stable(float(v)) for v in grid]
    intervals = []
    k = 0
    while k <= n:
        if not ok[k]:
            k += 1
            continue
        start = k
        while k + 1 <= n and ok[k + 1]:
            k += 1
        lo = float(grid[start]) if start == 0 else edge(float(grid[start - 1]),
                                                         float(grid[start]))
        hi = float(grid[k]) if k == n else edge(float(grid[k + 1]), float(grid[k]))
        intervals.append((lo, hi))
        k += 1
    return tuple(intervals)
