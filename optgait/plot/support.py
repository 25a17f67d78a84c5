"""The support polygon of the moment along a gait, for figures: computed and drawn.

Every figure of a ZMP shows where the ZMP may be: the convex hull of the sole points on the
ground at each node (the whole soles of flat feet, the toe or heel edge of a rolling one:
:func:`optgait.geometry.ground_contact`, as the check and the verification find them),
its extent along x and y, and the nodes where a ZMP lies outside it. The footholds, their
soles, the rolling feet's edges and the double-support polygons are drawn here too, so the
ground reads the same in every figure.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from matplotlib.axes import Axes
from matplotlib.patches import Polygon
from numpy.typing import ArrayLike, NDArray

from optgait import geometry
from optgait.plot.style import EXIT_COLOUR, LEFT_COLOUR, RIGHT_COLOUR, SUPPORT_COLOUR

Array = NDArray[np.float64]

SOLE_GID = "sole"
"""Prefix of the ``gid`` of every drawn sole outline ("sole-left", "sole-right")."""

_SAME_POINT = 1e-9
"""Ankle displacement [m] below which two contact nodes stand on the same foothold."""

SUPPORT_LABEL = "support polygon: min to max"
"""Legend label of the band of the support polygon's extent in the time series."""
EXIT_LABEL = "ZMP outside the support"
"""Legend label of the markers at the nodes where a ZMP lies outside the support polygon."""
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
                  sole_right: ArrayLike, pitch_left: ArrayLike | None = None,
                  pitch_right: ArrayLike | None = None,
                  ankle_height: float = float("nan")) -> SupportTrack:
    """The support polygon of every node from the contacts, ankle poses and soles.

    ``contact_*``: (N,) flags; ``ankle_*``: (N, 3) ankle positions [m] ((N, 2) for flat
    feet); ``sole_*``: (k, 2) sole corners relative to the ankle [m], or (k, 3) sole points in
    the ankle frame (their z then gives the ankle height); ``pitch_*``: (N,) foot pitch
    [rad], heel up positive (default flat); ``ankle_height``: the ankle above the sole [m]
    for (k, 2) soles of pitched feet. A foot supports with its sole points on the ground
    (``optgait.geometry.ground_contact``: an edge while it rolls). Nodes with the same sole
    points down share one polygon.
    """
    left = np.asarray(contact_left, dtype=bool).ravel()
    right = np.asarray(contact_right, dtype=bool).ravel()
    n = len(left)
    feet = [_world_soles(ankle_left, pitch_left, sole_left, ankle_height),
            _world_soles(ankle_right, pitch_right, sole_right, ankle_height)]
    # One row per node naming its support: which sole points are down, and where (1 um).
    cols = [left[:, None], right[:, None]]
    masks = []
    for on, pts in zip((left, right), feet, strict=True):
        down = geometry.ground_contact(pts) & on[:, None]
        masks.append(down)
        cols.append(np.round(np.where(down[..., None], pts[..., :2], 0.0).reshape(n, -1), 6))
    keys = np.hstack(cols)
    _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.ravel()
    order = np.argsort(first)  # polygons numbered in order of appearance
    polygons: list[Array] = []
    which = np.full(n, -1, dtype=np.int64)
    lower = np.full((n, 2), np.nan)
    upper = np.full((n, 2), np.nan)
    for u in order:
        node = int(first[u])
        corners = [pts[node][down[node], :2] for down, pts in zip(masks, feet, strict=True)
                   if down[node].any()]
        if not corners:
            continue
        polygon = geometry.convex_hull(np.vstack(corners))
        nodes = np.flatnonzero(inverse == u)
        which[nodes] = len(polygons)
        lower[nodes] = polygon.min(axis=0)
        upper[nodes] = polygon.max(axis=0)
        polygons.append(polygon)
    return SupportTrack(polygons=polygons, which=which, lower=lower, upper=upper)


