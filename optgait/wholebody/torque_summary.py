"""Peaks of joint torques and sole forces, per joint and side, to compare motions.

Reads the arrays of ``wholebody.npz`` (``Verification.arrays()``,
``PlannedDynamics.arrays()``): ``t``, ``tau``, ``joint_names``, ``balance_joints``,
``contact_*`` and ``sole_forces_*``. Seed 002 names its joints by body (Table 1): the
spherical hips J2 and J5, the knees J3 and J6, the universal ankles J4 and J7; the model has
one revolute joint per degree of freedom, so a paper joint's torque is the norm of its
components (:data:`PAPER_JOINTS`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from optgait.wholebody.base import WholeBodyModel

Array = NDArray[np.float64]


class TorqueSummaryError(ValueError):
    """The arrays cannot be summarised: a joint or side missing, a foot never in contact."""


SIDES = ("left", "right")
PAPER_JOINTS: dict[str, tuple[str, ...]] = {"hip": ("hip_yaw", "hip_roll", "hip_pitch"),
                                             "knee": ("knee",),
                                             "ankle": ("ankle_pitch", "ankle_roll")}
"""Seed 002's leg joints (Table 1) by the model's one-DOF joints, without the side prefix."""


@dataclass(frozen=True)
class TorquePeaks:
    """Largest torques of one motion [N m]."""

    dof: dict[str, float]
    """Per model joint (``left_knee``, ``balance_pitch``, ...): the largest |tau|."""
    joint: dict[tuple[str, str], float]
    """Per (side, paper joint of :data:`PAPER_JOINTS`): the largest norm of its components."""
    joint_time: dict[tuple[str, str], float]
    """When each of :attr:`joint` occurs [s]."""
    stance: tuple[tuple[float, float, str, dict[str, float]], ...]
    """Per single-support phase: start and end [s], the stance side and the largest |tau|
    of each of its leg's joints (keys without the side prefix)."""

    def ranking(self) -> list[tuple[str, float]]:
        """The paper's leg joints by their larger side's peak, largest first."""
        peaks = {j: max(self.joint[s, j] for s in SIDES) for j in PAPER_JOINTS}
        return sorted(peaks.items(), key=lambda kv: -kv[1])

    def dof_ranking(self) -> list[tuple[str, float]]:
        """The model's leg joints (side prefix dropped) by their larger side's peak.

        A joint that only one side has (``left_toe`` without ``right_toe``) is ranked by
        that side's peak.
        """
        peaks: dict[str, float] = {}
        for name, value in self.dof.items():
            side, _, kind = name.partition("_")
            if side in SIDES and kind:
                peaks[kind] = max(peaks.get(kind, 0.0), value)
        return sorted(peaks.items(), key=lambda kv: -kv[1])

    def asymmetry(self, joint: str) -> float:
        """``(left - right) / max(left, right)`` of a paper joint's peaks (0: equal)."""
        if joint not in PAPER_JOINTS:
            raise TorqueSummaryError(f"no paper joint {joint!r}: one of "
                                     f"{', '.join(PAPER_JOINTS)}")
        left, right = self.joint["left", joint], self.joint["right", joint]
        top = max(left, right)
        return 0.0 if top == 0.0 else (left - right) / top

    def step_spread(self, dof: str) -> float:
        """Largest minus smallest stance-phase peak of a leg joint (no side prefix) [N m].

        0 when every step loads the joint alike, whichever leg stands.
        """
        missing = [side for _, _, side, peaks in self.stance if dof not in peaks]
        if missing:
            raise TorqueSummaryError(f"the {missing[0]} leg has no joint {dof!r} (names "
                                     "without the side prefix: knee, hip_pitch, ...)")
        values = [peaks[dof] for _, _, _, peaks in self.stance]
        return float(max(values) - min(values)) if values else 0.0


def _names(data: Mapping[str, np.ndarray], key: str) -> list[str]:
    return [str(x) for x in np.asarray(data[key]).ravel()]


def single_supports(contact_left: np.ndarray,
                    contact_right: np.ndarray) -> list[tuple[int, int, str]]:
    """``(first, last, side)`` sample indices of each single-support phase, in order."""
    left = np.asarray(contact_left, dtype=bool)
    single = left ^ np.asarray(contact_right, dtype=bool)
    out = []
    k, n = 0, len(single)
    while k < n:
        if not single[k]:
            k += 1
            continue
        start = k
        while k + 1 < n and single[k + 1] and left[k + 1] == left[start]:
            k += 1
        out.append((start, k, "left" if left[start] else "right"))
        k += 1
    return out


