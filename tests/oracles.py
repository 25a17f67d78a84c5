"""Independent NumPy/SciPy reference implementations used by the tests.

Nothing here imports ``optgait``: each function is written from the physics or from the
formula a module docstring documents, by another route where one exists (matrix exponential
instead of the Taylor polynomial, circle intersection instead of the law of cosines, Qhull
instead of the monotone chain), so an agreement with the library is evidence, not an echo.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import expm
from scipy.spatial import ConvexHull

Array = NDArray[np.float64]

# --------------------------------------------------------------------------------------
# Point-mass dynamics


def triple_integrator_flow(c: Array, v: Array, a: Array, u: Array,
                           h: float) -> tuple[Array, Array, Array]:
    """Exact flow of c''' = u (u constant) over ``h`` seconds, per axis.

    The augmented state s = (c, v, a, u) obeys s' = M s with M the 4x4 shift matrix, so
    s(h) = expm(M h) s(0).
    """
    m = np.diag([1.0, 1.0, 1.0], k=1)
    phi = expm(m * h)
    c1, v1, a1 = np.empty(3), np.empty(3), np.empty(3)
    for axis in range(3):
        s = phi @ np.array([c[axis], v[axis], a[axis], u[axis]])
        c1[axis], v1[axis], a1[axis] = s[0], s[1], s[2]
    return c1, v1, a1


def point_mass_zmp(c: Array, a: Array, g: float) -> Array:
    """ZMP (x, y) of a point mass at ``c`` with acceleration ``a`` over flat ground z = 0.

    The ground force F = m (a + g e_z) acts at p and passes through c, so its horizontal
    moment about p vanishes: p = c_xy - c_z a_xy / (g + a_z).
    """
    return c[:2] - c[2] * a[:2] / (g + a[2])


def dynamics_rows(c: Array, a: Array, p: Array, g: float) -> Array:
    """The documented residual ((c_xy - p)(g + c_z'') - c_z c_xy'') / g, written as the ZMP
    error scaled by the normal-force ratio: (p_zmp(c, a) - p) (g + a_z) / g."""
    return (point_mass_zmp(c, a, g) - p) * (g + a[2]) / g


def friction_rows(a: Array, g: float, mu: float, mass: float, f_min: float) -> Array:
    """Cone |F_t|^2 - mu^2 F_n^2 and normal force F_n - F_min, both over the weight m g."""
    force = mass * (np.asarray(a, float) + np.array([0.0, 0.0, g]))
    weight = mass * g
    tangential2 = (force[0] ** 2 + force[1] ** 2) / weight**2
    normal = force[2] / weight
    return np.array([tangential2 - mu**2 * normal**2, normal - f_min / weight])


def com_height_shape(t: float, standing_start: float, n_steps: int, period: float) -> float:
    """1 - cos(2 pi tau / T) while walking (tau: time since the step start), 0 standing."""
    start, end = standing_start, standing_start + n_steps * period
    if t < start - 1e-9 or t > end + 1e-9:
        return 0.0
    # 1 - cos is T-periodic, so the step index need not be found.
    return 1.0 - math.cos(2.0 * math.pi * (t - start) / period)


# --------------------------------------------------------------------------------------
# Legs


def leg_reach(l1: float, l2: float, knee_deg: float) -> float:
    """Hip-to-ankle distance of a two-link leg by forward kinematics.

    Thigh straight down from the hip, shank rotated by the knee flexion (0 = straight).
    """
    knee = np.array([0.0, -l1])
    phi = math.radians(knee_deg)
    ankle = knee + l2 * np.array([-math.sin(phi), -math.cos(phi)])
    return float(np.linalg.norm(ankle))


def knee_in_front(hip_xz: Array, ankle_xz: Array, l1: float, l2: float) -> Array:
    """Knee (x, z) of a two-link leg: intersection of the circle of radius l1 about the hip
    with the circle of radius l2 about the ankle, the one in front of the hip-to-ankle line.

    Subtracting the circle equations gives the radical line n . k = r; the knee is where it
    meets the hip circle, found by solving a quadratic in the line parameter.
    """
    hip_xz, ankle_xz = np.asarray(hip_xz, float), np.asarray(ankle_xz, float)
    # Work relative to the hip: |k|^2 = l1^2 and |k - e|^2 = l2^2, e = ankle - hip.
    e = ankle_xz - hip_xz
    rhs = 0.5 * (l1**2 - l2**2 + e @ e)          # radical line: e . k = rhs
    # Parametrise the line: k = k0 + s t, k0 the foot of the perpendicular, t along it.
    k0 = rhs * e / (e @ e)
    t = np.array([-e[1], e[0]]) / math.sqrt(e @ e)
    # |k0 + s t|^2 = l1^2 with k0 . t = 0: s^2 = l1^2 - |k0|^2.
    disc = l1**2 - k0 @ k0
    if disc < 0.0:
        raise ValueError("the ankle is out of reach")
    roots = [k0 + s * t for s in (math.sqrt(disc), -math.sqrt(disc))]
    # "In front": on the side of the line that the line's direction e, rotated by +90 deg
    # in the (x, z) plane, points to; that is +x for a leg pointing straight down.
    front = np.array([-e[1], e[0]])
    knee = max(roots, key=lambda k: float(front @ k)) + hip_xz
    assert abs(np.linalg.norm(knee - hip_xz) - l1) < 1e-12
    assert abs(np.linalg.norm(knee - ankle_xz) - l2) < 1e-12
    return knee


def hip_flexion(hip: Array, ankle: Array, l1: float, l2: float) -> float:
    """Thigh angle from the downward vertical, positive forward, in the sagittal (x, z) plane.

    Assumes hip and ankle have the same lateral coordinate, so the leg plane is the
    sagittal plane.
    """
    hip, ankle = np.asarray(hip, float), np.asarray(ankle, float)
    if abs(hip[1] - ankle[1]) > 1e-12:
        raise ValueError("hip_flexion needs a leg in the sagittal plane (zero lateral offset)")
    knee = knee_in_front(hip[[0, 2]], ankle[[0, 2]], l1, l2)
    return math.atan2(knee[0] - hip[0], hip[2] - knee[1])


# --------------------------------------------------------------------------------------
# Plane geometry


def hull_halfplanes(points: ArrayLike) -> tuple[Array, Array, Array]:
    """Qhull's convex hull: vertices (CCW), unit outward normals a and offsets b (a p <= b)."""
    pts = np.asarray(points, float).reshape(-1, 2)
    hull = ConvexHull(pts)
    normals = hull.equations[:, :2]
    offsets = -hull.equations[:, 2]
    return pts[hull.vertices], normals, offsets


def point_segment_distance(p: Array, a: Array, b: Array) -> float:
    """Euclidean distance from ``p`` to the segment [a, b]."""
    ab = b - a
    s = float(np.clip((p - a) @ ab / (ab @ ab), 0.0, 1.0))
    return float(np.linalg.norm(p - (a + s * ab)))


def boundary_distance(p: Array, vertices: Array) -> float:
    """Distance from ``p`` to the boundary of the polygon, by brute force over the edges."""
    v = np.asarray(vertices, float)
    return min(point_segment_distance(np.asarray(p, float), v[i], v[(i + 1) % len(v)])
               for i in range(len(v)))


def inside_convex(p: Array, vertices: Array) -> bool:
    """Strictly inside a counter-clockwise convex polygon (every edge turns left to p)."""
    v = np.asarray(vertices, float)
    for i in range(len(v)):
        e = v[(i + 1) % len(v)] - v[i]
        w = np.asarray(p, float) - v[i]
        if e[0] * w[1] - e[1] * w[0] <= 0.0:
            return False
    return True


def signed_area(vertices: Array) -> float:
    """Shoelace area: positive for counter-clockwise order."""
    v = np.asarray(vertices, float)
    x, y = v[:, 0], v[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def sole_corners(ankle_xy: Array, heel: float, toe: float, inner: float, outer: float,
                 left: bool) -> Array:
    """The four sole corners around an ankle; the outer edge is +y on the left foot."""
    y_lo, y_hi = (-inner, outer) if left else (-outer, inner)
    return np.asarray(ankle_xy, float)[:2] + np.array(
        [[x, y] for x in (-heel, toe) for y in (y_lo, y_hi)])


# --------------------------------------------------------------------------------------
# Seed 001 (Park and Kwon) single-support CoM


def seed001_cx(t: Array, k_x: float, a1: float, a2: float, t_d: float, omega: float) -> Array:
    """Eq. 6: x CoM in single support from c(t_d) = K_x, c'(t_d) = K_x / t_d."""
    tau = np.asarray(t, float) - t_d
    return (a2 + a1 * tau + (k_x - a2) * np.cosh(omega * tau)
            + (k_x / t_d - a1) / omega * np.sinh(omega * tau))


def seed001_cy(t: Array, k_y: float, a: float, t_d: float, omega: float) -> Array:
    """Eq. 11 with the lost K_y restored: lateral CoM over the stance ankle at A."""
    tau = np.asarray(t, float) - t_d
    return a + (k_y - a) * np.cosh(omega * tau) + k_y / (omega * t_d) * np.sinh(omega * tau)
