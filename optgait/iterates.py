"""Each solver iterate's solution and independent check, computed once.

``pipeline.run`` and the correction loop (``optgait.correct``) both give ``auto`` an
acceptance test (the check of a banded success) and then read the accepted iterate's check;
this memo lets them check each iterate once. It sits above :mod:`optgait.check` and
:mod:`optgait.solution` and below both callers.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from optgait.check import CheckReport, check
from optgait.problem import GaitProblem
from optgait.solution import Solution

Array = NDArray[np.float64]


class _Iterate(Protocol):
    """A solver result: its decision vector identifies the iterate."""

    @property
    def w(self) -> Array: ...


class CheckedIterates:
    """The solution of each solver iterate and its check, computed once per iterate.

    ``solution_of`` turns a solver result into its :class:`Solution`. ``accept`` is the test
    ``auto`` applies to a banded success (:func:`optgait.nlp.solve.solve`); the caller reads
    the same iterate's check back through :meth:`of` instead of checking it again. An iterate
    is known by the identity of its decision vector (``result.w is ...``): ``auto`` hands
    back the very result it accepted, and routing copies results with
    ``dataclasses.replace``, which keeps ``w``; equal values from another solve are not
    taken for it.
    """

    def __init__(self, problem: GaitProblem,
                 solution_of: Callable[[Any], Solution]) -> None:
        self.problem, self.solution_of = problem, solution_of
        self._done: list[tuple[Array, Solution, CheckReport]] = []

    def of(self, result: _Iterate) -> tuple[Solution, CheckReport]:
        """The solution of ``result`` and its check."""
        for w, sol, report in self._done:
            if w is result.w:
                return sol, report
        sol = self.solution_of(result)
        self._done.append((result.w, sol, check(sol, self.problem)))
        return self._done[-1][1], self._done[-1][2]

    def accept(self, result: _Iterate) -> str | None:
        """None when the check of ``result`` passes, else why it is doubted."""
        return self.of(result)[1].doubt()
