"""Figures of one gait: footprints, time series and the stability circle.

Every figure is a function of a :class:`~optgait.solution.Solution` only. Figures are built
on :class:`matplotlib.figure.Figure` with the Agg canvas and never touch ``pyplot``, so they
hold no global state, need no display and are safe in parallel workers.
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import numpy as np
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Annulus, Circle
from numpy.typing import NDArray

from optgait.plot.canvas import (
    LABEL_SIZE,
    LEGEND_FONT,
    Blank,
    bottom_legend,
    figure_entries,
    grid,
    inches,
    new_figure,
    panel,
    save,
    title,
)
from optgait.plot.style import (
    COM_COLOUR,
    LEFT_COLOUR,
    LEFT_SHADE,
    REF_COLOUR,
    RIGHT_COLOUR,
    RIGHT_SHADE,
    ZMP_COLOUR,
)
from optgait.plot.support import (
    EXIT_LABEL,
    SUPPORT_LABEL,
    SupportTrack,
    draw_ground_support,
    exits_note,
    footholds,
    mark_exits,
    runs,
    shade_support_bounds,
    sole_outline,
    support_track,
)
from optgait.solution import Solution

Array = NDArray[np.float64]

BAND_LABEL = "allowed band, r_min to r_max"
"""Legend label of the shaded annulus of the stability-circle figure."""
TOUCHDOWN_OWN = "touchdown of this foot"
TOUCHDOWN_OTHER = "touchdown of the other foot"
POINT_MASS_ZMP = "point-mass ZMP"
"""Legend label of the NLP's own ZMP where a whole-body correction moved the one it held."""
CORRECTED_ZMP = "planned whole-body ZMP"
"""Legend label of the ZMP the support polygons held, where a whole-body correction moved it."""


def _held_zmp(sol: Solution) -> Array:
    """The ZMP the support polygons held: the point-mass ZMP plus the correction.

    ``sol.zmp`` itself when there is no whole-body correction.
    """
    if not np.any(sol.zmp_correction):
        return sol.zmp
    return np.asarray(sol.zmp + sol.zmp_correction, dtype=float)


def _zmp_label(sol: Solution) -> str:
    return "ZMP" if not np.any(sol.zmp_correction) else CORRECTED_ZMP


def solution_support(sol: Solution) -> SupportTrack:
    """The support polygon of every node of ``sol``."""
    return support_track(sol.contact_left, sol.contact_right, sol.ankle_left,
                         sol.ankle_right, sol.sole_left, sol.sole_right, sol.pitch_left,
                         sol.pitch_right, sol.ankle_height)


# --------------------------------------------------------------------------------------
# Footprints
# --------------------------------------------------------------------------------------


