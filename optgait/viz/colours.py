"""Colours of the views: left and right as in every figure, the rest the figures' palette."""

from __future__ import annotations

from optgait.plot.style import LEFT_COLOUR, RIGHT_COLOUR
from optgait.viz.motion import Side

BODY_COLOUR = "#4d4d4d"
"""Trunk, pelvis and balance weight (dark grey)."""
COM_COLOUR = "#2ca02c"
"""Centre of mass and its ground path (matplotlib's tab:green)."""
ZMP_COLOUR = "#000000"
"""ZMP of the point-mass plan (black)."""
WHOLEBODY_COLOUR = "#9467bd"
"""ZMP of the whole-body model (tab:purple)."""
SUPPORT_COLOUR = "#8c8c8c"
"""Support polygon of the moment (grey)."""
SIDE_COLOURS = {Side.LEFT: LEFT_COLOUR, Side.RIGHT: RIGHT_COLOUR, Side.BODY: BODY_COLOUR}
"""Colour of a bone by the side it belongs to."""

LEGEND = (
    (LEFT_COLOUR, "left leg and sole"), (RIGHT_COLOUR, "right leg and sole"),
    (SUPPORT_COLOUR, "support polygon of the moment"), (ZMP_COLOUR, "ZMP planned"),
    (WHOLEBODY_COLOUR, "ZMP whole body"), (COM_COLOUR, "CoM and its ground path"),
)
"""(colour, label) of the views' legends."""
