"""Contact and friction conditions on three sole points (seed 002 eqs. 27, 28, Fig. 5).

Seed 002 models each sole by three points: A at the heel, B and C at the two toe corners
(Fig. 5). While the foot is flat on the ground, its contact wrench (the force and moment the
ground exerts on the foot) is carried by three vertical point forces f_A, f_B, f_C plus the
tangential force; three points and three equations (the normal force and the two horizontal
moments) fix the three normal forces exactly. Contact holds while every normal force is
``>= 0`` (eq. 27), friction while ``|F_t| <= mu F_n`` (eq. 28).

World frame x forward, y left, z up. The sole points are given in the ankle frame, whose axes
are taken parallel to the world's (a flat foot with no yaw).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

COLLINEAR_TOL = 1e-9
"""Smallest area [m^2] of the A, B, C triangle: below it the three forces are not determined."""


def abc_points(heel: float, toe: float, inner: float, outer: float,
               left: bool) -> Array:
    """Sole points A, B, C (3, 2) in the ankle frame [m] from a rectangular sole.

    A is on the heel edge, centred across the sole; B the inner and C the outer toe corner
    (our reading of seed 002 Fig. 5, whose dimensions are not legible). ``heel``, ``toe``,
    ``inner``, ``outer`` are the distances [m] from the ankle to the sole's edges; ``left``
    selects the foot (inner is -y for the left foot, +y for the right).
    """
    side = 1.0 if left else -1.0
    return np.array([[-heel, side * 0.5 * (outer - inner)],
                     [toe, -side * inner],
                     [toe, side * outer]])


def three_point_forces(points: ArrayLike, ankle_position: ArrayLike, force: ArrayLike,
                       moment_about_ankle: ArrayLike, ground_height: float = 0.0) -> Array:
    """Normal forces at the three sole points that carry a foot's contact wrench.

    Parameters
    ----------
    points
        (3, 2) sole points A, B, C in the ankle frame (x forward, y left) [m].
    ankle_position
        (N, 3) ankle positions in the world [m].
    force
        (N, 3) contact force of the ground on the foot, world frame [N].
    moment_about_ankle
        (N, 3) contact moment of the ground on the foot about the ankle, world frame [N m].
    ground_height
        Height of the ground plane, where the points touch [m].

    Returns
    -------
    (N, 3) normal forces f_A, f_B, f_C [N]; negative where the wrench needs the ground to
    pull (eq. 27 fails).

    Notes
    -----
    With ``d_j = (p_jx, p_jy, h - a_z)`` the point offsets from the ankle, the normal forces
    solve ``sum f_j = F_z``, ``sum d_jy f_j = M_x + d_z F_y`` and
    ``-sum d_jx f_j = M_y - d_z F_x``: the tangential force acts in the sole plane, a height
    ``d_z = h - a_z`` from the ankle, whatever its split among the points. The yaw moment is
    not carried by normal forces and is not used.

    """
    p = np.asarray(points, dtype=float)
    a = np.atleast_2d(np.asarray(ankle_position, dtype=float))
    f = np.atleast_2d(np.asarray(force, dtype=float))
    m = np.atleast_2d(np.asarray(moment_about_ankle, dtype=float))
    if p.shape != (3, 2):
        raise ValueError(f"points must have shape (3, 2) (A, B, C in the ankle frame); got "
                         f"{p.shape}")
    if not (a.shape == f.shape == m.shape and a.shape[1:] == (3,)):
        raise ValueError(f"ankle_position, force and moment_about_ankle must all be (N, 3); got "
                         f"{a.shape}, {f.shape}, {m.shape}")
    e1, e2 = p[1] - p[0], p[2] - p[0]
    area = 0.5 * abs(float(e1[0] * e2[1] - e1[1] * e2[0]))
    if area < COLLINEAR_TOL:
        raise ValueError(f"the sole points span an area of {area:.3g} m^2: A, B and C must "
                         "not be collinear")
    # Rows: normal force, moment about x, moment about y (all about the ankle).
    matrix = np.vstack([np.ones(3), p[:, 1], -p[:, 0]])
    dz = ground_height - a[:, 2]
    rhs = np.column_stack([f[:, 2], m[:, 0] + dz * f[:, 1], m[:, 1] - dz * f[:, 0]])
    return np.asarray(np.linalg.solve(matrix, rhs.T).T, dtype=float)


def point_wrench(points: ArrayLike, ankle_position: ArrayLike, normal_forces: ArrayLike,
                 tangential_force: ArrayLike, ground_height: float = 0.0) -> tuple[Array, Array]:
    """Force and moment about the ankle of point forces on the sole (the inverse map).

    The tangential force (N, 2) is split among the points in proportion to their normal
    forces (equally where they sum to zero); the yaw moment depends on that split.
    Returns ``(force, moment_about_ankle)``, each (N, 3) [N], [N m].
    """
    p = np.asarray(points, dtype=float)
    a = np.atleast_2d(np.asarray(ankle_position, dtype=float))
    fn = np.atleast_2d(np.asarray(normal_forces, dtype=float))
    ft = np.atleast_2d(np.asarray(tangential_force, dtype=float))
    total = fn.sum(axis=1, keepdims=True)
    share = np.divide(fn, total, out=np.full_like(fn, 1.0 / 3.0),
                      where=np.abs(total) > 1e-12)
    n = len(a)
    offsets = np.empty((n, 3, 3))
    offsets[:, :, :2] = p[None, :, :]
    offsets[:, :, 2] = (ground_height - a[:, 2])[:, None]
    per_point = np.empty((n, 3, 3))
    per_point[:, :, :2] = share[:, :, None] * ft[:, None, :]
    per_point[:, :, 2] = fn
    return per_point.sum(axis=1), np.cross(offsets, per_point).sum(axis=1)


@dataclass(frozen=True, eq=False)
class ContactCheck:
    """Seed 002 eqs. 27 and 28 on one foot's three sole points over time (N samples)."""

    t: Array
    """(N,) sample times [s]."""
    normal_forces: Array
    """(N, 3) normal forces at A, B, C [N] (zero where the foot is off the ground)."""
    friction_usage: Array
    """(N,) ``|F_t| / (mu F_n)`` of the foot (eq. 28 holds while <= 1); 0 off the ground,
    ``inf`` where a tangential force meets F_n <= 0."""
    in_contact: BoolArray
    """(N,) samples that were checked (the foot on the ground)."""
    mu: float
    """Static friction coefficient mu_s."""
    point_names: tuple[str, ...] = ("A", "B", "C")
    """Names of the three points."""
    tolerance: float = 0.0
    """Slack [N] on eq. 27: a normal force >= -tolerance counts as contact."""
    contact_ok: BoolArray = field(init=False, repr=False)
    """(N,) eq. 27 holds at every point (True off the ground)."""
    friction_ok: BoolArray = field(init=False, repr=False)
    """(N,) eq. 28 holds (True off the ground)."""

    def __post_init__(self) -> None:
        contact = np.all(self.normal_forces >= -self.tolerance, axis=1) | ~self.in_contact
        friction = (self.friction_usage <= 1.0) | ~self.in_contact
        object.__setattr__(self, "contact_ok", contact)
        object.__setattr__(self, "friction_ok", friction)

    @property
    def ok(self) -> bool:
        """Both conditions hold at every checked sample."""
        return bool(self.contact_ok.all() and self.friction_ok.all())

    @property
    def min_normal_force(self) -> float:
        """Smallest normal force over the checked samples and points [N] (nan if none)."""
        if not self.in_contact.any():
            return float("nan")
        return float(self.normal_forces[self.in_contact].min())

    @property
    def max_friction_usage(self) -> float:
        """Largest ``|F_t| / (mu F_n)`` over the checked samples (0 if none)."""
        return float(self.friction_usage[self.in_contact].max(initial=0.0))

    def first_contact_failure(self) -> tuple[float, str] | None:
        """``(time, point name)`` of the first negative normal force, or None."""
        bad = np.flatnonzero(~self.contact_ok)
        if not bad.size:
            return None
        k = int(bad[0])
        j = int(np.argmin(self.normal_forces[k]))
        return float(self.t[k]), self.point_names[j]

    def first_friction_failure(self) -> float | None:
        """Time [s] of the first sample with ``|F_t| > mu F_n``, or None."""
        bad = np.flatnonzero(~self.friction_ok)
        return float(self.t[bad[0]]) if bad.size else None

    def summary(self) -> str:
        """One line: the extremes and the first failures."""
        contact = self.first_contact_failure()
        friction = self.first_friction_failure()
        c = "contact holds" if contact is None else \
            f"point {contact[1]} lifts (f < 0) first at t = {contact[0]:.3f} s"
        f = "friction holds" if friction is None else \
            f"slips first at t = {friction:.3f} s"
        return (f"min normal force {self.min_normal_force:.2f} N, max friction usage "
                f"{100 * self.max_friction_usage:.1f} %; {c}; {f}")


