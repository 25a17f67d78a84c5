"""Boundary conditions: rest-to-rest (seed 002) or a periodic gait (seed 001).

Rest-to-rest: CoM velocity and acceleration are zero at the first and the last node (the ZMP
relation then puts the ZMP under the CoM). Periodic: the last node's CoM state and ZMP equal
the first node's shifted forward by the walk's advance, mirrored left-right when the number
of steps is odd (the feet have swapped roles).

Rows that other families already imply are left out, because linearly dependent equality
constraints make the KKT matrix singular (Ipopt then regularises every iteration and its
multipliers grow without bound):

- with ``com_height`` on, the whole vertical state is prescribed at every node by the spline
  through the heights that is at rest at both ends (rest-to-rest) or periodic
  (:mod:`optgait.nlp.constraints.com_height`): every vertical row here is implied;
- with ``dynamics`` on, the periodic ZMP rows follow from the CoM rows.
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
        residuals = boundary_residuals(s, problem)
        n = len(residuals)
        return NodeRows(ca.vertcat(*residuals.values()), tuple(residuals), np.zeros(n),
                        np.zeros(n), "SI")


def boundary_rows(problem: GaitProblem) -> list[str]:
    """Names of the boundary rows imposed for ``problem`` (see the module docstring)."""
    cons = problem.constraints
    axes = "xy" if cons.com_height.enabled else "xyz"
    if cons.boundary.kind is BoundaryKind.REST_TO_REST:
        return [f"{end}_{q}_{a}" for end in ("start", "end") for q in ("vel", "acc")
                for a in axes]
    rows = [f"pos_{a}" for a in axes] + [f"{q}_{a}" for q in ("vel", "acc") for a in axes]
    if not cons.dynamics.enabled:
        rows += ["zmp_x", "zmp_y"]
    return rows


def boundary_residuals(s: Symbols, problem: GaitProblem) -> dict[str, ca.SX]:
    """Residual of each imposed boundary row, by name."""
    axis = {"x": 0, "y": 1, "z": 2}
    mirror = [1.0, -1.0 if problem.gait.n_steps % 2 else 1.0, 1.0]
    shift = ca.vertcat(s.glob("advance"), 0.0, 0.0)
    out = {}
    for name in boundary_rows(problem):
        parts = name.split("_")
        k = axis[parts[-1]]
        if problem.constraints.boundary.kind is BoundaryKind.REST_TO_REST:
            end, quantity = parts[0], {"vel": "com_vel", "acc": "com_acc"}[parts[1]]
            value = s.var(quantity) if end == "start" else s.partner_var(quantity)
            out[name] = value[k]
        else:
            quantity = {"pos": "com", "vel": "com_vel", "acc": "com_acc", "zmp": "zmp"}[parts[0]]
            offset = shift[k] if parts[0] in ("pos", "zmp") else 0.0
            out[name] = s.partner_var(quantity)[k] - (mirror[k] * s.var(quantity)[k] + offset)
    return out
