"""Transcription: exact discretisation of the CoM triple integrator (always on).

The CoM position, velocity and acceleration are states at the nodes and the jerk is held
constant over each interval (multiple shooting). The integrator c''' = u is linear, so its
exact flow over one interval is a closed form and the shooting gaps carry no integration
error: between nodes the CoM is the cubic polynomial the states define. The nonlinear ZMP
relation is then imposed at the nodes (``dynamics``).

With ``com_height`` on, the vertical position and velocity gaps are left out: that family
prescribes the whole vertical state at each node (from a spline, which closes them), and the
vertical acceleration gap alone defines the vertical jerk.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from optgait.nlp.constraints.base import NodeRows, Symbols
from optgait.problem import GaitProblem
from optgait.schedule import Schedule


def flow(c: ca.SX, v: ca.SX, a: ca.SX, u: ca.SX, h: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX]:
    """State after ``h`` seconds of constant jerk ``u`` from (c, v, a)."""
    return (c + h * v + h**2 / 2 * a + h**3 / 6 * u, v + h * a + h**2 / 2 * u, a + h * u)


class Integrator:
    """Shooting gaps x_{k+1} - Phi(x_k, u_k) = 0 over the intervals."""

    name = "integrator"

    def nodes(self, problem: GaitProblem, schedule: Schedule) -> NDArray[np.int_]:
        """The start node of every interval."""
        return np.arange(schedule.n - 1)

    def partners(self, problem: GaitProblem, schedule: Schedule) -> NDArray[np.int_]:
        """The end node of every interval."""
        return np.arange(1, schedule.n)

    def rows(self, s: Symbols, problem: GaitProblem) -> NodeRows:
        """Gaps in position [m], velocity [m/s] and acceleration [m/s^2]; scaled by h^-k."""
        h = s.glob("h")
        c1, v1, a1 = flow(s.var("com"), s.var("com_vel"), s.var("com_acc"), s.var("jerk"), h)
        gaps = {"pos": (s.partner_var("com") - c1) / h, "vel": s.partner_var("com_vel") - v1,
                "acc": h * (s.partner_var("com_acc") - a1)}
        labels = integrator_rows(problem)
        residual = ca.vertcat(*(gaps[label[:3]]["xyz".index(label[-1])] for label in labels))
        return NodeRows(residual, labels, np.zeros(len(labels)), np.zeros(len(labels)), "m/s")


def integrator_rows(problem: GaitProblem) -> tuple[str, ...]:
    """Labels of the gaps imposed for ``problem`` (module docstring)."""
    implied = {"pos_z", "vel_z"} if problem.constraints.com_height.enabled else set()
    return tuple(label for label in (f"{q}_{axis}" for q in ("pos", "vel", "acc")
                                     for axis in "xyz") if label not in implied)
