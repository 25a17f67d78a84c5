"""Figures of a whole-body verification, drawn from the arrays of ``wholebody.npz`` only.

Each function takes a mapping of those arrays (``np.load("wholebody.npz")`` or
``Verification.arrays()``): joint torques per leg and of the balance weight (as seed 002
Fig. 10), normal forces at the sole points with the friction bound (Fig. 11), a stick diagram
of the walk from the side and the front (Fig. 12) with a top view of the footholds and the
CoM and ZMP paths, and the planned versus the whole-body ZMP inside the support polygon of
the moment. Figures use :class:`matplotlib.figure.Figure` with the Agg canvas and fixed
layouts (:mod:`optgait.plot.canvas`); no ``pyplot``. Every drawn line has a legend entry
and legends sit outside the data. Left and right take the colours of
:mod:`optgait.plot.style`.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection
from matplotlib.colors import to_hex, to_rgb
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Polygon
from numpy.typing import NDArray

from optgait import geometry
from optgait.plot.canvas import (
    DPI,
    LABEL_SIZE,
    LEGEND_FONT,
    Blank,
    bottom_legend,
    figure_entries,
    grid,
    new_figure,
    panel,
    save,
    title,
)
from optgait.plot.style import (
    COM_COLOUR,
    F_T,
    LEFT_COLOUR,
    MU_FN,
    RIGHT_COLOUR,
    TRUNK_COLOUR,
    WHOLEBODY_COLOUR,
    ZMP_COLOUR,
)
from optgait.plot.support import (
    SUPPORT_LABEL,
    SupportTrack,
    draw_ground_support,
    exits_note,
    mark_exits,
    shade_support_bounds,
    support_track,
)

Array = NDArray[np.float64]

__all__ = ["DPI", "FIGURES", "LIMIT_LABEL", "STICK_SNAPSHOTS", "sole_forces_figure",
           "sole_prints", "stick_figure", "stick_sides", "torque_groups", "torques_figure",
           "wholebody_figures", "wholebody_support", "zmp_figure"]

POINT_COLOURS = ("tab:orange", "tab:green", "tab:brown", "tab:pink", "tab:olive", "tab:cyan",
                 "tab:gray", "gold")
"""Colours of the sole points' normal forces: none is a foot's colour, so the friction
curves of the figure's legend stay distinct."""

LIMIT_LABEL = "\N{PLUS-MINUS SIGN} effort limit"
"""Legend label of the dotted effort-limit lines of :func:`torques_figure`."""
STICK_SNAPSHOTS = 8
"""Most snapshots drawn by :func:`stick_figure`: few enough to tell apart."""
STICK_LABELS = {"left": "left leg", "right": "right leg", "trunk": "trunk and pelvis"}
"""Legend label of the bones of each part of the stick diagram."""
FRICTION_LABEL = MU_FN + " (\N{GREEK SMALL LETTER MU} = {mu:g})"
"""Legend label of the friction bound of :func:`sole_forces_figure`."""
TANGENTIAL_LABEL = F_T + " {side}"
"""Legend label of a foot's tangential force in :func:`sole_forces_figure`."""
COM_LABEL = "CoM planned"
PLANNED_LABEL = "planned (point mass)"
WHOLEBODY_LABEL = "whole body"
FRONT_TITLE = ("front (the robot faces you: its left leg on your right), one slot per "
               "snapshot")
"""Title of the front view of :func:`stick_figure`."""
EXIT_MARKS = (("planned ZMP outside the support", "o"),
              ("whole-body ZMP outside the support", "X"))
"""Legend label and marker of the samples where the planned and the whole-body ZMP leave
the support polygon (:func:`zmp_figure`)."""
PANEL_TITLE = 9.0
"""Font size of the panel titles [pt]."""
TORQUE_LEGEND = 7.0
"""Font size of the torque panels' legends [pt]."""
GUIDE_GID = "guide"
"""``gid`` of the reference lines of the front views (ground, walking line): axis marks,
without a legend entry."""