def torque_peaks(data: Mapping[str, np.ndarray]) -> TorquePeaks:
    """The peaks of :class:`TorquePeaks` from the arrays of a whole-body motion."""
    names = _names(data, "joint_names")
    tau = np.asarray(data["tau"], dtype=float)[:, 6:]
    if tau.shape[1] != len(names):
        raise TorqueSummaryError(f"tau has {tau.shape[1]} joint columns but joint_names names "
                                 f"{len(names)}")
    col = {name: i for i, name in enumerate(names)}
    missing = [f"{side}_{p}" for side in SIDES for parts in PAPER_JOINTS.values()
               for p in parts if f"{side}_{p}" not in col]
    if missing:
        raise TorqueSummaryError(f"joint_names lacks {', '.join(missing)}: the peaks need a "
                                 "biped with hip yaw, roll, pitch, knee, ankle pitch and roll "
                                 "on each side")
    dof = {name: float(np.abs(tau[:, i]).max()) for name, i in col.items()}
    t = np.asarray(data["t"], dtype=float)
    joint, joint_time = {}, {}
    for side in SIDES:
        for j, parts in PAPER_JOINTS.items():
            norm = np.linalg.norm(tau[:, [col[f"{side}_{p}"] for p in parts]], axis=1)
            k = int(np.argmax(norm))
            joint[side, j], joint_time[side, j] = float(norm[k]), float(t[k])
    stance = []
    for first, last, side in single_supports(data["contact_left"], data["contact_right"]):
        part = np.abs(tau[first:last + 1])
        peaks = {name.split("_", 1)[1]: float(part[:, i].max()) for name, i in col.items()
                 if name.startswith(side + "_")}
        stance.append((float(t[first]), float(t[last]), side, peaks))
    return TorquePeaks(dof=dof, joint=joint, joint_time=joint_time, stance=tuple(stance))


def sole_force_peaks(data: Mapping[str, np.ndarray]) -> dict[tuple[str, str], tuple[float,
                                                                                     float]]:
    """Per (side, sole point): the smallest and largest normal force while in contact [N].

    Raises :class:`TorqueSummaryError` when a foot is never in contact (no range to give).
    """
    points = _names(data, "sole_point_names")
    out = {}
    for side in SIDES:
        on = np.asarray(data[f"contact_{side}"], dtype=bool)
        if not on.any():
            raise TorqueSummaryError(f"the {side} foot is never in contact (contact_{side} "
                                     "is all false): it has no normal-force range")
        forces = np.asarray(data[f"sole_forces_{side}"], dtype=float)[on]
        for j, point in enumerate(points):
            out[side, point] = (float(forces[:, j].min()), float(forces[:, j].max()))
    return out


LEVER_DOFS = {"hip_pitch": 0, "knee": 0, "ankle_pitch": 0, "hip_roll": 1, "ankle_roll": 1}
"""Leg joints and the ground axis (0: x, 1: y) along which a vertical force's lever is
measured: pitch joints turn about y, so a vertical force's moment arm is its distance in x."""


@dataclass(frozen=True)
class Lever:
    """A stance-leg joint's moment arm to the ground reaction over single support."""

    arm: float
    """Median distance [m] along x (pitch joints) or y (roll joints) from the joint to the
    centre of pressure of the stance foot (the ZMP in single support)."""
    force: float
    """Median normal force of the ground [N]."""
    torque: float
    """Median |tau| of the joint [N m]."""

    @property
    def estimate(self) -> float:
        """``force * arm`` [N m]: the torque if the ground's vertical force alone loaded it.

        The legs' own weight and inertia and the tangential force are left out.
        """
        return self.force * self.arm


def stance_levers(wb: WholeBodyModel, data: Mapping[str, np.ndarray]) -> dict[str, Lever]:
    """The moment arms of :data:`LEVER_DOFS` of the stance leg over every single support.

    ``data``: the arrays of a whole-body motion of ``wb`` (``q``, ``tau``, ``joint_names``,
    ``zmp_wholebody``, ``wrench_total``, ``contact_*``). A joint's position is its origin
    (Pinocchio forward kinematics).
    """
    import pinocchio as pin

    model = wb.model
    mdata = model.createData()
    names = _names(data, "joint_names")
    missing = [f"{side}_{dof}" for side in SIDES for dof in LEVER_DOFS
               if f"{side}_{dof}" not in names or not model.existJointName(f"{side}_{dof}")]
    if missing:
        raise TorqueSummaryError(f"{wb.name} or joint_names lacks the joints {', '.join(missing)}")
    tau = np.asarray(data["tau"], dtype=float)[:, 6:]
    q = np.asarray(data["q"], dtype=float)
    zmp = np.asarray(data["zmp_wholebody"], dtype=float)
    fz = np.asarray(data["wrench_total"], dtype=float)[:, 2]
    arms: dict[str, list[float]] = {k: [] for k in LEVER_DOFS}
    torques: dict[str, list[float]] = {k: [] for k in LEVER_DOFS}
    forces: list[float] = []
    for first, last, side in single_supports(data["contact_left"], data["contact_right"]):
        for k in range(first, last + 1):
            pin.forwardKinematics(model, mdata, q[k])
            forces.append(float(fz[k]))
            for dof, axis in LEVER_DOFS.items():
                joint = f"{side}_{dof}"
                origin = mdata.oMi[model.getJointId(joint)].translation
                arms[dof].append(abs(float(origin[axis] - zmp[k, axis])))
                torques[dof].append(abs(float(tau[k, names.index(joint)])))
    if not forces:
        raise TorqueSummaryError("the motion has no single support")
    return {dof: Lever(float(np.median(arms[dof])), float(np.median(forces)),
                       float(np.median(torques[dof]))) for dof in LEVER_DOFS}
