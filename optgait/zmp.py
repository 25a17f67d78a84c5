"""The zero-moment point from point masses (seed 002 eqs. 20, 21) and from a contact wrench.

Both forms answer the same question: where on the ground plane ``z = h`` does the contact
wrench that the motion needs have no horizontal moment?  The point-mass form sums the masses'
gravity and inertia forces (with the masses that eqs. 20 and 21 drop from their second sums
restored, see ``docs/seed_errata.md``); the wrench form takes the total contact force and moment
from whole-body inverse dynamics, and so also counts the links' rotational inertia.

World frame x forward, y left, z up; gravity is ``(0, 0, -g)``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]


def zmp_from_wrench(force: ArrayLike, moment: ArrayLike, ground_height: float = 0.0,
                    min_normal_force: float = 1e-9) -> Array:
    """ZMP of a contact wrench acting on the robot.

    Parameters
    ----------
    force
        (..., 3) total contact force on the robot [N].
    moment
        (..., 3) total contact moment on the robot about the world origin [N m].
    ground_height
        Height h of the ground plane [m].
    min_normal_force
        A normal force at or below this [N] has no ZMP; ``ValueError`` names the first sample.

    Returns
    -------
    (..., 2) ZMP (x, y) on the plane ``z = h`` [m].

    Notes
    -----
    The moment about p = (p_x, p_y, h) is ``m - p x f``; its x and y components vanish at
    ``p_x = (h f_x - m_y) / f_z`` and ``p_y = (h f_y + m_x) / f_z``.

    """
    f = np.asarray(force, dtype=float)
    m = np.asarray(moment, dtype=float)
    if f.shape != m.shape or f.shape[-1:] != (3,):
        raise ValueError(f"force and moment must both have shape (..., 3); got {f.shape} and "
                         f"{m.shape}")
    fz = f[..., 2]
    low = np.flatnonzero(np.ravel(fz) <= min_normal_force)
    if low.size:
        raise ValueError(f"the normal force is {np.ravel(fz)[low[0]]:.3g} N at sample "
                         f"{low[0]}: the feet are not loaded, so there is no ZMP")
    px = (ground_height * f[..., 0] - m[..., 1]) / fz
    py = (ground_height * f[..., 1] + m[..., 0]) / fz
    return np.stack([px, py], axis=-1)


def point_mass_wrench(masses: ArrayLike, positions: ArrayLike, accelerations: ArrayLike,
                      gravity: float = 9.81,
                      spin_rate: ArrayLike | None = None) -> tuple[Array, Array]:
    """Contact force and moment (about the origin) that moving point masses need.

    Parameters
    ----------
    masses
        (m,) masses [kg].
    positions, accelerations
        (N, m, 3) positions [m] and accelerations [m/s^2] of the masses.
    gravity
        Magnitude g [m/s^2].
    spin_rate
        Optional (N, 3) rate of change of the bodies' angular momentum about their own centres
        of mass [N m]; zero for point masses.

    Returns
    -------
    ``(force, moment)``, each (N, 3): ``f = sum m_i (a_i + g e_z)`` and
    ``n = sum c_i x m_i (a_i + g e_z) + spin_rate``.

    """
    mass = np.asarray(masses, dtype=float)
    c = np.asarray(positions, dtype=float)
    a = np.asarray(accelerations, dtype=float)
    if mass.ndim != 1 or c.shape != a.shape or c.ndim != 3 or c.shape[1:] != (mass.size, 3):
        raise ValueError(f"expected masses (m,), positions and accelerations (N, m, 3); got "
                         f"{mass.shape}, {c.shape}, {a.shape}")
    per_mass = mass[None, :, None] * (a + np.array([0.0, 0.0, gravity]))
    force = per_mass.sum(axis=1)
    moment = np.cross(c, per_mass).sum(axis=1)
    if spin_rate is not None:
        moment = moment + np.asarray(spin_rate, dtype=float)
    return force, moment


def multimass_zmp(masses: ArrayLike, positions: ArrayLike, accelerations: ArrayLike,
                  gravity: float = 9.81, ground_height: float = 0.0) -> Array:
    """Seed 002 eqs. 20 and 21 (masses restored): the ZMP of a set of point masses.

    ``X = (sum m_i (z_i'' + g)(x_i) - sum m_i x_i'' (z_i - h)) / sum m_i (z_i'' + g)`` and the
    same with y; ``h`` is the ground height.  Returns (N, 2) [m].
    """
    force, moment = point_mass_wrench(masses, positions, accelerations, gravity)
    return zmp_from_wrench(force, moment, ground_height)
