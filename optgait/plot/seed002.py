"""Figures of seed 002's FFT balance-weight planning: Figs. 6, 7, 8, 9, 10 and 11.

Each function takes result data only (a :class:`~optgait.patterns.fft_trunk.Seed002Walk`,
an :class:`~optgait.patterns.fft_trunk.FftTrunkResult`,
:class:`~optgait.contact.ContactCheck` objects, or the arrays of whole-body motions in the
names of ``wholebody.npz``) and returns a :class:`matplotlib.figure.Figure` on the Agg
canvas, without ``pyplot``.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.gridspec import GridSpec

from optgait.contact import ContactCheck
from optgait.patterns.fft_trunk import FftTrunkResult, Seed002Walk
from optgait.plot.canvas import bottom_legend, figure_entries, grid, new_figure, title
from optgait.plot.style import F_T, LEFT_COLOUR, MU_FN, REF_COLOUR, RIGHT_COLOUR, ZMP_COLOUR
from optgait.plot.support import mark_exits, shade_support_bounds, support_track
from optgait.plot.wholebody import torque_groups

POINT_COLOURS = ("tab:purple", "tab:olive", "tab:cyan")
"""Colours of the sole points A, B, C."""


def _figure(rows: int, cols: int = 1, height: float = 2.4) -> tuple[Figure, np.ndarray]:
    fig = Figure(figsize=(8.0, height * rows), layout="constrained")
    FigureCanvasAgg(fig)
    axes = np.atleast_1d(fig.subplots(rows, cols, sharex=True, squeeze=False)).ravel()
    return fig, axes


def body_figure(walk: Seed002Walk) -> Figure:
    """Fig. 6: body 1's Cartesian position over time."""
    fig, axes = _figure(3, height=1.8)
    for ax, i, name in zip(axes, range(3), "xyz", strict=True):
        ax.plot(walk.t, walk.body1[:, i], color="k")
        ax.set_ylabel(f"body 1 {name} [m]")
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle("Body 1 trajectory (seed 002 Fig. 6)")
    return fig


def feet_figure(walk: Seed002Walk) -> Figure:
    """Fig. 7: the ankles' x and z (a) and the feet's pitch angles (b) over time."""
    fig, axes = _figure(3, height=2.0)
    for side, colour in (("left", LEFT_COLOUR), ("right", RIGHT_COLOUR)):
        ankle = getattr(walk, f"ankle_{side}")
        axes[0].plot(walk.t, ankle[:, 0], color=colour, label=f"{side} ankle")
        axes[1].plot(walk.t, ankle[:, 2], color=colour, label=f"{side} ankle")
        axes[2].plot(walk.t, np.degrees(getattr(walk, f"pitch_{side}")), color=colour,
                     label=f"{side} foot")
    axes[0].set_ylabel("ankle x [m]")
    axes[1].set_ylabel("ankle z [m]")
    axes[2].set_ylabel("pitch, toe down [deg]")
    axes[2].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper left", fontsize="small")
    fig.suptitle("Feet position and orientation (seed 002 Fig. 7 (a), (b))")
    return fig


def balance_figure(result: FftTrunkResult) -> Figure:
    """Fig. 8: planned and multi-mass ZMP, and the balance weight relative to body 1.

    The ZMP panels shade the support polygon's extent along x and y (soles A, B, C of the
    feet on the ground) and mark the samples where the multi-mass ZMP lies outside it.
    """
    walk = result.walk
    fig, axes = _figure(4, height=1.9)
    track = support_track(walk.contact_left, walk.contact_right, walk.ground_ankle_left,
                          walk.ground_ankle_right, walk.sole_left, walk.sole_right)
    outside = track.outside(result.zmp)
    for i, name in enumerate("xy"):
        ax = axes[i]
        ax.plot(walk.t, walk.zmp_plan[:, i], color=REF_COLOUR, lw=2.0, label="planned ZMP")
        ax.plot(walk.t, result.zmp[:, i], color=ZMP_COLOUR, lw=0.8, ls="--",
                label="multi-mass ZMP (eqs. 20, 21)")
        shade_support_bounds(ax, walk.t, track, i, label=True)
        mark_exits(ax, walk.t, result.zmp[:, i], outside, label="multi-mass ZMP outside")
        ax.set_ylabel(f"ZMP {name} [m]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper left", fontsize="small")
    for i, name in enumerate("xy"):
        ax = axes[2 + i]
        ax.plot(walk.t, result.balance[:, i], color="tab:green")
        ax.set_ylabel(f"{name}_T [m]")
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle("Planned ZMP and balance-weight trajectory (seed 002 Fig. 8)")
    return fig