def footprints_figure(sol: Solution, blank: Blank | None = None) -> Figure:
    """Top view of the walk: soles, double-support polygons, ZMP and CoM ground paths.

    Sole outlines carry ``gid`` "sole-left" / "sole-right", one patch per foothold. Nodes
    where the ZMP lies outside the support polygon of the moment are marked. ``blank``: the
    figure and panels made ahead (:class:`~optgait.plot.canvas.Blank`; the same figure).
    """
    corners = [sol.zmp, sol.zmp_ref, sol.com[:, :2]]
    for ankle, contact, sole, pitch in ((sol.ankle_left, sol.contact_left, sol.sole_left,
                                         sol.pitch_left),
                                        (sol.ankle_right, sol.contact_right, sol.sole_right,
                                         sol.pitch_right)):
        corners += [sole_outline(ankle[a], sole) for a, _ in footholds(contact, ankle, pitch)]
    pts = np.vstack(corners)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    span = np.ptp(pts, axis=0) if len(pts) else np.ones(2)
    width = 10.0
    height = float(np.clip((width - 1.0) * (span[1] + 0.1) / (span[0] + 0.1) + 1.6, 3.6, 8.0))
    fig = new_figure(width, height, blank)
    ax = panel(fig, grid(fig, 1, 1, bottom=1.0, top=0.35, left=0.8)[0], blank)

    draw_ground_support(ax, sol.contact_left, sol.contact_right, sol.ankle_left,
                        sol.ankle_right, sol.sole_left, sol.sole_right,
                        pitch_left=sol.pitch_left, pitch_right=sol.pitch_right,
                        ankle_height=sol.ankle_height)
    draw_nominal_footholds(ax, sol)
    ax.plot(sol.com[:, 0], sol.com[:, 1], color=COM_COLOUR, linewidth=1.4, zorder=3,
            label="CoM ground path")
    ax.plot(sol.zmp_ref[:, 0], sol.zmp_ref[:, 1], color=REF_COLOUR, linestyle="--",
            linewidth=1.2, zorder=4, label="ZMP reference")
    held = _held_zmp(sol)
    if held is not sol.zmp:
        ax.plot(sol.zmp[:, 0], sol.zmp[:, 1], color=ZMP_COLOUR, linewidth=0.8, zorder=5,
                linestyle=":", label=POINT_MASS_ZMP)
    ax.plot(held[:, 0], held[:, 1], color=ZMP_COLOUR, linewidth=1.0, zorder=5,
            label=_zmp_label(sol))
    outside = solution_support(sol).outside(held)
    count = mark_exits(ax, held[:, 0], held[:, 1], outside)

    ax.set_aspect("equal", adjustable="datalim")
    ax.autoscale_view()
    ax.set_xlabel("x (forward) [m]")
    ax.set_ylabel("y (left) [m]")
    title(ax, f"Footprints, support polygons, ZMP and CoM (top view); "
                 f"{exits_note(count, sol.t, outside)}", fontsize="medium")
    ax.grid(True, linewidth=0.4, alpha=0.5)
    handles, labels = ax.get_legend_handles_labels()
    bottom_legend(fig, handles, labels, ncol=4)
    return fig


NOMINAL_LABEL = "nominal footholds (problem file)"
"""Legend label of the nominal soles, drawn where the NLP chose other footholds."""


def draw_nominal_footholds(ax: Axes, sol: Solution) -> None:
    """Dotted outlines of the soles at the nominal footholds the NLP moved.

    ``gid`` "sole-nominal", an arrow to each chosen foothold; nothing when every foothold
    is nominal (fixed footholds).
    """
    if len(sol.footholds_nominal) != len(sol.footholds):
        return
    moved = np.linalg.norm(sol.footholds - sol.footholds_nominal, axis=1) > 1e-6
    label = NOMINAL_LABEL
    for j in np.flatnonzero(moved):
        sole = sol.sole_left if str(sol.foothold_side[j]) == "left" else sol.sole_right
        outline = sole_outline(sol.footholds_nominal[j], sole)
        outline = np.vstack([outline, outline[:1]])
        ax.plot(outline[:, 0], outline[:, 1], color="0.35", linestyle=":", linewidth=1.0,
                zorder=2, label=label, gid="sole-nominal")
        ax.plot(*sol.footholds_nominal[j], marker="+", color="0.35", zorder=2)
        ax.annotate("", xy=sol.footholds[j], xytext=sol.footholds_nominal[j],
                    arrowprops={"arrowstyle": "->", "color": "0.35", "linewidth": 0.8},
                    zorder=2)
        label = "_nolegend_"


def plot_footprints(sol: Solution, path: Path, blank: Blank | None = None) -> Path:
    """Write the footprints figure (:func:`footprints_figure`) to ``path``; return ``path``."""
    return save(footprints_figure(sol, blank), path)


# --------------------------------------------------------------------------------------
# Time series
# --------------------------------------------------------------------------------------


def _node_edges(t: Array) -> Array:
    """Cell boundaries of the nodes: midpoints, the first and last node at the ends."""
    t = np.asarray(t, dtype=float)
    if len(t) < 2:
        return np.concatenate([t, t])
    return np.concatenate([[t[0]], 0.5 * (t[1:] + t[:-1]), [t[-1]]])