def _names(data: Mapping[str, np.ndarray], key: str) -> list[str]:
    return [str(x) for x in np.asarray(data[key]).ravel()] if key in data else []


def torque_groups(data: Mapping[str, np.ndarray]) -> dict[str, list[int]]:
    """Columns of ``tau[:, 6:]`` per group (empty groups left out).

    Groups: ``left leg``, ``right leg``, ``balance weight`` and ``other``.
    """
    names = _names(data, "joint_names")
    balance = set(_names(data, "balance_joints"))
    groups: dict[str, list[int]] = {"left leg": [], "right leg": [], "balance weight": [],
                                    "other": []}
    for i, name in enumerate(names):
        if name in balance:
            groups["balance weight"].append(i)
        elif name.startswith("left"):
            groups["left leg"].append(i)
        elif name.startswith("right"):
            groups["right leg"].append(i)
        else:
            groups["other"].append(i)
    return {k: v for k, v in groups.items() if v}


def torques_figure(data: Mapping[str, np.ndarray], blank: Blank | None = None) -> Figure:
    """Joint torques over time, one panel per leg and one for the balance weight.

    A joint's effort limit (dotted, in the joint's colour, at plus and minus the limit) is
    drawn when its torque exceeds half of it. Each panel's legend sits to the right of the
    data, so no curve is hidden. ``blank``: the figure and panels made ahead
    (:class:`~optgait.plot.canvas.Blank`; the same figure).
    """
    t = np.asarray(data["t"])
    tau = np.asarray(data["tau"])[:, 6:]
    names = _names(data, "joint_names")
    limit = np.asarray(data["effort_limit"])[6:] if "effort_limit" in data else None
    groups = torque_groups(data)
    fig = new_figure(10.0, 2.0 * len(groups) + 0.75, blank)
    spec = grid(fig, len(groups), 1, left=0.85, right=2.3, top=0.3, bottom=0.5, hspace=0.4)
    axes = [panel(fig, spec[0], blank)]
    axes += [panel(fig, spec[i], blank, sharex=axes[0]) for i in range(1, len(groups))]
    for ax, (group, cols) in zip(axes, groups.items(), strict=True):
        bounds: list[float] = []
        colours: list[str] = []
        for i in cols:
            line = ax.plot(t, tau[:, i], lw=1.0, label=names[i])[0]
            if limit is not None and np.isfinite(limit[i]) and limit[i] > 0 and \
                    np.abs(tau[:, i]).max() > 0.5 * limit[i]:
                bounds += [float(limit[i]), -float(limit[i])]
                colours += [to_hex(line.get_color())] * 2
        handles, labels = ax.get_legend_handles_labels()
        if bounds:
            ax.hlines(bounds, float(t[0]), float(t[-1]), colors=colours, linestyles=":",
                      lw=0.8, label=LIMIT_LABEL)
            handles.append(Line2D([], [], color="0.3", ls=":", lw=0.8))
            labels.append(LIMIT_LABEL)
        ax.set_ylabel("torque [N m]")
        title(ax, group, fontsize=PANEL_TITLE)
        ax.grid(alpha=0.3)
        ax.margins(x=0.0)
        ax.legend(handles, labels, fontsize=TORQUE_LEGEND, loc="center left",
                  bbox_to_anchor=(1.01, 0.5), frameon=False)
        if ax is not axes[-1]:
            ax.tick_params(labelbottom=False)
    axes[-1].set_xlabel("t [s]")
    return fig


