"""The whole-body verdict on a planned gait: IK, inverse dynamics, contact forces, checks.

``verify(problem, solution)`` drives the problem's whole-body model through the planned CoM
and ankle trajectories (:mod:`optgait.wholebody.ik`), computes the joint torques and the
contact wrenches the motion needs (:mod:`optgait.wholebody.dynamics`) and judges them:

=================================  ==============================================  ==========
check (``checks`` key)             what                                            verified if
=================================  ==============================================  ==========
``zmp_distance_max_m``             whole-body ZMP vs the planned ZMP (the          (reported)
                                   point-mass ZMP plus the correction loop's
                                   ``Solution.zmp_correction``)
``zmp_pointmass_distance_max_m``   whole-body ZMP vs the point-mass ZMP            (reported)
``zmp_margin_min_m``               whole-body ZMP inside the support polygon       >= 0
``friction_usage_max``             largest ``|F_t| / (mu F_n)`` of a loaded foot   <= 1
                                   (in double support the least any split has)
``sole_normal_force_min_N``        smallest normal force at a sole point           >= -tol
``torque_max_Nm``                  largest joint torque                            (reported)
``torque_limit_ratio_max``         largest ``|tau| / effortLimit``                 <= 1
``joint_range_violation_max_rad``  largest excursion outside a joint range         <= tol
``ik_residual_max_m``              largest CoM or ankle position residual          <= tol
``com_deviation_horizontal_max_m`` largest horizontal distance of the whole-body   <= bound
                                   CoM from the planned CoM
``com_deviation_vertical_max_m``   largest vertical distance of the whole-body     <= bound
                                   CoM from the planned CoM (a balance weight
                                   lets the height drift)
``ik_rotation_residual_max_rad``   largest ankle or trunk orientation residual     <= tol
``ik_failed_samples``              samples where the IK did not converge           0
``split_failed_samples``           double-support samples with no split whose      0
                                   centres of pressure are inside both soles
``unloaded_samples``               samples whose total normal force is <= 0        0
``base_wrench_residual``           largest free-flyer entry of ``tau`` (the split  (reported)
                                   adding up to the total; round-off when it does)
=================================  ==============================================  ==========

The model's gravity is the problem's (``Solution.gravity``), whatever the model file says.

Velocities and accelerations are second-order finite differences of the IK's joint
trajectory (see :mod:`optgait.wholebody.ik`), so a finer grid (:func:`refine`) gives more
accurate inertial forces; samples where the IK failed carry the jumps of its joint
trajectory into the forces, which is why the first IK failure is reported with the rest.

The planned gait is a point-mass model; the whole-body ZMP also counts the rotational
inertia of the links (the rate of change of the centroidal angular momentum), so the ZMP
distance measures how far the point-mass plan can be trusted for this robot.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from optgait.fmt import number
from optgait.geometry import distance_inside, halfplanes, support_runs
from optgait.problem import GaitProblem
from optgait.solution import Solution, nominal_hip_shift
from optgait.wholebody.base import WholeBodyModel
from optgait.wholebody.dynamics import (
    ContactForces,
    ContactSettings,
    contact_forces,
    generalized_forces,
    joint_torques,
)
from optgait.wholebody.ik import IkResult, IkSettings, IkTargets, solve_ik
from optgait.wholebody.kinematics import (
    TrajectoryPoses,
    batch_kinematics,
    blocks,
    trajectory_poses,
)

Array = NDArray[np.float64]

WHOLEBODY_NPZ = "wholebody.npz"
"""File name of the whole-body arrays in an output directory."""


@dataclass(frozen=True)
class Tolerances:
    """Limits of the verdict (see the module table)."""

    zmp_distance_m: float | None = None
    """Largest distance of the whole-body ZMP from the planned one [m]; ``None`` (the
    default) reports the distance without judging it.  The distance measures the
    point-mass plan's fidelity (it grows with the links' rotational inertia, e.g. heavy
    swinging legs); whether the robot can make the motion is decided by the whole-body ZMP
    staying inside the support polygon, which ``zmp_margin_m`` judges."""
    zmp_margin_m: float = 0.0
    """Smallest margin of the whole-body ZMP inside the support polygon [m]."""
    friction_usage: float = 1.0
    """Largest friction usage ``|F_t| / (mu F_n)``."""
    sole_normal_force_N: float = 1e-6
    """A sole-point normal force below ``-sole_normal_force_N`` needs the ground to pull [N]."""
    torque_limit_ratio: float = 1.0
    """Largest ratio of a joint torque to its limit."""
    joint_range_rad: float = 1e-9
    """Largest excursion outside a joint's range [rad]."""
    ik_residual_m: float = 1e-6
    """Largest IK position residual [m]."""
    ik_rotation_rad: float = 1e-6
    """Largest IK orientation residual [rad]."""
    com_deviation_m: float = 0.01
    """Largest horizontal or vertical distance of the whole-body CoM from the planned one
    [m] (``wholebody.com_deviation`` of the problem by default)."""


