"""Whole-body inverse kinematics by CoM-Jacobian resolution (the method of seed 001).

The tasks (:data:`TASKS`) are the CoM position (3 rows), the position and orientation of each
ankle frame (3 + 3 rows each) and the orientation of the trunk frame (3 rows), 18 rows in all
(stacked internally with the CoM height last, see ``_Kinematics``).  The unknowns are the
free-flyer base (6) and the joints on the chains from the root to the two ankle frames (the
legs).  For the 6-DOF legs of the seed robots the system is
square; longer legs take the minimum-norm step.

A model with a balance weight (``WholeBodyModel.balance_joints``, seed 002) also solves those
joints, with one more task: the midpoint of the two hip frames where the gait NLP puts the
hips when it checks the legs' reach, at the planned CoM shifted down by the standing pose's
CoM-to-hip height (3 rows; hip = CoM + a vertical offset in the NLP).  The weight then moves
the CoM horizontally, as seed 002's balance weight does.  The CoM height is not imposed for
such a model (its row is dropped, 20 equations for 20 unknowns): as the weight tilts its
height changes (z_T = sqrt(r^2 - x_T^2 - y_T^2) above the pivot) and the legs move their
masses, so keeping the CoM height would move the pelvis (measured on the seed 002 walk: up to
5.5 mm higher than the NLP's hips, which put the straight swing leg past its reach).  The
CoM height error is reported (``IkResult.com_height_error``) and bounded by
``IkSettings.com_height_tolerance``.  Every other joint (arms, a head) is held at
``q_neutral``, because the gait NLP plans nothing for it.

Each sample is solved by Gauss-Newton steps with Levenberg-Marquardt damping,

    dq = (J^T J + lambda^2 I)^-1 J^T e      (or J^T (J J^T + lambda^2 I)^-1 e, the smaller),

in two passes (see :func:`solve_ik`).  The batched pass takes these steps for all samples
at once, in NumPy (:mod:`optgait.wholebody.kinematics`: the call overhead of Pinocchio per
sample from Python was most of the IK's time), from the correction loop's last joint
trajectory or from the cubic interpolation of samples 50 ms apart solved one by one; a sample
converges there or is handed on.  The per-sample path solves what is left (and everything
for a model the batched kinematics does not cover, or with more unknowns than equations),
warm-started from the previous three samples' solutions (quadratic extrapolation on the
configuration manifold; at 1 ms it often meets the tolerances without a step), with chord
steps that reuse the last Cholesky factor while it contracts the error by 100 per step.
Both passes judge convergence on the error evaluated at the final configuration with the
same tolerances, so they give the same solution to those tolerances: where the system is
square or overdetermined, the solution near the guess is unique.  Joint position
limits are kept by an active set in the per-sample path: a step that would cross a limit
stops the joint there, its column is removed and the step is solved again for the rest (the
batched pass hands such a sample on).  A sample has converged when
every position error is below ``tol_position`` and every orientation error below
``tol_rotation``; the residuals of the final iterate are reported per sample and per task.

Velocities and accelerations are finite differences of the joint trajectory (central,
second order, on the configuration manifold with ``pin.difference``), so that ``q``, ``v`` and
``a`` are one consistent motion; the CoM acceleration they imply differs from the planned one
by the differencing error, which the verification reports through the whole-body ZMP.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import cast

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from optgait.errors import OptgaitError
from optgait.linalg import Cholesky
from optgait.wholebody.base import WholeBodyModel
from optgait.wholebody.kinematics import (
    BatchKinematics,
    Index,
    Poses,
    batch_kinematics,
    blocks,
    integrate,
    log3,
)

Array = NDArray[np.float64]

TASKS: tuple[str, ...] = ("CoM position", "left ankle position", "left ankle orientation",
                          "right ankle position", "right ankle orientation",
                          "trunk orientation", "hip centre over the CoM")
"""The IK tasks, in the order of ``IkResult.task_residual``'s columns."""

_POSITION_TASKS = (0, 1, 3, 6)
_ROTATION_TASKS = (2, 4, 5)


class IkError(OptgaitError):
    """A whole-body IK target could not be met.

    Attributes:
        t: Time of the first sample that failed [s].
        task: Name of the task with the largest residual there (one of :data:`TASKS`).
        residual: That task's residual [m or rad].

    """

    def __init__(self, t: float, task: str, residual: float, unit: str,
                 at_limits: list[str] | None = None) -> None:
        self.t = t
        self.task = task
        self.residual = residual
        self.at_limits = list(at_limits or [])
        hint = (f"; at their limits: {', '.join(self.at_limits)}" if self.at_limits
                else " (outside the legs' reach?)")
        super().__init__(f"whole-body IK failed at t = {t:.3f} s: the {task} is "
                         f"{residual:.3g} {unit} from its target{hint}")


@dataclass(frozen=True)
class IkTargets:
    """What the IK tracks at each sample; world frame x forward, y left, z up."""

    t: Array
    """(N,) sample times [s], uniformly spaced."""
    com: Array
    """(N, 3) CoM position [m]."""
    ankle_left: Array
    """(N, 3) left ankle frame origin [m]."""
    ankle_right: Array
    """(N, 3) right ankle frame origin [m]."""
    pitch_left: Array
    """(N,) left foot pitch about the world y axis [rad] (positive: toes down); 0 is flat."""
    pitch_right: Array
    """(N,) right foot pitch [rad]."""

    def __post_init__(self) -> None:
        n = len(self.t)
        for name in ("com", "ankle_left", "ankle_right"):
            if np.shape(getattr(self, name)) != (n, 3):
                raise ValueError(f"IkTargets.{name} must have shape ({n}, 3), got "
                                 f"{np.shape(getattr(self, name))}")
        for name in ("pitch_left", "pitch_right"):
            if np.shape(getattr(self, name)) != (n,):
                raise ValueError(f"IkTargets.{name} must have shape ({n},), got "
                                 f"{np.shape(getattr(self, name))}")


