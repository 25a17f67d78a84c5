"""Seed 002's FFT-planned motion run through the whole-body model (its Figs. 10 and 11).

The FFT planner (:mod:`optgait.patterns.fft_trunk`) prescribes body 1 (position, upright), both
feet (ankle position and pitch: the kick about B-C and the landing about A of Fig. 7(b)) and
the balance weight's horizontal position relative to body 1 (Fig. 8). Here that motion drives
the whole-body model ``seed002_biped14`` joint by joint, as the paper's driving constraints
(eq. 30) drive its multibody model, and the inverse dynamics give the joint torques (Fig. 10)
and the sole-point forces (Fig. 11):

* **Body 1** is the model's free-flyer root, upright, at the planned position.
* **The balance weight** hangs on the model's two revolute joints. The paper's Table 1 gives
  the chain, body 8 on body 1 and body 9 on body 8, each by a revolute joint (axes named
  u_8^1, u_9^8 only); which axes these are and in which order is the model's reading: body 8
  about y on body 1, body 9 about x on body 8. With the pitch joint on body 1, the roll joint
  ``a`` above it and the weight's centre of mass ``r`` from the roll axis (all read from the
  model), ``x_T = sin(pitch) (a + r cos(roll))`` and ``y_T = -r sin(roll)`` give the two
  angles in closed form. The planner reads the weight as a point on a sphere
  about one pivot, so its tilt from the vertical (:func:`tilt_from_vertical`) is not a joint
  angle, and the joint angles are smaller (``docs/problems.md``). The weight's height then
  differs from the planner's (``balance_height_error``), and the pendulum base tilts with the
  pitch joint where the planner keeps it on body 1.
* **Each leg**: the six joints that put the ankle frame at the planned pose, by Newton steps
  on the frame's SE(3) error (exact for the square 6-DOF legs), warm-started from the
  previous sample.
* **Joint limits**: the paper gives none and drives every joint as planned. The model's
  limits are optgait's choice, so a motion that leaves them is refused unless the caller says
  ``allow_beyond_limits=True``; then it is driven as planned and ``limit_excess`` states the
  deviation from the model's ranges (on the section 6 walk, the swing ankles' pitch).
* **Derivatives**: central differences on the configuration manifold, periodic (the plan is
  one period; the next one starts shifted by the walk's advance).
* **Contact**: the total contact wrench is the free-flyer rows of ``rnea`` (world axes); the
  planner's rule splits it between the touching sole points
  (:func:`optgait.patterns.fft_trunk.split_wrench`: A, B, C of a flat foot, B and C of the
  kicking foot, A of the landing foot, minimum norm). The yaw moment that the points'
  tangential forces leave over is given to the feet in proportion to their normal forces,
  so the feet's wrenches add up to the total and ``tau = rnea - J_L^T w_L - J_R^T w_R`` has
  zero free-flyer rows.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from optgait.contact import ContactCheck, check_contact
from optgait.patterns.fft_trunk import FftTrunkResult, split_wrench
from optgait.wholebody.base import WholeBodyModel
from optgait.wholebody.dynamics import generalized_forces, joint_torques, total_contact_wrench
from optgait.wholebody.ik import rotation_y
from optgait.wholebody.verify import joint_velocity_names, with_gravity
from optgait.zmp import zmp_from_wrench

Array = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

PITCH_JOINT = "balance_pitch"
"""The balance weight's joint about y on body 1 (body 8 of Table 1; the axis is the model's
reading, the table names it u_8^1)."""
ROLL_JOINT = "balance_roll"
"""Its joint about x on the pendulum base (body 9 of Table 1, axis u_9^8: the model's x)."""
LEG_TOLERANCE = 1e-11
"""Largest SE(3) error [m, rad] of an ankle frame after the leg IK."""
LEG_MAX_ITER = 30
"""Newton steps per leg and sample (a warm-started sample needs two or three)."""


class PlannedMotionError(ValueError):
    """The planned motion cannot be put on the model (a leg out of reach, no balance joints)."""


@dataclass(frozen=True, eq=False)
class PlannedDynamics:
    """Joint trajectory, torques and contact forces of a planned motion on a whole-body model.

    Per-sample arrays (N samples at the plan's times); wrenches are of the ground on the
    robot, world axes, force then moment.
    """

    model: WholeBodyModel
    """The whole-body model driven."""
    t: Array
    """(N,) times [s]."""
    q: Array
    """(N, nq) configurations."""
    v: Array
    """(N, nv) velocities (periodic central differences)."""
    a: Array
    """(N, nv) accelerations."""
    tau: Array
    """(N, nv) generalized forces with the contact wrenches applied; the first six (free
    flyer) are zero up to round-off, the others are the joint torques [N m]."""
    wrench_total: Array
    """(N, 6) total contact wrench, moment about the world origin [N, N m]."""
    wrench_left: Array
    """(N, 6) left foot's wrench, moment about its ankle frame origin [N, N m]."""
    wrench_right: Array
    """(N, 6) right foot's wrench, moment about its ankle frame origin."""
    sole_left: ContactCheck
    """Eqs. 27, 28 on the left sole points A, B, C (normal forces [N], friction usage)."""
    sole_right: ContactCheck
    """The same for the right sole."""
    zmp: Array
    """(N, 2) whole-body ZMP of the total wrench [m]."""
    zmp_planned: Array
    """(N, 2) the planned ZMP [m] (Fig. 8)."""
    leg_residual: Array
    """(N,) largest SE(3) error of the two ankle frames after the IK [m, rad]."""
    balance_height_error: Array
    """(N,) the model's balance-weight height minus the planner's [m]."""
    limit_excess: dict[str, float]
    """Per joint the motion takes beyond the model's position limits, how far at most [rad]
    (empty when every joint stays inside; non-empty only with ``allow_beyond_limits``)."""
    mu: float
    """Friction coefficient of the contact checks."""

    def joint_range(self, joint: str) -> tuple[float, float]:
        """Smallest and largest value [rad] of a one-DOF joint over the motion."""
        j = self.model.model.getJointId(joint)
        if j >= self.model.model.njoints:
            raise KeyError(f"{joint!r} is not a joint of {self.model.name}")
        column = self.q[:, self.model.model.joints[j].idx_q]
        return float(column.min()), float(column.max())

    def arrays(self) -> dict[str, Array]:
        """The arrays under the names of ``wholebody.npz`` (``Verification.arrays``).

        Those that the figures of :mod:`optgait.plot.wholebody` and
        :mod:`optgait.plot.seed002` and :mod:`optgait.wholebody.torque_summary` read.
        """
        model = self.model
        return {
            "t": self.t, "q": self.q, "v": self.v, "a": self.a, "tau": self.tau,
            "wrench_left": self.wrench_left, "wrench_right": self.wrench_right,
            "wrench_total": self.wrench_total, "zmp_wholebody": self.zmp,
            "zmp_planned": self.zmp_planned, "contact_left": self.sole_left.in_contact,
            "contact_right": self.sole_right.in_contact,
            "sole_forces_left": self.sole_left.normal_forces,
            "sole_forces_right": self.sole_right.normal_forces,
            "sole_points_left": model.sole_left, "sole_points_right": model.sole_right,
            "sole_point_names": np.array(model.sole_point_names),
            "joint_names": np.array(joint_velocity_names(model.model)[6:]),
            "balance_joints": np.array(model.balance_joints, dtype=str),
            "mu": np.array(self.mu),
            "effort_limit": np.asarray(model.model.effortLimit, dtype=float),
        }


@dataclass(frozen=True)
class _BalanceGeometry:
    """Where the model's balance weight sits: the two joints and the weight's lever [m]."""

    pitch_q: int
    roll_q: int
    pitch_height: float
    roll_offset: float
    radius: float

    def angles(self, xy: Array) -> tuple[Array, Array]:
        """Pitch and roll [rad] that put the weight at ``xy`` (N, 2) relative to body 1.

        Raises :class:`PlannedMotionError` for a position the weight cannot reach sideways
        (``|y_T| > r``) or forwards (``|x_T|`` beyond its arm at that roll).
        """
        over = np.abs(xy[:, 1]) - self.radius
        if np.any(over > 0.0):
            k = int(np.argmax(over))
            raise PlannedMotionError(f"the balance weight cannot reach y_T = {xy[k, 1]:.3f} m "
                                     f"at sample {k} (|y_T| <= r = {self.radius:.3f} m)")
        roll = -np.arcsin(xy[:, 1] / self.radius)
        arm = self.roll_offset + self.radius * np.cos(roll)
        if np.any(np.abs(xy[:, 0]) > arm):
            k = int(np.argmax(np.abs(xy[:, 0]) - arm))
            raise PlannedMotionError(f"the balance weight cannot reach x_T = {xy[k, 0]:.3f} m "
                                     f"at sample {k} (its arm is {arm[k]:.3f} m)")
        return np.arcsin(xy[:, 0] / arm), roll

    def height(self, pitch: Array, roll: Array) -> Array:
        """The weight's height above body 1's origin [m] at those angles."""
        return np.asarray(self.pitch_height + np.cos(pitch)
                          * (self.roll_offset + self.radius * np.cos(roll)), dtype=float)


def _balance_geometry(wb: WholeBodyModel) -> _BalanceGeometry:
    """Read the balance weight's joints from the model; refuse a model without them."""
    model = wb.model
    for name in (PITCH_JOINT, ROLL_JOINT):
        if not model.existJointName(name):
            raise PlannedMotionError(f"{wb.name} has no joint {name!r}: the FFT plan drives a "
                                     "balance weight on two revolute joints (seed002_biped14)")
    jp, jr = model.getJointId(PITCH_JOINT), model.getJointId(ROLL_JOINT)
    pitch_at = model.jointPlacements[jp].translation
    roll_at = model.jointPlacements[jr].translation
    lever = model.inertias[jr].lever
    if model.parents[jp] != 1 or model.parents[jr] != jp or \
            np.abs([*pitch_at[:2], *roll_at[:2], *lever[:2]]).max() > 1e-12:
        raise PlannedMotionError(f"{wb.name}'s balance weight is not a vertical pendulum on "
                                 "body 1 (pitch joint on the root, roll joint above it)")
    return _BalanceGeometry(model.joints[jp].idx_q, model.joints[jr].idx_q,
                            float(pitch_at[2]), float(roll_at[2]), float(lever[2]))


def _check_hips(wb: WholeBodyModel, drop: float, width: float) -> None:
    """Refuse a model whose hips are not where the planner put them (below body 1) [m]."""
    model = wb.model
    data = model.createData()
    q = wb.q_neutral.copy()
    q[:7] = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)
    pin.framesForwardKinematics(model, data, q)
    left = data.oMf[model.getFrameId(wb.left_hip)].translation
    right = data.oMf[model.getFrameId(wb.right_hip)].translation
    want_l, want_r = np.array([0.0, 0.5 * width, -drop]), np.array([0.0, -0.5 * width, -drop])
    if max(np.abs(left - want_l).max(), np.abs(right - want_r).max()) > 1e-9:
        raise PlannedMotionError(
            f"{wb.name}'s hips are at {np.round(left, 4).tolist()} and "
            f"{np.round(right, 4).tolist()} m from body 1, the plan's at "
            f"{want_l.tolist()} and {want_r.tolist()} m (layout.hip_drop, layout.hip_width)")