def sole_forces_figure(data: Mapping[str, np.ndarray],
                       blank: Blank | None = None) -> Figure:
    """Normal forces at the sole points (top) and friction against its bound (bottom).

    The black horizontal line (``gid`` "zero") marks 0 N, the unilateral bound of a normal
    force; it is an axis mark and has no legend entry. ``blank`` as for
    :func:`torques_figure`.
    """
    t = np.asarray(data["t"])
    mu = float(np.asarray(data["mu"]))
    points = _names(data, "sole_point_names")
    fig = new_figure(9.0, 5.6, blank)
    spec = grid(fig, 2, 2, left=0.8, right=0.2, top=0.3, bottom=1.0, wspace=0.75, hspace=0.4)
    axes = np.array([[panel(fig, spec[i, j], blank) for j in range(2)] for i in range(2)])
    for j in range(2):
        axes[1, j].sharex(axes[0, j])
        axes[0, j].tick_params(labelbottom=False)
    for col, side, colour in ((0, "left", LEFT_COLOUR), (1, "right", RIGHT_COLOUR)):
        contact = np.asarray(data[f"contact_{side}"], dtype=bool)
        forces = np.where(contact[:, None], np.asarray(data[f"sole_forces_{side}"]), np.nan)
        ax = axes[0, col]
        for j in range(forces.shape[1]):
            ax.plot(t, forces[:, j], lw=1.0, color=POINT_COLOURS[j % len(POINT_COLOURS)],
                    label=points[j] if j < len(points) else str(j))
        ax.axhline(0.0, color="black", lw=0.8, gid="zero")
        title(ax, f"{side} sole: normal forces", fontsize=PANEL_TITLE)
        ax.set_ylabel("normal force [N]")
        ax.grid(alpha=0.3)
        wrench = np.asarray(data[f"wrench_{side}"])
        tangential = np.where(contact, np.hypot(wrench[:, 0], wrench[:, 1]), np.nan)
        bound = np.where(contact, mu * wrench[:, 2], np.nan)
        ax = axes[1, col]
        ax.plot(t, tangential, color=colour, lw=1.0, label=TANGENTIAL_LABEL.format(side=side))
        ax.plot(t, bound, color="black", ls="--", lw=1.0, label=FRICTION_LABEL.format(mu=mu))
        ax.set_ylabel("force [N]")
        ax.set_xlabel("t [s]")
        title(ax, f"{side} foot: friction", fontsize=PANEL_TITLE)
        ax.grid(alpha=0.3)
    handles, labels = figure_entries(fig)
    bottom_legend(fig, handles, labels, ncol=min(len(labels), 5))
    return fig


def _segments(points: Array, parents: NDArray[np.int64], i: int, j: int) -> Array:
    """Bone segments (S * bones, 2, 2) of every snapshot, projected on axes ``i`` and ``j``."""
    child = np.flatnonzero(parents >= 0)
    ends = np.stack([points[:, parents[child]], points[:, child]], axis=2)  # (S, B, 2, 3)
    return ends[..., [i, j]].reshape(-1, 2, 2)


def _sole_slices(data: Mapping[str, np.ndarray]) -> dict[str, slice]:
    """Where the left and the right sole points sit among the stick points (they end it)."""
    total = np.asarray(data["stick_points"]).shape[1]
    n_left = len(np.asarray(data["sole_points_left"]))
    n_right = len(np.asarray(data["sole_points_right"]))
    return {"left": slice(total - n_left - n_right, total - n_right),
            "right": slice(total - n_right, total)}


def sole_prints(data: Mapping[str, np.ndarray]) -> dict[str, list[Array]]:
    """Sole outlines (k, 2) on the ground [m] per foot, one per distinct foothold.

    Read from the stick snapshots: their last points are the left then the right sole
    points in the world, and a snapshot draws a foot's sole when that foot is in contact at
    the snapshot's sample. Outlines closer than 1 mm to one already found are left out.
    """
    points = np.asarray(data["stick_points"], dtype=float)
    index = np.asarray(data["stick_index"], dtype=int)
    prints: dict[str, list[Array]] = {"left": [], "right": []}
    for side, cut in _sole_slices(data).items():
        contact = np.asarray(data[f"contact_{side}"], dtype=bool)
        seen: list[Array] = []
        for snap, sample in zip(points, index, strict=True):
            if not contact[sample]:
                continue
            xy = snap[cut, :2]
            centre = xy.mean(axis=0)
            if any(np.hypot(*(centre - c)) < 1e-3 for c in seen):
                continue
            seen.append(centre)
            prints[side].append(geometry.convex_hull(xy))
    return prints