@dataclass(frozen=True)
class IkSettings:
    """Tolerances and effort of the IK."""

    tol_position: float = 1e-10
    """Convergence when every position error is below this [m].  Tight, because the
    accelerations are second differences: an error e in q costs about 4 e / dt^2 in a."""
    tol_rotation: float = 1e-10
    """Convergence when every orientation error is below this [rad]."""
    max_iter: int = 30
    """Gauss-Newton iterations per sample (a warm-started sample needs one or two)."""
    damping: float = 1e-6
    """Levenberg-Marquardt damping lambda at zero error; it grows with the error as
    lambda^2 = damping^2 + (damping_gain |e|)^2."""
    damping_gain: float = 1e-2
    """Growth of the damping with the error norm [1/m]."""
    stall_ratio: float = 0.99
    """A sample is given up after four steps in a row that each leave more than this
    fraction of the error norm, or are rejected (a target out of reach, or held off by a
    joint limit).  A step that increases the error is rejected and the damping raised."""
    max_step: float = 0.5
    """Largest joint or base change in one iteration [rad or m]; longer steps are scaled."""
    com_height_tolerance: float = 0.01
    """With a balance weight, where the CoM height is not imposed: the largest distance of
    the whole-body CoM height from the planned one for a converged sample [m].  A height
    error dz changes the ZMP by about x_rel dz'' / g + dz x''/g (x_rel the CoM's horizontal
    distance from the ZMP), which the whole-body ZMP check measures."""
    batch: bool = True
    """Solve the samples together first (:func:`solve_ik`'s batched pass), the per-sample
    path taking only the samples it leaves; False: every sample by the per-sample path (the
    reference the tests compare with; same tolerances, several times slower)."""


@dataclass(frozen=True)
class IkResult:
    """Joint trajectory and per-sample diagnostics."""

    t: Array
    """(N,) sample times [s]."""
    q: Array
    """(N, nq) configurations, free flyer first (Pinocchio's conventions)."""
    v: Array
    """(N, nv) velocities from central differences of ``q``."""
    a: Array
    """(N, nv) accelerations from second differences of ``q``."""
    converged: NDArray[np.bool_]
    """(N,) the sample met both tolerances."""
    task_residual: Array
    """(N, 7) residual norm of each task in :data:`TASKS` [m or rad] (the hip-centre task is
    0 for a model without a balance weight; with one, the CoM task is its horizontal part,
    the height being in ``com_height_error``)."""
    iterations: NDArray[np.int64]
    """(N,) Gauss-Newton iterations used."""
    limited_joints: tuple[str, ...] = ()
    """Names of the joints with position limits (for the failure message)."""
    limited_q: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    """Their indices in ``q``."""
    lower: Array = field(default_factory=lambda: np.zeros(0))
    """Their lower limits [rad or m]."""
    upper: Array = field(default_factory=lambda: np.zeros(0))
    """Their upper limits."""
    com_height_error: Array = field(default_factory=lambda: np.zeros(0))
    """(N,) planned minus whole-body CoM height [m]: 0 up to the tolerance for a model
    whose IK imposes the CoM height, the relaxed height for one with a balance weight."""
    batched: NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, dtype=bool))
    """(N,) the sample was solved by the batched pass (``iterations`` then counts its
    Newton and chord steps there), not by the per-sample path."""

    def joints_at_limits(self, k: int) -> list[str]:
        """Joints at (within 1e-6 of) a position limit at sample ``k``."""
        qk = self.q[k, self.limited_q]
        hit = (qk <= self.lower + 1e-6) | (qk >= self.upper - 1e-6)
        return [self.limited_joints[i] for i in np.flatnonzero(hit)]

    @property
    def position_residual(self) -> Array:
        """(N,) largest position residual (CoM, ankles) [m]."""
        return np.max(self.task_residual[:, list(_POSITION_TASKS)], axis=1)

    @property
    def rotation_residual(self) -> Array:
        """(N,) largest orientation residual (ankles, trunk) [rad]."""
        return np.max(self.task_residual[:, list(_ROTATION_TASKS)], axis=1)

    @property
    def ok(self) -> bool:
        """Every sample converged."""
        return bool(np.all(self.converged))

    def failure(self) -> IkError | None:
        """The first failed sample as an :class:`IkError` (time and task), or None."""
        bad = np.flatnonzero(~self.converged)
        if not bad.size:
            return None
        k = int(bad[0])
        row = self.task_residual[k]
        scaled = row.copy()
        scaled[list(_ROTATION_TASKS)] *= 0.1  # 0.1 rad counts like 1 cm
        j = int(np.argmax(scaled))
        return IkError(float(self.t[k]), TASKS[j], float(row[j]),
                       "rad" if j in _ROTATION_TASKS else "m", self.joints_at_limits(k))


_POSITION = pin.KinematicLevel.POSITION
"""Kinematic level of the CoM in :meth:`_Kinematics.error` (looked up once, not per call)."""
_FLAT = np.eye(3)
"""The flat-foot orientation target (compared by identity to skip a product)."""