def _shade_single_support(ax: Axes, sol: Solution, label: bool) -> None:
    """Shade left and right single-support intervals on ``ax``."""
    edges = _node_edges(sol.t)
    left = np.asarray(sol.contact_left, bool)
    right = np.asarray(sol.contact_right, bool)
    for mask, shade, name in ((left & ~right, LEFT_SHADE, "left single support"),
                              (right & ~left, RIGHT_SHADE, "right single support")):
        for k, (start, stop) in enumerate(runs(mask)):
            ax.axvspan(float(edges[start]), float(edges[stop]), color=shade, zorder=0,
                       linewidth=0, label=name if label and k == 0 else f"_{name}")


def time_series_figure(sol: Solution, blank: Blank | None = None) -> Figure:
    """CoM, ZMP and ZMP reference against time: x, y and CoM z on three shared axes.

    The x and y panels shade the support polygon's extent along that axis at each node
    (its smallest to largest vertex coordinate), so a ZMP leaving the band has left the
    support; nodes where the ZMP lies outside the polygon itself are marked. ``blank`` as
    for :func:`footprints_figure`.
    """
    fig = new_figure(10.0, 7.5, blank)
    spec = grid(fig, 3, 1, left=0.85, top=0.4, bottom=1.05, hspace=0.12)
    axes = [panel(fig, spec[0], blank)]
    axes += [panel(fig, spec[i], blank, sharex=axes[0]) for i in (1, 2)]
    track = solution_support(sol)
    held = _held_zmp(sol)
    outside = track.outside(held)
    for i, (ax, name) in enumerate(zip(axes[:2], ("x", "y"), strict=True)):
        _shade_single_support(ax, sol, label=i == 0)
        shade_support_bounds(ax, sol.t, track, i, label=i == 0)
        ax.plot(sol.t, sol.com[:, i], color=COM_COLOUR, linewidth=1.4, label="CoM")
        if held is not sol.zmp:
            ax.plot(sol.t, sol.zmp[:, i], color=ZMP_COLOUR, linewidth=0.8, linestyle=":",
                    label=POINT_MASS_ZMP)
        ax.plot(sol.t, held[:, i], color=ZMP_COLOUR, linewidth=1.0, label=_zmp_label(sol))
        ax.plot(sol.t, sol.zmp_ref[:, i], color=REF_COLOUR, linestyle="--", linewidth=1.2,
                label="ZMP reference")
        mark_exits(ax, sol.t, held[:, i], outside)
        ax.set_ylabel(f"{name} [m]")
        ax.tick_params(labelbottom=False)
    _shade_single_support(axes[2], sol, label=False)
    axes[2].plot(sol.t, sol.com[:, 2], color=COM_COLOUR, linewidth=1.4, label="_CoM")
    axes[2].set_ylabel("CoM z [m]")
    axes[2].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(True, linewidth=0.4, alpha=0.5)
        ax.margins(x=0.0)
    count = int(np.count_nonzero(outside))
    title(axes[0], f"CoM and ZMP (shaded: single support; grey band: support polygon); "
                      f"{exits_note(count, sol.t, outside)}", fontsize="medium")
    handles, labels = figure_entries(fig)
    bottom_legend(fig, handles, labels, ncol=5)
    return fig


def plot_time_series(sol: Solution, path: Path, blank: Blank | None = None) -> Path:
    """Write the time-series figure (:func:`time_series_figure`) to ``path``; return ``path``."""
    return save(time_series_figure(sol, blank), path)


# --------------------------------------------------------------------------------------
# Stability circle
# --------------------------------------------------------------------------------------


