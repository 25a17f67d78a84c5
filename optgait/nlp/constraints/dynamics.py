"""Point-mass ZMP relation with vertical CoM motion (seed 001 eq. 3).

Moment balance about the ZMP p of a point mass at c with acceleration c'':
(c_xy - p)(g + c_z'') = c_z c_xy''. This is not the constant-height approximation of
seed 001 eq. 4: the vertical acceleration of the sinusoid enters exactly.
"""

from __future__ import annotations

import numpy as np

from optgait.nlp.constraints.base import NodeFamily, NodeRows, Symbols
from optgait.problem import GaitProblem


class Dynamics(NodeFamily):
    """The ZMP relation at every node."""

    name = "dynamics"

    def rows(self, s: Symbols, problem: GaitProblem) -> NodeRows:
        """Residual divided by g, so it is in metres: the ZMP error it implies."""
        c, a, p = s.var("com"), s.var("com_acc"), s.var("zmp")
        g = s.glob("gravity")
        residual = ((c[0:2] - p) * (g + a[2]) - c[2] * a[0:2]) / g
        return NodeRows(residual, ("x", "y"), np.zeros(2), np.zeros(2), "m")