def rotation_y(angle: float) -> Array:
    """Rotation matrix about the y axis by ``angle`` [rad]."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def leg_joints(wb: WholeBodyModel) -> list[int]:
    """Joint indices on the chains from the root to the two ankle frames (root excluded)."""
    model = wb.model
    joints: set[int] = set()
    for frame in (wb.left_ankle, wb.right_ankle):
        parent = model.frames[model.getFrameId(frame)].parentJoint
        joints.update(int(j) for j in model.supports[parent])
    joints.discard(0)
    joints.discard(1)  # the free flyer
    return sorted(joints)


class _Kinematics:
    """Workspace of one IK run: the data, frame ids, the active velocity columns and rows.

    Rows of the stacked error: CoM x, y (0:2); left ankle position (2:5) and orientation
    (5:8); right ankle position (8:11) and orientation (11:14); trunk orientation (14:17);
    then the CoM height (17) — or, with a balance weight, the hip centre (17:20) and the CoM
    height (20), which is not solved for.  The solved rows are the first ``n_solved``, so
    the solver works on a view.
    """

    def __init__(self, wb: WholeBodyModel) -> None:
        model = wb.model
        if model.joints[1].shortname() != "JointModelFreeFlyer":
            raise ValueError(f"model {wb.name}: the first joint must be a free flyer, got "
                             f"{model.joints[1].shortname()}")
        self.model = model
        self.data = model.createData()
        self.frames = []
        self.balance = bool(wb.balance_joints)
        task_frames = [wb.left_ankle, wb.right_ankle, wb.trunk]
        if self.balance:
            task_frames += [wb.left_hip, wb.right_hip]
        for name in task_frames:
            if not model.existFrame(name):
                raise ValueError(f"model {wb.name}: no frame named {name!r}")
            self.frames.append(model.getFrameId(name))
        self.left, self.right, self.trunk = self.frames[:3]
        solved = leg_joints(wb)
        for name in wb.balance_joints:
            if not model.existJointName(name):
                raise ValueError(f"model {wb.name}: no balance-weight joint named {name!r}")
            solved.append(int(model.getJointId(name)))
        cols = list(range(6))
        limited_v: list[int] = []
        lower: list[float] = []
        upper: list[float] = []
        limited_q: list[int] = []
        names: list[str] = []
        for j in solved:
            joint = model.joints[j]
            cols += list(range(joint.idx_v, joint.idx_v + joint.nv))
            if joint.nq == joint.nv:
                for k in range(joint.nq):
                    lo = float(model.lowerPositionLimit[joint.idx_q + k])
                    hi = float(model.upperPositionLimit[joint.idx_q + k])
                    if math.isfinite(lo) or math.isfinite(hi):
                        names.append(model.names[j] if joint.nq == 1 else
                                     f"{model.names[j]}[{k}]")
                        limited_v.append(joint.idx_v + k)
                        limited_q.append(joint.idx_q + k)
                        lower.append(lo)
                        upper.append(hi)
        self.cols = np.array(cols)
        self.all_cols = cols == list(range(model.nv))
        # positions of the limited joints within ``cols``
        col_pos = {c: i for i, c in enumerate(cols)}
        self.lim_col = np.array([col_pos[v] for v in limited_v], dtype=int)
        self.lim_q = np.array(limited_q, dtype=int)
        self.lower = np.array(lower)
        self.upper = np.array(upper)
        self.limited_names = tuple(names)
        self.rows = 21 if self.balance else 18
        self.n_solved = 20 if self.balance else 18
        self.z_row = 20 if self.balance else 17
        extra = [17, 18, 19] if self.balance else [17]
        self.pos_rows = np.array([0, 1, 2, 3, 4, 8, 9, 10, *extra])
        self.rot_rows = np.array([5, 6, 7, 11, 12, 13, 14, 15, 16])
        self.hip_drop = 0.0
        if self.balance:  # the standing pose's CoM-to-hip height
            data = model.createData()
            com = pin.centerOfMass(model, data, wb.q_neutral)
            pin.framesForwardKinematics(model, data, wb.q_neutral)
            hips = 0.5 * (data.oMf[self.frames[3]].translation[2]
                          + data.oMf[self.frames[4]].translation[2])
            self.hip_drop = float(com[2] - hips)
        self.jac = np.zeros((self.n_solved, model.nv))

    def goals(self, com: Array, left: Array, right: Array) -> Array:
        """Stacked targets (N, rows) of the error rows; 0 in the orientation rows."""
        goal = np.zeros((len(com), self.rows))
        goal[:, 0:2] = com[:, :2]
        goal[:, 2:5] = left
        goal[:, 8:11] = right
        if self.balance:
            goal[:, 17:20] = com
            goal[:, 19] -= self.hip_drop
        goal[:, self.z_row] = com[:, 2]
        return goal

    def error(self, q: Array, goal: Array, rot_left: Array, rot_right: Array) -> Array:
        """Stacked task error e (18, or 21 with a balance weight) at ``q``, a new array.

        ``goal`` is one row of :meth:`goals`; the orientation rows are
        ``log3(R_target R^T)`` of each ankle and ``log3(R^T)`` of the trunk.  One
        ``concatenate`` of the current values keeps the per-call overhead low.
        """
        model, data = self.model, self.data
        place, log3 = pin.updateFramePlacement, pin.log3  # looked up once per call
        pin.forwardKinematics(model, data, q)  # joints, the CoM and only the task frames
        c = pin.centerOfMass(model, data, _POSITION, False)
        ml = place(model, data, self.left)
        mr = place(model, data, self.right)
        rl, rr = ml.rotation, mr.rotation
        # current values; the orientation rows are -log3(R_target R^T) = log3(R R_target^T)
        parts = [c[:2], ml.translation, log3(rl if rot_left is _FLAT else rl @ rot_left.T),
                 mr.translation, log3(rr if rot_right is _FLAT else rr @ rot_right.T),
                 log3(place(model, data, self.trunk).rotation)]
        if self.balance:
            parts.append(0.5 * (place(model, data, self.frames[3]).translation
                                + place(model, data, self.frames[4]).translation))
        parts.append(c[2:])
        return goal - np.concatenate(parts)

    def jacobian(self, q: Array) -> Array:
        """Jacobian (n_solved, len(cols)) of the solved rows at ``q``, a new array."""
        model, data = self.model, self.data
        pin.computeJointJacobians(model, data, q)  # getFrameJacobian places its frame
        jac = self.jac
        j_com = pin.jacobianCenterOfMass(model, data, False)
        jac[0:2] = j_com[:2]
        lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        fl, fr, ft = self.frames[:3]
        jac[2:8] = pin.getFrameJacobian(model, data, fl, lwa)
        jac[8:14] = pin.getFrameJacobian(model, data, fr, lwa)
        jac[14:17] = pin.getFrameJacobian(model, data, ft, lwa)[3:]
        if self.balance:
            hl, hr = self.frames[3:]
            jac[17:20] = 0.5 * (pin.getFrameJacobian(model, data, hl, lwa)[:3]
                                + pin.getFrameJacobian(model, data, hr, lwa)[:3])
        else:
            jac[17] = j_com[2]
        return jac.copy() if self.all_cols else jac[:, self.cols]

    def residuals(self, e: Array) -> Array:
        """Per-task residual norms (N, 7) of stacked errors (N, rows), in :data:`TASKS` order.

        With a balance weight the CoM task is its horizontal part only.
        """
        sq = e * e
        out = np.zeros((len(e), len(TASKS)))
        if self.balance:
            out[:] = np.sqrt(np.add.reduceat(sq[:, :20], [0, 2, 5, 8, 11, 14, 17], axis=1))
        else:
            out[:, :6] = np.add.reduceat(sq[:, :17], [0, 2, 5, 8, 11, 14], axis=1)
            out[:, 0] += sq[:, 17]
            np.sqrt(out, out=out)
        return out


class _Factor:
    """The Cholesky factor of one damped normal matrix; chord steps reuse it."""

    def __init__(self, jac: Array, damping2: float) -> None:
        m, n = jac.shape
        self.jac = jac
        self.tall = n <= m
        normal = jac.T @ jac if self.tall else jac @ jac.T
        normal.flat[:: normal.shape[0] + 1] += damping2
        self.normal = normal
        self.chol = Cholesky(normal)  # LAPACK directly: np.linalg.solve's overhead dominates

    def step(self, e: Array) -> Array:
        rhs = self.jac.T @ e if self.tall else e
        if self.chol.ok:
            x = self.chol.solve(rhs)
        else:  # not positive definite to working precision
            x = cast(Array, np.linalg.lstsq(self.normal, rhs, rcond=None)[0])
        return cast(Array, x if self.tall else self.jac.T @ x)


def _step(jac: Array, e: Array, damping2: float) -> tuple[Array, _Factor]:
    """Damped least-squares step for ``J dq = e``, and the factor that gave it."""
    factor = _Factor(jac, damping2)
    return factor.step(e), factor


CHORD_RATIO = 1e-4
"""The batched pass refreshes a sample's Jacobian after a chord step that left more than
this fraction of the squared error (the per-sample path's: a contraction by 100)."""
BATCH_ITERATIONS = 8
"""Newton steps the batched pass of :func:`solve_ik` takes at most; a sample not converged
by then (or whose step was rejected or would cross a joint limit) is solved by the
per-sample path."""
COARSE_SPACING = 0.05
"""Spacing of the samples solved one by one for the batched pass's initial guess [s] (the
rest start from their cubic interpolation: about 1e-4 rad from the answer on the seed
walks)."""


@dataclass
class _Solved:
    """The samples solved so far: joint trajectory, errors and convergence (filled in place)."""

    q: Array
    errors: Array
    converged: NDArray[np.bool_]
    iterations: NDArray[np.int64]
    done: NDArray[np.bool_]
    """The sample's ``q`` and ``errors`` are final (converged or given up)."""

    @classmethod
    def empty(cls, n: int, nq: int, rows: int) -> _Solved:
        return cls(q=np.empty((n, nq)), errors=np.empty((n, rows)),
                   converged=np.zeros(n, dtype=bool), iterations=np.zeros(n, dtype=np.int64),
                   done=np.zeros(n, dtype=bool))


def solve_ik(wb: WholeBodyModel, targets: IkTargets, settings: IkSettings | None = None,
             q0: Array | None = None, q_guess: Array | None = None) -> IkResult:
    """Joint trajectory that puts the CoM, ankles and trunk on their targets.

    Two passes.  The batched pass (:class:`_Batch`, for models of a free flyer and revolute
    joints whose IK has no more unknowns than equations, so that its solution is unique
    near the guess) takes damped Newton steps for all samples at once, from ``q_guess``
    or, without one, from the cubic interpolation of the samples every
    :data:`COARSE_SPACING` solved by the per-sample path; a sample converges there, or is
    handed on.  The per-sample path then solves the samples left, in time order: each starts
    from the extrapolation of the last two solutions.  When the last sample converged in
    one step, it takes chord steps with the factor of the last Jacobian (a previous
    sample's: at 1 ms the Jacobian hardly changes), else a Newton step.  A chord step that
    contracts the error by less than a factor 100, or would cross a joint limit, is followed
    by a Newton step with a fresh Jacobian at the current iterate.  Convergence is always
    judged on the error evaluated at the final configuration, with the same tolerances in
    both passes.

    Parameters
    ----------
    wb
        The whole-body model.
    targets
        CoM, ankle positions and foot pitches over time.
    settings
        Tolerances and iteration limits (defaults: :class:`IkSettings`).
    q0
        Initial guess for the first sample (default ``wb.q_neutral`` shifted so that its CoM
        is above the first target).
    q_guess
        (N, nq) the joint trajectory of a slightly different plan (the last iteration of
        the correction loop): the batched pass starts from it, and a sample left to the
        per-sample path starts from the quadratic extrapolation of its three predecessors
        plus the guess's own departure from its extrapolation there (what the two plans
        share); ``q0`` is ignored.

    Returns
    -------
    IkResult
        ``q``, finite-difference ``v`` and ``a``, and per-sample convergence and residuals.
        It does not raise on an unmet target; :meth:`IkResult.failure` names the first one.

    """
    settings = settings or IkSettings()
    kin = _Kinematics(wb)
    model = wb.model
    n = len(targets.t)
    if q_guess is not None and np.shape(q_guess) != (n, model.nq):
        raise ValueError(f"q_guess must have shape ({n}, {model.nq}), got {np.shape(q_guess)}")
    if q_guess is not None:
        q_start = np.asarray(q_guess[0], dtype=float).copy()
    elif q0 is None:
        q_start = wb.q_neutral.copy()
        pin.centerOfMass(model, kin.data, q_start)
        q_start[:3] += targets.com[0] - kin.data.com[0]
    else:
        q_start = np.asarray(q0, dtype=float).copy()
    pitch_left = np.asarray(targets.pitch_left, dtype=float)
    pitch_right = np.asarray(targets.pitch_right, dtype=float)
    goals = kin.goals(np.asarray(targets.com, dtype=float),
                      np.asarray(targets.ankle_left, dtype=float),
                      np.asarray(targets.ankle_right, dtype=float))
    t = np.asarray(targets.t, dtype=float)
    solved = _Solved.empty(n, model.nq, kin.rows)
    batch = _Batch.of(kin) if settings.batch else None
    stride = max(1, round(COARSE_SPACING / float(t[1] - t[0]))) if n > 1 else 1
    if batch is not None and (q_guess is not None or (stride > 1 and n >= 4 * stride)):
        if q_guess is not None:
            start = np.asarray(q_guess, dtype=float)
        else:
            start = _coarse_guess(kin, goals, pitch_left, pitch_right, settings, q_start, t,
                                  stride)
        batch.newton(start, goals, pitch_left, pitch_right, settings, solved)
    batched = solved.done.copy()
    _sequential(kin, goals, pitch_left, pitch_right, settings, q_start, q_guess, solved)
    residual = kin.residuals(solved.errors)
    com_height_error = solved.errors[:, kin.z_row].copy()
    v, a = joint_derivatives(model, solved.q, targets.t)
    return IkResult(t=t, q=solved.q, v=v, a=a, converged=solved.converged,
                    task_residual=residual, iterations=solved.iterations,
                    limited_joints=kin.limited_names, limited_q=kin.lim_q.astype(np.int64),
                    lower=kin.lower, upper=kin.upper, com_height_error=com_height_error,
                    batched=batched)


def _coarse_guess(kin: _Kinematics, goals: Array, pitch_left: Array, pitch_right: Array,
                  settings: IkSettings, q_start: Array, t: Array, stride: int) -> Array:
    """Every ``stride``-th sample (and the last) solved one by one, the rest interpolated.

    (Solving these samples batched in turn, from every 4th of them, saved 0-10 % of the
    IK's time on the bundled walks: not worth a second level.)
    """
    n = len(t)
    knots = np.arange(0, n, stride)
    if n and knots[-1] != n - 1:
        knots = np.append(knots, n - 1)
    coarse = _Solved.empty(len(knots), kin.model.nq, kin.rows)
    _sequential(kin, goals[knots], pitch_left[knots], pitch_right[knots], settings, q_start,
                None, coarse)
    return _interpolate(t[knots], coarse.q, t)


def _interpolate(tk: Array, qk: Array, t: Array) -> Array:
    """Configurations at ``t`` from those at the knots ``tk``.

    Cubic Hermite interpolation with Catmull-Rom slopes, per coordinate (the base
    quaternion's too, then normalised).
    """
    qk = qk.copy()
    flip = np.cumprod(np.r_[1.0, np.sign(np.sum(qk[1:, 3:7] * qk[:-1, 3:7], axis=1) + 1e-300)])
    qk[:, 3:7] *= flip[:, None]  # one sign for the whole quaternion path
    slope = np.empty_like(qk)
    slope[1:-1] = (qk[2:] - qk[:-2]) / (tk[2:] - tk[:-2])[:, None]
    slope[0] = (qk[1] - qk[0]) / (tk[1] - tk[0])
    slope[-1] = (qk[-1] - qk[-2]) / (tk[-1] - tk[-2])
    seg = np.clip(np.searchsorted(tk, t, side="right") - 1, 0, len(tk) - 2)
    h = (tk[seg + 1] - tk[seg])[:, None]
    u = (t - tk[seg])[:, None] / h
    u2, u3 = u * u, u * u * u
    q = ((2 * u3 - 3 * u2 + 1) * qk[seg] + (u3 - 2 * u2 + u) * h * slope[seg]
         + (3 * u2 - 2 * u3) * qk[seg + 1] + (u3 - u2) * h * slope[seg + 1])
    q[:, 3:7] /= np.linalg.norm(q[:, 3:7], axis=1)[:, None]
    return q


class _Batch:
    """The IK's damped Newton steps for many samples at once (NumPy over the samples)."""

    def __init__(self, kin: _Kinematics, batch: BatchKinematics) -> None:
        self.kin = kin
        self.bk = batch
        self.cols = [int(c) for c in kin.cols]

    @classmethod
    def of(cls, kin: _Kinematics) -> _Batch | None:
        """The batched pass for ``kin``'s model, or None where it does not apply.

        It needs the batched kinematics (a free flyer and revolute joints) and no more
        unknowns than solved rows: with more, the solution is not unique and depends on the
        path (the per-sample path's minimum-norm steps).
        """
        if len(kin.cols) > kin.n_solved:
            return None
        batch = batch_kinematics(kin.model, kin.frames)
        return None if batch is None else cls(kin, batch)

    def error(self, q: Array, goal: Array, pitch_left: Array, pitch_right: Array
              ) -> tuple[Poses, Array, Array]:
        """Poses, stacked errors (M, rows) as :meth:`_Kinematics.error`'s, largest angle."""
        kin = self.kin
        poses = self.bk.poses(q)
        fl, fr, ft = kin.frames[:3]
        rot_l, ang_l = log3(_relative(poses.frame_rotation[fl], pitch_left))
        rot_r, ang_r = log3(_relative(poses.frame_rotation[fr], pitch_right))
        rot_t, ang_t = log3(poses.frame_rotation[ft])
        c = poses.com
        parts = [c[:, :2], poses.frame_position[fl], rot_l, poses.frame_position[fr], rot_r,
                 rot_t]
        if kin.balance:
            parts.append(0.5 * (poses.frame_position[kin.frames[3]]
                                + poses.frame_position[kin.frames[4]]))
        parts.append(c[:, 2:])
        return poses, goal - np.hstack(parts), np.maximum(np.maximum(ang_l, ang_r), ang_t)

    def jacobian(self, poses: Poses, index: Index | None = None) -> Array:
        """(M, n_solved, len(cols)) Jacobian of the solved rows.

        The rows of :meth:`_Kinematics.jacobian`, at the configurations ``index`` selects
        (default: all).
        """
        kin, bk, cols = self.kin, self.bk, self.cols
        j_com = bk.com_jacobian(poses, cols, index)
        # zeros: the frames' Jacobians are written into their rows, columns they lack left
        jac = np.zeros((len(j_com), kin.n_solved, len(cols)))
        fl, fr, ft = kin.frames[:3]
        jac[:, 0:2] = j_com[:, :2]
        bk.frame_jacobian(poses, fl, cols, index, out=jac[:, 2:8])
        bk.frame_jacobian(poses, fr, cols, index, out=jac[:, 8:14])
        bk.frame_jacobian(poses, ft, cols, index, rows="angular", out=jac[:, 14:17])
        if kin.balance:
            hl, hr = kin.frames[3:]
            hips = jac[:, 17:20]
            np.add(bk.frame_jacobian(poses, hl, cols, index, rows="linear"),
                   bk.frame_jacobian(poses, hr, cols, index, rows="linear"), out=hips)
            hips *= 0.5
        else:
            jac[:, 17] = j_com[:, 2]
        return jac

    def newton(self, start: Array, goals: Array, pitch_left: Array, pitch_right: Array,
               settings: IkSettings, out: _Solved) -> None:
        """:meth:`newton_block` on blocks of ``kinematics.BLOCK`` samples.

        Its arrays (up to 2048 x 20 x 20 doubles) then stay in the cache: a 1 ms walk's
        16,001 samples in one block took 2.5 times as long.
        """
        for block in blocks(len(start)):
            self.newton_block(start[block], goals[block], pitch_left[block],
                              pitch_right[block], settings, block.start, out)

    def newton_block(self, start: Array, goals: Array, pitch_left: Array,
                     pitch_right: Array, settings: IkSettings, offset: int,
                     out: _Solved) -> None:
        """Damped Newton steps from ``start`` (M, nq); converged samples go into ``out``.

        Sample ``i`` of the block is sample ``offset + i`` of ``out``.  The per-sample
        path's steps without its active set: a Newton step (fresh Jacobian, the damping of
        the current error), then chord steps with that sample's factor while each
        contracts the error by at least 100.  A sample whose step is rejected (the error
        grows) or would cross a joint limit, or whose orientation error is beyond 3 rad
        (where the batched ``log3`` loses its axis), leaves this pass not done.
        """
        kin = self.kin
        ns = kin.n_solved
        active = np.arange(len(start))
        q = start.copy()
        if kin.lim_q.size:  # as in the per-sample path: the guess clamped to the limits
            q[:, kin.lim_q] = np.clip(q[:, kin.lim_q], kin.lower, kin.upper)
        height_tol = settings.com_height_tolerance if kin.balance else math.inf
        damping_min2, gain2 = settings.damping ** 2, settings.damping_gain ** 2
        ee_last = np.full(len(q), np.inf)
        n_cols = len(self.cols)
        # J of each sample's last Newton step, stored as computed: the rows a sample's
        # departure drops are then contiguous to copy (J^T, a strided view, was slow to)
        jac_last = np.zeros((len(q), ns, n_cols))
        low = np.zeros((len(q), n_cols, n_cols))  # the Cholesky factor of J^T J + lambda^2 I
        fresh = np.ones(len(q), dtype=bool)  # the next step needs a fresh Jacobian
        for it in range(BATCH_ITERATIONS + 1):
            poses, e, angle = self.error(q, goals[active], pitch_left[active],
                                         pitch_right[active])
            es = e[:, :ns]
            ee = np.einsum("ij,ij->i", es, es)
            keep = (ee < ee_last) & (angle < 3.0)
            met = ((np.abs(es[:, kin.pos_rows]).max(axis=1) <= settings.tol_position)
                   & (np.abs(es[:, kin.rot_rows]).max(axis=1) <= settings.tol_rotation) & keep)
            if met.any():
                k = offset + active[met]
                out.q[k], out.errors[k], out.iterations[k] = q[met], e[met], it
                out.converged[k] = np.abs(e[met, kin.z_row]) <= height_tol
                out.done[k] = True
            keep &= ~met
            if it == BATCH_ITERATIONS or not keep.any():
                return
            fresh |= ee > CHORD_RATIO * ee_last
            need = fresh & keep
            if not keep.all():
                active, q, e, es, ee = active[keep], q[keep], e[keep], es[keep], ee[keep]
                jac_last, low, fresh = jac_last[keep], low[keep], fresh[keep]
            if need.any():
                jac = self.jacobian(poses, None if need.all() else np.flatnonzero(need))
                normal = np.matmul(jac.transpose(0, 2, 1), jac)
                # the diagonal as a strided view (an indexed update gathers and scatters)
                normal.reshape(len(normal), -1)[:, ::n_cols + 1] += (
                    damping_min2 + gain2 * ee[fresh])[:, None]
                try:
                    factor = np.linalg.cholesky(normal)
                except np.linalg.LinAlgError:
                    return  # not positive definite to working precision: the per-sample path
                if fresh.all():
                    low, jac_last = factor, jac
                else:
                    low[fresh], jac_last[fresh] = factor, jac
                fresh[:] = False
            dq = _cholesky_solve(low, np.einsum("mij,mj->mi", jac_last.transpose(0, 2, 1), es))
            biggest = np.abs(dq).max(axis=1)
            dq *= np.minimum(1.0, settings.max_step / np.maximum(biggest, 1e-300))[:, None]
            if kin.lim_q.size:
                new = q[:, kin.lim_q] + dq[:, kin.lim_col]
                inside = ~((new > kin.upper) | (new < kin.lower)).any(axis=1)
                if not inside.all():
                    active, q, dq, ee = active[inside], q[inside], dq[inside], ee[inside]
                    jac_last, low, fresh = jac_last[inside], low[inside], fresh[inside]
                    if not len(active):
                        return
            dv = np.zeros((len(q), kin.model.nv))
            dv[:, self.cols] = dq
            q = integrate(q, dv)
            ee_last = ee


def _relative(rotation: Array, pitch: Array) -> Array:
    """``R R_target^T`` with ``R_target`` the rotation about y by ``pitch`` (M,) [rad]."""
    if not pitch.any():
        return rotation
    c, s = np.cos(pitch), np.sin(pitch)
    target_t = np.zeros((len(pitch), 3, 3))  # rotation_y(pitch) transposed
    target_t[:, 0, 0] = target_t[:, 2, 2] = c
    target_t[:, 1, 1] = 1.0
    target_t[:, 0, 2], target_t[:, 2, 0] = -s, s
    return rotation @ target_t


def _cholesky_solve(low: Array, rhs: Array) -> Array:
    """``x`` (M, n) with ``L L^T x = rhs`` for lower triangular factors ``L`` (M, n, n)."""
    n = rhs.shape[1]
    y = np.empty_like(rhs)
    for i in range(n):
        y[:, i] = (rhs[:, i] - np.einsum("mj,mj->m", low[:, i, :i], y[:, :i])) / low[:, i, i]
    x = np.empty_like(rhs)
    for i in range(n - 1, -1, -1):
        x[:, i] = (y[:, i] - np.einsum("mj,mj->m", low[:, i + 1:, i], x[:, i + 1:])
                   ) / low[:, i, i]
    return x


def _sequential(kin: _Kinematics, goals: Array, pitch_left: Array, pitch_right: Array,
                settings: IkSettings, q_start: Array, q_guess: Array | None,
                out: _Solved) -> None:
    """The per-sample path of :func:`solve_ik` for the samples of ``out`` not done."""
    model = kin.model
    n = len(goals)
    q_all, errors, converged, iterations = out.q, out.errors, out.converged, out.iterations
    q = q_start.copy()
    nv = model.nv
    ns = kin.n_solved
    pos_rows, rot_rows = kin.pos_rows, kin.rot_rows
    same_tol = settings.tol_position == settings.tol_rotation
    tol = settings.tol_position
    height_tol = settings.com_height_tolerance if kin.balance else math.inf
    z_row = kin.z_row
    rot_l = [_FLAT if p == 0.0 else rotation_y(float(p)) for p in pitch_left]
    rot_r = [_FLAT if p == 0.0 else rotation_y(float(p)) for p in pitch_right]
    lim_q, lim_col, lower, upper = kin.lim_q, kin.lim_col, kin.lower, kin.upper
    limited = bool(lim_q.size)
    dq_full = np.zeros(nv)
    damping_min2 = settings.damping ** 2
    gain2 = settings.damping_gain ** 2
    max_step = settings.max_step
    stall2 = settings.stall_ratio ** 2
    factor: _Factor | None = None  # carried over from sample to sample
    for k in range(n):
        if out.done[k]:
            factor = None  # solved by the batched pass: no factor of its own to reuse
            continue
        if k >= 3:  # quadratic extrapolation of the last three solutions
            d1 = pin.difference(model, q_all[k - 2], q_all[k - 1])
            d0 = pin.difference(model, q_all[k - 3], q_all[k - 2])
            q = pin.integrate(model, q_all[k - 1], 2.0 * d1 - d0)
            if q_guess is not None:  # plus the guess's own departure from its extrapolation
                g1 = pin.difference(model, q_guess[k - 2], q_guess[k - 1])
                g0 = pin.difference(model, q_guess[k - 3], q_guess[k - 2])
                q = pin.integrate(model, q, pin.difference(
                    model, pin.integrate(model, q_guess[k - 1], 2.0 * g1 - g0), q_guess[k]))
        elif q_guess is not None and k:  # the guess, moved as the last sample moved
            q = pin.integrate(model, q_guess[k], pin.difference(model, q_guess[k - 1],
                                                                q_all[k - 1]))
        elif k == 2:  # linear extrapolation of the last two
            q = pin.integrate(model, q_all[k - 1], pin.difference(model, q_all[k - 2],
                                                                  q_all[k - 1]))
        elif k == 1:
            q = q_all[0].copy()
        if k and iterations[k - 1] > 1:
            factor = None  # the last sample needed several steps: start with a Newton step
        if limited:  # an extrapolation may step past a limit
            q[lim_q] = np.minimum(np.maximum(q[lim_q], lower), upper)
        goal = (goals[k], rot_l[k], rot_r[k])
        e_full = kin.error(q, *goal)
        e = e_full[:ns]
        ee = float(e @ e)
        it = 0
        stalled = 0
        boost = 1.0
        while True:
            if (np.abs(e).max() <= tol if same_tol else
                    (np.abs(e[pos_rows]).max() <= settings.tol_position
                     and np.abs(e[rot_rows]).max() <= settings.tol_rotation)):
                converged[k] = abs(e_full[z_row]) <= height_tol
                break
            if it == settings.max_iter:
                break
            it += 1
            dq = None
            if factor is not None:  # a chord step
                dq = factor.step(e)
                if limited:
                    new = q[lim_q] + dq[lim_col]
                    if ((new > upper) | (new < lower)).any():
                        dq = None
            if dq is None:  # a Newton step with a fresh Jacobian and the active set
                jac = kin.jacobian(q)
                damping2 = (damping_min2 + gain2 * ee) * boost
                dq, factor = _clamped_step(kin, q, jac, e, damping2)
            biggest = float(np.abs(dq).max())
            if biggest > max_step:
                dq *= max_step / biggest
            if kin.all_cols:
                dq_full = dq
            else:
                dq_full[kin.cols] = dq
            q_new = pin.integrate(model, q, dq_full)
            if limited:  # round-off past a limit the active set stopped at
                q_new[lim_q] = np.minimum(np.maximum(q_new[lim_q], lower), upper)
            e_full_new = kin.error(q_new, *goal)
            e_new = e_full_new[:ns]
            ee_new = float(e_new @ e_new)
            ratio = ee_new / max(ee, 1e-300)
            if ratio >= 1.0:  # reject the step: more damping, a fresh Jacobian
                boost *= 100.0
                factor = None
                stalled += 1
                if stalled >= 4:
                    break
                continue  # the next Newton step re-evaluates the Jacobian at q
            boost = max(boost / 10.0, 1.0)
            if ratio > 1e-4:
                factor = None  # the chord contracts too slowly: refresh the Jacobian
            stalled = stalled + 1 if ratio > stall2 else 0
            q, e, e_full, ee = q_new, e_new, e_full_new, ee_new
            if stalled >= 4:  # no progress in four steps: the target is out of reach
                break
        iterations[k] = it
        errors[k] = e_full
        q_all[k] = q
        out.done[k] = True


def _clamped_step(kin: _Kinematics, q: Array, jac: Array, e: Array,
                  damping2: float) -> tuple[Array, _Factor | None]:
    """Damped step with the joints that would cross a position limit stopped at it.

    Returns the step and, when no joint was stopped, the factor for chord steps.
    """
    if not kin.lim_q.size:
        step, factor = _step(jac, e, damping2)
        return step, factor
    q_lim = q[kin.lim_q]
    step, factor = _step(jac, e, damping2)  # most steps cross no limit
    new = q_lim + step[kin.lim_col]
    if not ((new > kin.upper + 1e-12) | (new < kin.lower - 1e-12)).any():
        return step, factor
    n = jac.shape[1]
    free = np.ones(n, dtype=bool)
    dq = np.zeros(n)
    rhs = e.copy()
    for _ in range(n):
        dq_free, factor = _step(jac[:, free], rhs, damping2)
        trial = dq.copy()
        trial[free] = dq_free
        new = q_lim + trial[kin.lim_col]
        over = (new > kin.upper + 1e-12) | (new < kin.lower - 1e-12)
        over &= free[kin.lim_col]
        if not over.any():
            return trial, factor if free.all() else None
        idx = kin.lim_col[over]
        stop = np.clip(new[over], kin.lower[over], kin.upper[over]) - q_lim[over]
        dq[idx] = stop
        free[idx] = False
        rhs = e - jac[:, ~free] @ dq[~free]
        if not free.any():
            break
    return dq, None


def joint_derivatives(model: pin.Model, q: Array, t: Array) -> tuple[Array, Array]:
    """Velocities and accelerations (N, nv) of a sampled joint trajectory.

    Central differences on the configuration manifold, ``v_k = (q_{k+1} - q_{k-1}) / 2 dt``
    and ``a_k = ((q_{k+1} - q_k) - (q_k - q_{k-1})) / dt^2`` with ``-`` meaning
    ``pin.difference``; one-sided at the two ends (the acceleration there repeats its
    neighbour's). On a non-uniform grid (free timing) the three-point formulas of unequal
    spacings h0, h1: ``v_k = (h0^2 d1 + h1^2 d0) / (h0 h1 (h0 + h1))`` and
    ``a_k = 2 (h0 d1 - h1 d0) / (h0 h1 (h0 + h1))``, exact for quadratics like the uniform
    ones.
    """
    n = len(t)
    nv = model.nv
    v = np.zeros((n, nv))
    a = np.zeros((n, nv))
    if n < 2:
        return v, a
    dt = float(t[1] - t[0])
    steps = np.diff(np.asarray(t, float))
    if np.any(steps <= 0.0):
        raise ValueError("joint_derivatives needs increasing sample times")
    d = np.array([pin.difference(model, q[k], q[k + 1]) for k in range(n - 1)])  # (N-1, nv)
    if not np.allclose(steps, dt, rtol=1e-6, atol=1e-12):
        h0, h1 = steps[:-1, None], steps[1:, None]
        v[0] = d[0] / steps[0]
        v[-1] = d[-1] / steps[-1]
        if n > 2:
            den = h0 * h1 * (h0 + h1)
            v[1:-1] = (h0**2 * d[1:] + h1**2 * d[:-1]) / den
            a[1:-1] = 2.0 * (h0 * d[1:] - h1 * d[:-1]) / den
            a[0] = a[1]
            a[-1] = a[-2]
        return v, a
    v[0] = d[0] / dt
    v[-1] = d[-1] / dt
    if n > 2:
        v[1:-1] = (d[:-1] + d[1:]) / (2.0 * dt)
        a[1:-1] = (d[1:] - d[:-1]) / (dt * dt)
        a[0] = a[1]
        a[-1] = a[-2]
    return v, a