@dataclass(frozen=True, eq=False)
class Verification:
    """The verdict, its reasons and numbers, and the whole-body trajectories behind them."""

    verdict: str
    """``"verified"`` or ``"not verified"``."""
    reasons: list[str]
    """Why not (empty when verified): each names the check, its value, the limit and when."""
    checks: dict[str, float]
    """The check numbers (keys in the module table)."""
    model: WholeBodyModel
    """The whole-body model used."""
    t: Array
    """(N,) sample times [s]."""
    ik: IkResult
    """Joint trajectory and IK diagnostics."""
    tau: Array
    """(N, nv) generalized forces with the contact forces applied; the free-flyer rows are
    zero up to round-off, the others are the joint torques [N m]."""
    contact: ContactForces
    """Contact wrenches and sole-point forces."""
    zmp_planned: Array
    """(N, 2) the planned ZMP [m]."""
    contact_left: NDArray[np.bool_]
    """(N,) left foot on the ground."""
    contact_right: NDArray[np.bool_]
    """(N,) right foot on the ground."""
    mu: float
    """Friction coefficient used."""
    com_planned: Array = field(default_factory=lambda: np.zeros((0, 3)))
    """(N, 3) the planned CoM [m]."""
    ankle_left_planned: Array = field(default_factory=lambda: np.zeros((0, 3)))
    """(N, 3) the planned left ankle [m]: with the soles, the support polygon of the figures."""
    ankle_right_planned: Array = field(default_factory=lambda: np.zeros((0, 3)))
    """(N, 3) the planned right ankle [m]."""
    pitch_left_planned: Array = field(default_factory=lambda: np.zeros(0))
    """(N,) the left foot pitch the IK tracked [rad], heel up positive (rolling feet)."""
    pitch_right_planned: Array = field(default_factory=lambda: np.zeros(0))
    """(N,) the right foot pitch the IK tracked [rad]."""
    stick_index: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, np.int64))
    """(S,) samples of the stick-diagram snapshots."""
    stick_points: Array = field(default_factory=lambda: np.zeros((0, 0, 3)))
    """(S, P, 3) joint origins, then the left and the right sole points, at those samples."""
    stick_parents: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, np.int64))
    """(P,) index of each stick point's parent point (-1: none)."""
    tolerances: Tolerances = field(default_factory=Tolerances)
    """The limits applied."""
    notes: list[str] = field(default_factory=list)
    """What the verification assumed (e.g. flat feet), for the report."""
    timing: dict[str, float] = field(default_factory=dict)
    """Wall time of each stage [s]: ``ik_s``, ``dynamics_s``, ``checks_s``."""
    violated: list[tuple[str, float]] = field(default_factory=list)
    """The check (a ``checks`` key) and the time [s] of each of ``reasons``."""
    hips: tuple[Array, Array] | None = None
    """(N, 3) each: the model's left and right hip frames at ``q`` [m] (what the correction
    loop compares with the NLP's hips), where the verification placed them (not saved)."""

    @property
    def ok(self) -> bool:
        """The verdict is ``verified``."""
        return self.verdict == "verified"

    @property
    def q(self) -> Array:
        """(N, nq) configurations."""
        return self.ik.q

    def torque_names(self) -> list[str]:
        """Names of the actuated velocity coordinates, in ``tau[:, 6:]`` order."""
        return joint_velocity_names(self.model.model)[6:]

    def torques(self, *names: str) -> Array:
        """(N, k) the torques of the named joints [N m], e.g. ``torques("left_knee")``.

        ``tau``'s first six columns are the free flyer's (zero up to round-off); this
        reads past them, by name.
        """
        order = self.torque_names()
        missing = [name for name in names if name not in order]
        if missing:
            raise KeyError(f"no joint {missing[0]!r}; the model's: {', '.join(order)}")
        return self.tau[:, [6 + order.index(name) for name in names]]

    def summary(self) -> str:
        """A few lines for the terminal."""
        c, tol = self.checks, self.tolerances
        # Each number as its limit needs: 100.4 %, not 100 %, for a usage above the limit.
        margin = number(1e3 * c["zmp_margin_min_m"], 1, least=1e3 * tol.zmp_margin_m)
        usage = number(100 * c["friction_usage_max"], 0, most=100 * tol.friction_usage)
        force = number(c["sole_normal_force_min_N"], 1, least=-tol.sole_normal_force_N)
        ratio = number(100 * c["torque_limit_ratio_max"], 0, most=100 * tol.torque_limit_ratio)
        residual = number(c["ik_residual_max_m"], 2, "g", most=tol.ik_residual_m)
        lines = [
            f"  whole body {self.verdict} with {self.model.name} ({len(self.t)} samples, "
            f"{sum(self.timing.values()):.2f} s)",
            f"  ZMP       whole body {number(1e3 * c['zmp_distance_max_m'], 1)} mm from the "
            f"plan at most, margin {margin} mm; friction usage {usage} %; sole force min "
            f"{force} N",
            f"  CoM       whole body {number(1e3 * c['com_deviation_horizontal_max_m'], 1)} mm "
            f"(horizontal), {number(1e3 * c['com_deviation_vertical_max_m'], 1)} mm (vertical) "
            f"from the plan at most",
            f"  joints    torque max {number(c['torque_max_Nm'], 1)} N m ({ratio} % of its "
            f"limit), IK residual {residual} m",
        ]
        lines += [f"  not met   {reason}" for reason in self.reasons]
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """The ``verification`` section of ``report.json``."""
        return {
            "verdict": self.verdict,
            "ok": self.ok,
            "reasons": list(self.reasons),
            "violated": [{"check": key, "t": t} for key, t in self.violated],
            "checks": dict(self.checks),
            "model": self.model.name,
            "model_notes": list(self.model.notes),
            "notes": list(self.notes),
            "samples": len(self.t),
            "tolerances": asdict(self.tolerances),
            "timing": dict(self.timing),
        }

    def arrays(self) -> dict[str, Array]:
        """The arrays of ``wholebody.npz`` (without ``urdf``)."""
        return {
            "t": self.t, "q": self.ik.q, "v": self.ik.v, "a": self.ik.a, "tau": self.tau,
            "wrench_left": self.contact.left, "wrench_right": self.contact.right,
            "wrench_total": self.contact.total, "zmp_wholebody": self.contact.zmp,
            "zmp_planned": self.zmp_planned, "contact_left": self.contact_left,
            "contact_right": self.contact_right, "sole_forces_left": self.contact.sole_left,
            "sole_forces_right": self.contact.sole_right,
            "sole_points_left": self.model.sole_left, "sole_points_right": self.model.sole_right,
            "sole_point_names": np.array(self.model.sole_point_names),
            "joint_names": np.array(self.torque_names()),
            "balance_joints": np.array(self.model.balance_joints, dtype=str),
            "ik_converged": self.ik.converged, "ik_residual": self.ik.task_residual,
            "split_ok": self.contact.split_ok, "mu": np.array(self.mu),
            "effort_limit": np.asarray(self.model.model.effortLimit, dtype=float),
            "com_planned": self.com_planned, "ankle_left_planned": self.ankle_left_planned,
            "ankle_right_planned": self.ankle_right_planned,
            "pitch_left_planned": self.pitch_left_planned,
            "pitch_right_planned": self.pitch_right_planned, "stick_index": self.stick_index,
            "stick_points": self.stick_points, "stick_parents": self.stick_parents,
        }

    def save(self, directory: str | Path) -> Path:
        """Write ``wholebody.npz`` and the model's URDF into ``directory``.

        ``wholebody.npz`` (readable with ``allow_pickle=False``) holds :meth:`arrays` and
        ``urdf``, the URDF file's path relative to ``directory``.  Returns the npz path.
        """
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        urdf_name = f"{self.model.name}.urdf"
        (directory / urdf_name).write_text(self.model.urdf, encoding="utf-8")
        path = directory / WHOLEBODY_NPZ
        arrays: dict[str, Any] = {"urdf": np.array(urdf_name), **self.arrays()}
        # not compressed: deflate made the file a quarter smaller at ten times the time
        np.savez(path, **arrays)
        return path


