"""The support polygon of the moment along a gait, for figures: its bounds and the exits.

Every figure of a ZMP shows where the ZMP may be: the convex hull of the soles in contact
at each node (:func:`optgait.geometry.support_vertices`, the definition the NLP, the check
and the verification share), its extent along x and y, and the nodes where a ZMP lies
outside it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from optgait import geometry

Array = NDArray[np.float64]

EXIT_TOLERANCE = 1e-6
"""Distance outside the support polygon [m] from which a ZMP counts as having left it: far
above the round-off of a ZMP planned on the boundary (1e-9 m), far below a pixel."""


@dataclass(frozen=True)
class SupportTrack:
    """The support polygon at every node of a gait."""

    polygons: list[Array]
    """The distinct support polygons (k, 2), counter-clockwise, in order of appearance [m]."""
    which: NDArray[np.int64]
    """(N,) index into ``polygons`` of each node's polygon; -1 where no foot is in contact."""
    lower: Array
    """(N, 2) smallest x and y of each node's polygon [m] (NaN where no foot is in contact)."""
    upper: Array
    """(N, 2) largest x and y of each node's polygon [m] (NaN where no foot is in contact)."""

    def distance_inside(self, points: ArrayLike) -> Array:
        """Signed distance (N,) of ``points`` (N, 2) inside each node's polygon [m].

        Negative outside; NaN where no foot is in contact or the point is not finite.
        """
        pts = np.asarray(points, dtype=float)[:, :2]
        out = np.full(len(self.which), np.nan)
        for k, polygon in enumerate(self.polygons):
            nodes = np.flatnonzero(self.which == k)
            if len(polygon) < 3 or not len(nodes):
                continue
            a, b = geometry.halfplanes(polygon)
            out[nodes] = geometry.distance_inside(pts[nodes], a, b)
        return out

    def outside(self, points: ArrayLike, tolerance: float = EXIT_TOLERANCE) -> NDArray[np.bool_]:
        """(N,) nodes where ``points`` lie more than ``tolerance`` [m] outside the polygon.

        A node without a polygon (no foot in contact) or with a non-finite point is not
        counted: there is no support to leave, or no ZMP (the feet would have to pull).
        """
        distance = self.distance_inside(points)
        return np.asarray(np.nan_to_num(distance, nan=0.0) < -tolerance, dtype=bool)


def support_track(contact_left: ArrayLike, contact_right: ArrayLike, ankle_left: ArrayLike,
                  ankle_right: ArrayLike, sole_left: ArrayLike,
                  sole_right: ArrayLike) -> SupportTrack:
    """The support polygon of every node from the contacts, ankles and soles.

    ``contact_*``: (N,) flags; ``ankle_*``: (N, 2) or (N, 3) ankle positions [m] (only x, y
    read); ``sole_*``: (k, 2) or (k, 3) sole corners relative to the ankle [m] (x, y read).
    Nodes with the same feet in contact at the same places share one polygon.
    """
    left = np.asarray(contact_left, dtype=bool).ravel()
    right = np.asarray(contact_right, dtype=bool).ravel()
    xy_left = np.asarray(ankle_left, dtype=float)[:, :2]
    xy_right = np.asarray(ankle_right, dtype=float)[:, :2]
    soles = (np.asarray(sole_left, dtype=float)[:, :2], np.asarray(sole_right, dtype=float)[:, :2])
    n = len(left)
    # One row per node naming its support: which feet, and where (rounded to 1 um).
    keys = np.column_stack([left, right, np.where(left[:, None], xy_left, 0.0),
                            np.where(right[:, None], xy_right, 0.0)])
    keys[:, 2:] = np.round(keys[:, 2:], 6)
    _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.ravel()
    order = np.argsort(first)  # polygons numbered in order of appearance
    polygons: list[Array] = []
    which = np.full(n, -1, dtype=np.int64)
    lower = np.full((n, 2), np.nan)
    upper = np.full((n, 2), np.nan)
    for u in order:
        node = int(first[u])
        feet = [(xy, sole) for on, xy, sole in ((left, xy_left, soles[0]),
                                               (right, xy_right, soles[1])) if on[node]]
        if not feet:
            continue
        polygon = geometry.support_vertices([xy[node] for xy, _ in feet],
                                            [sole for _, sole in feet])
        nodes = np.flatnonzero(inverse == u)
        which[nodes] = len(polygons)
        lower[nodes] = polygon.min(axis=0)
        upper[nodes] = polygon.max(axis=0)
        polygons.append(polygon)
    return SupportTrack(polygons=polygons, which=which, lower=lower, upper=upper)
