"""Figures of a whole-body verification, drawn from the arrays of ``wholebody.npz`` only.

Each function takes a mapping of those arrays (``np.load("wholebody.npz")`` or
``Verification.arrays()``): joint torques per leg and of the balance weight (as seed 002
Fig. 10), normal forces at the sole points with the friction bound (Fig. 11), a stick diagram
of the walk from the side and the front (Fig. 12) with a top view of the footholds and the
CoM and ZMP paths, and the planned versus the whole-body ZMP.  Figures use
:class:`matplotlib.figure.Figure` with the Agg canvas; no ``pyplot``. Every drawn line has a
legend entry and legends sit outside the data.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
from matplotlib.artist import Artist
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.colors import to_hex
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Polygon
from numpy.typing import NDArray

from optgait import geometry

Array = NDArray[np.float64]

DPI = 150
"""Resolution of the saved PNG files [dots per inch]."""

LEFT_COLOUR = "tab:blue"
RIGHT_COLOUR = "tab:red"
COM_COLOUR = "tab:green"
WHOLEBODY_COLOUR = "tab:purple"
POINT_COLOURS = ("tab:orange", "tab:green", "tab:brown", "tab:pink", "tab:olive", "tab:cyan",
                 "tab:gray", "gold")
"""Colours of the sole points' normal forces: none is a foot's colour, so the friction
curves of the figure's legend stay distinct."""

LIMIT_LABEL = "\N{PLUS-MINUS SIGN} effort limit"
"""Legend label of the dotted effort-limit lines of :func:`torques_figure`."""
STICK_LABEL = "body at snapshots (light: early, dark: late)"
"""Legend label of the stick lines of :func:`stick_figure`."""
COM_LABEL = "CoM planned"
PLANNED_LABEL = "planned (point mass)"


def _new_figure(width: float, height: float) -> Figure:
    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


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


def torques_figure(data: Mapping[str, np.ndarray]) -> Figure:
    """Joint torques over time, one panel per leg and one for the balance weight.

    A joint's effort limit (dotted, in the joint's colour, at plus and minus the limit) is
    drawn when its torque exceeds half of it. Each panel's legend sits to the right of the
    data, so no curve is hidden.
    """
    t = np.asarray(data["t"])
    tau = np.asarray(data["tau"])[:, 6:]
    names = _names(data, "joint_names")
    limit = np.asarray(data["effort_limit"])[6:] if "effort_limit" in data else None
    groups = torque_groups(data)
    fig = _new_figure(10.0, 2.2 * len(groups) + 0.4)
    axes = fig.subplots(len(groups), 1, sharex=True, squeeze=False)[:, 0]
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
        ax.set_title(group, fontsize=9)
        ax.grid(alpha=0.3)
        ax.margins(x=0.0)
        ax.legend(handles, labels, fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5),
                  frameon=False)
    axes[-1].set_xlabel("t [s]")
    return fig


def _figure_legend(fig: Figure, ncol: int | None = None) -> None:
    """One legend below all panels, each label once, in the order first drawn."""
    entries: dict[str, Artist] = {}
    for ax in fig.axes:
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            entries.setdefault(label, handle)
    fig.legend(list(entries.values()), list(entries), loc="outside lower center",
               ncol=ncol or len(entries), frameon=False, fontsize=8)


def sole_forces_figure(data: Mapping[str, np.ndarray]) -> Figure:
    """Normal forces at the sole points (top) and friction against its bound (bottom).

    The black horizontal line (``gid`` "zero") marks 0 N, the unilateral bound of a normal
    force; it is an axis mark and has no legend entry.
    """
    t = np.asarray(data["t"])
    mu = float(np.asarray(data["mu"]))
    points = _names(data, "sole_point_names")
    fig = _new_figure(9.0, 5.4)
    axes = fig.subplots(2, 2, sharex=True)
    for col, side, colour in ((0, "left", LEFT_COLOUR), (1, "right", RIGHT_COLOUR)):
        contact = np.asarray(data[f"contact_{side}"], dtype=bool)
        forces = np.where(contact[:, None], np.asarray(data[f"sole_forces_{side}"]), np.nan)
        ax = axes[0, col]
        for j in range(forces.shape[1]):
            ax.plot(t, forces[:, j], lw=1.0, color=POINT_COLOURS[j % len(POINT_COLOURS)],
                    label=points[j] if j < len(points) else str(j))
        ax.axhline(0.0, color="black", lw=0.8, gid="zero")
        ax.set_title(f"{side} sole: normal forces", fontsize=9)
        ax.set_ylabel("normal force [N]")
        ax.grid(alpha=0.3)
        wrench = np.asarray(data[f"wrench_{side}"])
        tangential = np.where(contact, np.hypot(wrench[:, 0], wrench[:, 1]), np.nan)
        bound = np.where(contact, mu * wrench[:, 2], np.nan)
        ax = axes[1, col]
        ax.plot(t, tangential, color=colour, lw=1.0, label=f"|F_t| {side}")
        ax.plot(t, bound, color="black", ls="--", lw=1.0, label=f"mu F_n (mu = {mu:g})")
        ax.set_ylabel("force [N]")
        ax.set_xlabel("t [s]")
        ax.set_title(f"{side} foot: friction", fontsize=9)
        ax.grid(alpha=0.3)
    _figure_legend(fig)
    return fig