def save_verification(verification: Verification, directory: str | Path,
                      figures: bool = True) -> dict[str, Any]:
    """Write ``wholebody.npz``, the URDF and (optionally) the figures into ``directory``.

    The figures go to ``directory/figures/wholebody/``.  Returns the ``verification``
    section of ``report.json``, with ``wholebody`` (the npz path), ``urdf`` and ``figures``
    relative to ``directory``.
    """
    directory = Path(directory)
    npz = verification.save(directory)
    section = verification.to_dict()
    section["wholebody"] = npz.name
    section["urdf"] = f"{verification.model.name}.urdf"
    if figures:
        from optgait.plot.wholebody import wholebody_figures

        drawn = wholebody_figures(verification.arrays(), directory / "figures" / "wholebody")
        section["figures"] = {k: f"figures/{v}" for k, v in drawn.items()}
    return section


def joint_velocity_names(model: pin.Model) -> list[str]:
    """A name for every velocity coordinate: the free flyer's six, then one per joint dof."""
    names = ["base_vx", "base_vy", "base_vz", "base_wx", "base_wy", "base_wz"]
    for j in range(2, model.njoints):
        joint = model.joints[j]
        name = model.names[j]
        names += [name] if joint.nv == 1 else [f"{name}_{i}" for i in range(joint.nv)]
    return names


