"""The solution format: named arrays every other tool reads (``solution.npz``).

Keep these names and shapes stable: whole-body verification, sweeps, figures and
benchmarks read them. Per-node arrays have N rows; booleans are booleans.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from optgait.nlp.build import Nlp
from optgait.nlp.solve import SolverResult
from optgait.problem import annulus

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Solution:
    """Gait trajectory on the time grid. Units: m, s, kg, m/s^2."""

    t: Array
    """(N,) node times [s]."""
    com: Array
    """(N, 3) CoM position [m]."""
    com_vel: Array
    """(N, 3) CoM velocity [m/s]."""
    com_acc: Array
    """(N, 3) CoM acceleration [m/s^2]."""
    com_jerk: Array
    """(N, 3) CoM jerk held over the interval that starts at each node [m/s^3]."""
    zmp: Array
    """(N, 2) ZMP on the ground [m]."""
    zmp_ref: Array
    """(N, 2) ZMP reference of the objective [m]."""
    ankle_left: Array
    """(N, 3) left ankle position [m]."""
    ankle_right: Array
    """(N, 3) right ankle position [m]."""
    contact_left: NDArray[np.bool_]
    """(N,) left foot on the ground."""
    contact_right: NDArray[np.bool_]
    """(N,) right foot on the ground."""
    hip_left: Array
    """(N, 3) left hip joint, the point the stability circle constrains [m]."""
    hip_right: Array
    """(N, 3) right hip joint [m]."""
    sole_left: Array
    """(M, 2) left sole polygon vertices relative to the ankle, counter-clockwise [m]."""
    sole_right: Array
    """(M, 2) right sole polygon vertices relative to the ankle [m]."""
    annulus: Array
    """(2,) [r_min, r_max] of the stability circle [m] (without the margin)."""
    hip_range: Array
    """(2,) hip flexion range [rad] (extension negative)."""
    leg_lengths: Array
    """(2,) thigh and shank lengths [m]."""
    load_left: Array
    """(N,) share of the weight on the left foot used by the ankle-torque proxy."""
    touchdown_left: NDArray[np.bool_]
    """(N,) nodes at which the left foot lands (first node of each later left foothold)."""
    touchdown_right: NDArray[np.bool_]
    """(N,) nodes at which the right foot lands."""
    height_shape: Array
    """(N,) 1 - cos(2 pi tau / T) of the vertical sinusoid (0 while standing)."""
    mass: float
    """Total mass [kg]."""
    gravity: float
    """Gravitational acceleration magnitude [m/s^2] (positive)."""
    mu: float
    """Friction coefficient."""
    com_height: float
    """c_z0: standing CoM height [m]."""
    D: float
    """Vertical CoM amplitude [m] (the optimised value when it is free)."""

    def save(self, path: str | Path) -> None:
        """Write an ``.npz`` readable with ``np.load(path, allow_pickle=False)``."""
        arrays = {f.name: np.asarray(getattr(self, f.name)) for f in fields(self)}
        np.savez_compressed(path, **arrays)  # type: ignore[arg-type]

    @staticmethod
    def load(path: str | Path) -> Solution:
        """Read a solution written by :meth:`save`."""
        with np.load(path, allow_pickle=False) as data:
            values: dict[str, Any] = {}
            for f in fields(Solution):
                value = data[f.name]
                values[f.name] = float(value) if value.ndim == 0 else value
        return Solution(**values)


def from_result(nlp: Nlp, result: SolverResult) -> Solution:
    """Solution arrays from the solver's decision vector and the problem's schedule."""
    layout, schedule, problem = nlp.layout, nlp.schedule, nlp.problem
    stage = layout.stage_matrix(result.w)
    com = stage[layout.stage["com"]].T.copy()
    robot = problem.robot
    shift_left = np.array([0.0, 0.5 * robot.hip_width, -robot.hip_offset])
    D = float(layout.global_var(result.w, "D")) if "D" in layout.globals else problem.gait.D
    node_par = layout.node_param_matrix(nlp.p_value)
    return Solution(
        t=schedule.t.copy(), com=com, com_vel=stage[layout.stage["com_vel"]].T.copy(),
        com_acc=stage[layout.stage["com_acc"]].T.copy(),
        com_jerk=stage[layout.stage["jerk"]].T.copy(),
        zmp=stage[layout.stage["zmp"]].T.copy(), zmp_ref=nlp.zmp_ref.copy(),
        ankle_left=schedule.ankle_left.copy(), ankle_right=schedule.ankle_right.copy(),
        contact_left=schedule.contact_left.copy(), contact_right=schedule.contact_right.copy(),
        hip_left=com + shift_left, hip_right=com + shift_left * np.array([1.0, -1.0, 1.0]),
        sole_left=schedule.sole_left.copy(), sole_right=schedule.sole_right.copy(),
        annulus=np.array(annulus(robot)),
        hip_range=np.radians([robot.hip_flexion_min, robot.hip_flexion_max]),
        leg_lengths=np.array([robot.thigh_length, robot.shank_length]),
        load_left=schedule.load_left.copy(),
        touchdown_left=schedule.touchdown_left.copy(),
        touchdown_right=schedule.touchdown_right.copy(),
        height_shape=node_par[layout.node_params["height_shape"]].ravel().copy(),
        mass=robot.mass, gravity=problem.environment.gravity,
        mu=problem.constraints.friction.mu, com_height=robot.com_height, D=D)
