"""Colours and symbols shared by every figure and view of a gait, defined once.

Left and right are told apart by the same colour in every figure (footprints, time series,
stability circle, whole-body figures) and in the animation, so a reader learns them once.
All values are hex strings, usable by matplotlib, HTML/CSS and three.js alike.
"""

from __future__ import annotations

LEFT_COLOUR = "#1f77b4"
"""Left foot, sole and leg (matplotlib's tab:blue)."""
RIGHT_COLOUR = "#d62728"
"""Right foot, sole and leg (matplotlib's tab:red)."""
LEFT_SHADE = "#dbe8f6"
"""Background band of left single support (a pale LEFT_COLOUR)."""
RIGHT_SHADE = "#f8dcdc"
"""Background band of right single support (a pale RIGHT_COLOUR)."""
SUPPORT_COLOUR = "#8c8c8c"
"""Support polygon of the moment (grey)."""
COM_COLOUR = "#2ca02c"
"""Centre of mass and its ground path (tab:green)."""
ZMP_COLOUR = "#000000"
"""ZMP of the point-mass plan (black)."""
REF_COLOUR = "#ff7f0e"
"""ZMP reference of the objective (tab:orange)."""
WHOLEBODY_COLOUR = "#9467bd"
"""ZMP of the whole-body model (tab:purple)."""
TRUNK_COLOUR = "#4d4d4d"
"""Trunk and pelvis of the whole-body model (dark grey)."""
EXIT_COLOUR = "#f5c400"
"""Marks where a ZMP leaves its support polygon (yellow, drawn with a black edge: no foot's
colour, visible on the grey support and on both feet's shades)."""

MU_FN = "\N{GREEK SMALL LETTER MU}F\N{LATIN SUBSCRIPT SMALL LETTER N}"
"""mu F_n, the friction bound, in plain text: mathtext would cost a figure process its
parser (a tenth of a second to build), and the font has these glyphs."""
F_T = "|F\N{LATIN SUBSCRIPT SMALL LETTER T}|"
"""|F_t|, the tangential force's magnitude, in plain text (as :data:`MU_FN`)."""
