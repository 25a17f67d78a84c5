"""Reach of the swing leg along its ankle path: the stability circle's annulus in the air.

:mod:`optgait.nlp.constraints.stability_circle` keeps the hip-to-ankle distance of each leg
*in contact* inside [r_min, r_max] (from the link lengths and the knee range of motion, see
:func:`optgait.problem.annulus`); nothing kept the swing leg's. A swing leg past its reach
(the trailing leg just after lift-off, the leading one just before touch-down, a high swing
path under a low hip) is a plan the whole-body IK cannot follow: a knee or a hip at its
limit, an IK failure, a gait "solved but not verified". This family imposes the same
annulus, shrunk by its own margin (``constraints.swing_reach.margin``), and optionally the
hip flexion range, at every node where the foot is off the ground, reading the swing ankle
path of :mod:`optgait.schedule` (the node's ``ankle_<side>`` parameter) and the hip at
``com + (0, +-hip_width / 2, -hip_offset)``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from optgait.nlp.constraints.base import NodeFamily, NodeRows, Symbols
from optgait.nlp.constraints.stability_circle import reach_rows
from optgait.problem import GaitProblem, Side
from optgait.schedule import Schedule


class SwingReach(NodeFamily):
    """Annulus (and hip range) of one leg at the nodes where its foot swings."""

    name = "swing_reach"

    def __init__(self, side: Side, hip_angle: bool) -> None:
        self.side = side
        self.hip_angle = hip_angle

    def nodes(self, problem: GaitProblem, schedule: Schedule) -> NDArray[np.int_]:
        """Nodes with this foot off the ground."""
        return np.flatnonzero(~np.asarray(schedule.contact(self.side), dtype=bool))

    def rows(self, s: Symbols, problem: GaitProblem) -> NodeRows:
        """Distance slack to both circles [m], then hip-angle slack to both limits [rad]."""
        return reach_rows(s, self.side, self.hip_angle, s.glob("swing_r_min"),
                          s.glob("swing_r_max"))
