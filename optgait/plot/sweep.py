"""Figures of a parameter sweep, drawn from its rows (a DataFrame of ``load_results``) only.

:func:`sweep_figure` draws one key figure over two swept keys as a heatmap with the feasible
region outlined (or over one key as a line with the feasible stretches shaded). Points on a
full grid become cells; scattered points (random or Latin-hypercube plans) become coloured
markers with the region outlined over their triangulation. A line plot draws only feasible
points; the others are crosses in a strip of their own under the plot (they have no value
that means anything), and the shading covers an x value only when every point there is
feasible. Swept-key axes carry the unit of their problem field (``frame.attrs["units"]``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.tri import Triangulation
from numpy.typing import NDArray

Array = NDArray[np.float64]

REGION_GID = "feasible-region"
"""``gid`` of the artist that outlines (2-D) or shades (1-D) the feasible region."""
REGION_COLOUR = "white"
INFEASIBLE_COLOUR = "tab:red"

LABELS = {
    "objective": "objective",
    "iterations": "solver iterations",
    "solve_s": "solve time [s]",
    "build_s": "build time [s]",
    "point_s": "point time [s]",
    "zmp_min_margin_m": "smallest ZMP margin [m]",
    "friction_max_usage": "largest friction usage",
    "stability_min_margin_m": "smallest stability-circle margin [m]",
    "torque_max_Nm": "largest joint torque [N m]",
}


def _numeric(values: Any, what: str) -> Array:
    try:
        return np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{what}: the values are not numbers") from None


def _edges(centres: Array) -> Array:
    """Cell edges around sorted cell centres: midpoints, half a spacing beyond the ends."""
    if centres.size == 1:
        half = 0.5 * (abs(centres[0]) or 1.0) * 0.1
        return np.array([centres[0] - half, centres[0] + half])
    mid = 0.5 * (centres[1:] + centres[:-1])
    return np.concatenate([[2 * centres[0] - mid[0]], mid, [2 * centres[-1] - mid[-1]]])


def grid_of(frame: Any, x: str, y: str, column: str) -> tuple[Array, Array, Array]:
    """The mean of ``column`` on the grid of distinct ``x`` and ``y`` values.

    Returns:
        (xs, ys, values): sorted distinct values of ``x`` (nx,) and ``y`` (ny,), and the
        (ny, nx) means (NaN where no point, or no value, is stored).

    """
    xv = _numeric(frame[x], x)
    yv = _numeric(frame[y], y)
    zv = _numeric(frame[column].astype(float), column)
    xs, ys = np.unique(xv), np.unique(yv)
    total = np.zeros((ys.size, xs.size))
    count = np.zeros((ys.size, xs.size))
    ix, iy = np.searchsorted(xs, xv), np.searchsorted(ys, yv)
    ok = np.isfinite(zv)
    np.add.at(total, (iy[ok], ix[ok]), zv[ok])
    np.add.at(count, (iy[ok], ix[ok]), 1.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        values = np.where(count > 0, total / np.maximum(count, 1.0), np.nan)
    return xs, ys, values


def sweep_figure(frame: Any, x: str, y: str | None = None, figure: str = "objective",
                 feasible: str = "feasible") -> Figure:
    """One key figure of a sweep over one or two swept keys.

    Args:
        frame: Rows of a sweep (:func:`optgait.sweep.load_results`).
        x: Swept key on the x axis.
        y: Swept key on the y axis; None draws a line over ``x``.
        figure: Column to draw (e.g. ``objective``, ``zmp_min_margin_m``).
        feasible: Boolean column that defines the feasible region.

    Returns:
        The figure (Agg canvas, no pyplot state).

    """
    for name in (x, figure, feasible, *(() if y is None else (y,))):
        if name not in frame.columns:
            raise ValueError(f"{name}: not a column of the sweep rows (columns: "
                             f"{', '.join(map(str, frame.columns))})")
    fig = Figure(figsize=(6.4, 4.8), layout="constrained")
    FigureCanvasAgg(fig)
    if y is None:
        strip = not frame[feasible].astype(bool).all()
        if strip:
            ax, below = fig.subplots(2, 1, sharex=True, height_ratios=[7, 1])
        else:
            ax, below = fig.add_subplot(), None
        _line(ax, below, frame, x, figure, feasible)
    else:
        ax = fig.add_subplot()
        _heatmap(fig, ax, frame, x, y, figure, feasible)
    n_ok = int(frame[feasible].astype(bool).sum())
    ax.set_title(f"{LABELS.get(figure, figure)}: {n_ok} of {len(frame)} points feasible",
                 fontsize=10)
    return fig


def axis_label(frame: Any, key: str) -> str:
    """``key [unit]`` with the unit from ``frame.attrs["units"]`` (the key alone without)."""
    unit = frame.attrs.get("units", {}).get(key, "")
    return f"{key} [{unit}]" if unit else key


def _line(ax: Axes, below: Axes | None, frame: Any, x: str, figure: str,
          feasible: str) -> None:
    """One line per combination of the other swept keys, through its feasible points.

    x values where every point is feasible are shaded; the points that are not feasible are
    crosses in the strip ``below`` (one row per line), away from the data.
    """
    xv_all = _numeric(frame[x], x)
    xs = np.unique(xv_all)
    edges = _edges(xs)
    ok_all = frame[feasible].to_numpy(dtype=bool)
    first = True
    for i, value in enumerate(xs):  # shade the cell of each x whose points are all feasible
        if not ok_all[xv_all == value].all():
            continue
        ax.axvspan(edges[i], edges[i + 1], color="tab:green", alpha=0.12, lw=0,
                   gid=REGION_GID, label="every point feasible" if first else None)
        first = False
    others = [k for k in frame.attrs.get("parameters", []) if k != x and k in frame.columns]
    groups = list(frame.groupby(others, sort=True, dropna=False)) if others \
        else [((), frame)]
    for i, (key, group) in enumerate(groups):
        order = np.argsort(_numeric(group[x], x), kind="stable")
        xv = _numeric(group[x], x)[order]
        zv = _numeric(group[figure].astype(float), figure)[order]
        ok = group[feasible].to_numpy(dtype=bool)[order]
        keys = key if isinstance(key, tuple) else (key,)
        label = ", ".join(
            f"{k} = {v:g}{' ' + frame.attrs.get('units', {}).get(k, '')}".rstrip()
            if isinstance(v, (int, float)) else f"{k} = {v}"
            for k, v in zip(others, keys, strict=True)) or "feasible points"
        line = ax.plot(xv, np.where(ok, zv, np.nan), "o-", ms=4, lw=1.2, label=label)[0]
        if below is not None and (~ok).any():
            below.plot(xv[~ok], np.full((~ok).sum(), float(i)), "x", ms=6,
                       color=line.get_color())
    if below is not None:
        below.set_ylim(len(groups) - 0.5, -0.5)
        below.set_yticks([])
        below.set_ylabel("not\nfeasible", fontsize=7, rotation=0, ha="right", va="center")
        below.set_xlabel(axis_label(frame, x))
    else:
        ax.set_xlabel(axis_label(frame, x))
    ax.set_ylabel(LABELS.get(figure, figure))
    ax.legend(fontsize=7)


def _padded(centres: Array) -> Array:
    """Cell centres with the two outer cell edges added (so contours reach the border)."""
    edges = _edges(centres)
    return np.concatenate([[edges[0]], centres, [edges[-1]]])


def _heatmap(fig: Figure, ax: Axes, frame: Any, x: str, y: str, figure: str,
             feasible: str) -> None:
    """Feasible points coloured by ``figure``, the others grey, the region outlined."""
    xs, ys, values = grid_of(frame, x, y, figure)
    ok_frame = frame.assign(_ok=frame[feasible].astype(float))
    _, _, ok = grid_of(ok_frame, x, y, "_ok")
    label = LABELS.get(figure, figure)
    on_grid = len(frame) >= 0.5 * xs.size * ys.size
    if on_grid:
        bad = np.isfinite(ok) & (ok < 0.5)
        shown = np.where(ok >= 0.5, values, np.nan)
        ax.pcolormesh(_edges(xs), _edges(ys), np.ma.masked_where(~bad, np.ones_like(ok)),
                      cmap="Greys", vmin=0.0, vmax=4.0, shading="flat")
        mesh = ax.pcolormesh(_edges(xs), _edges(ys), np.ma.masked_invalid(shown),
                             cmap="viridis", shading="flat")
        fig.colorbar(mesh, ax=ax, label=f"{label} (feasible points)")
        gx, gy = np.meshgrid(xs, ys)
        ax.plot(gx[bad], gy[bad], "x", color=INFEASIBLE_COLOUR, ms=5, label="not feasible")
        if np.nanmin(ok) < 0.5 < np.nanmax(ok):
            filled = np.pad(np.nan_to_num(ok, nan=0.0), 1, mode="edge")
            region = ax.contour(_padded(xs), _padded(ys), filled, levels=[0.5],
                                colors=REGION_COLOUR, linewidths=2.5)
            region.set_gid(REGION_GID)
        ex, ey = _edges(xs), _edges(ys)
        ax.set_xlim(float(ex[0]), float(ex[-1]))
        ax.set_ylim(float(ey[0]), float(ey[-1]))
    else:
        xv, yv = _numeric(frame[x], x), _numeric(frame[y], y)
        zv = _numeric(frame[figure].astype(float), figure)
        okv = frame[feasible].to_numpy(dtype=bool)
        points = ax.scatter(xv[okv], yv[okv], c=zv[okv], cmap="viridis", s=30)
        fig.colorbar(points, ax=ax, label=f"{label} (feasible points)")
        ax.plot(xv[~okv], yv[~okv], "x", color=INFEASIBLE_COLOUR, ms=5, label="not feasible")
        ax.margins(0.06)  # markers on the edge of the sampled box stay whole
        if okv.any() and not okv.all() and len(frame) >= 3:
            try:
                tri = Triangulation(xv, yv)
                outline = ax.tricontour(tri, okv.astype(float), levels=[0.5],
                                        colors="black", linewidths=1.5)
                outline.set_gid(REGION_GID)
            except (ValueError, RuntimeError):  # collinear points: no triangulation
                pass
    ax.set_xlabel(axis_label(frame, x))
    ax.set_ylabel(axis_label(frame, y))
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8, loc="upper right")


def region_segments(fig: Figure) -> list[Array]:
    """The outline segments of the feasible region drawn in ``fig`` (each (K, 2) x, y)."""
    out: list[Array] = []
    for ax in fig.axes:
        for artist in ax.get_children():
            if artist.get_gid() == REGION_GID and hasattr(artist, "allsegs"):
                for level in artist.allsegs:
                    out += [np.asarray(seg) for seg in level]
    return out