def _segments(points: Array, parents: NDArray[np.int64], i: int, j: int) -> Array:
    """Bone segments (S * bones, 2, 2) of every snapshot, projected on axes ``i`` and ``j``."""
    child = np.flatnonzero(parents >= 0)
    ends = np.stack([points[:, parents[child]], points[:, child]], axis=2)  # (S, B, 2, 3)
    return ends[..., [i, j]].reshape(-1, 2, 2)


def sole_prints(data: Mapping[str, np.ndarray]) -> dict[str, list[Array]]:
    """Sole outlines (k, 2) on the ground [m] per foot, one per distinct foothold.

    Read from the stick snapshots: their last points are the left then the right sole
    points in the world, and a snapshot draws a foot's sole when that foot is in contact at
    the snapshot's sample. Outlines closer than 1 mm to one already found are left out.
    """
    points = np.asarray(data["stick_points"], dtype=float)
    index = np.asarray(data["stick_index"], dtype=int)
    n_left = len(np.asarray(data["sole_points_left"]))
    n_right = len(np.asarray(data["sole_points_right"]))
    total = points.shape[1]
    slices = {"left": slice(total - n_left - n_right, total - n_right),
              "right": slice(total - n_right, total)}
    prints: dict[str, list[Array]] = {"left": [], "right": []}
    for side, cut in slices.items():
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


def stick_figure(data: Mapping[str, np.ndarray]) -> Figure:
    """Stick diagram from the side (x-z) and the front (y-z), and the walk seen from above.

    Side and front show the body at every snapshot, light (early) to dark (late), with the
    planned CoM. The top view (x-y) shows no sticks: the sole outlines of the footholds,
    the planned CoM path and the planned and whole-body ZMP paths. One legend below all.
    """
    points = np.asarray(data["stick_points"], dtype=float)  # (S, P, 3)
    parents = np.asarray(data["stick_parents"], dtype=int)  # (P,)
    com = np.asarray(data["com_planned"], dtype=float) if "com_planned" in data else None
    fig = _new_figure(12.0, 4.6)
    axes = fig.subplots(1, 3)
    shades = np.linspace(0.75, 0.0, len(points))
    for ax, (title, i, j) in zip(axes[:2], (("side", 0, 2), ("front", 1, 2)), strict=True):
        segments = _segments(points, parents, i, j)
        bones = int(np.count_nonzero(parents >= 0))
        colours = [str(s) for s in np.repeat(shades, bones)]
        ax.add_collection(LineCollection(list(segments), colors=colours, linewidths=0.8,
                                         label=STICK_LABEL))
        if com is not None and len(com):
            ax.plot(com[:, i], com[:, j], color=COM_COLOUR, lw=1.2, label=COM_LABEL)
        ax.autoscale_view()
        ax.set_title(title, fontsize=9)
        ax.set_xlabel(f"{'xy'[i]} [m]")
        ax.set_ylabel("z [m]")

    ax = axes[2]
    for side, colour in (("left", LEFT_COLOUR), ("right", RIGHT_COLOUR)):
        for k, outline in enumerate(sole_prints(data)[side]):
            ax.add_patch(Polygon(outline, closed=True, facecolor=colour, alpha=0.25,
                                 edgecolor=colour, lw=1.0,
                                 label=f"{side} sole" if k == 0 else f"_{side} sole"))
    if com is not None and len(com):
        ax.plot(com[:, 0], com[:, 1], color=COM_COLOUR, lw=1.2, label=COM_LABEL)
    ax.plot(*np.asarray(data["zmp_planned"])[:, :2].T, color="black", lw=1.0,
            label="ZMP planned")
    ax.plot(*np.asarray(data["zmp_wholebody"])[:, :2].T, color=WHOLEBODY_COLOUR, lw=1.0,
            label="ZMP whole body")
    ax.autoscale_view()
    ax.set_title("above", fontsize=9)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    for ax in axes:
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    _figure_legend(fig)
    return fig


def zmp_figure(data: Mapping[str, np.ndarray]) -> Figure:
    """Planned and whole-body ZMP: x(t), y(t) and the path on the ground."""
    t = np.asarray(data["t"])
    planned = np.asarray(data["zmp_planned"])
    whole = np.asarray(data["zmp_wholebody"])
    fig = _new_figure(10.0, 4.4)
    grid = fig.add_gridspec(2, 2)
    for row, axis in enumerate("xy"):
        ax = fig.add_subplot(grid[row, 0])
        ax.plot(t, planned[:, row], color="black", lw=1.0, label=PLANNED_LABEL)
        ax.plot(t, whole[:, row], color=WHOLEBODY_COLOUR, lw=1.0, label="whole body")
        ax.set_ylabel(f"ZMP {axis} [m]")
        ax.grid(alpha=0.3)
        if row == 1:
            ax.set_xlabel("t [s]")
    ax = fig.add_subplot(grid[:, 1])
    ax.plot(planned[:, 0], planned[:, 1], color="black", lw=1.0, label=PLANNED_LABEL)
    ax.plot(whole[:, 0], whole[:, 1], color=WHOLEBODY_COLOUR, lw=1.0, label="whole body")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    _figure_legend(fig)
    return fig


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
    out_dir.mkdir(parents=True, exist_ok=True)
    written: dict[str, str] = {}
    for name, build in FIGURES.items():
        path = out_dir / f"{name}.png"
        build(data).savefig(path, dpi=DPI, format="png")
        written[name] = path.relative_to(out_dir.parent).as_posix()
    return written
