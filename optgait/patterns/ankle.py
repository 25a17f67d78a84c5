"""Seed 001 (Park and Kwon) ankles of a gait problem: both feet, and the swing's defects.

The equations of one swing (eqs. 15-19, the three readings of eqs. 18 and 19) are in
:mod:`optgait.patterns.ankle_swing`; its names are re-exported here.
:func:`ankle_trajectory` gives the consistent trajectory of both feet of a
:class:`~optgait.problem.GaitProblem`, on the footholds and contact phases of
:func:`optgait.schedule.build_schedule`, for the whole-body IK.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from optgait.patterns.ankle_swing import (
    DEFAULT_ANGLE,
    AnkleVariant,
    SwingShape,
    foot_path,
    lateral,
    pitch,
    sole_heights,
    swing,
)
from optgait.patterns.human_like import HumanLikeParams, one_sided
from optgait.problem import GaitProblem, Side, ZmpReference
from optgait.schedule import Foothold, build_schedule

Array = NDArray[np.float64]

__all__ = ["DEFAULT_ANGLE", "AnkleTrajectory", "AnkleVariant", "SwingShape", "ankle_defects",
           "ankle_trajectory", "lateral", "phase_times", "pitch", "problem_shape",
           "shape_from_params", "sole_heights", "swing", "trajectory_defects"]

def shape_from_params(params: HumanLikeParams, variant: AnkleVariant) -> SwingShape:
    """The swing of the paper's periodic walk: stride 2 B as printed, 4 B when consistent."""
    stride = (4.0 if variant is AnkleVariant.CONSISTENT else 2.0) * params.b
    return SwingShape(period=params.period, t_p=params.t_p, t_d=params.t_d, t_c=params.t_c,
                      l_n=params.l_n, l_f=params.l_f, l_b=params.l_b, h_0=params.h_0,
                      phi_take=params.phi_take, phi_land=params.phi_land, stride=stride)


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
    shape = problem_shape(problem, 0.0, heel_off, takeoff_angle, landing_angle)
    out = {side: foot_path([fh for fh in schedule.footholds if fh.side is side], times, shape,
                           problem.foot.ankle_height)
           for side in Side}
    left, right = out[Side.LEFT], out[Side.RIGHT]
    return AnkleTrajectory(t=times, position_left=left[0], position_right=right[0],
                           pitch_left=left[2], pitch_right=right[2], velocity_left=left[1],
                           velocity_right=right[1], pitch_rate_left=left[3],
                           pitch_rate_right=right[3])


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
