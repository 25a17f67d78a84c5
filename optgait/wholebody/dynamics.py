"""Floating-base inverse dynamics, the contact wrench of each foot and the sole-point forces.

For a floating base the equation of motion ``M a + b = tau + J_L^T w_L + J_R^T w_R`` has no
actuator in its first six rows, so ``rnea(q, v, a)[:6]`` *is* the total contact wrench
(expressed in the base frame); the joint torques follow once the wrench is split between the
feet, ``tau = rnea(q, v, a) - J_L^T w_L - J_R^T w_R`` (whose base rows then vanish).

- Single support: the stance foot carries the total wrench.
- Double support: the split with the least worst friction usage ``|f_t| / (mu f_z)``.
  Written as each foot's force at its centre of pressure c_i on the ground plus a yaw
  moment, a split must satisfy ``sum_i f_z,i c_i = F_z p`` (p the ZMP; the tangential forces
  act in the ground plane and drop out of the horizontal moments), so which normal forces
  and centres of pressure are possible does not depend on how the tangential force is
  shared. And since ``|F_t| <= sum |f_t,i| <= max_i(usage_i) mu F_z``, no split has a worst
  usage below the total's, ``|F_t| / (mu F_z)``, which the proportional share
  ``f_t,i = f_z,i F_t / F_z`` attains. So a QP (proxsuite) first chooses the normal forces
  and moments, and the proportional tangential share then replaces its own (each foot's
  moment about the world origin and so its centre of pressure kept, its free yaw moment
  about the ankle changed; :func:`proportional_share`). The QP's
  unknowns: each foot's wrench ``w = (f, n)`` at its ankle frame origin in world axes.
  Equalities: the two add up to the total. Inequalities, per foot: ``f_z >=
  min_normal_force`` and the centre of pressure inside the convex hull of the foot's sole
  points. The yaw moment is left free. Criterion: minimise ``sum_feet |f|^2 + |n_c|^2 /
  l^2``, with ``n_c`` the moment about the centre of the sole points on the ground and
  ``l = moment_length`` (0.1 m): the smallest forces, each foot's centre of pressure as
  central as the total wrench allows. Both feet are then inside their friction cones
  exactly when the total is; the verdict judges that by the friction usage.
- Sole points: the normal forces at the model's sole points (A, B, C of seed 002, exactly
  determined by ``optgait.contact.three_point_forces``; four corners otherwise, the
  minimum-norm non-negative set) carry each foot's normal force and horizontal moments.

Feet in contact are flat (the ankle frames' axes parallel to the world's) unless the plan
rolls them (``gait.heel_toe``): a foot pitched about y stands on its toe or heel edge, where
its centre of pressure is held and its lifted sole points carry nothing. Wrenches are forces
of the ground on the robot.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from optgait.geometry import convex_hull, ground_contact, halfplanes, pitched
from optgait.wholebody.base import WholeBodyModel
from optgait.wholebody.kinematics import (
    TrajectoryPoses,
    cross,
    quaternion_matrix,
    trajectory_poses,
)
from optgait.zmp import zmp_from_wrench

Array = NDArray[np.float64]
BoolArray = NDArray[np.bool_]



@dataclass(frozen=True)
class ContactSettings:
    """Physical limits and the criterion of the double-support split."""

    mu: float = 0.7
    """Friction coefficient the usage is judged with (the split's tangential share is the
    least-usage one for every mu)."""
    min_normal_force: float = 0.0
    """Smallest normal force a loaded foot may carry in double support [N]."""
    moment_length: float = 0.1
    """Length l that weighs moments against forces in the criterion [m]."""
    eps: float = 1e-8
    """Absolute tolerance of the QP solver [N, N m]."""
    max_iter: int = 200
    """Iterations of the QP solver; a split not found by then counts as impossible (a
    feasible one takes a few dozen from the previous sample's solution)."""


@dataclass(frozen=True)
class ContactForces:
    """Per-sample wrenches of the ground on the robot, world axes, force then moment."""

    total: Array
    """(N, 6) total contact wrench, moment about the world origin [N, N m]."""
    left: Array
    """(N, 6) left foot wrench, moment about the left ankle frame origin."""
    right: Array
    """(N, 6) right foot wrench, moment about the right ankle frame origin."""
    split_ok: BoolArray
    """(N,) the double-support QP found a split with both centres of pressure inside their
    soles (True in single support); friction is judged by the usage, the least possible."""
    sole_left: Array
    """(N, k) normal forces at the left sole points [N] (0 while the foot swings)."""
    sole_right: Array
    """(N, k) normal forces at the right sole points [N]."""
    zmp: Array
    """(N, 2) ZMP of the total wrench on z = 0 [m] (NaN where the normal force is <= 0)."""


def skew(r: Array) -> Array:
    """Cross-product matrices (..., 3, 3) of vectors (..., 3)."""
    r = np.asarray(r, dtype=float)
    out = np.zeros((*r.shape[:-1], 3, 3))
    out[..., 0, 1], out[..., 0, 2] = -r[..., 2], r[..., 1]
    out[..., 1, 0], out[..., 1, 2] = r[..., 2], -r[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -r[..., 1], r[..., 0]
    return out


def generalized_forces(model: pin.Model, q: Array, v: Array, a: Array) -> Array:
    """``rnea(q, v, a)`` for every sample (N, nv), batched (``pin.rneaInParallel``)."""
    pool = pin.ModelPool(model, 1)
    tau = pin.rneaInParallel(1, pool, np.ascontiguousarray(q.T), np.ascontiguousarray(v.T),
                             np.ascontiguousarray(a.T))
    return np.asarray(tau).reshape(model.nv, len(q)).T.copy()


def total_contact_wrench(q: Array, rnea: Array) -> Array:
    """Total contact wrench (N, 6) in world axes about the origin from the base rows.

    ``rnea[:, :6]`` is the wrench in the free-flyer frame about its origin; rotate it to the
    world and move its moment from the base origin ``q[:, :3]`` to the world origin.
    """
    rot = quaternion_matrix(q[:, 3:7])
    force = np.einsum("nij,nj->ni", rot, rnea[:, :3])
    moment = np.einsum("nij,nj->ni", rot, rnea[:, 3:6]) + cross(q[:, :3], force)
    return np.hstack([force, moment])


def shift_wrench(wrench: Array, point: Array) -> Array:
    """The wrench (N, 6) about the origin moved to ``point`` (N, 3): ``n_p = n - p x f``."""
    f = wrench[:, :3]
    return np.hstack([f, wrench[:, 3:] - cross(point, f)])


class _FootGeometry:
    """Inequality rows on one foot's wrench (at the ankle, world axes): CoP, f_z.

    The CoP must lie in the foot's points on the ground (:func:`ground_patch`): the sole's
    hull when flat; on a rolling foot's edge (one equality row, two end caps) or at a single
    point (two equalities). Every patch has the same number of rows (padded with free
    rows), so that one QP takes them all.
    """

    def __init__(self, sole: Array, f_min: float) -> None:
        self.sole = np.asarray(sole, dtype=float)
        self.f_min = f_min
        self.height = float(-np.mean(self.sole[:, 2]))
        hull = convex_hull(self.sole[:, :2])
        if len(hull) < 3:
            raise ValueError("the sole points span no area; a foot needs three points not on "
                             "a line")
        self.n_rows = max(len(hull), 3)
        self.c, self.l, self.u = self.rows(hull, self.height)
        self.centre = np.array([*np.mean(hull, axis=0), -self.height])

    def at(self, pitch: float) -> tuple[Array, Array, Array]:
        """The rows of the foot pitched by ``pitch`` [rad] (heel up positive)."""
        if pitch == 0.0:
            return self.c, self.l, self.u
        xy, height = ground_patch(self.sole, pitch)
        return self.rows(xy, height)

    def rows(self, patch: Array, h: float) -> tuple[Array, Array, Array]:
        """Rows (c, l, u) keeping the CoP in ``patch`` (xy relative to the ankle, h below)."""
        # CoP (dx, dy) = (-(n_y + h f_x), n_x - h f_y) / f_z; a . d <= b  times f_z > 0
        def row(a: Array, b: float) -> list[float]:
            return [-a[0] * h, -a[1] * h, -b, a[1], -a[0], 0.0]

        hull = convex_hull(patch) if len(patch) > 2 else np.asarray(patch, dtype=float)
        rows, lo, hi = [], [], []
        if len(hull) >= 3:
            normals, offsets = halfplanes(hull)
            for a, b in zip(normals, offsets, strict=True):
                rows.append(row(a, b))
                lo.append(-1e20)
                hi.append(0.0)
        elif len(hull) == 2 and np.linalg.norm(hull[1] - hull[0]) > 1e-9:
            along = (hull[1] - hull[0]) / np.linalg.norm(hull[1] - hull[0])
            normal = np.array([-along[1], along[0]])
            rows += [row(normal, float(normal @ hull[0])), row(-along, float(-along @ hull[0])),
                     row(along, float(along @ hull[1]))]
            lo += [0.0, -1e20, -1e20]
            hi += [0.0, 0.0, 0.0]
        else:  # a single point: the CoP is there
            point = hull[0]
            rows += [row(np.array([1.0, 0.0]), float(point[0])),
                     row(np.array([0.0, 1.0]), float(point[1]))]
            lo += [0.0, 0.0]
            hi += [0.0, 0.0]
        while len(rows) < self.n_rows:
            rows.append([0.0] * 6)
            lo.append(-1e20)
            hi.append(1e20)
        rows.append([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])  # f_z >= f_min
        lo.append(self.f_min)
        hi.append(1e20)
        return np.array(rows), np.array(lo), np.array(hi)


def ground_patch(sole: Array, pitch: float) -> tuple[Array, float]:
    """A foot's sole points on the ground when pitched by ``pitch`` [rad] (heel up > 0).

    ``sole`` (k, 3) in the ankle frame, rotated by ``R_y(pitch)``
    (:func:`optgait.geometry.pitched`); the points
    :func:`optgait.geometry.ground_contact` finds lowest are down. Returns their
    xy relative to the ankle in world axes and the ankle's height above them [m].
    """
    pts, down = _pitched_sole(sole, pitch)
    return pts[down, :2], float(-np.mean(pts[down, 2]))


def _pitched_sole(sole: Array, pitch: float) -> tuple[Array, NDArray[np.bool_]]:
    """Sole points (k, 3) rotated by ``R_y(pitch)`` and which of them are on the ground."""
    pts = pitched(sole, pitch)[0]
    return pts, ground_contact(pts[None])[0]


def _criterion(centre: Array, length: float) -> Array:
    """Hessian (6, 6) of |f|^2 + |n - r x f|^2 / l^2 for one foot's wrench (f, n)."""
    s = skew(centre)
    # n_c = n - s f = [-s, I] w
    m = np.hstack([-s, np.eye(3)]) / length
    f = np.hstack([np.eye(3), np.zeros((3, 3))])
    return 2.0 * (f.T @ f + m.T @ m)


def split_double_support(total: Array, ankle_left: Array, ankle_right: Array,
                         sole_left: Array, sole_right: Array,
                         settings: ContactSettings | None = None,
                         pitch_left: Array | None = None, pitch_right: Array | None = None,
                         ) -> tuple[Array, Array, BoolArray]:
    """Split total wrenches between two feet as described in the module.

    Parameters
    ----------
    total
        (N, 6) total contact wrench, moment about the world origin.
    ankle_left, ankle_right
        (N, 3) ankle frame origins [m].
    sole_left, sole_right
        (k, 3) sole points in the ankle frames [m].
    settings
        Smallest normal force, criterion length, QP tolerances.
    pitch_left, pitch_right
        (N,) foot pitch [rad], heel up positive (default flat): a rolling foot's centre of
        pressure is held on the edge it stands on.

    Returns
    -------
    ``(left, right, ok)``: (N, 6) wrenches at each ankle (world axes) and (N,) whether a
    split with both centres of pressure inside their soles was found; where it was not, the
    equality-only minimiser of the criterion is returned instead (its tangential share
    proportional too). Each foot's friction usage is the total's wherever both feet carry a
    positive normal force.

    """
    from proxsuite import proxqp

    settings = settings or ContactSettings()
    n = len(total)
    feet = [_FootGeometry(sole_left, settings.min_normal_force),
            _FootGeometry(sole_right, settings.min_normal_force)]
    hess = np.zeros((12, 12))
    hess[:6, :6] = _criterion(feet[0].centre, settings.moment_length)
    hess[6:, 6:] = _criterion(feet[1].centre, settings.moment_length)
    pitches = [np.zeros(n) if pitch_left is None else np.asarray(pitch_left, dtype=float),
               np.zeros(n) if pitch_right is None else np.asarray(pitch_right, dtype=float)]
    rows_l = len(feet[0].c)

    def rows(pitch: tuple[float, float]) -> tuple[Array, Array, Array]:
        """Both feet's rows (c, l, u) at their pitches (left, right) [rad]."""
        (cl, ll, ul), (cr, lr, ur) = (foot.at(p) for foot, p in zip(feet, pitch, strict=True))
        c = np.zeros((rows_l + len(cr), 12))
        c[:rows_l, :6] = cl
        c[rows_l:, 6:] = cr
        return c, np.concatenate([ll, lr]), np.concatenate([ul, ur])

    if n == 0:
        return np.zeros((0, 6)), np.zeros((0, 6)), np.zeros(0, dtype=bool)
    last_pitch = (0.0, 0.0)
    c, lo, hi = rows(last_pitch)  # flat feet
    left = np.zeros((n, 6))
    right = np.zeros((n, 6))
    ok = np.zeros(n, dtype=bool)
    g = np.zeros(12)
    eq = np.zeros((6, 12))
    eq[:3, :3] = eq[:3, 6:9] = eq[3:, 3:6] = eq[3:, 9:12] = np.eye(3)
    # flat feet as rows a x <= b: the upper bounds as they are, the lower ones negated (a
    # rolling foot's edge is an equality, and its ankle moves: proxsuite below)
    upper = hi < 1e19
    a_rows = np.where(upper[:, None], c, -c)
    b_rows = np.where(upper, hi, -lo)
    anchors = np.hstack([ankle_left, ankle_right, pitches[0][:, None], pitches[1][:, None]])
    starts = np.flatnonzero(np.r_[True, np.any(anchors[1:] != anchors[:-1], axis=1)])
    for first, last in zip(starts, np.r_[starts[1:], n], strict=True):
        if last - first < ACTIVE_SET_MIN_SAMPLES or np.any(anchors[first, 6:] != 0.0):
            continue  # a few samples, or a rolling foot: proxsuite below
        eq[3:, :3] = skew(ankle_left[first])
        eq[3:, 6:9] = skew(ankle_right[first])
        x, exact = _active_set(hess, eq, a_rows, b_rows, total[first:last])
        left[first:last][exact], right[first:last][exact] = x[exact, :6], x[exact, 6:]
        ok[first:last] = exact
    qp = proxqp.dense.QP(12, 6, len(lo))
    qp.settings.eps_abs = settings.eps
    qp.settings.eps_rel = 0.0
    qp.settings.max_iter = settings.max_iter
    qp.settings.verbose = False
    qp.settings.initial_guess = proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
    done = proxqp.QPSolverOutput.PROXQP_SOLVED
    last_anchor: tuple[float, ...] | None = None
    for k in np.flatnonzero(~ok):
        anchor = (*ankle_left[k], *ankle_right[k])
        pitch = (float(pitches[0][k]), float(pitches[1][k]))
        if pitch != last_pitch:
            c, lo, hi = rows(pitch)
        if anchor != last_anchor:
            eq[3:, :3] = skew(ankle_left[k])
            eq[3:, 6:9] = skew(ankle_right[k])
        if last_anchor is None:
            qp.init(hess, g, eq, total[k], c, lo, hi)
        elif pitch != last_pitch:
            qp.update(A=eq, b=total[k], C=c, l=lo, u=hi)
        elif anchor != last_anchor:
            qp.update(A=eq, b=total[k])
        else:
            qp.update(b=total[k])
        last_anchor, last_pitch = anchor, pitch
        x, solved = _solve(qp, done, eq, total[k], c, lo, hi, settings.eps)
        if not solved:  # a warm start from an infeasible sample can stall: start cold
            qp.settings.initial_guess = proxqp.InitialGuess.NO_INITIAL_GUESS
            x, solved = _solve(qp, done, eq, total[k], c, lo, hi, settings.eps)
            qp.settings.initial_guess = proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        if not solved:
            x = _equality_only(hess, eq, total[k])
        left[k], right[k], ok[k] = x[:6], x[6:], solved
    left, right = proportional_share(total, left, right, ankle_left, ankle_right)
    return left, right, ok


ACTIVE_SET_MIN_SAMPLES = 8
"""Runs of double-support samples on the same footholds at least this long are split by
:func:`_active_set` (a few NumPy operations for the whole run); shorter runs, and the
samples it leaves, by proxsuite one at a time."""
ACTIVE_SET_ROUNDS = 12
"""Changes of the active set :func:`_active_set` tries before it hands a sample on."""


def _active_set(hess: Array, eq: Array, rows: Array, bounds: Array, totals: Array
                ) -> tuple[Array, BoolArray]:
    """The split QP solved exactly for many totals ``b`` (M, 6) with the same feet.

    ``min x^T H x / 2`` subject to ``E x = b`` and ``A x <= c`` (``rows``, ``bounds``), by
    a primal-dual active-set iteration run on all samples at once: each round solves the
    KKT system of every distinct active set in use (one factorisation, the samples' totals
    as right-hand sides), accepts the samples whose solution is feasible with
    non-negative multipliers (H is positive definite, so that KKT point is the unique
    optimum), and for the others drops the most negative multiplier or else adds the most
    violated constraint. Returns the solutions (M, 12) and which samples were solved;
    the others (a cycle, a degenerate active set, or no feasible split) are left to the
    caller.
    """
    m, n_rows = len(totals), len(rows)
    n, n_eq = hess.shape[0], eq.shape[0]
    x = np.zeros((m, n))
    solved = np.zeros(m, dtype=bool)
    if n_rows > 62:  # the active sets are coded as int64 bits: soles of 30 edges and more
        return x, solved
    active = np.zeros((m, n_rows), dtype=bool)
    bits = 2 ** np.arange(n_rows, dtype=np.int64)
    scale = 1.0 + np.abs(totals).max(axis=1)
    pending = np.arange(m)
    for _ in range(ACTIVE_SET_ROUNDS):
        if not len(pending):
            break
        codes = active[pending] @ bits  # each active set as one integer
        still: list[NDArray[np.int64]] = []
        ordered = np.sort(codes)  # the distinct codes (np.unique imports numpy.ma)
        for code in ordered[np.r_[True, ordered[1:] != ordered[:-1]]]:
            idx = pending[codes == code]
            act = np.flatnonzero(active[idx[0]])
            size = n + n_eq + len(act)
            kkt = np.zeros((size, size))
            kkt[:n, :n] = hess
            kkt[:n, n:n + n_eq] = eq.T
            kkt[n:n + n_eq, :n] = eq
            kkt[:n, n + n_eq:] = rows[act].T
            kkt[n + n_eq:, :n] = rows[act]
            rhs = np.zeros((size, len(idx)))
            rhs[n:n + n_eq] = totals[idx].T
            rhs[n + n_eq:] = bounds[act, None]
            try:
                sol = np.linalg.solve(kkt, rhs).T
            except np.linalg.LinAlgError:
                continue  # dependent active rows: left to the caller
            xs, mult = sol[:, :n], sol[:, n + n_eq:]
            viol = xs @ rows.T - bounds
            viol[:, act] = -np.inf
            tol = 1e-9 * scale[idx]
            primal = viol.max(axis=1) <= tol
            dual = mult.min(axis=1, initial=0.0) >= -tol
            good = primal & dual
            x[idx[good]] = xs[good]
            solved[idx[good]] = True
            drop = ~dual
            if drop.any():
                active[idx[drop], act[np.argmin(mult[drop], axis=1)]] = False
            add = dual & ~primal
            if add.any():
                active[idx[add], np.argmax(viol[add], axis=1)] = True
            still.append(idx[~good])
        pending = np.concatenate(still) if still else pending[:0]
    return x, solved


def proportional_share(total: Array, left: Array, right: Array, ankle_left: Array,
                       ankle_right: Array) -> tuple[Array, Array]:
    """The split ``left``, ``right`` (N, 6) with the tangential force in proportion to f_z.

    ``f_t,i = s_i F_t`` with ``s_L = clip(f_z,L / F_z, 0, 1)``, ``s_R = 1 - s_L`` (a foot at
    the QP's ``f_z >= 0`` bound, -1e-10 N, gets none). Each foot's moment about its ankle
    ``a_i`` changes by ``-a_i x df_i``, so its moment about the world origin, and hence the
    total, is unchanged, and so is its centre of pressure on the ground (its horizontal
    moment about the ground point below the ankle is unchanged); only the free yaw moments
    move. The wrenches are at the ankles, world axes; samples whose total normal force is
    not positive are left as given.
    """
    out_l, out_r = left.copy(), right.copy()
    fz = total[:, 2]
    good = fz > 0.0
    if not good.any():
        return out_l, out_r
    share = np.clip(left[good, 2] / fz[good], 0.0, 1.0)
    for out, w, ankle, part in ((out_l, left, ankle_left, share),
                                (out_r, right, ankle_right, 1.0 - share)):
        df = np.zeros((int(good.sum()), 3))
        df[:, :2] = part[:, None] * total[good, :2] - w[good, :2]
        out[good, :2] = w[good, :2] + df[:, :2]
        out[good, 3:] = w[good, 3:] - cross(ankle[good], df)
    return out_l, out_r


def _solve(qp: Any, solved: Any, eq: Array, b: Array, c: Array, lo: Array, hi: Array,
           eps: float) -> tuple[Array, bool]:
    """Solve the set-up QP; solved means proxsuite says so and the constraints hold."""
    qp.solve()
    results = qp.results
    x = np.array(results.x)
    if results.info.status != solved:
        return x, False
    cx = c @ x
    viol = max((cx - hi).max(), (lo - cx).max(), np.abs(eq @ x - b).max(), 0.0)
    return x, bool(viol <= 1e3 * eps + 1e-9 * np.abs(b).max())


def _equality_only(hess: Array, eq: Array, b: Array) -> Array:
    """Minimiser of x^T H x / 2 subject to E x = b (the KKT system)."""
    n, m = hess.shape[0], eq.shape[0]
    kkt = np.zeros((n + m, n + m))
    kkt[:n, :n] = hess
    kkt[:n, n:] = eq.T
    kkt[n:, :n] = eq
    return np.linalg.solve(kkt, np.concatenate([np.zeros(n), b]))[:n]


def sole_normal_forces(points: Array, wrench: Array) -> Array:
    """Normal forces (N, k) at a flat foot's sole points carrying its wrench at the ankle.

    Three points: the exact solution (``optgait.contact.three_point_forces``).  More: the
    minimum-norm set, replaced by the (nearly minimum-norm) *non-negative* set at samples where
    it has a negative entry and a non-negative one exists (``scipy.optimize.nnls`` with a
    small norm penalty); where none exists the minimum-norm set, negative entries and all,
    is kept, so that the check sees the pull.  Equations:
    ``sum f_j = F_z``, ``sum d_jy f_j = M_x - h F_y``, ``-sum d_jx f_j = M_y + h F_x``.
    """
    pts = np.asarray(points, dtype=float)
    h = float(-np.mean(pts[:, 2]))
    if len(pts) == 3:
        from optgait.contact import three_point_forces

        ankles = np.zeros((len(wrench), 3))
        ankles[:, 2] = h
        return three_point_forces(pts[:, :2], ankles, wrench[:, :3], wrench[:, 3:],
                                  ground_height=0.0)
    f, m = wrench[:, :3], wrench[:, 3:]
    g = np.vstack([np.ones(len(pts)), pts[:, 1], -pts[:, 0]])
    rhs = np.column_stack([f[:, 2], m[:, 0] - h * f[:, 1], m[:, 1] + h * f[:, 0]])
    forces = rhs @ np.linalg.pinv(g).T
    negative = np.flatnonzero(forces.min(axis=1) < 0.0)
    if negative.size and len(pts) == 4:
        negative = _four_points(g, forces, negative)
    if negative.size:
        from scipy.optimize import nnls

        # min |W (G f - b)|^2 + delta^2 |f|^2, f >= 0; W scales the moment rows by 1/l so
        # that a newton and a newton-decimetre weigh alike; delta keeps f near minimum-norm
        scale = np.array([1.0, 10.0, 10.0])
        delta = 1e-4
        k = len(pts)
        matrix = np.vstack([g * scale[:, None], delta * np.eye(k)])
        for i in negative:
            b = rhs[i] * scale
            x, _ = nnls(matrix, np.concatenate([b, np.zeros(k)]))
            free = x > 0.0  # polish: the exact minimum-norm set on the loaded points
            if free.any():
                exact = np.zeros(k)
                exact[free] = np.linalg.lstsq(g[:, free], rhs[i], rcond=None)[0]
                if exact.min() >= 0.0:
                    x = exact
            if np.abs(g @ x - rhs[i]).max() <= 1e-6 * max(1.0, float(np.abs(rhs[i]).max())):
                forces[i] = x
    return forces


def rolling_normal_forces(points: Array, pitch: Array, wrench: Array) -> Array:
    """Normal forces (N, k) at a pitched foot's sole points carrying its wrench at the ankle.

    Only the points on the ground (those :func:`ground_patch` finds: an edge, or one point)
    carry force; the lifted ones carry none. The same equations as
    :func:`sole_normal_forces` with each sample's rotated points: the minimum-norm set, or
    the non-negative least-squares one where that has a negative entry. The split holds the
    centre of pressure on the edge, so the equations have an exact solution there; where
    the split failed (``ContactForces.split_ok``) they may not.
    """
    out = np.zeros((len(wrench), len(points)))
    for i, w in enumerate(wrench):
        pts, on_ground = _pitched_sole(points, float(pitch[i]))
        down = np.flatnonzero(on_ground)
        h = float(-np.mean(pts[down, 2]))
        f, m = w[:3], w[3:]
        g = np.vstack([np.ones(len(down)), pts[down, 1], -pts[down, 0]])
        rhs = np.array([f[2], m[0] - h * f[1], m[1] + h * f[0]])
        forces = np.linalg.lstsq(g, rhs, rcond=None)[0]
        if forces.min() < 0.0:
            from scipy.optimize import nnls

            forces = nnls(g, rhs)[0]
        out[i, down] = forces
    return out


def _four_points(g: Array, forces: Array, negative: NDArray[np.int64]
                 ) -> NDArray[np.int64]:
    """Four sole points: the least-norm non-negative solutions in closed form, in place.

    The solutions of ``G f = b`` (3 equations, rank 3) are ``f_mn + t n`` with ``n`` the
    null vector of ``G``, and ``|f|^2 = |f_mn|^2 + t^2 |n|^2``; the non-negative ones are an
    interval of ``t``, and the least-norm one is its end nearest 0 (the solution the nnls
    loop of :func:`sole_normal_forces` polishes to). Returns the samples of ``negative``
    with no non-negative solution (an empty interval), left to that loop; all of them
    when ``G`` has rank < 3.
    """
    _, sv, vt = np.linalg.svd(g)
    if sv[-1] <= 1e-9 * sv[0]:
        return negative
    null = vt[-1]
    base = forces[negative]
    with np.errstate(divide="ignore"):
        bound = -base / null  # t at which each force reaches 0
    up, down = null > 1e-12, null < -1e-12
    t_lo = np.max(np.where(up, bound, -np.inf), axis=1)
    t_hi = np.min(np.where(down, bound, np.inf), axis=1)
    flat = ~(up | down)  # a point the null vector does not move must already carry >= 0
    ok = (t_lo <= t_hi) & np.all(~flat | (base >= 0.0), axis=1)
    t = np.clip(0.0, t_lo, t_hi)
    # the point that bounds the interval carries 0 up to round-off: 0
    solved = np.maximum(base + t[:, None] * null, 0.0)
    forces[negative[ok]] = solved[ok]
    return negative[~ok]


def contact_forces(wb: WholeBodyModel, q: Array, rnea: Array, ankle_left: Array,
                   ankle_right: Array, contact_left: BoolArray, contact_right: BoolArray,
                   settings: ContactSettings | None = None, pitch_left: Array | None = None,
                   pitch_right: Array | None = None) -> ContactForces:
    """The total wrench, its split between the feet and the sole-point forces.

    ``ankle_left``/``ankle_right`` are the ankle frame origins of the whole-body motion
    (N, 3); ``contact_*`` say which feet are on the ground; ``pitch_*`` (N,) how far each
    foot is pitched about y [rad], heel up positive (default: flat). A rolling foot stands
    on the edge its pitch puts lowest.
    """
    settings = settings or ContactSettings()
    n_samples = len(q)
    pitch_l = np.zeros(n_samples) if pitch_left is None else np.asarray(pitch_left, float)
    pitch_r = np.zeros(n_samples) if pitch_right is None else np.asarray(pitch_right, float)
    total = total_contact_wrench(q, rnea)
    n = len(q)
    left = np.zeros((n, 6))
    right = np.zeros((n, 6))
    ok = np.ones(n, dtype=bool)
    only_left = contact_left & ~contact_right
    only_right = contact_right & ~contact_left
    both = contact_left & contact_right
    if np.any(~contact_left & ~contact_right):
        k = int(np.flatnonzero(~contact_left & ~contact_right)[0])
        raise ValueError(f"sample {k}: neither foot is in contact; a flight phase has no "
                         "contact wrench to verify")
    left[only_left] = shift_wrench(total[only_left], ankle_left[only_left])
    right[only_right] = shift_wrench(total[only_right], ankle_right[only_right])
    if both.any():
        wl, wr, ok_ds = split_double_support(total[both], ankle_left[both],
                                             ankle_right[both], wb.sole_left, wb.sole_right,
                                             settings, pitch_l[both], pitch_r[both])
        left[both], right[both], ok[both] = wl, wr, ok_ds
    sole_l = np.zeros((n, len(wb.sole_left)))
    sole_r = np.zeros((n, len(wb.sole_right)))
    for out, contact, pitch, sole, wrench in ((sole_l, contact_left, pitch_l, wb.sole_left, left),
                                              (sole_r, contact_right, pitch_r, wb.sole_right,
                                               right)):
        flat = contact & (pitch == 0.0)
        rolling = contact & (pitch != 0.0)
        if flat.any():
            out[flat] = sole_normal_forces(sole, wrench[flat])
        if rolling.any():
            out[rolling] = rolling_normal_forces(sole, pitch[rolling], wrench[rolling])
    zmp = np.full((n, 2), np.nan)
    loaded = total[:, 2] > 1e-9  # an unloaded sample (a failed IK's motion) has no ZMP
    zmp[loaded] = zmp_from_wrench(total[loaded, :3], total[loaded, 3:])
    return ContactForces(total=total, left=left, right=right, split_ok=ok, sole_left=sole_l,
                         sole_right=sole_r, zmp=zmp)


def joint_torques(wb: WholeBodyModel, q: Array, rnea: Array, left: Array,
                  right: Array, poses: TrajectoryPoses | None = None) -> Array:
    """``tau = rnea - J_L^T w_L - J_R^T w_R`` (N, nv) with frame Jacobians at the ankles.

    With the split of :func:`contact_forces`, the first six entries (the free flyer) are zero
    up to round-off. ``poses``: the kinematics of ``q`` with both ankle frames, where the
    caller has them (default: evaluated here).
    """
    model = wb.model
    fl, fr = model.getFrameId(wb.left_ankle), model.getFrameId(wb.right_ankle)
    tau = rnea.copy()
    if poses is None:
        poses = trajectory_poses(model, (fl, fr), q)
    if poses is not None:  # the whole trajectory in a few blocks
        columns = range(model.nv)
        for block, part in poses.parts:
            for frame, wrench in ((fl, left), (fr, right)):
                jac = poses.batch.frame_jacobian(part, frame, columns)
                tau[block] -= np.einsum("mij,mi->mj", jac, wrench[block])
        return tau
    data = model.createData()
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for k in range(len(q)):
        pin.computeJointJacobians(model, data, q[k])
        tau[k] -= pin.getFrameJacobian(model, data, fl, lwa).T @ left[k]
        tau[k] -= pin.getFrameJacobian(model, data, fr, lwa).T @ right[k]
    return tau
