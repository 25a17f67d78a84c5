"""Step bounds of free footholds, and the target-speed term that uses them.

Each step lands foothold j relative to the other foot's foothold p it is taken from
(:mod:`optgait.footholds`): its length ``F_j,x - F_p,x`` stays in
``[step_length_min, step_length_max]`` and its width ``+-(F_j,y - F_p,y)`` (left foot to
the left) in ``[step_width_min, step_width_max]`` [m]. The variables are the deviations from
the nominal footholds, so each row is the difference of two deviations, bounded by the
bounds less the nominal step: linear rows of the global variables alone, imposed once
(at node 0). Steps between two fixed footholds (the first stances, a periodic walk's last
footholds) are not rows; the box ``nominal_box`` around each nominal foothold is a bound on
its deviation (:func:`optgait.nlp.build.build_nlp`).

The regularity term (``objective.step_regularity``): the squared change of length and width
from each step to the next. The speed term (``gait.speed``): v = v_nominal + (the mean
delta_x of the last two footholds) / walking time, the average speed of the mean of the
last two footholds over the first two; the cost is ``objective.speed (v - gait.speed)^2``.
"""

from __future__ import annotations

import itertools

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from optgait.footholds import FootholdPlan
from optgait.nlp.constraints.base import NodeRows, Symbols
from optgait.nlp.footholds import deviation
from optgait.problem import GaitProblem, Side, step_width_min
from optgait.schedule import Schedule


class FootstepBounds:
    """Length and width of every step with a free foothold (module docstring)."""

    name = "footsteps"

    def __init__(self, plan: FootholdPlan) -> None:
        self.plan = plan

    def nodes(self, problem: GaitProblem, schedule: Schedule) -> NDArray[np.int_]:
        """Node 0 only: the rows read global variables."""
        return np.array([0])

    def partners(self, problem: GaitProblem, schedule: Schedule) -> NDArray[np.int_]:
        """Node 0."""
        return np.array([0])

    def rows(self, s: Symbols, problem: GaitProblem) -> NodeRows:
        """Step length and width less the nominal step [m], within the bounds less it."""
        plan, steps = self.plan, problem.gait.footsteps
        rows, labels, lb, ub = [], [], [], []
        for k, j in enumerate(plan.steps.tolist()):
            p = int(plan.previous[j])
            if plan.free[j] < 0 and plan.free[p] < 0:
                continue
            sign = 1.0 if plan.sides[j] is Side.LEFT else -1.0
            length, width = plan.nominal[j] - plan.nominal[p]
            rows += list(ca.vertsplit(step_change(s, plan, j)))
            labels += [f"step{k + 1}_length", f"step{k + 1}_width"]
            lb += [steps.step_length_min - length, step_width_min(problem) - sign * width]
            ub += [steps.step_length_max - length, steps.step_width_max - sign * width]
        return NodeRows(ca.vertcat(*rows), tuple(labels), np.array(lb), np.array(ub), "m")


def step_change(s: Symbols, plan: FootholdPlan, j: int) -> ca.SX:
    """(2,) step ``j``'s length and width change from its nominal one [m].

    The width is measured outward: + to the left for a left foot.
    """
    p = int(plan.previous[j])
    change = ca.SX.zeros(2)
    if plan.free[j] >= 0:
        change = change + deviation(s, int(plan.free[j]))
    if plan.free[p] >= 0:
        change = change - deviation(s, int(plan.free[p]))
    sign = 1.0 if plan.sides[j] is Side.LEFT else -1.0
    return ca.vertcat(change[0], sign * change[1])


def speed_cost(s: Symbols, plan: FootholdPlan) -> ca.SX:
    """``w_speed (v - v_target)^2`` with v the chosen footholds' average speed [m/s]."""
    change = ca.SX(0)
    for j in (len(plan.sides) - 2, len(plan.sides) - 1):
        if plan.free[j] >= 0:
            change = change + deviation(s, int(plan.free[j]))[0]
    v = s.glob("speed_nominal") + 0.5 * change / s.glob("walking_time")
    return s.glob("w_speed") * (v - s.glob("speed_target")) ** 2


def regularity_cost(s: Symbols, plan: FootholdPlan) -> ca.SX:
    """``w_step_change`` times the squared change of (length, width) between steps [m^2].

    The nominal steps are all equal (``optgait.schedule``: each lands one step length ahead,
    at the step width), so the change is that of the deviations alone.
    """
    steps = [step_change(s, plan, int(j)) for j in plan.steps]
    total = ca.SX(0)
    for before, after in itertools.pairwise(steps):
        total = total + ca.sumsqr(after - before)
    return s.glob("w_step_change") * total


def nominal_speed(plan: FootholdPlan, walking_time: float) -> float:
    """The nominal footholds' average speed [m/s]: last two over first two."""
    x = plan.nominal[:, 0]
    return float((x[-2:].mean() - x[:2].mean()) / walking_time)
