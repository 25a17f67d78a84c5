"""Colours shared by every figure and view of a gait, defined once.

Hex strings, usable by matplotlib, HTML/CSS and three.js alike.
"""

from __future__ import annotations

LEFT_COLOUR = "#1f77b4"
"""Left foot, sole and leg (matplotlib's tab:blue)."""
RIGHT_COLOUR = "#d62728"
"""Right foot, sole and leg (matplotlib's tab:red)."""
