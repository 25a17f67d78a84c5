"""The error a sweep raises for a bad plan, a database it must not reuse, or a missing tool."""

from __future__ import annotations

from optgait.errors import OptgaitError


class SweepError(OptgaitError):
    """A sweep cannot start as asked (bad ``--grid``, a database of another sweep, ...)."""


class SweepFaultWarning(UserWarning):
    """Points of a sweep were lost to faults of their infrastructure (not stored; rerun)."""
