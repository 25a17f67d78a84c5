"""Numbers printed for people: as many digits as a comparison with a limit needs, no "-0".

A friction usage of 1.0004 against a limit of 1 printed to three significant digits reads
"1 > 1"; a force of -0.01 N printed to one decimal reads "-0.0 N".  :func:`number` rounds
as asked, then adds digits until a value beyond its limit (by more than a tolerance) also
reads beyond it, and never prints a negative zero.
"""

from __future__ import annotations

import math

MAX_DIGITS = 17
"""Enough digits for any double to read as itself."""


def _beyond(value: float, most: float | None, least: float | None, tol: float) -> int:
    """+1 above ``most``, -1 below ``least`` (each by more than ``tol``), else 0."""
    if most is not None and value > most + tol:
        return 1
    if least is not None and value < least - tol:
        return -1
    return 0


def _reads_beyond(text: float, side: int, most: float | None, least: float | None) -> bool:
    """The printed number reads strictly on ``side`` of its limit."""
    if side > 0:
        return most is not None and text > most
    return least is not None and text < least


def number(value: float, precision: int, style: str = "f", *, most: float | None = None,
           least: float | None = None, tol: float = 0.0) -> str:
    """``value`` with ``precision`` decimals (``style`` "f") or significant digits ("g").

    Args:
        value: The number.
        precision: Decimals ("f") or significant digits ("g") when the value is within its
            limits.
        style: "f" or "g", as in a format specification.
        most: An upper limit: a value above ``most + tol`` is printed with as many more
            digits as it takes to read above ``most``.
        least: A lower limit, likewise.
        tol: How far beyond a limit still counts as on it (in the value's unit).

    Returns:
        The text; a value that rounds to zero prints without a minus sign.

    """
    if style not in ("f", "g"):
        raise ValueError(f"style must be 'f' or 'g', got {style!r}")
    if not math.isfinite(value):
        return f"{value:{style}}"
    side = _beyond(value, most, least, tol)
    text = f"{value:.{precision}{style}}"
    while side and not _reads_beyond(float(text), side, most, least) \
            and precision < MAX_DIGITS:
        precision += 1
        text = f"{value:.{precision}{style}}"
    if text.startswith("-") and float(text) == 0.0:
        text = text[1:]
    return text
