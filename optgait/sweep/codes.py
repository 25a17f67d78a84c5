"""Exit codes of ``optgait sweep``, consistent with ``optgait solve``'s.

Imported by the command's parser (its ``--help`` epilog), so it imports nothing heavy.
"""

from __future__ import annotations

import enum


class ExitCode(enum.IntEnum):
    """What the exit code of ``optgait sweep`` says about the whole sweep in the database.

    The code describes every point of the plan stored after the run, including the rows of
    earlier runs it resumed, so running a finished sweep again gives the same code.
    """

    FEASIBLE = 0
    """Every point is stored, solved, and verified where verified (as ``solve``'s 0)."""
    NOT_FEASIBLE = 1
    """Every point is stored, and some are infeasible, failed, timed out or not verified (as
    ``solve``'s 1: the outcome is a result, the sweep is complete)."""
    BAD_INPUT = 2
    """Nothing ran: a bad grid or option, a foreign or unwritable database, an unreachable
    scheduler, a whole-body model that does not load (as ``solve``'s 2)."""
    FAULTS = 3
    """Some points were lost to faults of their infrastructure (a worker process, Dask worker
    or scheduler died, a connection was lost): they have no row, and the same command again
    computes exactly them."""
    INTERRUPTED = 130
    """Stopped by Ctrl-C; the finished rows are kept and the same command resumes."""


EPILOG = """exit codes (for every point of the plan in --db after the run, resumed rows included):
  0    every point stored, solved, and verified where verified
  1    every point stored; some infeasible, failed, timed out or not verified
  2    bad input: nothing ran (bad --grid or option, another sweep's --db, unwritable --db,
       unreachable --scheduler, a whole-body model that does not load)
  3    some points lost to faults of workers, the scheduler or connections: not stored, and
       the same command again computes exactly them
  130  interrupted (Ctrl-C): the finished rows are kept, the same command resumes"""
"""The ``--help`` epilog: one line per :class:`ExitCode`."""