def stick_sides(data: Mapping[str, np.ndarray]) -> NDArray[np.str_]:
    """The part of the body of every stick point: "left", "right" or "trunk".

    The points after the first (the base) are the joints' origins in the order of
    ``joint_names`` (one-dof joints), then the left and the right sole points. A joint whose
    name starts with "left" or "right" is on that leg; others (base, balance weight) are
    trunk. When the names do not match the points, every joint point counts as trunk.
    """
    points = np.asarray(data["stick_points"])
    slices = _sole_slices(data)
    sides = np.full(points.shape[1], "trunk", dtype="<U5")
    names = _names(data, "joint_names")
    joints = slices["left"].start
    if len(names) == joints - 1:
        for i, name in enumerate(names, start=1):
            for side in ("left", "right"):
                if name.startswith(side):
                    sides[i] = side
    for side, cut in slices.items():
        sides[cut] = side
    return sides


def _snapshots(data: Mapping[str, np.ndarray]) -> NDArray[np.int64]:
    """At most :data:`STICK_SNAPSHOTS` snapshots, evenly spread over the stored ones."""
    count = len(np.asarray(data["stick_index"]))
    return np.unique(np.linspace(0, count - 1, min(count, STICK_SNAPSHOTS)).round()
                     .astype(np.int64))


def _faded(colour: str, weights: Array) -> Array:
    """RGB rows of ``colour`` blended with white: weight 1 is the colour, 0 white."""
    rgb = np.asarray(to_rgb(colour))
    w = np.asarray(weights, dtype=float)[:, None]
    return np.asarray(1.0 - w * (1.0 - rgb))


PART_COLOURS = {"left": LEFT_COLOUR, "right": RIGHT_COLOUR, "trunk": TRUNK_COLOUR}


def _draw_sticks(ax: Axes, points: Array, parents: NDArray[np.int64],
                 sides: NDArray[np.str_], i: int, j: int, weights: Array) -> None:
    """One LineCollection per body part: every snapshot's bones, faded by ``weights``."""
    child = np.flatnonzero(parents >= 0)
    for part, colour in PART_COLOURS.items():
        bones = child[sides[child] == part]
        if not len(bones):
            continue
        segments = _segments(points, np.where(np.isin(np.arange(len(parents)), bones),
                                              parents, -1), i, j)
        colours = np.repeat(_faded(colour, weights), len(bones), axis=0)
        ax.add_collection(LineCollection(list(segments), colors=colours, linewidths=1.3,
                                         capstyle="round", label=STICK_LABELS[part],
                                         zorder=3))


def wholebody_support(data: Mapping[str, np.ndarray]) -> SupportTrack | None:
    """The support polygon of every sample, or ``None`` without the planned ankles.

    From ``ankle_left_planned`` / ``ankle_right_planned`` (the IK tracks them), the contact
    flags and the sole points; files written before those arrays existed have none.
    """
    if "ankle_left_planned" not in data or "ankle_right_planned" not in data:
        return None
    return support_track(data["contact_left"], data["contact_right"],
                         data["ankle_left_planned"], data["ankle_right_planned"],
                         data["sole_points_left"], data["sole_points_right"],
                         data.get("pitch_left_planned"), data.get("pitch_right_planned"))