def convergence_figure(result: FftTrunkResult) -> Figure:
    """Fig. 9: largest and RMS ZMP error after each solve, with the tolerance."""
    fig = Figure(figsize=(6.0, 3.5), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    it = np.arange(1, result.iterations + 1)
    ax.semilogy(it, result.max_error, "o-", color="k", label="max |ZMP error|")
    ax.semilogy(it, result.rms_error, "s--", color="0.5", label="RMS ZMP error")
    ax.axhline(result.tolerance, color="tab:red", lw=0.8, label="tolerance")
    ax.set_xlabel("iteration")
    ax.set_ylabel("ZMP error [m]")
    ax.set_xticks(it)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize="small")
    ax.set_title(f"Convergence, {result.n_harmonics} harmonics (seed 002 Fig. 9)")
    return fig


def sole_forces_figure(checks: Mapping[str, ContactCheck]) -> Figure:
    """Fig. 11: normal forces at A, B, C of each foot, one panel per foot.

    The friction usage ``|F_t| / (mu F_n)`` is drawn dotted on a second axis.
    """
    fig, axes = _figure(len(checks), height=2.6)
    for ax, (name, chk) in zip(axes, checks.items(), strict=True):
        forces = np.where(chk.in_contact[:, None], chk.normal_forces, np.nan)
        for j, point in enumerate(chk.point_names):
            ax.plot(chk.t, forces[:, j], color=POINT_COLOURS[j], lw=1.0, label=point)
        ax.axhline(0.0, color="k", lw=0.6)
        ax.set_ylabel(f"{name} normal force [N]")
        ax.grid(alpha=0.3)
        usage = ax.twinx()
        usage.plot(chk.t, np.where(chk.in_contact, chk.friction_usage, np.nan), color="0.6",
                   lw=0.8, ls=":")
        usage.set_ylabel(f"|F_t| / ({chk.mu:g} F_n)")
        usage.set_ylim(0.0, 1.05)
        ax.legend(loc="upper right", fontsize="small", ncols=3)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle("Normal forces at the sole points A, B, C (seed 002 Fig. 11)")
    return fig


JOINT_COLOURS = {"hip_yaw": "tab:gray", "hip_roll": "tab:purple", "hip_pitch": "tab:blue",
                 "knee": "tab:green", "ankle_pitch": "tab:red", "ankle_roll": "tab:orange",
                 "balance_pitch": "tab:brown", "balance_roll": "tab:pink"}
"""One colour per joint (without the side prefix), the same in every column and row."""
FIG10_ROWS = (("left leg", "(a) left leg"), ("right leg", "(b) right leg"),
              ("balance weight", "(c) trunk (balance weight)"))
"""Fig. 10's panels: the groups of :func:`optgait.plot.wholebody.torque_groups`."""


def _joint_kind(name: str) -> str:
    return name.split("_", 1)[1] if name.startswith(("left_", "right_")) else name


def _comparison_axes(fig: Figure, spec: GridSpec, rows: int, cols: int) -> np.ndarray:
    """A (rows, cols) grid of axes: each row on one y scale, each column on one time axis."""
    axes = np.empty((rows, cols), dtype=object)
    for c in range(cols):
        for r in range(rows):
            axes[r, c] = fig.add_subplot(spec[r, c], sharey=axes[r, 0] if c else None,
                                         sharex=axes[0, c] if r else None)
    return axes


def _comparison_cell(ax: Axes, r: int, c: int, rows: int, label: str, ylabel: str) -> None:
    """Zero line, grid and title of one cell; y labels in the first column, t in the last row."""
    ax.axhline(0.0, color="k", lw=0.5, gid="zero")  # an axis mark, no legend entry
    ax.grid(alpha=0.3)
    ax.margins(x=0.0)
    title(ax, label, fontsize=9)
    if c == 0:
        ax.set_ylabel(ylabel)
    else:
        ax.tick_params(labelleft=False)
    if r < rows - 1:
        ax.tick_params(labelbottom=False)
    else:
        ax.set_xlabel("t [s]")


