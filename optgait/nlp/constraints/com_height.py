"""Vertical CoM sinusoid, seed 001 eq. 14 as corrected in docs/seed_errata.md.

c_z(t) = c_z0 + D (1 - cos(2 pi tau / T)) within each step (tau: time since the step start),
c_z = c_z0 while standing. The shape (1 - cos) is a per-node parameter; D is a parameter or,
with ``constraints.com_height.D_free``, a global decision variable.

Through heights prescribed at every node the CoM's vertical cubic spline keeps two free end
conditions, which the boundary settles (:func:`vertical_ends`): zero vertical velocity at
both ends of a rest-to-rest walk (the clamped spline), equal end velocity and acceleration on
a periodic one, the least jerk without boundary rows. The family prescribes the whole
vertical state at each node, c_z, v_z and a_z of that spline, D times the spline of the
shape plus c_z0 (the spline is linear in the heights and keeps constants). Imposing only the
heights and two end rows instead makes the vertical rows a two-point boundary-value problem
in multiple-shooting form, whose growing mode (-2 - sqrt(3) per interval) Gaussian elimination
with pivoting does not survive (Wright 1993): with the vertical end-velocity rows Ipopt's
MUMPS factorisation stalled on the seed 002 walk from 534 nodes on (3.73^540 is beyond double
precision's range).
Prescribed node by node, the vertical rows are solved node by node; the integrator keeps only
its vertical acceleration row (the jerk), the others being implied.

The end acceleration of a rest-to-rest walk is then the clamped spline's own: zero to rounding
after a standing phase (the spline's end modes decay by 2 - sqrt(3) per interval, 4e-12 after
20 nodes), exactly zero for a constant height (D = 0); pinning it as well would
over-determine the spline.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from optgait.nlp import bspline
from optgait.nlp.constraints.base import NodeFamily, NodeRows, Symbols
from optgait.problem import BoundaryKind, GaitProblem

SHAPE_PARAMS = ("height_shape", "height_shape_vel", "height_shape_acc")
"""Node parameters: the shape and its spline's velocity [1/s] and acceleration [1/s^2]."""


def vertical_ends(problem: GaitProblem) -> str:
    """How the boundary settles the height spline's end conditions (``bspline.HEIGHT_ENDS``)."""
    boundary = problem.constraints.boundary
    if not boundary.enabled:
        return "min_jerk"
    return "periodic" if boundary.kind is BoundaryKind.PERIODIC else "rest"


def shape_states(shape: NDArray[np.float64], h: float,
                 ends: str) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Velocity and acceleration at the nodes of the spline through ``shape`` (per metre of D)."""
    _, vel, acc, _ = bspline.node_states(bspline.interpolate_heights(shape, h, ends), h)
    return vel, acc


class ComHeight(NodeFamily):
    """c_z, v_z, a_z of the height spline at every node (module docstring)."""

    name = "com_height"

    def rows(self, s: Symbols, problem: GaitProblem) -> NodeRows:
        """Height [m], vertical velocity [m/s] and acceleration [m/s^2] errors."""
        d = s.glob("D")
        residual = ca.vertcat(s.var("com")[2] - s.glob("com_height") - d * s.par("height_shape"),
                              s.var("com_vel")[2] - d * s.par("height_shape_vel"),
                              s.var("com_acc")[2] - d * s.par("height_shape_acc"))
        return NodeRows(residual, ("z", "vel_z", "acc_z"), np.zeros(3), np.zeros(3), "SI")
