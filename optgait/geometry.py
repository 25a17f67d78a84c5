"""Plane geometry of support polygons, in plain NumPy.

Shared by the NLP (half-plane data), the independent check and the figures, so that all
three use one definition of "inside the support polygon".
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

MAX_EDGES = 8
"""Half-planes per node: the convex hull of two quadrilaterals has at most 8 edges."""


def convex_hull(points: ArrayLike) -> NDArray[np.float64]:
    """Vertices of the convex hull, counter-clockwise, without collinear points.

    Andrew's monotone chain; exact for the handful of sole corners used here.
    """
    # The distinct points by x, then y: np.unique(axis=0), whose first call imports numpy.ma.
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    pts = pts[np.lexsort((pts[:, 1], pts[:, 0]))]
    pts = pts[np.r_[True, np.any(pts[1:] != pts[:-1], axis=1)]]
    if len(pts) < 3:
        return pts

    def cross(o: NDArray[np.float64], a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
        return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))

    lower: list[NDArray[np.float64]] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 1e-15:
            lower.pop()
        lower.append(p)
    upper: list[NDArray[np.float64]] = []
    for p in pts[::-1]:
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 1e-15:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def halfplanes(vertices: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Unit outward normals ``a`` (K, 2) and offsets ``b`` (K,) with the polygon {a p <= b}.

    The vertices must be a convex polygon in counter-clockwise order. The distance of an
    inside point from the boundary is then min(b - a p), so shrinking every ``b`` by a margin
    is the exact inward offset of the polygon.
    """
    v = np.asarray(vertices, dtype=float)
    edges = np.roll(v, -1, axis=0) - v
    normals = np.column_stack([edges[:, 1], -edges[:, 0]])
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    offsets = np.einsum("ij,ij->i", normals, v)
    return normals, offsets


def padded_halfplanes(vertices: ArrayLike,
                      k: int = MAX_EDGES) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """:func:`halfplanes` padded to ``k`` rows with the always-true row 0 p <= 1."""
    a, b = halfplanes(vertices)
    if len(b) > k:
        raise ValueError(f"polygon has {len(b)} edges, more than {k}")
    a_pad = np.zeros((k, 2))
    b_pad = np.ones(k)
    a_pad[: len(b)] = a
    b_pad[: len(b)] = b
    return a_pad, b_pad


def support_vertices(ankles: list[NDArray[np.float64]],
                     soles: list[NDArray[np.float64]]) -> NDArray[np.float64]:
    """Support polygon of the feet in contact: the convex hull of their sole corners."""
    corners = [np.asarray(a, float)[:2] + np.asarray(s, float)
               for a, s in zip(ankles, soles, strict=True)]
    return convex_hull(np.vstack(corners))


def distance_inside(points: ArrayLike, a: ArrayLike, b: ArrayLike) -> NDArray[np.float64]:
    """Signed distance min_i (b_i - a_i p) of points from the polygon boundary.

    It is the distance to the boundary for inside points and negative outside, where its
    magnitude is the largest half-plane violation.
    """
    p = np.asarray(points, dtype=float)
    return np.min(np.asarray(b) - np.einsum("...kj,...j->...k", np.asarray(a), p), axis=-1)


# --------------------------------------------------------------------------------------
# Feet on the ground, from the ankle pose alone

GROUND_TOLERANCE = 1e-6
"""Sole points this close to the lowest one [m] are on the ground with it."""


def pitched(points: ArrayLike, pitch: ArrayLike) -> NDArray[np.float64]:
    """Points (k, 3) of a foot's frame rotated by ``R_y(pitch)``: (N, k, 3) for pitch (N,).

    Heel up positive (the IK's convention): x' = cos x + sin z, z' = -sin x + cos z.
    """
    v = np.asarray(points, dtype=float)
    phi = np.atleast_1d(np.asarray(pitch, dtype=float))
    c, s = np.cos(phi)[:, None], np.sin(phi)[:, None]
    out = np.empty((len(phi), len(v), 3))
    out[..., 0] = c * v[None, :, 0] + s * v[None, :, 2]
    out[..., 1] = v[None, :, 1]
    out[..., 2] = -s * v[None, :, 0] + c * v[None, :, 2]
    return out


def sole_points(ankle: ArrayLike, pitch: ArrayLike, sole: ArrayLike,
                ankle_height: float) -> NDArray[np.float64]:
    """World positions (N, k, 3) of a foot's sole vertices for ankle poses (N, 3), (N,).

    The sole lies ``ankle_height`` below the ankle in the foot's frame, which is pitched
    about the world y axis by ``pitch`` (:func:`pitched`). A flat foot's points need no
    ``ankle_height`` (it may be NaN then: only their xy and relative heights are read).
    """
    a = np.asarray(ankle, dtype=float)
    phi = np.asarray(pitch, dtype=float)
    v = np.asarray(sole, dtype=float)
    if np.isnan(ankle_height) and np.any(phi != 0.0):
        raise ValueError("a pitched foot needs the ankle height above its sole (NaN given)")
    l_n = 0.0 if np.isnan(ankle_height) else ankle_height
    return a[:, None, :] + pitched(np.column_stack([v[:, :2], np.full(len(v), -l_n)]), phi)


def ground_contact(points: ArrayLike) -> NDArray[np.bool_]:
    """(N, k) the sole points (N, k, 3) within :data:`GROUND_TOLERANCE` of the lowest."""
    z = np.asarray(points, dtype=float)[..., 2]
    return z <= z.min(axis=1, keepdims=True) + GROUND_TOLERANCE


def support_runs(contacts: list[NDArray[np.bool_]], soles: list[NDArray[np.float64]],
                 ) -> list[tuple[int, int, NDArray[np.float64]]]:
    """The support polygon of every run of samples with the same sole points down.

    ``contacts``: per foot, (N,) in contact; ``soles``: per foot, its sole points (N, k, 3)
    from :func:`sole_points`. A foot in contact supports with its points on the ground
    (:func:`ground_contact`: the whole sole when flat, an edge when it rolls). Returns
    ``(first, end, vertices)`` with the hull's vertices for samples ``first:end``.
    """
    n = len(contacts[0])
    keys, patches = [], []
    for on, pts in zip(contacts, soles, strict=True):
        down = ground_contact(pts) & on[:, None]
        xy = np.where(down[..., None], pts[..., :2], 0.0)
        keys.append(np.column_stack([on, down, np.round(xy.reshape(n, -1), 9)]))
        patches.append((down, pts[..., :2]))
    key = np.hstack(keys)
    starts = np.flatnonzero(np.r_[True, np.any(key[1:] != key[:-1], axis=1)])
    runs = []
    for first, end in zip(starts.tolist(), np.r_[starts[1:], n].tolist(), strict=True):
        corners = [xy[first][down[first]] for down, xy in patches]
        runs.append((first, end, convex_hull(np.vstack(corners))))
    return runs