def check_contact(t: ArrayLike, points: ArrayLike, ankle_position: ArrayLike,
                  force: ArrayLike, moment_about_ankle: ArrayLike, mu: float,
                  in_contact: ArrayLike | None = None, ground_height: float = 0.0,
                  point_names: Sequence[str] = ("A", "B", "C"),
                  tolerance: float = 1e-9) -> ContactCheck:
    """Check eqs. 27 and 28 for one foot over time.

    Parameters
    ----------
    t
        (N,) sample times [s].
    points, ankle_position, force, moment_about_ankle, ground_height
        As :func:`three_point_forces`.
    mu
        Static friction coefficient mu_s (> 0).
    in_contact
        (N,) booleans, the samples where the foot is on the ground; default every sample.
        Other samples are not checked and get zero forces.
    point_names
        Names of the three points, in the order of ``points``.
    tolerance
        Slack [N] on eq. 27, for rounding in forces computed elsewhere.

    """
    if not (np.isfinite(mu) and mu > 0.0):
        raise ValueError(f"mu must be finite and > 0, got {mu!r}")
    times = np.asarray(t, dtype=float).ravel()
    f = np.atleast_2d(np.asarray(force, dtype=float))
    if len(times) != len(f):
        raise ValueError(f"t has {len(times)} samples but force has {len(f)}")
    on = np.ones(len(times), dtype=bool) if in_contact is None else \
        np.asarray(in_contact, dtype=bool).ravel()
    if on.shape != times.shape:
        raise ValueError(f"in_contact must have shape {times.shape}; got {on.shape}")
    if len(tuple(point_names)) != 3:
        raise ValueError(f"point_names must name 3 points; got {tuple(point_names)}")
    normal = np.zeros((len(times), 3))
    if on.any():
        normal[on] = three_point_forces(points, np.atleast_2d(ankle_position)[on], f[on],
                                        np.atleast_2d(moment_about_ankle)[on], ground_height)
    fn = f[:, 2]
    ft = np.hypot(f[:, 0], f[:, 1])
    usage = np.zeros(len(times))
    loaded = on & (fn > 0.0)
    usage[loaded] = ft[loaded] / (mu * fn[loaded])
    usage[on & ~loaded & (ft > 0.0)] = np.inf
    return ContactCheck(t=times, normal_forces=normal, friction_usage=usage, in_contact=on,
                        mu=float(mu), point_names=tuple(point_names), tolerance=tolerance)