def _window(rel: Array, r_min: float, r_max: float) -> tuple[float, float, float, float]:
    """View limits (x0, x1, z0, z1) [m] around the hip path and its nearest circle.

    The stability margin is the gap between the path and the circles, so the view is the
    path's bounding box grown to the arc of r_max above it and, when the path comes closer
    to it, the arc of r_min below it. Without data the whole upper half annulus is shown.
    """
    pts = rel[np.all(np.isfinite(rel), axis=1)]
    if len(pts) == 0 or r_max <= 0.0:
        pad = 0.08 * max(r_max, 0.5)
        return -r_max - pad, r_max + pad, -pad, r_max + pad
    x0, x1 = float(pts[:, 0].min()), float(pts[:, 0].max())
    z0, z1 = float(pts[:, 1].min()), float(pts[:, 1].max())
    rho = np.hypot(pts[:, 0], pts[:, 1])
    xs = np.linspace(x0, x1, 25)
    arcs = [r_max]
    if r_min > 0.0 and float(rho.min()) - r_min < r_max - float(rho.max()):
        arcs.append(r_min)
    for r in arcs:
        inside = np.abs(xs) < r
        if inside.any():
            arc = np.sqrt(r * r - xs[inside] ** 2)
            z0, z1 = min(z0, float(arc.min())), max(z1, float(arc.max()))
    span = max(x1 - x0, z1 - z0, 0.05)
    pad = 0.12 * span
    x0, x1, z0, z1 = x0 - pad, x1 + pad, z0 - pad, z1 + pad
    # Keep the panel no flatter or taller than 2:1 under the equal aspect.
    for _ in range(2):
        w, h = x1 - x0, z1 - z0
        if w < 0.5 * h:
            x0, x1 = 0.5 * (x0 + x1) - 0.25 * h, 0.5 * (x0 + x1) + 0.25 * h
        elif h < 0.5 * w:
            z0, z1 = 0.5 * (z0 + z1) - 0.25 * w, 0.5 * (z0 + z1) + 0.25 * w
    return x0, x1, z0, z1


def _sagittal(hip: Array, ankle: Array) -> Array:
    """Hip relative to the ankle in the leg plane: (N, 2) of (x, sqrt(y^2 + z^2)) [m].

    The vertical coordinate folds the lateral offset in, so the distance from the origin is
    the 3-D hip-to-ankle distance the stability circle constrains (a plain sagittal
    projection would show the legs shorter than they are).
    """
    rel = np.asarray(hip, dtype=float) - np.asarray(ankle, dtype=float)
    return np.column_stack([rel[:, 0], np.hypot(rel[:, 1], rel[:, 2])])


def _stance_points(rel: Array, contact: NDArray[np.bool_], ankle: Array) -> Array:
    """Rows of ``rel`` at the nodes where the foot is in contact."""
    holds = runs(np.asarray(contact, dtype=bool))  # a rolling foot's ankle moves: one run
    return np.concatenate([rel[a:b] for a, b in holds]) if holds else np.empty((0, 2))


def circle_in_view(r: float, window: tuple[float, float, float, float]) -> bool:
    """Whether the circle of radius ``r`` [m] about the origin crosses the view ``window``.

    ``window`` is (x0, x1, z0, z1) [m]. The circle passes through the rectangle exactly when
    ``r`` lies between the rectangle's nearest and farthest distances from the origin.
    """
    x0, x1, z0, z1 = window
    near = float(np.hypot(np.clip(0.0, x0, x1), np.clip(0.0, z0, z1)))
    far = float(max(np.hypot(x, z) for x in (x0, x1) for z in (z0, z1)))
    return r > 0.0 and near <= r <= far