def _top_view_ground(ax: Axes, data: Mapping[str, np.ndarray], double_support: bool) -> None:
    """Soles of the footholds (and double-support polygons) from the planned ankles.

    Without the planned ankles, the sole outlines found in the stick snapshots.
    """
    if "ankle_left_planned" in data and "ankle_right_planned" in data:
        draw_ground_support(ax, np.asarray(data["contact_left"], dtype=bool),
                            np.asarray(data["contact_right"], dtype=bool),
                            np.asarray(data["ankle_left_planned"], dtype=float),
                            np.asarray(data["ankle_right_planned"], dtype=float),
                            np.asarray(data["sole_points_left"], dtype=float),
                            np.asarray(data["sole_points_right"], dtype=float),
                            double_support=double_support,
                            pitch_left=data.get("pitch_left_planned"),
                            pitch_right=data.get("pitch_right_planned"))
        return
    for side, colour in (("left", LEFT_COLOUR), ("right", RIGHT_COLOUR)):
        for k, outline in enumerate(sole_prints(data)[side]):
            ax.add_patch(Polygon(outline, closed=True, facecolor=colour, alpha=0.25,
                                 edgecolor=colour, lw=1.0,
                                 label=f"{side} sole" if k == 0 else f"_{side} sole"))


def stick_figure(data: Mapping[str, np.ndarray], blank: Blank | None = None) -> Figure:
    """Stick diagram from the side (x-z) and the front (y-z), and the walk seen from above.

    At most :data:`STICK_SNAPSHOTS` snapshots, the left leg, the right leg and the trunk in
    their colours, each snapshot lighter the earlier it is. The side view overlays them
    where they were; the front view sets them side by side, one slot per snapshot labelled
    with its time, each slot's dotted line the mean lateral position of the base (the
    walking line). The top view (x-y) shows no sticks: the sole outlines of the footholds,
    the planned CoM path and the planned and whole-body ZMP paths. One legend below all.
    ``blank`` as for :func:`torques_figure`.
    """
    stored = np.asarray(data["stick_points"], dtype=float)  # (S, P, 3)
    parents = np.asarray(data["stick_parents"], dtype=int)  # (P,)
    chosen = _snapshots(data)
    points = stored[chosen]
    times = np.asarray(data["t"], dtype=float)[np.asarray(data["stick_index"])[chosen]]
    sides = stick_sides(data)
    weights = np.linspace(0.35, 1.0, len(points)) if len(points) > 1 else np.ones(1)
    com = np.asarray(data["com_planned"], dtype=float) if "com_planned" in data else None

    fig = new_figure(12.0, 7.1, blank)
    spec = grid(fig, 2, 2, left=0.75, right=0.2, top=0.35, bottom=1.05, wspace=0.75,
                hspace=0.75, width_ratios=[1.6, 1.0], height_ratios=[1.45, 1.0])
    side_ax = panel(fig, spec[0, 0], blank)
    above = panel(fig, spec[0, 1], blank)
    front = panel(fig, spec[1, :], blank)

    _draw_sticks(side_ax, points, parents, sides, 0, 2, weights)
    if com is not None and len(com):
        side_ax.plot(com[:, 0], com[:, 2], color=COM_COLOUR, lw=1.2, label=COM_LABEL)
    side_ax.autoscale_view()
    title(side_ax, f"side: {len(points)} snapshots (light: early, dark: late)",
                      fontsize=PANEL_TITLE)
    side_ax.set_xlabel("x [m]")
    side_ax.set_ylabel("z [m]")

    # Front view: snapshot k in slot k, shifted by k * spacing along y.
    base_y = float(np.mean(points[:, 0, 1])) if len(points) else 0.0
    reach = float(np.nanmax(np.abs(points[..., 1] - base_y))) if points.size else 0.1
    spacing = 2.6 * max(reach, 0.05)
    slots = spacing * np.arange(len(points))
    shifted = points.copy()
    shifted[..., 1] += slots[:, None] - base_y
    _draw_sticks(front, shifted, parents, sides, 1, 2, np.ones(len(points)))
    ground = float(np.nanmin(points[..., 2])) if points.size else 0.0
    front.axhline(ground, color="0.5", lw=0.6, gid=GUIDE_GID, zorder=1)
    front.vlines(slots, ground, float(np.nanmax(points[..., 2])) if points.size else 1.0,
                 colors="0.6", linestyles=":", lw=0.7, gid=GUIDE_GID, zorder=1)
    front.set_xticks(slots, [f"{t:.1f} s" for t in times])
    # Room for half a slot at each end (data limits: the equal aspect may still widen them).
    front.update_datalim([(slots[0] - 0.5 * spacing, ground),
                          (slots[-1] + 0.5 * spacing, ground)])
    front.margins(x=0.0)
    front.autoscale_view()
    title(front, FRONT_TITLE, fontsize=PANEL_TITLE)
    front.set_xlabel("snapshot time")
    front.set_ylabel("z [m]")

    _top_view_ground(above, data, double_support=False)
    if com is not None and len(com):
        above.plot(com[:, 0], com[:, 1], color=COM_COLOUR, lw=1.2, label=COM_LABEL)
    above.plot(*np.asarray(data["zmp_planned"])[:, :2].T, color=ZMP_COLOUR, lw=1.0,
               label="ZMP planned")
    above.plot(*np.asarray(data["zmp_wholebody"])[:, :2].T, color=WHOLEBODY_COLOUR, lw=1.0,
               label="ZMP whole body")
    above.autoscale_view()
    title(above, "above", fontsize=PANEL_TITLE)
    above.set_xlabel("x [m]")
    above.set_ylabel("y [m]")
    for ax in (side_ax, above, front):
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    front.grid(False)

    handles, labels = figure_entries(fig)
    proxies = {label: Line2D([], [], color=PART_COLOURS[part], lw=1.6)
               for part, label in STICK_LABELS.items()}
    handles = [proxies.get(label, handle) for handle, label in zip(handles, labels,
                                                                     strict=True)]
    bottom_legend(fig, handles, labels, ncol=4)
    return fig