def footholds(contact: NDArray[np.bool_], ankle: Array,
              pitch: ArrayLike | None = None) -> list[tuple[int, int]]:
    """Footholds of one foot as half-open node ranges ``(start, stop)``, in time order.

    A foothold is a run of consecutive nodes in contact (``contact``, shape (N,)), flat
    (``pitch`` (N,) zero; default all flat: a rolling foot's nodes on its edge are left
    out, the ankle moving as it rolls), with the ankle at one ground position (``ankle``,
    shape (N, 2) or (N, 3), only x and y are read). Nodes ``start .. stop - 1`` are in
    contact, so ``contact[start:stop]`` is all True. A contact run is also split where the
    ankle's xy moves: it does not in schedules built by :mod:`optgait.schedule`, but two
    footholds of one foot could in principle touch without a swing node between them.
    """
    xy = np.asarray(ankle, dtype=float)[:, :2]
    flat = np.asarray(contact, dtype=bool).ravel()
    if pitch is not None:
        flat = flat & (np.asarray(pitch, dtype=float).ravel() == 0.0)
    holds: list[tuple[int, int]] = []
    for start, stop in runs(flat):
        while start < stop:
            moved = np.any(np.abs(xy[start:stop] - xy[start]) > _SAME_POINT, axis=1)
            split = start + int(np.argmax(moved)) if moved.any() else stop
            holds.append((start, split))
            start = split
    return holds


def runs(mask: NDArray[np.bool_]) -> list[tuple[int, int]]:
    """Half-open ``(start, stop)`` ranges of the True runs of a boolean array."""
    padded = np.concatenate([[False], np.asarray(mask, dtype=bool), [False]])
    edges = np.flatnonzero(np.diff(padded.astype(np.int8)))
    return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def sole_outline(ankle: Array, sole: Array) -> Array:
    """Sole polygon in world coordinates: ankle xy plus the sole vertices [m]."""
    return np.asarray(ankle, dtype=float)[:2] + np.asarray(sole, dtype=float)[:, :2]


def double_support_polygons(track: SupportTrack, contact_left: NDArray[np.bool_],
                            contact_right: NDArray[np.bool_]) -> list[Array]:
    """The distinct support polygons of the double-support nodes, in order of appearance."""
    both = np.asarray(contact_left, bool) & np.asarray(contact_right, bool)
    return [track.polygons[k] for k in dict.fromkeys(track.which[both].tolist()) if k >= 0]


def draw_ground_support(ax: Axes, contact_left: NDArray[np.bool_],
                        contact_right: NDArray[np.bool_], ankle_left: Array,
                        ankle_right: Array, sole_left: Array, sole_right: Array,
                        double_support: bool = True, pitch_left: Array | None = None,
                        pitch_right: Array | None = None,
                        ankle_height: float = float("nan")) -> None:
    """Draw the soles of every foothold and (optionally) the double-support polygons.

    Sole outlines carry ``gid`` "sole-left" / "sole-right", one patch per foothold, in the
    feet's colours; double-support polygons are grey; the edges a rolling foot stands on
    (``pitch_*`` nonzero in contact) are thick lines with ``gid`` "roll-left" /
    "roll-right". Shared by the footprints figure and the whole-body ZMP and stick figures,
    so the ground reads the same in all of them.
    """
    track = support_track(contact_left, contact_right, ankle_left, ankle_right, sole_left,
                          sole_right, pitch_left, pitch_right, ankle_height)
    polygons = double_support_polygons(track, contact_left, contact_right) \
        if double_support else []
    for k, poly in enumerate(polygons):
        if len(poly) >= 3:
            ax.add_patch(Polygon(poly, closed=True, facecolor=SUPPORT_COLOUR, alpha=0.15,
                                 edgecolor=SUPPORT_COLOUR, linewidth=0.6, zorder=1,
                                 label="double-support polygon" if k == 0
                                 else "_double-support polygon"))
    for side, colour, ankle, contact, sole, pitch in (
            ("left", LEFT_COLOUR, ankle_left, contact_left, sole_left, pitch_left),
            ("right", RIGHT_COLOUR, ankle_right, contact_right, sole_right, pitch_right)):
        for k, (start, _) in enumerate(footholds(contact, ankle, pitch)):
            ax.add_patch(Polygon(sole_outline(ankle[start], sole), closed=True,
                                 facecolor=colour, alpha=0.25, edgecolor=colour,
                                 linewidth=1.2, zorder=2, gid=f"{SOLE_GID}-{side}",
                                 label=f"{side} sole" if k == 0 else f"_{side} sole"))
        for k, edge in enumerate(rolling_edges(contact, ankle, sole, pitch, ankle_height)):
            ax.plot(edge[:, 0], edge[:, 1], color=colour, linewidth=3.0, zorder=3,
                    solid_capstyle="butt", gid=f"roll-{side}",
                    label=f"{side} toe / heel edge while rolling" if k == 0 else "_roll")