def _leg_columns(model: pin.Model, frame: str) -> tuple[list[int], list[int]]:
    """Configuration and velocity indices of the joints from the root to ``frame``."""
    joint = model.frames[model.getFrameId(frame)].parentJoint
    chain = [int(j) for j in model.supports[joint] if j > 1]
    return [model.joints[j].idx_q for j in chain], [model.joints[j].idx_v for j in chain]


def _solve_legs(wb: WholeBodyModel, q: Array, targets: list[tuple[str, Array, Array]],
                t: Array) -> Array:
    """Put each ankle frame at its target pose (Newton on the leg joints), in place."""
    model = wb.model
    data = model.createData()
    legs = [(model.getFrameId(frame), *_leg_columns(model, frame), pos, pitch)
            for frame, pos, pitch in targets]
    residual = np.zeros(len(q))
    for k in range(len(q)):
        if k > 0:
            for _, iq, _, _, _ in legs:
                q[k, iq] = q[k - 1, iq]
        for fid, iq, iv, pos, pitch in legs:
            goal = pin.SE3(rotation_y(float(pitch[k])), pos[k])
            for _ in range(LEG_MAX_ITER):
                pin.forwardKinematics(model, data, q[k])
                pin.updateFramePlacement(model, data, fid)
                err = pin.log6(data.oMf[fid].actInv(goal)).vector
                if np.abs(err).max() <= LEG_TOLERANCE:
                    break
                jac = pin.computeFrameJacobian(model, data, q[k], fid, pin.LOCAL)[:, iv]
                q[k, iq] += np.linalg.solve(jac, err)
            else:
                raise PlannedMotionError(f"the leg to {model.frames[fid].name} does not reach "
                                         f"its planned pose at t = {t[k]:.3f} s (error "
                                         f"{np.abs(err).max():.2e})")
            residual[k] = max(residual[k], float(np.abs(err).max()))
    return residual