def targets_from_solution(problem: GaitProblem,
                          solution: Solution) -> tuple[IkTargets, list[str]]:
    """IK targets (the planned CoM, ankles and foot pitch) and notes on what was assumed.

    A plan with rolling feet (``gait.heel_toe``) gives the pitch of every sample, in contact
    and in swing. Otherwise the feet are flat in contact, and with the seed 001 human-like
    ZMP reference the swing-ankle pitch of ``optgait.patterns.ankle.ankle_trajectory`` is
    used while the foot swings, provided it is flat (below 1e-3 rad) where the swing meets
    the plan's flat-footed contacts; otherwise (a toe-off or heel-strike angle at lift-off
    or touch-down, which flat-foot contacts cannot carry) the feet are kept flat and a note
    says so.
    """
    n = len(solution.t)
    pitch_left = np.zeros(n)
    pitch_right = np.zeros(n)
    notes: list[str] = []
    if np.any(solution.pitch_left != 0.0) or np.any(solution.pitch_right != 0.0):
        pitch_left = np.asarray(solution.pitch_left, dtype=float)
        pitch_right = np.asarray(solution.pitch_right, dtype=float)
        notes.append("rolling feet: the plan's foot pitch (toe-off and heel strike on the "
                     "toe and heel edges)")
    elif problem.objective.zmp_reference.value == "human_like":
        from optgait.patterns.ankle import ankle_trajectory

        ankle = ankle_trajectory(problem, solution.t)
        worst = 0.0
        pitches = []
        for contact, pitch in ((solution.contact_left, ankle.pitch_left),
                               (solution.contact_right, ankle.pitch_right)):
            swing = ~np.asarray(contact, dtype=bool)
            edges = swing & ~(np.roll(swing, 1) & np.roll(swing, -1))
            worst = max(worst, float(np.max(np.abs(np.asarray(pitch)[edges]), initial=0.0)))
            pitches.append(np.where(swing, pitch, 0.0))
        if worst <= 1e-3:
            pitch_left, pitch_right = pitches
            notes.append("swing-ankle pitch of the seed 001 human-like pattern")
        else:
            notes.append(f"feet kept flat: the human-like swing ankle is pitched "
                         f"{np.degrees(worst):.1f} deg at lift-off or touch-down, which the "
                         "plan's flat-foot contacts cannot carry (gait.heel_toe rolls them)")
    targets = IkTargets(t=solution.t, com=solution.com, ankle_left=solution.ankle_left,
                        ankle_right=solution.ankle_right, pitch_left=pitch_left,
                        pitch_right=pitch_right)
    return targets, notes


