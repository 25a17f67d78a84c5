"""Friction cone on the resultant ground force F = m (c'' + g e_z).

|F_t| <= mu F_n is imposed as |F_t|^2 - mu^2 F_n^2 <= 0 together with F_n >= F_min > 0,
which makes the squared form equivalent to the cone and keeps it smooth. Forces are divided
by the weight m g so the rows are dimensionless.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from optgait.nlp.constraints.base import NodeFamily, NodeRows, Symbols
from optgait.problem import GaitProblem


class FrictionCone(NodeFamily):
    """Cone and minimum normal force at every node."""

    name = "friction"

    def rows(self, s: Symbols, problem: GaitProblem) -> NodeRows:
        """Rows: cone (|f_t|^2 - mu^2 f_n^2 <= 0) and normal force (f_n - f_min >= 0)."""
        a = s.var("com_acc")
        g = s.glob("gravity")
        f_n = (g + a[2]) / g
        f_t2 = (a[0] ** 2 + a[1] ** 2) / g**2
        mu = s.glob("mu")
        f_min = s.glob("min_normal_force") / (s.glob("mass") * g)
        residual = ca.vertcat(f_t2 - mu**2 * f_n**2, f_n - f_min)
        return NodeRows(residual, ("cone", "normal_force"), np.array([-np.inf, 0.0]),
                        np.array([0.0, np.inf]), "x weight")
