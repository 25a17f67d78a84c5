"""ZMP inside the support polygon, with a safety margin.

In single support the polygon is the stance sole; in double support it is the exact convex
hull of both soles (not a bounding box), precomputed per contact phase by
:mod:`optgait.schedule` as half-planes a_i p <= b_i with unit normals, so the margin is an
exact inward offset.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from optgait import geometry
from optgait.nlp.constraints.base import NodeFamily, NodeRows, Symbols
from optgait.problem import GaitProblem


class ZmpPolygon(NodeFamily):
    """a_i p - b_i + margin (+ slack) <= 0 for every edge i of the node's polygon."""

    name = "zmp"

    def __init__(self, with_slack: bool) -> None:
        self.with_slack = with_slack

    def rows(self, s: Symbols, problem: GaitProblem) -> NodeRows:
        """Signed distance outside each edge, plus the margin, in metres."""
        k = geometry.MAX_EDGES
        a = ca.reshape(s.par("polygon_a"), k, 2)
        b = s.par("polygon_b")
        residual = a @ s.var("zmp") - b + s.glob("zmp_margin")
        if self.with_slack:
            residual = residual + s.var("zmp_slack")
        labels = tuple(f"edge{i}" for i in range(k))
        return NodeRows(residual, labels, np.full(k, -np.inf), np.zeros(k), "m")