def verify(problem: GaitProblem, solution: Solution, model: WholeBodyModel | None = None,
           tolerances: Tolerances | None = None,
           ik_settings: IkSettings | None = None,
           q_guess: Array | None = None) -> Verification:
    """Verify ``solution`` of ``problem`` with a whole-body model.

    Parameters
    ----------
    problem
        The gait problem (friction coefficient, the whole-body model it names).
    solution
        The planned gait (CoM, ankles, contacts, ZMP, soles).
    model
        Whole-body model (default ``optgait.wholebody.models.model_for(problem)``).
    tolerances
        Limits of the verdict (default :class:`Tolerances`).
    ik_settings
        IK tolerances and iterations (default :class:`~optgait.wholebody.ik.IkSettings`).
    q_guess
        (N, nq) a joint trajectory near the answer (the previous iteration's of the
        correction loop), the IK's initial guess at every sample.

    Returns
    -------
    Verification
        Never raises on a failed check; the verdict and reasons say what failed.

    """
    if model is None:
        from optgait.wholebody.models import model_for

        model = model_for(problem)
    tol = tolerances or Tolerances(com_deviation_m=problem.wholebody.com_deviation)
    timing: dict[str, float] = {}
    start = time.perf_counter()
    targets, notes = targets_from_solution(problem, solution)
    ik = solve_ik(model, targets, ik_settings, q_guess=q_guess)
    timing["ik_s"] = time.perf_counter() - start
    start = time.perf_counter()
    rnea = generalized_forces(with_gravity(model.model, solution.gravity), ik.q, ik.v, ik.a)
    settings = ContactSettings(mu=solution.mu)
    forces = contact_forces(model, ik.q, rnea, solution.ankle_left, solution.ankle_right,
                            solution.contact_left, solution.contact_right, settings,
                            targets.pitch_left, targets.pitch_right)
    frames = [model.model.getFrameId(name) for name in (model.left_ankle, model.right_ankle,
                                                         model.left_hip, model.right_hip)]
    poses = trajectory_poses(model.model, frames, ik.q)  # once, for the torques, CoM and hips
    tau = joint_torques(model, ik.q, rnea, forces.left, forces.right, poses)
    timing["dynamics_s"] = time.perf_counter() - start
    start = time.perf_counter()
    checks, reasons, violated = _checks(model, solution, ik, tau, forces, tol, poses)
    timing["checks_s"] = time.perf_counter() - start
    stick_index = np.linspace(0, len(solution.t) - 1, 41).round().astype(np.int64)
    stick_index = stick_index[np.r_[True, stick_index[1:] != stick_index[:-1]]]  # increasing
    stick_points, stick_parents = stick_diagram(model, ik.q[stick_index])
    return Verification(
        com_planned=np.asarray(solution.com, dtype=float), stick_index=stick_index, notes=notes,
        ankle_left_planned=np.asarray(solution.ankle_left, dtype=float),
        ankle_right_planned=np.asarray(solution.ankle_right, dtype=float),
        pitch_left_planned=np.asarray(targets.pitch_left, dtype=float),
        pitch_right_planned=np.asarray(targets.pitch_right, dtype=float),
        stick_points=stick_points, stick_parents=stick_parents,
        verdict="verified" if not reasons else "not verified", reasons=reasons,
        violated=violated,
        checks=checks, model=model, t=np.asarray(solution.t, dtype=float), ik=ik, tau=tau,
        contact=forces, zmp_planned=np.asarray(solution.zmp + solution.zmp_correction,
                                                dtype=float),
        contact_left=np.asarray(solution.contact_left, dtype=bool),
        contact_right=np.asarray(solution.contact_right, dtype=bool), mu=solution.mu,
        tolerances=tol, timing=timing,
        hips=None if poses is None else (poses.frame_position(frames[2]),
                                         poses.frame_position(frames[3])))


def with_gravity(model: pin.Model, gravity: float) -> pin.Model:
    """``model`` itself when its gravity is (0, 0, -``gravity``), else a copy with that."""
    target = np.array([0.0, 0.0, -float(gravity)])
    if np.array_equal(np.asarray(model.gravity.linear), target):
        return model
    copy = pin.Model(model)
    copy.gravity.linear = target
    return copy


def com_trajectory(model: pin.Model, q: Array, poses: TrajectoryPoses | None = None) -> Array:
    """Whole-body CoM (N, 3) of configurations ``q`` (N, nq) [m].

    ``poses``: the kinematics of ``q``, where the caller has them (default: evaluated here).
    """
    if poses is None:
        poses = trajectory_poses(model, (), q)
    if poses is not None:
        return poses.com()
    data = model.createData()
    return np.array([pin.centerOfMass(model, data, qk) for qk in q])


def hip_trajectories(wb: WholeBodyModel, q: Array) -> tuple[Array, Array]:
    """The model's left and right hip frames (N, 3) at configurations ``q`` (N, nq) [m]."""
    model = wb.model
    frames = (model.getFrameId(wb.left_hip), model.getFrameId(wb.right_hip))
    batch = batch_kinematics(model, frames)
    out = np.empty((2, len(q), 3))
    if batch is not None:
        for block in blocks(len(q)):
            poses = batch.poses(np.asarray(q[block], dtype=float))
            out[0, block], out[1, block] = (poses.frame_position[f] for f in frames)
        return out[0], out[1]
    data = model.createData()
    for k, qk in enumerate(q):
        pin.forwardKinematics(model, data, qk)
        for i, frame in enumerate(frames):
            out[i, k] = pin.updateFramePlacement(model, data, frame).translation
    return out[0], out[1]


