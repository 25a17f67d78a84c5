"""The walk as an animated GIF, from the side (x-z) and the front (y-z), for a README.

An Agg figure (no ``pyplot``) whose lines are moved frame by frame and grabbed by
matplotlib's :class:`~matplotlib.animation.PillowWriter`.  Left and right legs and soles carry the
figures' colours; the support polygon of the moment is a grey band on the ground (its extent
along the view), the planned and the whole-body ZMP are marks on it, the CoM a dot over its
path.  The walk is played ``GifSettings.speed`` times faster than real time and sampled at
``GifSettings.fps``, which keeps the file small.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.animation import PillowWriter
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import MaxNLocator
from numpy.typing import NDArray

from optgait.viz.colours import (
    BODY_COLOUR,
    COM_COLOUR,
    LEGEND,
    SIDE_COLOURS,
    SUPPORT_COLOUR,
    WHOLEBODY_COLOUR,
    ZMP_COLOUR,
)
from optgait.viz.motion import Motion, Side

Array = NDArray[np.float64]


@dataclass(frozen=True)
class GifSettings:
    """Timing and size of the GIF."""

    fps: int = 12
    """Frames per second of the GIF [1/s]."""
    speed: float = 2.0
    """Seconds of walk per second of GIF (2: twice as fast as real time)."""
    max_frames: int = 150
    """A longer walk is played faster, so that the file stays small (about 10 kB a frame)."""
    width: float = 8.0
    """Figure width [in]; the height follows from the views' extents (equal scales)."""
    margins: float = 1.1
    """Height of the title, axis labels and legend [in]."""
    dpi: int = 72
    """Resolution [dots per inch]: the GIF is width * dpi pixels wide."""


def playback_speed(motion: Motion, settings: GifSettings) -> float:
    """Seconds of walk per second of GIF: ``speed``, or more for a walk too long for it."""
    duration = float(motion.t[-1] - motion.t[0])
    return max(settings.speed, duration * settings.fps / max(settings.max_frames - 1, 1))


def frame_samples(motion: Motion, settings: GifSettings) -> NDArray[np.int64]:
    """Indices of the samples the GIF shows, one per frame, the first and last included.

    Frames are ``speed / fps`` of walk apart [s], or further apart when the walk would need
    more than ``max_frames``.
    """
    step = playback_speed(motion, settings) / settings.fps  # walk time between frames [s]
    wanted = np.arange(motion.t[0], motion.t[-1], step)
    index = np.clip(np.searchsorted(motion.t, wanted), 0, motion.n - 1)
    index = np.unique(np.append(index, motion.n - 1))
    return index.astype(np.int64)


def _limits(values: Array, pad: float) -> tuple[float, float]:
    return float(np.min(values) - pad), float(np.max(values) + pad)


class _View:
    """One panel: the body projected on axes ``i`` (horizontal) and z."""

    def __init__(self, ax: Axes, motion: Motion, axis: int, ends: Array,
                 soles: tuple[Array, Array]) -> None:
        self.motion, self.axis, self.ends, self.soles = motion, axis, ends, soles
        self.colours = [SIDE_COLOURS[b.side] for b in motion.bones]
        ax.axhline(0.0, color="#999999", lw=1.0, zorder=0)
        for colour, foot in ((SIDE_COLOURS[Side.LEFT], motion.left),
                             (SIDE_COLOURS[Side.RIGHT], motion.right)):
            for outline in foot.footholds:  # footholds: their extent along the view
                ax.plot(_limits(outline[:, axis], 0.0), [-0.006, -0.006], color=colour,
                        lw=2.0, alpha=0.35, solid_capstyle="butt", zorder=1)
        ax.plot(motion.com[:, axis], motion.com[:, 2], color=COM_COLOUR, lw=0.8, alpha=0.4,
                zorder=1)
        self.support = ax.plot([], [], color=SUPPORT_COLOUR, lw=5.0, alpha=0.6,
                               solid_capstyle="butt", zorder=2)[0]
        self.bones = LineCollection([], colors=self.colours, linewidths=2.0, zorder=3)
        ax.add_collection(self.bones)
        self.feet = [ax.plot([], [], color=SIDE_COLOURS[side], lw=2.0, zorder=3)[0]
                     for side in (Side.LEFT, Side.RIGHT)]
        self.masses = ax.plot([], [], "o", color=BODY_COLOUR, ms=7, zorder=4)[0]
        self.com = ax.plot([], [], "o", color=COM_COLOUR, ms=6, zorder=5)[0]
        self.com_ground = ax.plot([], [], "|", color=COM_COLOUR, ms=10, mew=2, zorder=5)[0]
        self.zmp = ax.plot([], [], "x", color=ZMP_COLOUR, ms=7, mew=1.5, zorder=6)[0]
        self.zmp_whole = ax.plot([], [], "o", mfc="none", color=WHOLEBODY_COLOUR, ms=7,
                                 mew=1.5, zorder=6)[0]
        self.mass_ends = (np.stack([motion.world(m.link, m.centre[None, :])[:, 0]
                                    for m in motion.masses], axis=1)
                          if motion.masses else np.zeros((motion.n, 0, 3)))

    def moving(self) -> list[Artist]:
        """The artists a frame changes."""
        return [self.support, self.bones, *self.feet, self.masses, self.com,
                self.com_ground, self.zmp, self.zmp_whole]

    def update(self, k: int) -> None:
        m, i = self.motion, self.axis
        self.bones.set_segments(list(self.ends[k][:, :, [i, 2]]))
        for line, sole in zip(self.feet, self.soles, strict=True):
            closed = np.vstack([sole[k], sole[k][:1]])
            line.set_data(closed[:, i], closed[:, 2])
        self.masses.set_data(self.mass_ends[k, :, i], self.mass_ends[k, :, 2])
        self.com.set_data([m.com[k, i]], [m.com[k, 2]])
        self.com_ground.set_data([m.com[k, i]], [0.0])
        self.zmp.set_data([m.zmp_planned[k, i]], [0.0])
        self.zmp_whole.set_data([m.zmp_wholebody[k, i]], [0.0])
        s = int(m.support_index[k])
        if s >= 0:
            self.support.set_data(_limits(m.supports[s][:, i], 0.0), [0.0, 0.0])
        else:
            self.support.set_data([], [])


