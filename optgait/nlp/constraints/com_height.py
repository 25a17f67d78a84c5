"""Vertical CoM sinusoid, seed 001 eq. 14 as corrected in docs/seed_errata.md.

c_z(t) = c_z0 + D (1 - cos(2 pi tau / T)) within each step (tau: time since the step start),
c_z = c_z0 while standing. The shape (1 - cos) is a per-node parameter; D is a parameter or,
with ``constraints.com_height.D_free``, a global decision variable.
"""

from __future__ import annotations

import numpy as np

from optgait.nlp.constraints.base import NodeFamily, NodeRows, Symbols
from optgait.problem import GaitProblem


class ComHeight(NodeFamily):
    """c_z - c_z0 - D shape = 0 at every node."""

    name = "com_height"

    def rows(self, s: Symbols, problem: GaitProblem) -> NodeRows:
        """Height error in metres."""
        residual = s.var("com")[2] - s.glob("com_height") - s.glob("D") * s.par("height_shape")
        return NodeRows(residual, ("z",), np.zeros(1), np.zeros(1), "m")
