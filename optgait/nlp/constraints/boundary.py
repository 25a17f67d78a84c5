"""Boundary conditions: rest-to-rest (seed 002) or a periodic gait (seed 001).

Rest-to-rest: CoM velocity and acceleration are zero at the first and the last node (the ZMP
relation then puts the ZMP under the CoM). Periodic: the last node's CoM state and ZMP equal
the first node's shifted forward by the walk's advance, mirrored left-right when the number
of steps is odd (the feet have swapped roles).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from optgait.nlp.constraints.base import NodeRows, Symbols
from optgait.problem import BoundaryKind, GaitProblem
from optgait.schedule import Schedule


class Boundary:
    """Rows linking the first node to the last."""

    name = "boundary"

    def nodes(self, problem: GaitProblem, schedule: Schedule) -> NDArray[np.int_]:
        """The first node."""
        return np.array([0])

    def partners(self, problem: GaitProblem, schedule: Schedule) -> NDArray[np.int_]:
        """The last node."""
        return np.array([schedule.n - 1])

    def rows(self, s: Symbols, problem: GaitProblem) -> NodeRows:
        """Equality rows in SI units of the quantity."""
        if problem.constraints.boundary.kind is BoundaryKind.REST_TO_REST:
            residual = ca.vertcat(s.var("com_vel"), s.var("com_acc"),
                                  s.partner_var("com_vel"), s.partner_var("com_acc"))
            labels = tuple(f"{end}_{q}_{axis}" for end in ("start", "end")
                           for q in ("vel", "acc") for axis in "xyz")
        else:
            mirror = -1.0 if problem.gait.n_steps % 2 else 1.0
            m3 = ca.DM([1.0, mirror, 1.0])
            shift = ca.vertcat(s.glob("advance"), 0.0, 0.0)
            residual = ca.vertcat(
                s.partner_var("com") - (m3 * s.var("com") + shift),
                s.partner_var("com_vel") - m3 * s.var("com_vel"),
                s.partner_var("com_acc") - m3 * s.var("com_acc"),
                s.partner_var("zmp") - (m3[0:2] * s.var("zmp") + shift[0:2]))
            labels = (*(f"{q}_{axis}" for q in ("pos", "vel", "acc") for axis in "xyz"),
                      "zmp_x", "zmp_y")
        n = residual.shape[0]
        return NodeRows(residual, labels, np.zeros(n), np.zeros(n), "SI")