def _periodic_derivatives(model: pin.Model, q: Array, dt: float,
                          advance: float) -> tuple[Array, Array]:
    """Central differences (N, nv) on the manifold, the period closed by the advance."""
    before = q[-1].copy()
    before[0] -= advance
    after = q[0].copy()
    after[0] += advance
    ext = np.vstack([before, q, after])
    d = np.array([pin.difference(model, ext[k], ext[k + 1]) for k in range(len(ext) - 1)])
    return (d[:-1] + d[1:]) / (2.0 * dt), (d[1:] - d[:-1]) / (dt * dt)


def _feet_wrenches(plan: FftTrunkResult, total: Array, ankle_left: Array,
                   ankle_right: Array) -> tuple[Array, Array]:
    """The planner's split of the total wrench, moments moved to the actual ankle frames.

    ``split_wrench`` gives each foot's force and moment about its ground ankle point; the
    yaw moment left over (total minus the feet's, about the origin) goes to the feet in
    proportion to their normal forces.
    """
    walk = plan.walk
    feet = split_wrench(walk, total[:, :3], total[:, 3:])
    parts = [(feet.force_left, feet.moment_left, walk.ground_ankle_left),
             (feet.force_right, feet.moment_right, walk.ground_ankle_right)]
    about_origin = sum(m + np.cross(g, f) for f, m, g in parts)
    rest = total[:, 3:] - about_origin
    fz = total[:, 2]
    share_left = np.divide(feet.force_left[:, 2], fz, out=np.full(len(fz), 0.5),
                           where=np.abs(fz) > 1e-9)
    out = []
    for (f, m, g), share, ankle in zip(parts, (share_left, 1.0 - share_left),
                                       (ankle_left, ankle_right), strict=True):
        moment = m + share[:, None] * rest - np.cross(ankle - g, f)
        out.append(np.hstack([f, moment]))
    return out[0], out[1]


