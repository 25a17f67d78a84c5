"""Figures of a whole-body verification, drawn from the arrays of ``wholebody.npz`` only.

Each function takes a mapping of those arrays (``np.load("wholebody.npz")`` or
``Verification.arrays()``): joint torques per leg and of the balance weight (as seed 002
Fig. 10), normal forces at the sole points with the friction bound (Fig. 11), a stick diagram
of the walk from the side, the front and above (Fig. 12), and the planned versus the
whole-body ZMP.  Figures use :class:`matplotlib.figure.Figure` with the Agg canvas; no
``pyplot``.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from numpy.typing import NDArray

Array = NDArray[np.float64]

DPI = 150
"""Resolution of the saved PNG files [dots per inch]."""

LEFT_COLOUR = "tab:blue"
RIGHT_COLOUR = "tab:red"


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
    """Joint torques over time, one panel per leg and one for the balance weight."""
    t = np.asarray(data["t"])
    tau = np.asarray(data["tau"])[:, 6:]
    names = _names(data, "joint_names")
    limit = np.asarray(data["effort_limit"])[6:] if "effort_limit" in data else None
    groups = torque_groups(data)
    fig = _new_figure(8.0, 2.2 * len(groups) + 0.4)
    axes = fig.subplots(len(groups), 1, sharex=True, squeeze=False)[:, 0]
    for ax, (group, cols) in zip(axes, groups.items(), strict=True):
        for i in cols:
            line = ax.plot(t, tau[:, i], lw=1.0, label=names[i])[0]
            if limit is not None and np.isfinite(limit[i]) and limit[i] > 0 and \
                    np.abs(tau[:, i]).max() > 0.5 * limit[i]:
                ax.axhline(limit[i], color=line.get_color(), ls=":", lw=0.8)
                ax.axhline(-limit[i], color=line.get_color(), ls=":", lw=0.8)
        ax.set_ylabel("torque [N m]")
        ax.set_title(group, fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6, ncol=3, loc="upper right")
    axes[-1].set_xlabel("t [s]")
    return fig


def sole_forces_figure(data: Mapping[str, np.ndarray]) -> Figure:
    """Normal forces at the sole points (top) and friction against its bound (bottom)."""
    t = np.asarray(data["t"])
    mu = float(np.asarray(data["mu"]))
    points = _names(data, "sole_point_names")
    fig = _new_figure(9.0, 5.0)
    axes = fig.subplots(2, 2, sharex=True)
    for col, side, colour in ((0, "left", LEFT_COLOUR), (1, "right", RIGHT_COLOUR)):
        contact = np.asarray(data[f"contact_{side}"], dtype=bool)
        forces = np.where(contact[:, None], np.asarray(data[f"sole_forces_{side}"]), np.nan)
        ax = axes[0, col]
        for j in range(forces.shape[1]):
            ax.plot(t, forces[:, j], lw=1.0, label=points[j] if j < len(points) else str(j))
        ax.axhline(0.0, color="black", lw=0.8)
        ax.set_title(f"{side} sole: normal forces", fontsize=9)
        ax.set_ylabel("normal force [N]")
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
        wrench = np.asarray(data[f"wrench_{side}"])
        tangential = np.where(contact, np.hypot(wrench[:, 0], wrench[:, 1]), np.nan)
        bound = np.where(contact, mu * wrench[:, 2], np.nan)
        ax = axes[1, col]
        ax.plot(t, tangential, color=colour, lw=1.0, label="|F_t|")
        ax.plot(t, bound, color="black", ls="--", lw=1.0, label=f"mu F_n (mu = {mu:g})")
        ax.set_ylabel("force [N]")
        ax.set_xlabel("t [s]")
        ax.set_title(f"{side} foot: friction", fontsize=9)
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    return fig


def stick_figure(data: Mapping[str, np.ndarray]) -> Figure:
    """Stick diagram of snapshots from the side (x-z), the front (y-z) and above (x-y)."""
    points = np.asarray(data["stick_points"])  # (S, P, 3)
    parents = np.asarray(data["stick_parents"], dtype=int)  # (P,)
    fig = _new_figure(11.0, 4.0)
    axes = fig.subplots(1, 3)
    views = (("side", 0, 2, "x [m]", "z [m]"), ("front", 1, 2, "y [m]", "z [m]"),
             ("above", 0, 1, "x [m]", "y [m]"))
    shades = np.linspace(0.75, 0.0, len(points))
    for ax, (title, i, j, xl, yl) in zip(axes, views, strict=True):
        for snap, shade in zip(points, shades, strict=True):
            for p, parent in enumerate(parents):
                if parent < 0:
                    continue
                ax.plot([snap[parent, i], snap[p, i]], [snap[parent, j], snap[p, j]],
                        color=str(shade), lw=0.8)
        if "com_planned" in data and len(data["com_planned"]):
            com = np.asarray(data["com_planned"])
            ax.plot(com[:, i], com[:, j], color="tab:green", lw=1.0, label="CoM")
        ax.set_title(title, fontsize=9)
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    return fig


def zmp_figure(data: Mapping[str, np.ndarray]) -> Figure:
    """Planned and whole-body ZMP: x(t), y(t) and the path on the ground."""
    t = np.asarray(data["t"])
    planned = np.asarray(data["zmp_planned"])
    whole = np.asarray(data["zmp_wholebody"])
    fig = _new_figure(10.0, 4.0)
    grid = fig.add_gridspec(2, 2)
    for row, axis in enumerate("xy"):
        ax = fig.add_subplot(grid[row, 0])
        ax.plot(t, planned[:, row], color="black", lw=1.0, label="planned (point mass)")
        ax.plot(t, whole[:, row], color="tab:purple", lw=1.0, label="whole body")
        ax.set_ylabel(f"ZMP {axis} [m]")
        ax.grid(alpha=0.3)
        if row == 0:
            ax.legend(fontsize=7)
        else:
            ax.set_xlabel("t [s]")
    ax = fig.add_subplot(grid[:, 1])
    ax.plot(planned[:, 0], planned[:, 1], color="black", lw=1.0, label="planned")
    ax.plot(whole[:, 0], whole[:, 1], color="tab:purple", lw=1.0, label="whole body")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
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
