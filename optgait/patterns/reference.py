"""The ZMP reference that the tracking term follows (chosen by ``objective.zmp_reference``)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from optgait.patterns import human_like
from optgait.problem import GaitProblem, ZmpReference
from optgait.schedule import Schedule, support_centre


def zmp_reference(problem: GaitProblem, schedule: Schedule) -> NDArray[np.float64]:
    """The ZMP reference of the tracking term (N, 2) [m]: support centre or human-like."""
    if problem.objective.zmp_reference is ZmpReference.HUMAN_LIKE:
        return human_like.zmp_reference(problem, schedule)
    return support_centre(schedule)