def planned_dynamics(plan: FftTrunkResult, wb: WholeBodyModel, mu: float,
                     gravity: float = 9.81, *,
                     allow_beyond_limits: bool = False) -> PlannedDynamics:
    """Drive ``wb`` with the FFT plan and compute its torques and sole-point forces.

    Parameters
    ----------
    plan
        The planned motion (:func:`optgait.patterns.fft_trunk.plan_trunk`).
    wb
        A model with body 1 as its free-flyer root, two 6-DOF legs and the balance weight's
        ``balance_pitch`` and ``balance_roll`` joints (``seed002_biped14``), built for the
        plan's geometry (hips 0.05 m below body 1, 0.16 m apart, as the planner's layout).
    mu
        Friction coefficient of the contact checks (eq. 28).
    gravity
        g [m/s^2].
    allow_beyond_limits
        Drive joints beyond the model's position limits as planned (a deviation from the
        model's ranges, reported in ``limit_excess``) instead of refusing the motion.

    Raises
    ------
    PlannedMotionError
        The model has no such balance weight, the weight or a leg cannot reach the plan, or
        (without ``allow_beyond_limits``) a joint leaves the model's range.

    """
    if not (math.isfinite(mu) and mu > 0.0):
        raise ValueError(f"mu must be finite and > 0, got {mu!r}")
    if not (math.isfinite(gravity) and gravity > 0.0):
        raise ValueError(f"gravity must be finite and > 0, got {gravity!r}")
    walk = plan.walk
    model = wb.model
    n = len(walk.t)
    balance = _balance_geometry(wb)
    _check_hips(wb, walk.layout.hip_drop, walk.layout.hip_width)
    q = np.tile(wb.q_neutral, (n, 1))
    q[:, :3] = walk.body1
    q[:, 3:7] = (0.0, 0.0, 0.0, 1.0)
    pitch, roll = balance.angles(plan.balance)
    q[:, balance.pitch_q], q[:, balance.roll_q] = pitch, roll
    residual = _solve_legs(wb, q, [(wb.left_ankle, walk.ankle_left, walk.pitch_left),
                                   (wb.right_ankle, walk.ankle_right, walk.pitch_right)],
                           walk.t)
    excess = _limit_excess(model, q)
    if excess and not allow_beyond_limits:
        raise PlannedMotionError(
            "the plan takes joints beyond the model's limits: " + ", ".join(
                f"{name} by {np.degrees(e):.1f} deg" for name, e in excess.items())
            + " (allow_beyond_limits=True drives them as planned)")
    v, a = _periodic_derivatives(model, q, walk.dt, walk.advance)
    rnea = generalized_forces(with_gravity(model, gravity), q, v, a)
    total = total_contact_wrench(q, rnea)
    data = model.createData()
    ankles = np.zeros((2, n, 3))
    fids = (model.getFrameId(wb.left_ankle), model.getFrameId(wb.right_ankle))
    for k in range(n):
        pin.framesForwardKinematics(model, data, q[k])
        for i, fid in enumerate(fids):
            ankles[i, k] = data.oMf[fid].translation
    left, right = _feet_wrenches(plan, total, ankles[0], ankles[1])
    tau = joint_torques(wb, q, rnea, left, right)
    soles = []
    for side, wrench, ground in (("left", left, walk.ground_ankle_left),
                                 ("right", right, walk.ground_ankle_right)):
        ankle = ankles[0] if side == "left" else ankles[1]
        moment = wrench[:, 3:] + np.cross(ankle - ground, wrench[:, :3])  # about the ground
        touching = np.asarray(getattr(walk, f"contact_{side}"), dtype=bool)
        soles.append(check_contact(walk.t, getattr(walk, f"sole_{side}"), ground,
                                   wrench[:, :3], moment, mu, in_contact=touching,
                                   tolerance=1e-6))
    return PlannedDynamics(
        model=wb, t=np.asarray(walk.t, dtype=float), q=q, v=v, a=a, tau=tau,
        wrench_total=total, wrench_left=left, wrench_right=right, sole_left=soles[0],
        sole_right=soles[1], zmp=zmp_from_wrench(total[:, :3], total[:, 3:]),
        zmp_planned=np.asarray(walk.zmp_plan, dtype=float), leg_residual=residual,
        balance_height_error=balance.height(pitch, roll) - plan.balance_height,
        limit_excess=excess, mu=float(mu))


def _limit_excess(model: pin.Model, q: Array) -> dict[str, float]:
    """How far [rad] each one-DOF joint goes beyond its position limits (those that do)."""
    out = {}
    for j in range(2, model.njoints):
        i = model.joints[j].idx_q
        over = max(float(model.lowerPositionLimit[i] - q[:, i].min()),
                   float(q[:, i].max() - model.upperPositionLimit[i]))
        if over > 1e-9:
            out[model.names[j]] = over
    return out


def tilt_from_vertical(plan: FftTrunkResult) -> Array:
    """The planner's tilt of the weight from the vertical through its pivot [rad] (N,)."""
    r = plan.walk.layout.pendulum_radius
    return np.asarray(np.arcsin(np.hypot(plan.balance[:, 0], plan.balance[:, 1]) / r),
                      dtype=float)


__all__ = ["LEG_TOLERANCE", "PITCH_JOINT", "ROLL_JOINT", "PlannedDynamics",
           "PlannedMotionError", "planned_dynamics", "tilt_from_vertical"]