def _stability_panel(ax: Axes, sol: Solution, side: str, colour: str,
                     contact: NDArray[np.bool_], ankle: Array, hip: Array,
                     window: tuple[float, float, float, float]) -> list[tuple[Artist, str]]:
    """One leg's hip-relative-to-stance-ankle path; return (handle, label) of what it drew.

    A circle is drawn only where it crosses the view, so the legend never names a line
    that is not in the picture.
    """
    r_min, r_max = (float(r) for r in sol.annulus)
    rel = _sagittal(hip, ankle)
    x0, x1, z0, z1 = window
    drawn: list[tuple[Artist, str]] = []

    if r_max > r_min:
        band = Annulus((0.0, 0.0), r_max, r_max - r_min, facecolor="0.6", alpha=0.15,
                       edgecolor="none", zorder=0, label=BAND_LABEL)
        ax.add_patch(band)
        drawn.append((band, BAND_LABEL))
    circles: tuple[tuple[float, Literal["--", ":"], str], ...] = (
        (r_max, "--", "r_max"), (r_min, ":", "r_min"))
    for r, style, name in circles:
        if circle_in_view(r, window):
            label = f"{name} = {r:.3f} m"
            ax.add_patch(Circle((0.0, 0.0), r, fill=False, edgecolor="0.3", linestyle=style,
                                linewidth=1.1, zorder=1, label=label))
            drawn.append((Line2D([], [], color="0.3", linestyle=style, linewidth=1.1), label))
    if x0 <= 0.0 <= x1 and z0 <= 0.0 <= z1:
        marker = ax.plot([0.0], [0.0], marker="^", color="0.2", linestyle="none",
                         markersize=7, label="stance ankle", zorder=3)[0]
        drawn.append((marker, "stance ankle"))

    for k, (start, stop) in enumerate(runs(np.asarray(contact, dtype=bool))):
        label = f"{side} hip (foot in contact)"
        line = ax.plot(rel[start:stop, 0], rel[start:stop, 1], color=colour, linewidth=1.5,
                       zorder=4, label=label if k == 0 else f"_{label}")[0]
        if k == 0:
            drawn.append((line, label))

    on = np.asarray(contact, dtype=bool)
    own_flags, other_flags = ((sol.touchdown_left, sol.touchdown_right) if side == "left"
                              else (sol.touchdown_right, sol.touchdown_left))
    own = np.flatnonzero(np.asarray(own_flags, dtype=bool) & on)
    other = np.flatnonzero(np.asarray(other_flags, dtype=bool) & on)
    if len(own):
        ax.plot(rel[own, 0], rel[own, 1], marker="o", color=colour, linestyle="none",
                markersize=7, zorder=5, label=TOUCHDOWN_OWN)
    if len(other):
        ax.plot(rel[other, 0], rel[other, 1], marker="o", markerfacecolor="white",
                markeredgecolor=colour, linestyle="none", markersize=7, zorder=5,
                label=TOUCHDOWN_OTHER)

    ax.set_xlim(x0, x1)
    ax.set_ylim(z0, z1)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("hip x \N{MINUS SIGN} ankle x [m]")
    title(ax, f"{side.capitalize()} leg", fontsize="medium")
    ax.grid(True, linewidth=0.4, alpha=0.5)
    return drawn


def stability_circle_figure(sol: Solution, blank: Blank | None = None) -> Figure:
    """Hip relative to the stance ankle (leg plane) inside the stability annulus.

    One panel per leg, only at nodes where that foot is in contact; both panels share one
    view, zoomed on the paths and the nearest circle (see :func:`_window`). The vertical
    axis is sqrt(dy^2 + dz^2) of the hip-minus-ankle vector (see :func:`_sagittal`), so the
    distance from the origin is the 3-D leg length the annulus bounds. Labels are short and
    the legend sits below the panels, outside the data. ``blank`` as for
    :func:`footprints_figure`.
    """
    r_min, r_max = (float(r) for r in sol.annulus)
    legs = (("left", LEFT_COLOUR, sol.contact_left, sol.ankle_left, sol.hip_left),
            ("right", RIGHT_COLOUR, sol.contact_right, sol.ankle_right, sol.hip_right))
    stance = np.concatenate([_stance_points(_sagittal(hip, ankle), contact, ankle)
                             for _, _, contact, ankle, hip in legs])
    window = _window(stance, r_min, r_max)

    # Panels sized to the view under the equal aspect, so no band of the figure is empty.
    x0, x1, z0, z1 = window
    ratio = (z1 - z0) / max(x1 - x0, 1e-9)
    left, right, gap, top, bottom = 0.85, 0.2, 0.3, 0.65, 1.05
    panel_w = (11.0 - left - right - gap) / 2
    panel_h = panel_w * ratio
    if panel_h > 6.0:
        panel_h = 6.0
        panel_w = panel_h / ratio
    fig = new_figure(2 * panel_w + left + right + gap, panel_h + top + bottom, blank)
    spec = grid(fig, 1, 2, left=left, right=right, top=top, bottom=bottom, wspace=gap)
    first = panel(fig, spec[0], blank)
    axes = [first, panel(fig, spec[1], blank, sharey=first)]
    entries: dict[str, Artist] = {}
    for ax, (side, colour, contact, ankle, hip) in zip(axes, legs, strict=True):
        for handle, label in _stability_panel(ax, sol, side, colour, contact, ankle, hip,
                                              window):
            entries.setdefault(label, handle)
    axes[0].set_ylabel("\N{SQUARE ROOT}(dy\N{SUPERSCRIPT TWO} + dz\N{SUPERSCRIPT TWO}) [m]")
    axes[1].tick_params(labelleft=False)
    entries[TOUCHDOWN_OWN] = Line2D([], [], marker="o", color="0.3", linestyle="none",
                                    markersize=7)
    entries[TOUCHDOWN_OTHER] = Line2D([], [], marker="o", markerfacecolor="white",
                                      markeredgecolor="0.3", linestyle="none", markersize=7)
    bottom_legend(fig, list(entries.values()), list(entries), ncol=4)
    hidden = [f"{name} = {r:.3f} m" for name, r in (("r_min", r_min), ("r_max", r_max))
              if not circle_in_view(r, window)]
    note = f" ({', '.join(hidden)}: outside the view)" if hidden else ""
    fig.suptitle(f"Hip relative to the stance ankle, in the leg plane{note}",
                 fontsize="medium", y=1.0 - inches(fig, 0.0, 0.12)[1], va="top")
    return fig