def zmp_figure(data: Mapping[str, np.ndarray], blank: Blank | None = None) -> Figure:
    """Planned and whole-body ZMP: x(t), y(t) and the path on the ground, with the support.

    The time panels shade the support polygon's extent along x and y at each sample; the
    ground panel draws the soles of every foothold and the double-support polygons. Samples
    where a ZMP lies outside the support polygon of the moment are marked in every panel.
    ``blank`` as for :func:`torques_figure`.
    """
    t = np.asarray(data["t"])
    planned = np.asarray(data["zmp_planned"])[:, :2]
    whole = np.asarray(data["zmp_wholebody"])[:, :2]
    track = wholebody_support(data)
    out_whole = track.outside(whole) if track else np.zeros(len(t), dtype=bool)
    out_planned = track.outside(planned) if track else np.zeros(len(t), dtype=bool)
    marks = ((EXIT_MARKS[0][0], planned, out_planned, EXIT_MARKS[0][1]),
             (EXIT_MARKS[1][0], whole, out_whole, EXIT_MARKS[1][1]))

    fig = new_figure(10.5, 5.0, blank)
    spec = grid(fig, 2, 2, left=0.8, right=0.2, top=0.4, bottom=0.95, wspace=0.8,
                hspace=0.15)
    first = panel(fig, spec[0, 0], blank)
    panels = [first, panel(fig, spec[1, 0], blank, sharex=first)]
    for row, (ax, axis) in enumerate(zip(panels, "xy", strict=True)):
        if track is not None:
            shade_support_bounds(ax, t, track, row, label=row == 0)
        ax.plot(t, planned[:, row], color=ZMP_COLOUR, lw=1.0, label=PLANNED_LABEL)
        ax.plot(t, whole[:, row], color=WHOLEBODY_COLOUR, lw=1.0, label=WHOLEBODY_LABEL)
        for label, zmp, outside, marker in marks:
            mark_exits(ax, t, zmp[:, row], outside, label=label, marker=marker)
        ax.set_ylabel(f"ZMP {axis} [m]")
        ax.grid(alpha=0.3)
        ax.margins(x=0.0)
    panels[0].tick_params(labelbottom=False)
    panels[1].set_xlabel("t [s]")
    ax = panel(fig, spec[:, 1], blank)
    _top_view_ground(ax, data, double_support=True)
    ax.plot(planned[:, 0], planned[:, 1], color=ZMP_COLOUR, lw=1.0, label=PLANNED_LABEL)
    ax.plot(whole[:, 0], whole[:, 1], color=WHOLEBODY_COLOUR, lw=1.0, label=WHOLEBODY_LABEL)
    for label, zmp, outside, marker in marks:
        mark_exits(ax, zmp[:, 0], zmp[:, 1], outside, label=label, marker=marker)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    note = (exits_note(int(np.count_nonzero(out_whole)), t, out_whole).replace(
        "ZMP", "whole-body ZMP", 1) if track is not None else "support polygon not recorded")
    fig.suptitle(f"Planned and whole-body ZMP (grey: support polygon); {note}",
                 fontsize="medium", y=1.0 - 0.1 / 5.0, va="top")
    handles, labels = figure_entries(fig)
    bottom_legend(fig, handles, labels, ncol=4)
    return fig