def _freeze_background(fig: Figure, moving: list[Artist]) -> None:
    """Draw everything that does not move once, as one image behind the moving artists.

    Axes, ticks, legend and the static lines cost nine tenths of a frame's drawing; the
    layout is fixed first (constrained layout on every frame doubled the time again).
    """
    fig.canvas.draw()  # the layout, with room for every artist
    fig.set_layout_engine("none")
    shown = {a: a.get_visible() for a in moving}
    for artist in moving:
        artist.set_visible(False)
    fig.canvas.draw()
    background = np.asarray(fig.canvas.buffer_rgba()).copy()  # type: ignore[attr-defined]
    for artist, visible in shown.items():
        artist.set_visible(visible)
    for ax in fig.axes:
        for artist in ax.get_children():
            if artist not in shown:
                artist.set_visible(False)
        ax.set_axis_off()
    for legend in fig.legends:
        legend.set_visible(False)
    fig.patch.set_visible(False)
    fig.figimage(background, origin="upper", zorder=-1)


def animation_figure(motion: Motion, settings: GifSettings
                     ) -> tuple[Figure, Callable[[int], None], int]:
    """The figure, the function that sets it to frame ``i`` and the number of frames."""
    ends = motion.bone_ends()  # (N, B, 2, 3)
    soles = (motion.sole(motion.left), motion.sole(motion.right))
    everything = np.concatenate([ends.reshape(motion.n, -1, 3), *soles], axis=1)
    x_lim = _limits(everything[..., 0], 0.05)
    y_lim = _limits(everything[..., 1], 0.05)
    z_lim = (-0.03, float(np.max(everything[..., 2])) + 0.05)
    spans = (x_lim[1] - x_lim[0], y_lim[1] - y_lim[0], z_lim[1] - z_lim[0])
    # Equal scales: the panels' height follows from the width they share [in].
    panels = 0.85 * settings.width * spans[2] / (spans[0] + spans[1])
    fig = Figure(figsize=(settings.width, panels + settings.margins), dpi=settings.dpi,
                 layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, 2, width_ratios=[x_lim[1] - x_lim[0], y_lim[1] - y_lim[0]])
    views = []
    for ax, axis, lim, title in ((axes[0], 0, x_lim, "side"), (axes[1], 1, y_lim, "front")):
        views.append(_View(ax, motion, axis, ends, soles))
        ax.set_xlim(*lim)
        ax.set_ylim(*z_lim)
        ax.set_aspect("equal")
        ax.set_xlabel(f"{'xy'[axis]} [m]", fontsize=8)
        ax.set_title(title, fontsize=9)
        ax.tick_params(labelsize=7)
        ax.xaxis.set_major_locator(MaxNLocator(5))
        ax.yaxis.set_major_locator(MaxNLocator(5))
    axes[0].set_ylabel("z [m]", fontsize=8)
    handles = [Line2D([], [], color=c, lw=2.0, label=label) for c, label in LEGEND]
    fig.legend(handles=handles, loc="outside lower center", ncol=3, fontsize=7, frameon=False)
    clock = fig.suptitle(f"{motion.name}: t = 00.00 s, left single support", fontsize=9)
    samples = frame_samples(motion, settings)
    speed = playback_speed(motion, settings)
    _freeze_background(fig, [a for view in views for a in view.moving()] + [clock])

    def draw(frame: int) -> None:
        k = int(samples[frame])
        for view in views:
            view.update(k)
        clock.set_text(f"{motion.name}: t = {motion.t[k]:5.2f} s, {motion.phase(k)} "
                       f"({speed:.3g}x speed)")

    return fig, draw, len(samples)


def write_gif(motion: Motion, path: str | Path, settings: GifSettings | None = None) -> Path:
    """Write the GIF to ``path`` (its name must end in ``.gif``); returns ``path``."""
    settings = settings or GifSettings()
    fig, draw, frames = animation_figure(motion, settings)
    writer = PillowWriter(fps=settings.fps)
    # The writer's own loop, not FuncAnimation.save: that draws every frame three times.
    with writer.saving(fig, str(path), dpi=settings.dpi):
        for frame in range(frames):
            draw(frame)
            writer.grab_frame()
    return Path(path)