def torques_comparison_figure(motions: Mapping[str, Mapping[str, np.ndarray]]) -> Figure:
    """Fig. 10 for each motion, side by side, one column per motion.

    Joint torques of (a) the left leg, (b) the right leg and (c) the balance weight, each row
    on one scale.

    ``motions`` maps a column title to the arrays of a whole-body motion (``t``, ``tau``,
    ``joint_names``, ``balance_joints``: ``Verification.arrays()`` or
    ``PlannedDynamics.arrays()``).
    """
    if not motions:
        raise ValueError("torques_comparison_figure needs at least one motion")
    ncols = len(motions)
    fig = new_figure(4.6 * ncols + 0.9, 7.4)
    spec = grid(fig, len(FIG10_ROWS), ncols, left=0.85, right=0.15, top=0.5, bottom=1.15,
                wspace=0.35, hspace=0.45)
    axes = _comparison_axes(fig, spec, len(FIG10_ROWS), ncols)
    for c, (name, data) in enumerate(motions.items()):
        t = np.asarray(data["t"])
        tau = np.asarray(data["tau"])[:, 6:]
        names = [str(x) for x in np.asarray(data["joint_names"]).ravel()]
        groups = torque_groups(data)
        for r, (group, label) in enumerate(FIG10_ROWS):
            ax = axes[r, c]
            for i in groups.get(group, []):
                kind = _joint_kind(names[i])
                ax.plot(t, tau[:, i], lw=0.9, color=JOINT_COLOURS.get(kind, "k"),
                        label=kind.replace("_", " "))
            _comparison_cell(ax, r, c, len(FIG10_ROWS), f"{name}: {label}", "torque [N m]")
    handles, labels = figure_entries(fig)
    bottom_legend(fig, handles, labels, ncol=min(len(labels), 8))
    return fig


def sole_forces_comparison_figure(motions: Mapping[str, Mapping[str, np.ndarray]]) -> Figure:
    """Fig. 11 for each motion, side by side, one column per motion.

    The normal forces at A, B, C of (a) the left and (b) the right foot, with the foot's
    tangential force and its friction bound mu F_n, each row on one scale.

    ``motions`` maps a column title to the arrays of a whole-body motion (``t``, ``mu``,
    ``contact_*``, ``sole_forces_*``, ``wrench_*``, ``sole_point_names``). Forces are drawn
    while the foot is on the ground.
    """
    if not motions:
        raise ValueError("sole_forces_comparison_figure needs at least one motion")
    ncols = len(motions)
    fig = new_figure(4.6 * ncols + 0.9, 5.4)
    spec = grid(fig, 2, ncols, left=0.85, right=0.15, top=0.5, bottom=1.0, wspace=0.35,
                hspace=0.45)
    axes = _comparison_axes(fig, spec, 2, ncols)
    for c, (name, data) in enumerate(motions.items()):
        t = np.asarray(data["t"])
        mu = float(np.asarray(data["mu"]))
        points = [str(x) for x in np.asarray(data["sole_point_names"]).ravel()]
        for r, side in enumerate(("left", "right")):
            ax = axes[r, c]
            on = np.asarray(data[f"contact_{side}"], dtype=bool)
            forces = np.where(on[:, None], np.asarray(data[f"sole_forces_{side}"]), np.nan)
            for j, point in enumerate(points):
                ax.plot(t, forces[:, j], lw=0.9, color=POINT_COLOURS[j % len(POINT_COLOURS)],
                        label=f"normal force at {point}")
            wrench = np.asarray(data[f"wrench_{side}"])
            ax.plot(t, np.where(on, np.hypot(wrench[:, 0], wrench[:, 1]), np.nan),
                    color="0.45", lw=0.9, ls=":", label=f"{F_T} of the foot")
            ax.plot(t, np.where(on, mu * wrench[:, 2], np.nan), color="k", lw=0.8, ls="--",
                    label=f"{MU_FN} of the foot")
            _comparison_cell(ax, r, c, 2, f"{name}: ({'ab'[r]}) {side} foot (mu = {mu:g})",
                             "force [N]")
    handles, labels = figure_entries(fig)
    bottom_legend(fig, handles, labels, ncol=min(len(labels), 5))
    return fig
