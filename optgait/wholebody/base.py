"""What the verification needs of a whole-body model: a Pinocchio model and named frames.

Every model, whether built from a seed paper's tables or loaded from a URDF file, is handed
to the IK, the inverse dynamics and the checks as a :class:`WholeBodyModel`.  Conventions:

- world frame x forward, y left, z up; the root joint is a free flyer (``nq = 7 + n``,
  ``nv = 6 + n``), in Pinocchio's ordering (position, then quaternion x, y, z, w);
- joint position limits and torque limits are the model's own ``lowerPositionLimit``,
  ``upperPositionLimit`` and ``effortLimit`` (the free flyer's entries are unbounded);
- each ankle frame sits at the ankle joint centre and, in ``q_neutral``, is aligned with the
  world axes, so the sole plane is ``z = -foot.ankle_height`` in it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin


@dataclass(frozen=True, eq=False)
class WholeBodyModel:
    """A biped's whole-body model with the frames and sole points the verification uses."""

    name: str
    """Short identifier, e.g. ``seed002_biped14``."""
    model: pin.Model
    """The Pinocchio model, free-flyer root first."""
    urdf: str
    """URDF text that loads into exactly this model (with a free-flyer root joint added)."""
    left_ankle: str
    """Name of the left ankle frame."""
    right_ankle: str
    """Name of the right ankle frame."""
    left_hip: str
    """Name of the left hip frame (the hip joint centre)."""
    right_hip: str
    """Name of the right hip frame."""
    trunk: str
    """Name of the frame whose orientation the IK holds (pelvis or trunk)."""
    sole_left: np.ndarray
    """(k, 3) contact points of the left sole in the left ankle frame [m]."""
    sole_right: np.ndarray
    """(k, 3) contact points of the right sole in the right ankle frame [m]."""
    sole_point_names: tuple[str, ...]
    """Names of the k sole points, e.g. ``("A", "B", "C")`` for seed 002."""
    q_neutral: np.ndarray
    """A standing configuration (nq,), knees slightly flexed, feet flat on z = 0."""
    balance_joints: tuple[str, ...] = ()
    """Joints of a balance weight (seed 002), reported apart from the legs."""
    description: str = ""
    """Where the numbers come from, and what was assumed."""
    notes: tuple[str, ...] = field(default=())
    """Deviations from the source worth telling a user (shown in reports)."""

    @property
    def mass(self) -> float:
        """Total mass [kg]."""
        return float(sum(inertia.mass for inertia in self.model.inertias))