def refine(problem: GaitProblem, solution: Solution, dt: float) -> tuple[GaitProblem, Solution]:
    """The problem and its planned gait on a finer grid of step ``dt`` [s].

    Between the NLP's nodes the CoM is the cubic its states and jerk define (exact: the jerk
    is held over each interval); the ankles, pitch, contacts and load share are the schedule's
    on the fine grid; the planned ZMP is the point-mass ZMP of that CoM,
    ``p = c_xy - c_z c''_xy / (g + c''_z)``.  The NLP grid step must be a multiple of ``dt``
    (with free timing, the fine grid has each phase's nominal count at ``dt`` on the chosen
    durations).
    """
    import dataclasses

    from optgait.schedule import build_schedule

    coarse_dt = float(solution.t[1] - solution.t[0])
    ratio = coarse_dt / dt
    timed = problem.gait.timing.optimise  # each phase its own step: the fine grid per phase
    if dt <= 0.0 or (not timed and abs(ratio - round(ratio)) > 1e-6):
        raise ValueError(f"the NLP grid step {coarse_dt:g} s is not a multiple of {dt:g} s")
    fine = problem.replace({"discretisation.dt": dt})
    # the solution's own footholds (chosen ones with gait.footsteps.optimise) and timing
    schedule = build_schedule(fine, solution.footholds if len(solution.footholds) else None,
                              solution.phase_durations if timed else None)
    t = schedule.t
    k = np.minimum(np.searchsorted(solution.t, t, side="right") - 1, len(solution.t) - 2)
    tau = (t - solution.t[k])[:, None]
    c0, v0, a0, j0 = (solution.com[k], solution.com_vel[k], solution.com_acc[k],
                      solution.com_jerk[k])
    com = c0 + v0 * tau + a0 * tau**2 / 2 + j0 * tau**3 / 6
    vel = v0 + a0 * tau + j0 * tau**2 / 2
    acc = a0 + j0 * tau
    g = solution.gravity
    zmp = com[:, :2] - com[:, 2:3] * acc[:, :2] / (g + acc[:, 2:3])
    shift = nominal_hip_shift(problem)
    mirror = np.array([1.0, -1.0, 1.0])

    def fine_grid(values: Array) -> Array:  # a per-node correction, linear between nodes
        return np.column_stack([np.interp(t, solution.t, v) for v in values.T])

    hip_left = com + shift + fine_grid(solution.hip_left - solution.com - shift)
    hip_right = com + shift * mirror + fine_grid(solution.hip_right - solution.com
                                                 - shift * mirror)
    zmp_ref = np.column_stack([np.interp(t, solution.t, solution.zmp_ref[:, i])
                               for i in range(2)])
    shape = np.interp(t, solution.t, solution.height_shape)
    return fine, dataclasses.replace(
        solution, t=t, com=com, com_vel=vel, com_acc=acc, com_jerk=j0.copy(), zmp=zmp,
        zmp_ref=zmp_ref, ankle_left=schedule.ankle_left, ankle_right=schedule.ankle_right,
        pitch_left=schedule.pitch_left, pitch_right=schedule.pitch_right,
        contact_left=schedule.contact_left, contact_right=schedule.contact_right,
        hip_left=hip_left, hip_right=hip_right, load_left=schedule.load_left,
        zmp_correction=fine_grid(solution.zmp_correction),
        touchdown_left=schedule.touchdown_left, touchdown_right=schedule.touchdown_right,
        height_shape=shape)


def stick_diagram(wb: WholeBodyModel, q: Array) -> tuple[Array, NDArray[np.int64]]:
    """Points of a stick diagram at configurations ``q`` (S, nq) and each point's parent.

    Points: the origins of the joints after the free flyer (parent: the parent joint; the
    free flyer's children hang from the first point, the base origin), then the sole points
    of each foot (parent: the ankle frame's joint).
    """
    model = wb.model
    data = model.createData()
    joints = list(range(1, model.njoints))
    index = {j: i for i, j in enumerate(joints)}
    parents = [index.get(int(model.parents[j]), -1) for j in joints]
    for frame, sole in ((wb.left_ankle, wb.sole_left), (wb.right_ankle, wb.sole_right)):
        parent = int(model.frames[model.getFrameId(frame)].parentJoint)
        parents += [index[parent]] * len(sole)
    points = np.empty((len(q), len(parents), 3))
    for s, qs in enumerate(q):
        pin.framesForwardKinematics(model, data, qs)
        row = [data.oMi[j].translation for j in joints]
        for frame, sole in ((wb.left_ankle, wb.sole_left), (wb.right_ankle, wb.sole_right)):
            placement = data.oMf[model.getFrameId(frame)]
            row += [placement.act(np.asarray(p, dtype=float)) for p in sole]
        points[s] = np.array(row)
    return points, np.array(parents, dtype=np.int64)


def support_margin(solution: Solution, points: Array) -> Array:
    """Signed distance (N,) of ``points`` (N, 2) inside each sample's support polygon [m].

    The polygon of the sole points on the ground (a rolling foot's edge), one per run of
    samples with the same points down (``optgait.geometry.support_runs``).
    """
    out = np.empty(len(points))
    for first, last, vertices in support_runs([solution.contact_left, solution.contact_right],
                                              solution.foot_points()):
        a, b = halfplanes(vertices)
        out[first:last] = distance_inside(points[first:last], a, b)
    return out


