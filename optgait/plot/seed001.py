"""Seed 001 figures: ZMP (Fig. 4), CoM (Fig. 7), swing ankle (Fig. 8), flat vs rolling (12, 13).

Every function takes arrays (times, trajectories, a few lengths) and returns a
:class:`matplotlib.figure.Figure` on the Agg canvas without touching ``pyplot``, like
:mod:`optgait.plot.gait`. Computing the patterns is :mod:`optgait.patterns.human_like` and
:mod:`optgait.patterns.ankle`'s business.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Protocol

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from numpy.typing import ArrayLike, NDArray

from optgait.plot.style import COM_COLOUR, REF_COLOUR, ZMP_COLOUR

Array = NDArray[np.float64]

SSP_SHADE = "#ececec"
"""Background of the single-support intervals."""

STYLES = ("-", "--", ":", "-.")


class WalkResultLike(Protocol):
    """What :func:`heel_toe_figure` reads of a row of :mod:`optgait.studies.heel_toe`."""

    @property
    def step_length(self) -> float:
        """[m]."""
        ...

    @property
    def feet(self) -> str:
        """``flat`` or ``rolling``."""
        ...

    @property
    def walks(self) -> bool:
        """Verified whole-body."""
        ...


def _figure(width: float, height: float) -> Figure:
    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _shade(ax: Axes, single_support: Sequence[tuple[float, float]]) -> None:
    for i, (a, b) in enumerate(single_support):
        ax.axvspan(a, b, color=SSP_SHADE, zorder=0, label="single support" if i == 0 else None)


def zmp_figure(t: ArrayLike, px: ArrayLike, py: ArrayLike,
               single_support: Sequence[tuple[float, float]] = (),
               title: str = "ZMP pattern (seed 001 Fig. 4)") -> Figure:
    """Fig. 4: ZMP x (a) and y (b) against time [s, m]; single supports shaded."""
    fig = _figure(9.0, 5.5)
    axes = fig.subplots(2, 1, sharex=True)
    for ax, values, label in ((axes[0], px, "(a) p_x [m]"), (axes[1], py, "(b) p_y [m]")):
        _shade(ax, single_support)
        ax.plot(np.asarray(t), np.asarray(values), color=ZMP_COLOUR, lw=1.4, label="ZMP")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper left")
    axes[1].set_xlabel("t [s]")
    fig.suptitle(title)
    return fig


def com_figure(t: ArrayLike, com: Mapping[str, tuple[ArrayLike, ArrayLike, ArrayLike]],
               zmp: tuple[ArrayLike, ArrayLike] | None = None,
               single_support: Sequence[tuple[float, float]] = (),
               title: str = "CoM pattern (seed 001 Fig. 7)") -> Figure:
    """Fig. 7: CoM x, y and z against time for one or more named patterns, with the ZMP.

    ``com`` maps a label to (c_x, c_y, c_z) arrays sampled at ``t`` [m]; ``zmp`` (p_x, p_y)
    is drawn thin behind them.
    """
    fig = _figure(9.0, 8.0)
    axes = fig.subplots(3, 1, sharex=True)
    tt = np.asarray(t)
    for axis, ax in enumerate(axes):
        _shade(ax, single_support)
        if zmp is not None and axis < 2:
            ax.plot(tt, np.asarray(zmp[axis]), color=REF_COLOUR, lw=0.9, label="ZMP")
        for k, (label, series) in enumerate(com.items()):
            colour = COM_COLOUR if k == 0 else f"C{k + 3}"
            ax.plot(tt, np.asarray(series[axis]), STYLES[k % len(STYLES)], color=colour,
                    lw=1.5, label=f"CoM, {label}")
        ax.set_ylabel(f"c_{'xyz'[axis]} [m]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper left", fontsize=8)
    axes[2].set_xlabel("t [s]")
    fig.suptitle(title)
    return fig


def _foot_outline(x: float, z: float, phi: float, l_n: float, l_f: float,
                  l_b: float) -> Array:
    """Side view of the foot (ankle, toe tip, heel, ankle) for paper angle phi (heel up)."""
    local = np.array([[0.0, 0.0], [l_f, -l_n], [-l_b, -l_n], [0.0, 0.0]])
    c, s = np.cos(phi), np.sin(phi)
    rot = np.array([[c, s], [-s, c]])  # heel up for phi > 0
    return np.array([x, z]) + local @ rot.T


def ankle_figure(tau: ArrayLike, paths: Mapping[str, Mapping[str, ArrayLike]],
                 l_n: float, l_f: float, l_b: float,
                 phases: Mapping[str, float] | None = None, snapshots: int = 11,
                 sketch: str | None = None,
                 title: str = "Swing ankle (seed 001 Fig. 8)") -> Figure:
    """Fig. 8: (a) the foot in the sagittal plane, (b) its angle, (c) x and (d) z of the ankle.

    ``paths`` maps a label to arrays ``x``, ``z`` [m] and ``phi`` [rad, heel up positive]
    sampled at the step times ``tau`` [s] (see :func:`optgait.patterns.ankle.swing`);
    panel (a) draws ``snapshots`` foot outlines (ankle, toe tip, heel) of the path named
    ``sketch`` (default: the first). ``phases`` names the phase
    changes (vertical lines). ``l_n``, ``l_f``, ``l_b`` are the ankle height and the ankle to
    toe and heel lengths [m].
    """
    fig = _figure(11.0, 7.5)
    grid = fig.subplots(2, 2)
    ax_a, ax_b, ax_c, ax_d = grid[0, 0], grid[0, 1], grid[1, 0], grid[1, 1]
    tt = np.asarray(tau)
    drawn = paths[sketch] if sketch is not None else next(iter(paths.values()))
    xs, zs, ps = (np.asarray(drawn[k]) for k in ("x", "z", "phi"))
    for i in np.linspace(0, len(tt) - 1, snapshots).astype(int):
        outline = _foot_outline(float(xs[i]), float(zs[i]), float(ps[i]), l_n, l_f, l_b)
        ax_a.plot(outline[:, 0], outline[:, 1], color="0.4", lw=0.8)
    ax_a.plot(xs, zs, color=COM_COLOUR, lw=1.5, label="ankle")
    ax_a.axhline(0.0, color="k", lw=1.0)
    ax_a.set_aspect("equal")
    ax_a.set_xlabel("x [m]")
    ax_a.set_ylabel("z [m]")
    ax_a.set_title(f"(a) take-off, swing and landing ({sketch or next(iter(paths))})",
                   fontsize=10)
    for k, (label, path) in enumerate(paths.items()):
        style = STYLES[k % len(STYLES)]
        colour = COM_COLOUR if k == 0 else f"C{k + 3}"
        ax_b.plot(tt, np.degrees(np.asarray(path["phi"])), style, color=colour, label=label)
        ax_c.plot(tt, np.asarray(path["x"]), style, color=colour, label=label)
        ax_d.plot(tt, np.asarray(path["z"]), style, color=colour, label=label)
    for ax, name in ((ax_b, "(b) foot angle phi (heel up +) [deg]"),
                     (ax_c, "(c) ankle x [m]"), (ax_d, "(d) ankle z [m]")):
        for when in (phases or {}).values():
            ax.axvline(when, color="0.7", lw=0.8, zorder=0)
        ax.set_title(name, fontsize=10)
        ax.set_xlabel("t [s]")
        ax.grid(alpha=0.3)
    ax_b.legend(fontsize=8)
    fig.suptitle(title)
    return fig


def heel_toe_figure(results: Sequence[WalkResultLike], t: ArrayLike,
                    ankle_torque: Mapping[str, ArrayLike], step_length: float) -> Figure:
    """Seed 001 Figs. 12 and 13 in optgait's terms: flat against rolling feet.

    (a) Which step lengths walk (verified whole-body: filled) and which do not (crosses),
    per kind of feet (``results``: rows of :mod:`optgait.studies.heel_toe`). (b) The ankle
    pitch torque of both ankles [N m] against time [s] at ``step_length`` [m], per kind of
    feet (``ankle_torque``: (N, 2) left and right on the times ``t``).
    """
    fig = _figure(9.0, 6.0)
    top, bottom = fig.subplots(2, 1, height_ratios=(1.0, 2.0))
    kinds = list(dict.fromkeys(r.feet for r in results))
    colours = {"flat": REF_COLOUR, "rolling": ZMP_COLOUR}
    for row, kind in enumerate(kinds):
        rows = [r for r in results if r.feet == kind]
        ok = [r.step_length for r in rows if r.walks]
        bad = [r.step_length for r in rows if not r.walks]
        colour = colours.get(kind, COM_COLOUR)
        top.plot(ok, [row] * len(ok), "o", color=colour, markersize=9,
                 label=f"{kind}: verified")
        top.plot(bad, [row] * len(bad), "x", color=colour, markersize=9, mew=2,
                 label=f"{kind}: not verified")
    top.set_yticks(range(len(kinds)), kinds)
    top.set_ylim(-0.6, len(kinds) - 0.4)
    top.set_xlabel("step length [m]")
    top.set_title("(a) the steps that walk (cf. Fig. 12)")
    top.grid(alpha=0.3)
    top.legend(loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize="small")
    times = np.asarray(t, dtype=float)
    for kind, tau in ankle_torque.items():
        values = np.asarray(tau, dtype=float)
        for side, style in ((0, "-"), (1, "--")):
            bottom.plot(times, values[:, side], style, color=colours.get(kind, COM_COLOUR),
                        lw=1.2, label=f"{kind}, {('left', 'right')[side]} ankle")
    bottom.set_xlabel("t [s]")
    bottom.set_ylabel("ankle pitch torque [N m]")
    bottom.set_title(f"(b) ankle pitch torque at {step_length:.2f} m steps (cf. Fig. 13)")
    bottom.grid(alpha=0.3)
    bottom.legend(loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize="small")
    return fig