def fixed_texts() -> list[tuple[str, float]]:
    """The texts of this module's figures that do not depend on the data, with sizes [pt].

    (The whole-body ZMP inside its support throughout.) The figure server lays them out
    ahead (:func:`optgait.plot.canvas.learn_texts`).
    """
    inside = exits_note(0, np.zeros(0), np.zeros(0, dtype=bool)).replace(
        "ZMP", "whole-body ZMP", 1)
    axes = ["torque [N m]", "t [s]", "normal force [N]", "force [N]", "x [m]", "y [m]",
            "z [m]", "snapshot time", "ZMP x [m]", "ZMP y [m]",
            f"Planned and whole-body ZMP (grey: support polygon); {inside}"]
    titles = ["left leg", "right leg", "balance weight", "other", "left sole: normal forces",
              "right sole: normal forces", "left foot: friction", "right foot: friction",
              "above", FRONT_TITLE]
    legend = ["lp", *STICK_LABELS.values(), COM_LABEL, "left sole", "right sole",
              "ZMP planned", "ZMP whole body", SUPPORT_LABEL, PLANNED_LABEL, WHOLEBODY_LABEL,
              "double-support polygon", *(label for label, _ in EXIT_MARKS),
              *(TANGENTIAL_LABEL.format(side=side) for side in ("left", "right"))]
    return ([(text, LABEL_SIZE) for text in axes] + [(text, PANEL_TITLE) for text in titles]
            + [(text, LEGEND_FONT) for text in legend]
            + [(text, TORQUE_LEGEND) for text in ("lp", LIMIT_LABEL)])


FIGURES = {
    "wholebody_torques": torques_figure,
    "wholebody_sole_forces": sole_forces_figure,
    "wholebody_stick": stick_figure,
    "wholebody_zmp": zmp_figure,
}
"""Figure name -> function building it; the file is ``<name>.png``."""


def wholebody_figures(data: Mapping[str, np.ndarray], out_dir: str | Path) -> dict[str, str]:
    """Write every figure of :data:`FIGURES` as ``out_dir/<name>.png``.

    Returns figure name -> PNG path relative to ``out_dir``'s parent (POSIX style).
    """
    out_dir = Path(out_dir)
    written: dict[str, str] = {}
    for name, build in FIGURES.items():
        path = save(build(data), out_dir / f"{name}.png")
        written[name] = path.relative_to(out_dir.parent).as_posix()
    return written
