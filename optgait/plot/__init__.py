"""Figures of a gait, drawn from a :class:`~optgait.solution.Solution` only.

``gait_figures(sol, out_dir)`` writes every figure as a PNG; the ``plot_*`` functions write
one each. No ``pyplot``: figures use :class:`matplotlib.figure.Figure` with the Agg canvas.
"""

from optgait.plot.gait import (
    FIGURES,
    footholds,
    footprints_figure,
    gait_figures,
    plot_footprints,
    plot_stability_circle,
    plot_time_series,
    stability_circle_figure,
    time_series_figure,
)

__all__ = [
    "FIGURES",
    "footholds",
    "footprints_figure",
    "gait_figures",
    "plot_footprints",
    "plot_stability_circle",
    "plot_time_series",
    "stability_circle_figure",
    "time_series_figure",
]