def rolling_edges(contact: NDArray[np.bool_], ankle: Array, sole: Array,
                  pitch: Array | None, ankle_height: float = float("nan")) -> list[Array]:
    """The distinct ground edges (m, 2) a rolling foot stands on (none for flat feet)."""
    if pitch is None:
        return []
    phi = np.asarray(pitch, dtype=float).ravel()
    nodes = np.flatnonzero(np.asarray(contact, dtype=bool).ravel() & (phi != 0.0))
    if not len(nodes):
        return []
    pts = _world_soles(np.asarray(ankle, dtype=float)[nodes], phi[nodes], sole, ankle_height)
    down = geometry.ground_contact(pts)
    edges: dict[tuple[float, ...], Array] = {}
    for k in range(len(nodes)):
        edge = pts[k][down[k], :2]
        edges.setdefault(tuple(np.round(edge.ravel(), 6)), edge)
    return list(edges.values())


def _world_soles(ankle: ArrayLike, pitch: ArrayLike | None, sole: ArrayLike,
                 ankle_height: float) -> Array:
    """Sole points in the world (N, k, 3) for the inputs :func:`support_track` takes.

    Ankles (N, 2) are flat feet's (z read as 0); soles (k, 3) carry their own height below
    the ankle, (k, 2) ones use ``ankle_height``; no ``pitch``: flat.
    """
    a = np.asarray(ankle, dtype=float)
    n = len(a)
    a = np.column_stack([a[:, :2], a[:, 2] if a.shape[1] > 2 else np.zeros(n)])
    v = np.asarray(sole, dtype=float)
    height = float(-np.mean(v[:, 2])) if v.shape[1] > 2 else ankle_height
    phi = np.zeros(n) if pitch is None else np.asarray(pitch, dtype=float).ravel()
    return geometry.sole_points(a, phi, v[:, :2], height)


def mark_exits(ax: Axes, x: Array, y: Array, outside: NDArray[np.bool_],
               label: str = EXIT_LABEL, marker: str = "X") -> int:
    """Mark the nodes ``outside`` the support at (``x``, ``y``); return how many there are.

    Nothing is drawn when there are none, so the legend never names a marker that is not
    in the picture.
    """
    count = int(np.count_nonzero(outside))
    if count:
        ax.plot(np.asarray(x)[outside], np.asarray(y)[outside], linestyle="none", marker=marker,
                markersize=5, markerfacecolor=EXIT_COLOUR, markeredgecolor="black",
                markeredgewidth=0.4, zorder=6, label=label)
    return count


def exits_note(count: int, t: Array, outside: NDArray[np.bool_]) -> str:
    """A few words on the nodes outside the support, for a title."""
    if not count:
        return "ZMP inside the support throughout"
    first = float(np.asarray(t)[np.argmax(outside)])
    return f"ZMP outside the support at {count} nodes, first t = {first:.2f} s"


def shade_support_bounds(ax: Axes, t: Array, track: SupportTrack, axis: int,
                         label: bool) -> None:
    """Shade the extent of the support polygon of the moment along ``axis`` (0: x, 1: y)."""
    lower, upper = track.lower[:, axis], track.upper[:, axis]
    ax.fill_between(t, lower, upper, where=np.isfinite(lower), facecolor=SUPPORT_COLOUR,
                    alpha=0.22, edgecolor=SUPPORT_COLOUR, linewidth=0.6, zorder=1,
                    label=SUPPORT_LABEL if label else f"_{SUPPORT_LABEL}")
