"""Colours of the views: those of every figure (:mod:`optgait.plot.style`), by bone side."""

from __future__ import annotations

from optgait.plot.style import (
    COM_COLOUR,
    LEFT_COLOUR,
    RIGHT_COLOUR,
    SUPPORT_COLOUR,
    WHOLEBODY_COLOUR,
    ZMP_COLOUR,
)
from optgait.plot.style import TRUNK_COLOUR as BODY_COLOUR
from optgait.viz.motion import Side

__all__ = [
    "BODY_COLOUR",
    "COM_COLOUR",
    "LEFT_COLOUR",
    "LEGEND",
    "RIGHT_COLOUR",
    "SIDE_COLOURS",
    "SUPPORT_COLOUR",
    "WHOLEBODY_COLOUR",
    "ZMP_COLOUR",
]
SIDE_COLOURS = {Side.LEFT: LEFT_COLOUR, Side.RIGHT: RIGHT_COLOUR, Side.BODY: BODY_COLOUR}
"""Colour of a bone by the side it belongs to."""

LEGEND = (
    (LEFT_COLOUR, "left leg and sole"), (RIGHT_COLOUR, "right leg and sole"),
    (SUPPORT_COLOUR, "support polygon of the moment"), (ZMP_COLOUR, "ZMP planned"),
    (WHOLEBODY_COLOUR, "ZMP whole body"), (COM_COLOUR, "CoM and its ground path"),
)
"""(colour, label) of the views' legends."""
