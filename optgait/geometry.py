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
    pts = np.unique(np.asarray(points, dtype=float).reshape(-1, 2), axis=0)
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