def plot_stability_circle(sol: Solution, path: Path, blank: Blank | None = None) -> Path:
    """Write the stability-circle figure (:func:`stability_circle_figure`); return ``path``."""
    return save(stability_circle_figure(sol, blank), path)


# --------------------------------------------------------------------------------------
# All figures
# --------------------------------------------------------------------------------------


def fixed_texts() -> list[tuple[str, float]]:
    """The texts of this module's figures that do not depend on the data, with sizes [pt].

    (A walk's ZMP inside its support throughout.) The figure server lays them out ahead
    (:func:`optgait.plot.canvas.learn_texts`).
    """
    inside = exits_note(0, np.zeros(0), np.zeros(0, dtype=bool))
    axes = ["x (forward) [m]", "y (left) [m]", "x [m]", "y [m]", "t [s]", "CoM z [m]",
            "hip x \N{MINUS SIGN} ankle x [m]", "Left leg", "Right leg",
            "\N{SQUARE ROOT}(dy\N{SUPERSCRIPT TWO} + dz\N{SUPERSCRIPT TWO}) [m]",
            f"Footprints, support polygons, ZMP and CoM (top view); {inside}",
            f"CoM and ZMP (shaded: single support; grey band: support polygon); {inside}",
            "Hip relative to the stance ankle, in the leg plane"]
    legend = ["lp", "double-support polygon", "left sole", "right sole", "CoM ground path",
              "ZMP reference", "ZMP", POINT_MASS_ZMP, CORRECTED_ZMP, NOMINAL_LABEL,
              "left toe / heel edge while rolling", "right toe / heel edge while rolling",
              EXIT_LABEL, "left single support", "right single support", SUPPORT_LABEL,
              "CoM", BAND_LABEL, "stance ankle", "left hip (foot in contact)",
              "right hip (foot in contact)", TOUCHDOWN_OWN, TOUCHDOWN_OTHER]
    return [(text, LABEL_SIZE) for text in axes] + [(text, LEGEND_FONT) for text in legend]


FIGURES = {
    "footprints": plot_footprints,
    "time_series": plot_time_series,
    "stability_circle": plot_stability_circle,
}
"""Figure name -> function writing it; the file is ``<name>.png``."""


def gait_figures(sol: Solution, out_dir: Path) -> dict[str, str]:
    """Write every figure of :data:`FIGURES` as ``out_dir/<name>.png`` (dirs created).

    Return figure name -> PNG path relative to ``out_dir``'s parent, POSIX style, e.g.
    ``{"footprints": "figures/footprints.png", ...}`` for ``out_dir = run/figures``.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written: dict[str, str] = {}
    for name, draw in FIGURES.items():
        path = draw(sol, out_dir / f"{name}.png")
        written[name] = path.relative_to(out_dir.parent).as_posix()
    return written
