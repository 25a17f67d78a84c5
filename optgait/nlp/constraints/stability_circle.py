"""Stability-circle reachability of the stance legs (seed 000, eqs. 26-27).

The hip-to-ankle distance d of a leg in contact stays in the annulus [r_min, r_max] given by
the link lengths and the knee range of motion (see :func:`optgait.problem.annulus`), and the
hip flexion angle stays in the hip range of motion. The nodes include every touchdown node,
so the swing leg must also reach its new foothold when it lands.

Hip flexion is measured in the sagittal plane from the downward vertical, positive forward
(the sagittal projection: with the hip displaced sideways from the ankle it differs from the
angle measured in the leg's own plane, by about 0.14 deg for the 0.13 m lateral sway of the
seed 001 walk):
theta = psi + beta, where psi = atan2(v_x, -v_z) is the angle of the hip-to-ankle vector v
and beta = acos((l1^2 + d^2 - l2^2) / (2 l1 d)) is the angle between thigh and leg axis for a
knee that flexes forward (law of cosines). beta is evaluated as atan2(sin, cos) with
sin = sqrt(max(1 - cos^2, 1e-12)), which has finite derivatives everywhere; the floor only
acts at the straight or fully folded leg, outside the annulus shrunk by the knee range.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from optgait.nlp.constraints.base import NodeFamily, NodeRows, Symbols
from optgait.problem import GaitProblem, Side
from optgait.schedule import Schedule


def hip_position(com: ca.SX, side: Side, hip_offset: ca.SX, hip_half_width: ca.SX) -> ca.SX:
    """Hip joint of one leg for an upright trunk: the CoM shifted sideways and down."""
    lateral = hip_half_width if side is Side.LEFT else -hip_half_width
    return com + ca.vertcat(0.0, lateral, -hip_offset)


class StabilityCircle(NodeFamily):
    """Annulus (and hip range) of one leg at the nodes where its foot is on the ground."""

    name = "stability_circle"

    def __init__(self, side: Side, hip_angle: bool) -> None:
        self.side = side
        self.hip_angle = hip_angle

    def nodes(self, problem: GaitProblem, schedule: Schedule) -> NDArray[np.int_]:
        """Nodes with this foot in contact."""
        return np.flatnonzero(schedule.contact(self.side))

    def rows(self, s: Symbols, problem: GaitProblem) -> NodeRows:
        """Distance slack to both circles [m], then hip-angle slack to both limits [rad].

        With ``objective.stability_margin``, the node's ``reach_slack`` (>= 0, rewarded)
        is kept beyond both circles as well.
        """
        rows = reach_rows(s, self.side, self.hip_angle, s.glob("r_min"), s.glob("r_max"))
        if "reach_slack" not in s.layout.stage:
            return rows
        slack = s.var("reach_slack")
        extra = ca.vertcat(slack, slack, *([0.0] * (len(rows.labels) - 2)))
        return NodeRows(rows.residual - extra, rows.labels, rows.lb, rows.ub, rows.unit)


def reach_rows(s: Symbols, side: Side, hip_angle: bool, r_min: ca.SX,
               r_max: ca.SX) -> NodeRows:
    """Rows keeping ``side``'s hip-to-ankle distance in [r_min, r_max] (and the hip angle).

    The ankle is the node's ``ankle_<side>`` parameter (the foothold in contact, the swing
    path in the air), the hip :func:`hip_position` plus the node's ``hip_correction_<side>``
    (0 unless the whole-body correction loop, ``optgait.correct``, put the model's own hip
    there); shared by the stance and the swing families.
    """
    hip = (hip_position(s.var("com"), side, s.glob("hip_offset"), s.glob("hip_half_width"))
           + s.par(f"hip_correction_{side.value}"))
    ankle = s.par(f"ankle_{side.value}")
    v = ankle - hip
    d = ca.sqrt(ca.sumsqr(v) + 1e-12)
    rows = [d - r_min, r_max - d]
    labels = [f"{side.value}_inner", f"{side.value}_outer"]
    if hip_angle:
        l1, l2 = s.glob("thigh"), s.glob("shank")
        cos_beta = (l1**2 + d**2 - l2**2) / (2 * l1 * d)
        sin_beta = ca.sqrt(ca.fmax(1.0 - cos_beta**2, 1e-12))
        theta = ca.atan2(v[0], -v[2]) + ca.atan2(sin_beta, cos_beta)
        rows += [theta - s.glob("hip_min"), s.glob("hip_max") - theta]
        labels += [f"{side.value}_hip_extension", f"{side.value}_hip_flexion"]
    n = len(rows)
    return NodeRows(ca.vertcat(*rows), tuple(labels), np.zeros(n), np.full(n, np.inf),
                    "m or rad")