def _checks(model: WholeBodyModel, solution: Solution, ik: IkResult, tau: Array,
            forces: ContactForces, tol: Tolerances, poses: TrajectoryPoses | None
            ) -> tuple[dict[str, float], list[str], list[tuple[str, float]]]:
    t = solution.t
    reasons: list[str] = []
    violated: list[tuple[str, float]] = []  # (check, time) of each reason
    checks: dict[str, float] = {}

    def at(worst: int) -> str:
        return f"t = {t[worst]:.3f} s"

    # ZMP: distance from the plan, margin in the support polygon (loaded samples only)
    loaded = np.isfinite(forces.zmp).all(axis=1)
    checks["unloaded_samples"] = float(np.sum(~loaded))
    if not loaded.all():
        k = int(np.flatnonzero(~loaded)[0])
        reasons.append(f"{int(np.sum(~loaded))} samples need a total normal force <= 0 (the "
                       f"feet would have to pull), first at {at(k)}")
        violated.append(("unloaded_samples", float(t[k])))
    planned = solution.zmp + solution.zmp_correction
    dist = np.where(loaded, np.linalg.norm(np.nan_to_num(forces.zmp) - planned, axis=1),
                    -np.inf)
    pointmass = np.where(loaded, np.linalg.norm(np.nan_to_num(forces.zmp) - solution.zmp,
                                                axis=1), -np.inf)
    checks["zmp_pointmass_distance_max_m"] = (float(pointmass.max()) if loaded.any()
                                              else float("nan"))
    k = int(np.argmax(dist))
    checks["zmp_distance_max_m"] = float(dist[k]) if loaded.any() else float("nan")
    if tol.zmp_distance_m is not None and dist[k] > tol.zmp_distance_m:
        reasons.append(f"whole-body ZMP {number(1e3 * dist[k], 1, most=1e3 * tol.zmp_distance_m)}"
                       f" mm from the planned ZMP (limit "
                       f"{1e3 * tol.zmp_distance_m:.1f} mm) at {at(k)}")
        violated.append(("zmp_distance_max_m", float(t[k])))
    margin = np.where(loaded, support_margin(solution, np.nan_to_num(forces.zmp)), np.inf)
    k = int(np.argmin(margin))
    checks["zmp_margin_min_m"] = float(margin[k]) if loaded.any() else float("nan")
    if margin[k] < tol.zmp_margin_m:
        outside = number(-1e3 * margin[k], 1, most=-1e3 * tol.zmp_margin_m)
        reasons.append(f"whole-body ZMP {outside} mm outside the support polygon at {at(k)}")
        violated.append(("zmp_margin_min_m", float(t[k])))
    # friction and sole-point forces of the loaded feet
    usage = np.zeros(len(t))
    sole_min = np.full(len(t), np.inf)
    for wrench, contact, sole in ((forces.left, solution.contact_left, forces.sole_left),
                                  (forces.right, solution.contact_right, forces.sole_right)):
        fn = wrench[:, 2]
        ft = np.hypot(wrench[:, 0], wrench[:, 1])
        with np.errstate(divide="ignore", invalid="ignore"):
            # a foot in contact that carries nothing needs no friction (a pull shows in
            # the sole forces); one that carries a tangential force without a normal one
            # slips
            foot_usage = np.where(fn > 0.0, ft / (solution.mu * fn),
                                  np.where(ft <= 1e-9, 0.0, np.inf))
        usage = np.where(contact, np.maximum(usage, foot_usage), usage)
        sole_min = np.where(contact, np.minimum(sole_min, sole.min(axis=1)), sole_min)
    k = int(np.argmax(usage))
    checks["friction_usage_max"] = float(usage[k])
    if usage[k] > tol.friction_usage:
        shown = number(float(usage[k]), 3, "g", most=tol.friction_usage)
        reasons.append(f"friction usage {shown} > {tol.friction_usage:g} at {at(k)}")
        violated.append(("friction_usage_max", float(t[k])))
    k = int(np.argmin(sole_min))
    checks["sole_normal_force_min_N"] = float(sole_min[k])
    if sole_min[k] < -tol.sole_normal_force_N:
        names = model.sole_point_names
        which = ""
        for side, sole, contact in (("left", forces.sole_left, solution.contact_left),
                                    ("right", forces.sole_right, solution.contact_right)):
            if contact[k] and sole[k].min() <= sole_min[k]:
                which = f" (point {names[int(np.argmin(sole[k]))]} of the {side} sole)"
        reasons.append(f"sole normal force {sole_min[k]:.3g} N < 0{which} at {at(k)}: "
                       "the ground would have to pull")
        violated.append(("sole_normal_force_min_N", float(t[k])))
    split_failed = int(np.sum(~forces.split_ok))
    checks["split_failed_samples"] = float(split_failed)
    if split_failed:
        k = int(np.flatnonzero(~forces.split_ok)[0])
        reasons.append(f"{split_failed} double-support samples have no split of the contact "
                       f"wrench with both centres of pressure inside the soles (first at t = "
                       f"{t[k]:.3f} s)")
        violated.append(("split_failed_samples", float(t[k])))
    # torques
    joints = tau[:, 6:]
    joint_names = joint_velocity_names(model.model)[6:]
    checks["torque_max_Nm"] = float(np.abs(joints).max()) if joints.size else 0.0
    limit = np.asarray(model.model.effortLimit, dtype=float)[6:]
    limited = np.isfinite(limit) & (limit > 0.0)
    if limited.any():
        ratio = np.abs(joints[:, limited]) / limit[limited]
        k, j = (int(i) for i in np.unravel_index(int(np.argmax(ratio)), ratio.shape))
        checks["torque_limit_ratio_max"] = float(ratio[k, j])
        if ratio[k, j] > tol.torque_limit_ratio:
            name = np.array(joint_names)[limited][j]
            reasons.append(f"joint {name} needs {joints[k, np.flatnonzero(limited)[j]]:.3g} N m,"
                           f" {number(float(ratio[k, j]), 2, most=tol.torque_limit_ratio)} x "
                           f"its limit, at t = {t[k]:.3f} s")
            violated.append(("torque_limit_ratio_max", float(t[k])))
    else:
        checks["torque_limit_ratio_max"] = 0.0
    checks["base_wrench_residual"] = float(np.abs(tau[:, :6]).max())
    # joint ranges
    lo = np.asarray(model.model.lowerPositionLimit, dtype=float)[7:]
    hi = np.asarray(model.model.upperPositionLimit, dtype=float)[7:]
    qj = ik.q[:, 7:]
    with np.errstate(invalid="ignore"):
        excess = np.maximum(np.nan_to_num(lo - qj, nan=0.0, neginf=0.0),
                            np.nan_to_num(qj - hi, nan=0.0, neginf=0.0))
    excess = np.maximum(excess, 0.0)
    worst = float(excess.max()) if excess.size else 0.0
    checks["joint_range_violation_max_rad"] = worst
    if worst > tol.joint_range_rad:
        k, j = (int(i) for i in np.unravel_index(int(np.argmax(excess)), excess.shape))
        reasons.append(f"joint coordinate {j} is {worst:.3g} rad outside its range at "
                       f"t = {t[k]:.3f} s")
        violated.append(("joint_range_violation_max_rad", float(t[k])))
    # the realised CoM against the plan
    com = com_trajectory(model.model, ik.q, poses)
    horizontal = np.linalg.norm(com[:, :2] - solution.com[:, :2], axis=1)
    vertical = np.abs(com[:, 2] - solution.com[:, 2])
    for key, dev, word in (("com_deviation_horizontal_max_m", horizontal, "horizontally"),
                           ("com_deviation_vertical_max_m", vertical, "vertically")):
        k = int(np.argmax(dev))
        checks[key] = float(dev[k])
        if dev[k] > tol.com_deviation_m:
            shown = number(1e3 * float(dev[k]), 1, most=1e3 * tol.com_deviation_m)
            reasons.append(f"whole-body CoM {shown} mm from the planned CoM {word} (limit "
                           f"{1e3 * tol.com_deviation_m:.1f} mm) at {at(k)}")
            violated.append((key, float(t[k])))
    # IK
    checks["ik_residual_max_m"] = float(ik.position_residual.max())
    checks["ik_rotation_residual_max_rad"] = float(ik.rotation_residual.max())
    checks["ik_failed_samples"] = float(np.sum(~ik.converged))
    failure = ik.failure()
    if (failure is not None or checks["ik_residual_max_m"] > tol.ik_residual_m
            or checks["ik_rotation_residual_max_rad"] > tol.ik_rotation_rad):
        detail = str(failure) if failure is not None else "IK residual above its tolerance"
        reasons.append(f"{int(checks['ik_failed_samples'])} samples not reached: {detail}")
        first_t = (failure.t if failure is not None
                   else t[int(np.argmax(ik.position_residual))])
        violated.append(("ik_failed_samples", float(first_t)))
    return checks, reasons, violated
