"""Figures on the Agg canvas with fixed layouts: the one place that creates and saves them.

A layout engine (constrained or tight) re-draws the whole figure to measure its texts
before the real draw, which doubled the cost of every figure; the figures of optgait have
known contents, so their margins are given here in inches and converted once.

A figure's panels and their ticks can also be made before its data exist (:class:`Blank`),
by a process that waits for them (:mod:`optgait.figure_workers`): the figure drawn into a
blank is the same figure, byte for byte.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from io import BytesIO
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.font_manager import FontProperties
from matplotlib.gridspec import GridSpec, SubplotSpec
from matplotlib.text import Text

from optgait.plot import agg, png
from optgait.plot.agg import Canvas
from optgait.plot.style import MU_FN

DPI = 100
"""Resolution of the saved PNG files [dots per inch]: a 10 in wide figure is 1000 px, enough
for 10 pt text and 1 px lines, at less than half the pixels (and time) of 150 dpi."""

LEGEND_FONT = 8.5
"""Font size of the figure legends [pt]."""

LABEL_SIZE = 10.0
"""Font size of the axis labels and the titles of "medium" size (matplotlib's 10 pt) [pt]."""


TICKS = 10
"""Ticks made ahead on each axis of a :class:`Blank`'s panels: the figures' axes show up to
nine (an axis that needs more makes them when drawn)."""


class Blank:
    """A figure and its panels, with their ticks, made before the data they will show.

    Making the axes and their ticks is a large part of drawing optgait's figures
    (benchmarks/README.md); a process that waits for the data makes them meanwhile. A
    figure function given a blank takes its figure (:func:`new_figure`) and its panels in
    order (:func:`panel`); a panel it does not take is never part of the figure, and one it
    needs beyond them is made then. A blank serves one figure.
    """

    def __init__(self, panels: int) -> None:
        self.figure = _agg_figure(1.0, 1.0)  # sized by new_figure
        self.panels: list[Axes] = []
        """Axes of ``figure``, not yet added to it (a figure draws only those it holds)."""
        self.used = False
        for _ in range(panels):
            ax = Axes(self.figure, (0.0, 0.0, 1.0, 1.0))  # placed by panel
            ax.xaxis.get_major_ticks(TICKS)
            ax.yaxis.get_major_ticks(TICKS)
            self.panels.append(ax)


def _agg_figure(width: float, height: float) -> Figure:
    fig = Figure(figsize=(width, height), dpi=DPI)
    Canvas(fig)
    return fig


def new_figure(width: float, height: float, blank: Blank | None = None) -> Figure:
    """A figure of ``width`` x ``height`` [in] with an Agg canvas attached and no layout.

    With an unused ``blank``, its figure resized (and the blank is used up).
    """
    if blank is None or blank.used:
        return _agg_figure(width, height)
    blank.used = True
    blank.figure.set_size_inches(width, height)
    return blank.figure


def panel(fig: Figure, spec: SubplotSpec, blank: Blank | None = None, *,
          sharex: Axes | None = None, sharey: Axes | None = None) -> Axes:
    """``fig.add_subplot(spec, sharex=sharex, sharey=sharey)``: a panel at ``spec``.

    The next panel of ``blank`` where it is ``fig``'s blank and has one left.
    """
    if blank is None or blank.figure is not fig or not blank.panels:
        return fig.add_subplot(spec, sharex=sharex, sharey=sharey)
    ax = fig.add_axes(blank.panels.pop(0))
    ax.set_subplotspec(spec)
    if sharex is not None:
        ax.sharex(sharex)
    if sharey is not None:
        ax.sharey(sharey)
    return ax


def grid(fig: Figure, nrows: int, ncols: int, *, left: float = 0.75, right: float = 0.2,
         top: float = 0.4, bottom: float = 0.6, wspace: float = 0.6, hspace: float = 0.5,
         **kwargs: object) -> GridSpec:
    """A grid of panels with margins and gaps given in inches.

    ``left``, ``right``, ``top`` and ``bottom`` are the margins [in] between the figure's
    edge and the panels (room for tick and axis labels, titles and a legend); ``wspace``
    and ``hspace`` the gaps between panels [in]. Other keywords (``width_ratios``,
    ``height_ratios``) go to :class:`~matplotlib.gridspec.GridSpec`.
    """
    width, height = fig.get_size_inches()
    inner_w = width - left - right
    inner_h = height - top - bottom
    if inner_w <= 0 or inner_h <= 0:
        raise ValueError(f"margins leave no room for panels in a {width} x {height} in figure")
    panel_w = (inner_w - (ncols - 1) * wspace) / ncols
    panel_h = (inner_h - (nrows - 1) * hspace) / nrows
    return fig.add_gridspec(nrows, ncols, left=left / width, right=1 - right / width,
                            bottom=bottom / height, top=1 - top / height,
                            wspace=wspace / panel_w if ncols > 1 else 0.0,
                            hspace=hspace / panel_h if nrows > 1 else 0.0,
                            **kwargs)


def inches(fig: Figure, x: float, y: float) -> tuple[float, float]:
    """Figure coordinates (fractions) of the point ``x``, ``y`` [in] from the lower left."""
    width, height = fig.get_size_inches()
    return x / width, y / height


def title(ax: Axes, text: str, **kwargs: Any) -> Text:
    """Set the title of ``ax`` at a fixed height just above the panel.

    A title left to matplotlib is moved above any tick labels on top of the panel, which
    costs a measure of every tick label at each draw; no panel here has ticks on top.
    """
    return ax.set_title(text, y=1.0, **kwargs)


def png_bytes(fig: Figure) -> bytes:
    """``fig`` drawn at :data:`DPI`, as the bytes of a PNG file (:func:`optgait.plot.png.encode`).

    The pixels of ``fig.savefig(..., dpi=DPI)``; a figure of another resolution or canvas
    (not made by :func:`new_figure`) is saved by matplotlib.
    """
    if fig.dpi != DPI or not isinstance(fig.canvas, FigureCanvasAgg):
        buffer = BytesIO()
        fig.savefig(buffer, dpi=DPI, format="png", pil_kwargs={"compress_level": png.LEVEL})
        return buffer.getvalue()
    fig.canvas.draw()
    return png.encode(np.asarray(fig.canvas.buffer_rgba()), DPI)


def save(fig: Figure, path: str | Path) -> Path:
    """Write ``fig`` as a PNG at :data:`DPI` (parent directories created); return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(png_bytes(fig))
    return path


def bottom_legend(fig: Figure, handles: list[Artist], labels: list[str], ncol: int) -> None:
    """One legend centred under the panels, in the figure's bottom margin."""
    fig.legend(handles, labels, loc="lower center", bbox_to_anchor=inches(fig, 0.5 *
               float(fig.get_size_inches()[0]), 0.05), ncol=ncol, frameon=False,
               fontsize=LEGEND_FONT)


def figure_entries(fig: Figure) -> tuple[list[Artist], list[str]]:
    """Every labelled artist of every panel, each label once, in the order first drawn."""
    entries: dict[str, Artist] = {}
    for ax in fig.axes:
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            entries.setdefault(label, handle)
    return list(entries.values()), list(entries)


def tick_labels() -> list[str]:
    """Tick labels the figures' axes are likely to show, as matplotlib writes them.

    Multiples of 1, 2, 2.5 and 5 times a power of ten over the ranges optgait's figures
    span (metres, seconds, newtons, newton metres), with as many decimals as the step needs
    and matplotlib's minus sign, in :data:`TICK_LABEL_SIZE`: measured and laid out ahead
    (:func:`learn_texts`).
    """
    labels: dict[str, tuple[float, int]] = {}
    for decimals, unit, lo, hi in ((0, 1, -20, 20), (0, 10, -50, 50), (0, 100, -20, 20),
                                   (1, 1, -10, 10), (1, 5, -10, 60), (2, 1, -30, 60),
                                   (2, 5, -40, 40), (3, 5, -20, 20)):
        for k in range(lo, hi + 1):  # k * unit in units of 10**-decimals (no -0.0)
            value = k * unit / 10 ** decimals
            text = ("\N{MINUS SIGN}" if value < 0 else "") + f"{abs(value):.{decimals}f}"
            labels.setdefault(text, (abs(value), decimals))
    # the smallest magnitudes first: every axis through zero shows them, and learning may be
    # cut short when the figures are asked for
    return sorted(labels, key=labels.__getitem__)


TICK_LABEL_SIZE = 10.0
"""Font size of the tick labels (matplotlib's "medium") [pt]."""


def learn_texts(texts: Iterable[tuple[str, float]],
                stop: Callable[[], bool] | None = None) -> None:
    """Measure and lay out each (text, font size [pt]) at :data:`DPI`, ahead of drawing.

    (:func:`optgait.plot.agg.learn_texts`.) ``stop``: asked between texts; learning ends
    when it returns ``True``.
    """
    props: dict[float, FontProperties] = {}

    def prop(size: float) -> FontProperties:
        if size not in props:
            props[size] = FontProperties(size=size)
        return props[size]

    agg.learn_texts(((text, prop(size)) for text, size in texts), DPI, stop)


def warm_up() -> None:
    """Draw a small figure with what optgait's figures use, into memory.

    The first drawing in a process loads fonts and the PNG encoder (optgait's figures write
    no mathtext, whose parser would cost as much again); a process that draws figures
    later (:mod:`optgait.figure_workers`) pays that here, while the caller is still
    computing what the figures show.
    """
    fig = new_figure(3.0, 2.0)
    spec = grid(fig, 2, 1, left=0.5, right=0.1, top=0.3, bottom=0.4, hspace=0.1)
    first = fig.add_subplot(spec[0])
    second = fig.add_subplot(spec[1], sharex=first)
    first.plot([0.0, 1.0], [0.0, 1.0], marker="X", label=f"{MU_FN} \N{MINUS SIGN}")
    first.fill_between([0.0, 1.0], [0.0, 0.5], [1.0, 1.5], alpha=0.2, label="band")
    first.axvspan(0.2, 0.4, color="0.9", linewidth=0)
    first.legend(fontsize=7, frameon=False)
    title(first, "\N{SQUARE ROOT}(dy\N{SUPERSCRIPT TWO}) \N{PLUS-MINUS SIGN}", fontsize=9)
    second.plot([0.0, 1.0], [1.0, 0.0], linestyle="--")
    second.grid(True, linewidth=0.4, alpha=0.5)
    second.set_xlabel("t [s]")
    fig.suptitle("warm-up", fontsize="medium")
    bottom_legend(fig, *figure_entries(fig), ncol=2)
    png_bytes(fig)
