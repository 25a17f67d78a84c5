"""Typed exceptions that carry their context.

Every error a user can cause names where it comes from (a file, a field, a time), so the
command line can print it as one line without a traceback.
"""

from __future__ import annotations


class OptgaitError(Exception):
    """Base class of every error optgait raises on purpose."""


class ProblemError(OptgaitError):
    """A problem file or override is invalid.

    Attributes:
        source: The file (or ``--set``) the bad value came from.
        field: Dotted key path of the offending field, e.g. ``gait.step_period``.
        message: What is wrong and what is allowed.
        inputs: The other fields the verdict depends on (a check of several fields together),
            so that an override of any of them is named as the source.

    """

    def __init__(self, source: str, field: str, message: str,
                 inputs: tuple[str, ...] = ()) -> None:
        if "\n" in field or "\r" in field:
            field = repr(field)
        self.source = source
        self.field = field
        self.message = message
        self.inputs = inputs
        where = f"{source}: {field}" if field else source
        super().__init__(f"{where}: {message}")


class OutputError(OptgaitError):
    """An output directory cannot be written as asked (exists, not a directory, ...)."""


class SolveError(OptgaitError):
    """The solver could not be run at all (not an infeasible result: those are reported)."""
