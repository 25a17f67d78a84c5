"""Whole-body biped models: the three seed robots, any URDF biped, and the problem's choice.

Every seed model is written as URDF text (:mod:`optgait.wholebody.urdf`) and loaded with
``pin.buildModelFromXML(text, pin.JointModelFreeFlyer())``, so ``WholeBodyModel.urdf`` is the
model by construction. Conventions shared by the seed models (see also
:mod:`optgait.wholebody.base`):

- joint names ``{side}_{hip_yaw, hip_roll, hip_pitch, knee, ankle_pitch, ankle_roll}``;
  ``hip_pitch`` turns about -y so that a positive angle is hip flexion, ``knee`` about +y so
  that a positive angle is knee flexion, ``ankle_pitch`` about -y (positive: dorsiflexion),
  ``hip_roll`` and ``ankle_roll`` about +x, ``hip_yaw`` about +z; all zero on a straight
  standing leg;
- the hip and knee position limits are the bundled problem's ``robot.hip_flexion_*`` and
  ``robot.knee_flexion_*``; the other ranges and every torque limit are chosen here and
  stated in each model's docstring (the seeds give none);
- frames ``trunk`` (the root body), ``left_hip``/``right_hip`` (hip joint centres, fixed to
  the root), ``left_ankle``/``right_ankle`` (ankle joint centres, fixed to the feet; aligned
  with the world at ``q_neutral``);
- ``q_neutral``: the feet flat side by side (ankles at x = 0, ``foot.ankle_height`` above the
  ground), the root upright, the hips at the problem's height ``com_height - hip_offset`` and
  the whole-body CoM over the middle of the ankles, found by :func:`standing_pose`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from optgait.errors import ProblemError
from optgait.problem import Foot, GaitProblem, RobotFrames, RobotModel, Side, SolePoints
from optgait.wholebody.base import WholeBodyModel
from optgait.wholebody.urdf import Joint, Link, RobotDescription, build_model, read_urdf

Vec3 = tuple[float, float, float]
Inertia6 = tuple[float, float, float, float, float, float]

FRAMES = RobotFrames()
"""Frame names of the seed models (the defaults of ``[robot.frames]``)."""

X_AXIS: Vec3 = (1.0, 0.0, 0.0)
Y_AXIS: Vec3 = (0.0, 1.0, 0.0)
MINUS_Y_AXIS: Vec3 = (0.0, -1.0, 0.0)
Z_AXIS: Vec3 = (0.0, 0.0, 1.0)


# --------------------------------------------------------------------------------------
# Building blocks


@dataclass(frozen=True)
class Dof:
    """One revolute joint of a leg, with its range [deg] and torque limit [N m]."""

    name: str
    axis: Vec3
    lower: float
    upper: float
    effort: float


@dataclass(frozen=True)
class Segment:
    """A leg segment: the joints at its proximal end and its rigid body.

    The joints sit at ``origin`` in the previous segment's frame (the root's for the hip);
    all but the last move massless intermediate links; the last moves ``body``.
    """

    dofs: tuple[Dof, ...]
    origin: Vec3
    body: Link


def _box(mass: float, x: float, y: float, z: float) -> Inertia6:
    """Inertia of a uniform box of edges x, y, z about its centre [kg m^2]."""
    return (mass * (y * y + z * z) / 12.0, 0.0, 0.0, mass * (x * x + z * z) / 12.0, 0.0,
            mass * (x * x + y * y) / 12.0)


def _cylinder(mass: float, length: float, radius: float) -> Inertia6:
    """Inertia of a uniform solid cylinder along z about its centre [kg m^2]."""
    transverse = mass * (3.0 * radius * radius + length * length) / 12.0
    return (transverse, 0.0, 0.0, transverse, 0.0, 0.5 * mass * radius * radius)


def _mirror(inertia: Inertia6) -> Inertia6:
    """The inertia of the body mirrored in the sagittal plane (y -> -y)."""
    ixx, ixy, ixz, iyy, iyz, izz = inertia
    return (ixx, -ixy, ixz, iyy, -iyz, izz)


def _mirror_link(link: Link, name: str) -> Link:
    x, y, z = link.com
    return Link(name, link.mass, (x, -y, z), _mirror(link.inertia))


def _leg(side: Side, root: str, segments: Sequence[Segment]) -> tuple[list[Link], list[Joint]]:
    """Links and joints of one leg, plus its hip and ankle frames."""
    s = side.value
    links: list[Link] = []
    joints: list[Joint] = []
    parent = root
    hip_origin = segments[0].origin
    links.append(Link(f"{s}_hip"))
    joints.append(Joint(f"{s}_hip_frame", "fixed", root, f"{s}_hip", hip_origin))
    for segment in segments:
        origin = segment.origin
        for i, dof in enumerate(segment.dofs):
            last = i == len(segment.dofs) - 1
            child = segment.body.name if last else f"{s}_{dof.name}_link"
            if not last:
                links.append(Link(child))
            joints.append(Joint(f"{s}_{dof.name}", "revolute", parent, child, origin, dof.axis,
                                math.radians(dof.lower), math.radians(dof.upper), dof.effort))
            parent, origin = child, (0.0, 0.0, 0.0)
        links.append(segment.body)
    links.append(Link(f"{s}_ankle"))
    joints.append(Joint(f"{s}_ankle_frame", "fixed", parent, f"{s}_ankle"))
    return links, joints


def _description(name: str, root: Link, left: Sequence[Segment], right: Sequence[Segment],
                 extra_links: Sequence[Link] = (),
                 extra_joints: Sequence[Joint] = ()) -> RobotDescription:
    links: list[Link] = [root, Link(FRAMES.trunk)]
    joints: list[Joint] = [Joint("trunk_frame", "fixed", root.name, FRAMES.trunk)]
    for side, segments in ((Side.LEFT, left), (Side.RIGHT, right)):
        leg_links, leg_joints = _leg(side, root.name, segments)
        links += leg_links
        joints += leg_joints
    return RobotDescription(name, (*links, *extra_links), (*joints, *extra_joints))


def _mirror_segments(segments: Sequence[Segment]) -> list[Segment]:
    """The right leg from the left one: y mirrored, names ``left_`` -> ``right_``."""
    out = []
    for seg in segments:
        x, y, z = seg.origin
        body = _mirror_link(seg.body, seg.body.name.replace("left_", "right_", 1))
        out.append(Segment(seg.dofs, (x, -y, z), body))
    return out


def sole_points(foot: Foot, side: Side, kind: SolePoints) -> tuple[np.ndarray, tuple[str, ...]]:
    """Contact points of a sole in its ankle frame (k, 3) [m], and their names.

    ``CORNERS`` (and ``MODEL``): heel-inner, toe-inner, toe-outer, heel-outer corners of the
    ``[foot]`` rectangle. ``ABC``: seed 002 Fig. 5, A at the heel edge midway across the
    sole, B at the inner and C at the outer toe corner (the kick of its mode 1 turns about
    B and C, the landing of mode 3 about A).
    """
    out = 1.0 if side is Side.LEFT else -1.0  # outward direction along y
    z = -foot.ankle_height
    inner, outer = -out * foot.inner, out * foot.outer
    if kind is SolePoints.ABC:
        points = [(-foot.heel, 0.5 * (inner + outer), z), (foot.toe, inner, z),
                  (foot.toe, outer, z)]
        return np.array(points), ("A", "B", "C")
    points = [(-foot.heel, inner, z), (foot.toe, inner, z), (foot.toe, outer, z),
              (-foot.heel, outer, z)]
    return np.array(points), ("heel_inner", "toe_inner", "toe_outer", "heel_outer")


# --------------------------------------------------------------------------------------
# Standing pose


def _start_configuration(model: pin.Model) -> np.ndarray:
    """Neutral configuration with every bounded joint at least 10 % inside its range."""
    q = pin.neutral(model)
    lo, hi = model.lowerPositionLimit, model.upperPositionLimit
    for j in range(1, model.njoints):
        joint = model.joints[j]
        if joint.nq != 1:
            continue
        i = joint.idx_q
        if np.isfinite(lo[i]) and np.isfinite(hi[i]) and hi[i] > lo[i]:
            span = hi[i] - lo[i]
            q[i] = min(max(q[i], lo[i] + 0.1 * span), hi[i] - 0.1 * span)
    return q


def _frame_id(model: pin.Model, name: str) -> int:
    if not model.existFrame(name):
        raise KeyError(name)
    return int(model.getFrameId(name))


def standing_pose(model: pin.Model, frames: RobotFrames, ankle_height: float,
                  hip_height: float | None = None, locked: Sequence[str] = (),
                  tol: float = 1e-10, max_iter: int = 200) -> tuple[np.ndarray, float]:
    """A standing configuration by damped Gauss-Newton on the whole body.

    Tasks (18 equations): each ankle frame at ``(0, y_0, ankle_height)`` with the world's
    orientation, where ``y_0`` is its lateral offset from the ankles' middle in the model's
    zero pose; the trunk frame with its zero-pose orientation; the middle of the hip frames
    at ``hip_height`` [m] above the ground (default: its height in the start configuration,
    every bounded joint 10 % inside its range, which bends the knees a little); the
    whole-body CoM over the middle of the ankles. Joints are clipped to their limits after
    each step; a redundant model takes the least-norm step. Joints named in ``locked``
    (one-DOF joints, e.g. a balance weight) stay at their start value.

    Returns
    -------
    q, residual
        The configuration (nq,) and the final residual norm (m and rad mixed).

    """
    data = model.createData()
    ids = {f: _frame_id(model, getattr(frames, f)) for f in
           ("left_ankle", "right_ankle", "left_hip", "right_hip", "trunk")}
    q = _start_configuration(model)
    pin.framesForwardKinematics(model, data, q)
    pos = {f: data.oMf[i].translation.copy() for f, i in ids.items()}
    ankle_mid = 0.5 * (pos["left_ankle"] + pos["right_ankle"])
    trunk_rotation = data.oMf[ids["trunk"]].rotation.copy()
    if hip_height is None:
        hip_height = 0.5 * (pos["left_hip"][2] + pos["right_hip"][2]) - ankle_mid[2] \
            + ankle_height
    targets = {side: np.array([0.0, pos[side][1] - ankle_mid[1], ankle_height])
               for side in ("left_ankle", "right_ankle")}
    lo, hi = model.lowerPositionLimit, model.upperPositionLimit
    bounded = np.isfinite(lo) & np.isfinite(hi)
    bounded[:7] = False
    free = np.ones(model.nv, dtype=bool)
    for joint_name in locked:
        free[model.joints[model.getJointId(joint_name)].idx_v] = False
    residual = math.inf
    for _ in range(max_iter):
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        rows, jac = [], []
        for side, target in targets.items():
            placement = data.oMf[ids[side]]
            j6 = pin.getFrameJacobian(model, data, ids[side], pin.LOCAL_WORLD_ALIGNED)
            rows += [placement.translation - target, pin.log3(placement.rotation)]
            jac.append(j6)
        trunk = data.oMf[ids["trunk"]]
        rows.append(pin.log3(trunk.rotation @ trunk_rotation.T))
        jac.append(pin.getFrameJacobian(model, data, ids["trunk"], pin.LOCAL_WORLD_ALIGNED)[3:])
        hips_z = 0.5 * (data.oMf[ids["left_hip"]].translation[2]
                        + data.oMf[ids["right_hip"]].translation[2])
        j_hips = 0.5 * (pin.getFrameJacobian(model, data, ids["left_hip"],
                                             pin.LOCAL_WORLD_ALIGNED)[2]
                        + pin.getFrameJacobian(model, data, ids["right_hip"],
                                               pin.LOCAL_WORLD_ALIGNED)[2])
        rows.append(np.array([hips_z - hip_height]))
        jac.append(j_hips[None, :])
        com = pin.centerOfMass(model, data, q)
        j_com = pin.jacobianCenterOfMass(model, data, q)
        middle = 0.5 * (data.oMf[ids["left_ankle"]].translation
                        + data.oMf[ids["right_ankle"]].translation)
        rows.append(com[:2] - middle[:2])
        jac.append(j_com[:2] - 0.5 * (
            pin.getFrameJacobian(model, data, ids["left_ankle"], pin.LOCAL_WORLD_ALIGNED)[:2]
            + pin.getFrameJacobian(model, data, ids["right_ankle"],
                                   pin.LOCAL_WORLD_ALIGNED)[:2]))
        r = np.concatenate(rows)
        big_j = np.vstack(jac) * free
        residual = float(np.linalg.norm(r))
        if residual < tol:
            break
        damping = 1e-10 + 1e-3 * min(residual, 1.0) ** 2
        dq = -big_j.T @ np.linalg.solve(big_j @ big_j.T + damping * np.eye(len(r)), r)
        q = pin.integrate(model, q, dq)
        q[bounded] = np.clip(q[bounded], lo[bounded], hi[bounded])
    return q, residual


# --------------------------------------------------------------------------------------
# Seed 002: 14-DOF biped with a balance weight

SEED002_HIP_WIDTH = 0.16
"""Lateral distance between the hip joints [m] (equal to the step width, as in the problem)."""
SEED002_HIP_BELOW_BODY1 = 0.05
"""Height of body 1's centre above the hip joint axes [m]: puts body 1 at 0.40 m (Fig. 6)
with the hips at 0.35 m."""
SEED002_ANKLE_HEIGHT = 0.0885
"""Table 3 foot length, read as the ankle-to-sole height [m]."""
SEED002_SOLE = Foot(heel=0.0575, toe=0.1025, inner=0.0225, outer=0.0575,
                    ankle_height=SEED002_ANKLE_HEIGHT)
"""Fig. 5 sole: the 16 x 8 cm stable region around the ankle of section 6 [m]."""
SEED002_PENDULUM_RADIUS = 0.380
"""Balance weight's centre of mass above its pivot [m]: the whole Table 3 pendulum length,
the weight lumped at the tip. Its Table 3 inertia (radius of gyration sqrt(0.10236 /
15.367) = 0.082 m about x) is that of a compact weight, not of a uniform 0.38 m rod
(0.110 m); and the FFT planner (``optgait.patterns.fft_trunk.Seed002Masses``) reads it so,
because the planned walk needs the weight's reach."""
SEED002_TABLE3_MASSES = {"pendulum": 15.367, "pendulum_base": 5.004, "hip": 5.367,
                         "upper_leg": 5.459, "lower_leg": 3.714, "foot": 2.014}
"""Table 3 masses [kg] (legs: each side)."""
SEED002_TABLE3_PRINTED_TOTAL = 46.124
"""Table 3's printed total [kg]; its rows sum to 48.112 kg."""


def seed002_biped14(hip_height: float = 0.35, foot: Foot = SEED002_SOLE,
                    sole: SolePoints = SolePoints.ABC) -> WholeBodyModel:
    """Seed 002 (Park and Kim): the 14-DOF biped with a 2-DOF balance weight.

    Bodies and joints of its Table 1: body 1 (hip, the free-flyer root), per leg a spherical
    hip (three revolute joints in URDF: yaw about z, roll about x, pitch about y, with
    massless links between them), a revolute knee and a universal ankle (pitch, then roll),
    and the balance weight: pendulum base (body 8) on a revolute joint about y on top of
    body 1, pendulum (body 9) on a revolute joint about x on top of the base. Table 1 gives
    the chain and the joint types only (axes named u_i^j); the axes and their order are our
    reading.

    Masses, lengths and inertias are Table 3's rows. The total is their sum, 48.112 kg, not
    the printed 46.124 kg (15.367 + 5.004 + 5.367 + 2 x (5.459 + 3.714 + 2.014)). Inertias
    are the table's values about each body's centre of mass in its frame, products as
    printed used as tensor elements (the table does not state its sign convention; they
    are below 1 % of the moments except the pendulum base's Jxz). One exception: the upper
    legs' Jxx = 1.386 and Jyy = 1.377 kg m^2 are implausible for a 0.15 m, 5.459 kg link
    (they would put its mass 0.50 m from its axis, beyond the whole leg); they are replaced
    by those of a uniform solid cylinder of the link's length whose axial moment is the
    table's Jzz = 0.01523 kg m^2 (radius 0.0747 m): Jxx = Jyy = 0.01785 kg m^2.

    Geometry (Table 3 lengths; the placements are our reading of Fig. 1): body 1 is 0.139 m
    tall with its centre 0.05 m above the hip axes (body 1 at 0.40 m in Fig. 6 with the hips
    at 0.35 m); hips 0.16 m apart; thigh and shank 0.15 m with their centres of mass at mid
    length; the ankle 0.0885 m above the sole (foot "length"), the foot's centre of mass
    halfway down, under the centre of the Fig. 5 sole; the pendulum base joint on top of
    body 1, the base 0.076 m tall with its centre of mass at mid height, the pendulum's
    centre of mass at its tip, 0.380 m above its pivot (``SEED002_PENDULUM_RADIUS``).

    Limits (chosen; the paper gives none): hip flexion -30 to 90 deg and knee 5 to 150 deg
    (as the problem file), hip yaw +-40, hip roll +-30, ankle pitch +-45, ankle roll +-30,
    balance joints +-45 deg; torques 100 N m at the legs, 60 N m at the balance joints.

    Sole points: A, B, C of Fig. 5 (``sole = ABC``): A at the heel edge midway across the
    sole, B and C at the toe corners (mode 1 kicks about B and C, mode 3 lands on A).
    """
    hip_z = -SEED002_HIP_BELOW_BODY1
    w = 0.5 * SEED002_HIP_WIDTH
    upper_r = math.sqrt(2.0 * 0.01523 / 5.459)
    upper_transverse = _cylinder(5.459, 0.150, upper_r)[0]
    left = [
        Segment((Dof("hip_yaw", Z_AXIS, -40.0, 40.0, 100.0),
                 Dof("hip_roll", X_AXIS, -30.0, 30.0, 100.0),
                 Dof("hip_pitch", MINUS_Y_AXIS, -30.0, 90.0, 100.0)), (0.0, w, hip_z),
                Link("left_upper_leg", 5.459, (0.0, 0.0, -0.075),
                     (upper_transverse, -0.00001, 0.00005, upper_transverse, -0.00800,
                      0.01523))),
        Segment((Dof("knee", Y_AXIS, 5.0, 150.0, 100.0),), (0.0, 0.0, -0.150),
                Link("left_lower_leg", 3.714, (0.0, 0.0, -0.075),
                     (0.02120, -0.00001, 0.00005, 0.01930, -0.00314, 0.00772))),
        Segment((Dof("ankle_pitch", MINUS_Y_AXIS, -45.0, 45.0, 100.0),
                 Dof("ankle_roll", X_AXIS, -30.0, 30.0, 100.0)), (0.0, 0.0, -0.150),
                Link("left_foot", 2.014, _foot_com(SEED002_SOLE, Side.LEFT),
                     (0.00422, -0.00002, -0.00067, 0.00773, -0.00028, 0.00500))),
    ]
    right_table = {"right_upper_leg": (upper_transverse, -0.00001, -0.00005, upper_transverse,
                                       0.00800, 0.01523),
                   "right_lower_leg": (0.02120, 0.00001, 0.00005, 0.01930, 0.00314, 0.00772),
                   "right_foot": (0.00422, 0.00002, -0.00067, 0.00773, 0.00028, 0.00500)}
    right = [Segment(seg.dofs, seg.origin, Link(seg.body.name, seg.body.mass, seg.body.com,
                                                 right_table[seg.body.name]))
             for seg in _mirror_segments(left)]
    root = Link("hip", 5.367, (0.0, 0.0, 0.0), (0.02473, 0.0, -0.00046, 0.02409, 0.0, 0.01832))
    top = 0.5 * 0.139
    balance_links = [
        Link("pendulum_base", 5.004, (0.0, 0.0, 0.038),
             (0.01908, 0.0, -0.00563, 0.02104, 0.0, 0.02075)),
        Link("pendulum", 15.367, (0.0, 0.0, SEED002_PENDULUM_RADIUS),
             (0.10236, 0.0, 0.0001, 0.10466, 0.0, 0.05210)),
    ]
    balance_joints = [
        Joint("balance_pitch", "revolute", "hip", "pendulum_base", (0.0, 0.0, top), Y_AXIS,
              math.radians(-45.0), math.radians(45.0), 60.0),
        Joint("balance_roll", "revolute", "pendulum_base", "pendulum", (0.0, 0.0, 0.076),
              X_AXIS, math.radians(-45.0), math.radians(45.0), 60.0),
    ]
    description = _description("seed002_biped14", root, left, right, balance_links,
                               balance_joints)
    return _finish(description, foot, sole, hip_height, balance=("balance_pitch",
                                                                "balance_roll"),
                   text=seed002_biped14.__doc__ or "")


def _foot_com(sole: Foot, side: Side) -> Vec3:
    """Centre of mass of a foot: under the sole's centre, halfway down to the sole [m]."""
    out = 1.0 if side is Side.LEFT else -1.0
    return (0.5 * (sole.toe - sole.heel), out * 0.5 * (sole.outer - sole.inner),
            -0.5 * sole.ankle_height)


# --------------------------------------------------------------------------------------
# Seed 001: 12-DOF biped

SEED001_HIP_WIDTH = 0.4
"""Lateral distance between the hips [m]: over the footholds (2A = 0.4 m) in a 0.6 m trunk."""
SEED001_TABLE1_MASSES = {"trunk": 10.0, "thigh": 4.0, "calf": 3.0, "foot": 1.0}
"""Table 1 masses [kg] (legs: each side)."""
SEED001_FOOT = Foot(heel=0.1, toe=0.2, inner=0.1, outer=0.1, ankle_height=0.1)
"""Table 1 foot: 0.3 m long (l_f = 0.2 m, l_b = 0.1 m), 0.2 m wide, 0.1 m high [m]."""


def seed001_biped12(hip_height: float = 0.975, foot: Foot = SEED001_FOOT,
                    sole: SolePoints = SolePoints.CORNERS) -> WholeBodyModel:
    """Seed 001 (Park and Kwon) Table 1: the 12-DOF biped of its Fig. 9.

    Per leg a 3-DOF pelvis joint (yaw about z, roll about x, pitch about y, massless links
    between), a revolute knee and a 2-DOF ankle (pitch, then roll). Table 1 masses: trunk
    10 kg, thigh 4 kg, calf 3 kg, foot 1 kg (26 kg). Each body is a uniform solid of
    Table 1's dimensions (our assumption: the paper gives no inertias or centres of mass):
    the trunk a 0.2 (x) x 0.6 (y) x 0.5 (z) m box standing on the hip axes (centre 0.25 m
    above them); thigh and calf solid cylinders 0.5 m long, 0.2 m in diameter, centred at
    mid length; the foot a 0.3 x 0.2 x 0.1 m box under the ankle, reaching l_f = 0.2 m
    ahead and l_b = 0.1 m behind it. Hips 0.4 m apart, over the footholds (2A = 0.4 m).

    With these masses the CoM lies 0.235 m below the hips with straight legs, so the
    paper's initial CoM height of 0.935 m cannot be reached (at most 0.865 m; see
    ``docs/seed_errata.md``); the bundled problems stand with the hips at 0.975 m (knees
    flexed 57 deg, which leaves the whole-body IK the reach the heavy legs need: 62 % of the
    mass is in them, so the pelvis moves further than the CoM) and use the CoM height this
    model has there.

    Limits (chosen): hip flexion -20 to 100 deg and knee 5 to 140 deg (as the problem files),
    hip yaw +-45, hip roll +-30, ankle pitch +-45 (the 15 deg toe-off and heel-strike of
    section IV fit), ankle roll +-30 deg; torques 150 N m at every joint.

    Sole points: the four corners of the problem's ``[foot]`` (the simulations' l_f =
    0.18 m, l_b = 0.115 m).
    """
    left = [
        Segment((Dof("hip_yaw", Z_AXIS, -45.0, 45.0, 150.0),
                 Dof("hip_roll", X_AXIS, -30.0, 30.0, 150.0),
                 Dof("hip_pitch", MINUS_Y_AXIS, -20.0, 100.0, 150.0)),
                (0.0, 0.5 * SEED001_HIP_WIDTH, 0.0),
                Link("left_thigh", 4.0, (0.0, 0.0, -0.25), _cylinder(4.0, 0.5, 0.1))),
        Segment((Dof("knee", Y_AXIS, 5.0, 140.0, 150.0),), (0.0, 0.0, -0.5),
                Link("left_calf", 3.0, (0.0, 0.0, -0.25), _cylinder(3.0, 0.5, 0.1))),
        Segment((Dof("ankle_pitch", MINUS_Y_AXIS, -45.0, 45.0, 150.0),
                 Dof("ankle_roll", X_AXIS, -30.0, 30.0, 150.0)), (0.0, 0.0, -0.5),
                Link("left_foot", 1.0, (0.05, 0.0, -0.05), _box(1.0, 0.3, 0.2, 0.1))),
    ]
    root = Link("trunk_body", 10.0, (0.0, 0.0, 0.25), _box(10.0, 0.2, 0.6, 0.5))
    description = _description("seed001_biped12", root, left, _mirror_segments(left))
    return _finish(description, foot, sole, hip_height, text=seed001_biped12.__doc__ or "")


# --------------------------------------------------------------------------------------
# Seed 000: WAP-2 exoskeleton with its wearer

WAP2_THIGH = 0.38
"""l1: pelvis-to-knee link [m] (seed 000 Table 1)."""
WAP2_SHANK = 0.465
"""l2: knee-to-foot link [m] (seed 000 Table 1); the ankle is at the sole."""
WAP2_HIP_WIDTH = 0.2
"""Lateral distance between the hip joints [m] (chosen)."""
WEARER_MASS = 75.0
"""Wearer's mass [kg] (chosen)."""
EXO_MASSES = {"pelvis_frame": 10.0, "thigh_link": 3.0, "shank_link": 2.0}
"""Exoskeleton masses [kg] (chosen, 20 kg in all; legs: each side)."""
WINTER_FRACTIONS = {"hat": (0.678, 0.626, 0.496), "thigh": (0.100, 0.433, 0.323),
                    "leg": (0.0465, 0.433, 0.302), "foot": (0.0145, 0.50, 0.475)}
"""Winter (Biomechanics and Motor Control of Human Movement, 4th ed., 2009, Table 4.1, after
Dempster): segment mass / body mass, centre of mass from the proximal joint / segment
length, radius of gyration about the centre of mass / segment length."""
WINTER_HAT_LENGTH = 0.288
"""Greater trochanter to glenohumeral joint / body height (Winter's segment lengths)."""
WINTER_HIP_HEIGHT = 0.530
"""Greater trochanter height / body height (Winter's segment lengths)."""


def _segment_inertia(mass: float, length: float, gyration: float) -> Inertia6:
    """Transverse moments m (k L)^2 about x and y; the axial moment a fifth of them."""
    transverse = mass * (gyration * length) ** 2
    return (transverse, 0.0, 0.0, transverse, 0.0, 0.2 * transverse)


def _combine(name: str, parts: Sequence[tuple[float, Vec3, Inertia6]]) -> Link:
    """One link carrying several bodies (mass, centre of mass, inertia about it)."""
    total = pin.Inertia.Zero()
    for mass, com, inertia in parts:
        ixx, ixy, ixz, iyy, iyz, izz = inertia
        tensor = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        total += pin.Inertia(mass, np.array(com), tensor)
    c = total.lever
    i = total.inertia
    return Link(name, float(total.mass), (float(c[0]), float(c[1]), float(c[2])),
                (float(i[0, 0]), float(i[0, 1]), float(i[0, 2]), float(i[1, 1]),
                 float(i[1, 2]), float(i[2, 2])))


WAP2_FOOT = Foot(heel=0.05, toe=0.20, inner=0.04, outer=0.05, ankle_height=0.0)
"""The bundled problem's sole; the ankle is at the sole (l2 reaches the ground)."""


def seed000_wap2(hip_height: float = 0.75, foot: Foot = WAP2_FOOT,
                 sole: SolePoints = SolePoints.CORNERS) -> WholeBodyModel:
    """Seed 000: the WAP-2 exoskeleton and its wearer as one body (95 kg).

    Joints per leg: the exoskeleton's sagittal hip and knee (l1 = 0.38 m, l2 = 0.465 m,
    seed 000 Table 1) and the ankle pitch, plus the wearer's hip ab/adduction (roll) and
    ankle inversion (roll), without which a free-floating model standing on both feet could
    not shift its weight sideways as the gait NLP's walk does. Order from the pelvis: hip
    roll, hip pitch, knee, ankle pitch, ankle roll (10 joints). The ankle is at the sole,
    as in the paper's Fig. 3 where l2 runs from the knee to the foot on the ground.

    Mass distribution (assumed; the paper gives no masses):

    - wearer 75 kg, segments by Winter's fractions (``WINTER_FRACTIONS``): head-arms-trunk
      0.678 (50.85 kg), thigh 0.100 (7.5 kg), leg 0.0465 (3.49 kg), foot 0.0145 (1.09 kg);
      centres of mass at 0.626 (HAT, above the hips), 0.433 (thigh, leg) of the segment from
      its proximal joint, the foot's at mid length of the sole; radii of gyration 0.496,
      0.323, 0.302, 0.475 of the segment length about the transverse axes (the axial
      moment taken as a fifth of the transverse one). Segment lengths: thigh l1, leg l2,
      foot the sole length, HAT 0.288 of the body height, 1.594 m = (l1 + l2) / 0.530
      (Winter's trochanter height), i.e. 0.459 m;
    - exoskeleton 20 kg (typical of powered lower-limb exoskeletons; WAP-2's mass is not
      published): a pelvis frame with battery 10 kg, 0.10 m behind and 0.10 m above the
      hips; a thigh link with the knee drive 3 kg at 0.6 l1 below the hip; a shank link
      with the foot plate 2 kg at 0.5 l2 below the knee; each a thin rod (m L^2 / 12).

    Limits (chosen): hip flexion -20 to 110 deg and knee 5 to 120 deg (as the problem file),
    hip roll +-20, ankle pitch +-45, ankle roll +-20 deg; torques (wearer and exoskeleton
    together) 200 N m at every joint: the problem's ZMP may reach 0.19 m ahead of the ankle
    (toe 0.20 m less the 1 cm margin), where the ankle carries 95 x 9.81 x 0.19 = 177 N m.

    Sole points: the four corners of the problem's ``[foot]``.
    """
    height = (WAP2_THIGH + WAP2_SHANK) / WINTER_HIP_HEIGHT
    hat_length = WINTER_HAT_LENGTH * height
    frac = WINTER_FRACTIONS
    m = {k: WEARER_MASS * v[0] for k, v in frac.items()}
    sole_length = foot.heel + foot.toe
    pelvis = _combine("pelvis", [
        (m["hat"], (0.0, 0.0, frac["hat"][1] * hat_length),
         _segment_inertia(m["hat"], hat_length, frac["hat"][2])),
        (EXO_MASSES["pelvis_frame"], (-0.10, 0.0, 0.10),
         _box(EXO_MASSES["pelvis_frame"], 0.1, 0.3, 0.3)),
    ])
    rod = EXO_MASSES
    thigh = _combine("left_thigh", [
        (m["thigh"], (0.0, 0.0, -frac["thigh"][1] * WAP2_THIGH),
         _segment_inertia(m["thigh"], WAP2_THIGH, frac["thigh"][2])),
        (rod["thigh_link"], (0.0, 0.0, -0.6 * WAP2_THIGH),
         _cylinder(rod["thigh_link"], WAP2_THIGH, 0.0)),
    ])
    shank = _combine("left_shank", [
        (m["leg"], (0.0, 0.0, -frac["leg"][1] * WAP2_SHANK),
         _segment_inertia(m["leg"], WAP2_SHANK, frac["leg"][2])),
        (rod["shank_link"], (0.0, 0.0, -0.5 * WAP2_SHANK),
         _cylinder(rod["shank_link"], WAP2_SHANK, 0.0)),
    ])
    foot_link = _combine("left_foot", [
        (m["foot"], (0.5 * (foot.toe - foot.heel), 0.0, 0.0),
         _segment_inertia(m["foot"], sole_length, frac["foot"][2])),
    ])
    left = [
        Segment((Dof("hip_roll", X_AXIS, -20.0, 20.0, 200.0),
                 Dof("hip_pitch", MINUS_Y_AXIS, -20.0, 110.0, 200.0)),
                (0.0, 0.5 * WAP2_HIP_WIDTH, 0.0), thigh),
        Segment((Dof("knee", Y_AXIS, 5.0, 120.0, 200.0),), (0.0, 0.0, -WAP2_THIGH), shank),
        Segment((Dof("ankle_pitch", MINUS_Y_AXIS, -45.0, 45.0, 200.0),
                 Dof("ankle_roll", X_AXIS, -20.0, 20.0, 200.0)), (0.0, 0.0, -WAP2_SHANK),
                foot_link),
    ]
    description = _description("seed000_wap2", pelvis, left, _mirror_segments(left))
    return _finish(description, foot, sole, hip_height, text=seed000_wap2.__doc__ or "")


# --------------------------------------------------------------------------------------
# Assembly


def _finish(description: RobotDescription, foot: Foot, sole: SolePoints, hip_height: float,
            text: str, balance: tuple[str, ...] = ()) -> WholeBodyModel:
    urdf = description.to_urdf()
    model = build_model(urdf, description.name)
    q, residual = standing_pose(model, FRAMES, foot.ankle_height, hip_height, locked=balance)
    if residual > 1e-8:
        raise ProblemError(description.name, "robot.com_height",
                           f"no standing pose of {description.name} puts the hips "
                           f"{hip_height:g} m above the ground (residual {residual:.2e})")
    kind = SolePoints.CORNERS if sole is SolePoints.MODEL else sole
    left, names = sole_points(foot, Side.LEFT, kind)
    right, _ = sole_points(foot, Side.RIGHT, kind)
    return WholeBodyModel(
        name=description.name, model=model, urdf=urdf, left_ankle=FRAMES.left_ankle,
        right_ankle=FRAMES.right_ankle, left_hip=FRAMES.left_hip, right_hip=FRAMES.right_hip,
        trunk=FRAMES.trunk, sole_left=left, sole_right=right, sole_point_names=names,
        q_neutral=q, balance_joints=balance, description=" ".join(text.split()))


def model_from_urdf(text: str, frames: RobotFrames = FRAMES, foot: Foot | None = None,
                    hip_height: float | None = None, q_neutral: np.ndarray | None = None,
                    name: str = "urdf", source: str = "<urdf>") -> WholeBodyModel:
    """Any biped from URDF text, with the frames ``frames`` names.

    ``q_neutral`` (nq,) is taken as given, else found by :func:`standing_pose` with the hips
    at ``hip_height`` [m] (default: the start pose's, knees a little flexed). The sole points
    are the corners of ``foot`` (or A, B, C with ``frames.sole_points = "abc"``).

    Raises
    ------
    ProblemError
        Naming ``robot.frames.<name>`` when a frame is not in the model (with the frames
        that are), ``robot.urdf`` when the text does not load, ``robot.com_height`` when no
        standing pose reaches ``hip_height``.

    """
    foot = Foot() if foot is None else foot
    model = build_model(text, source)
    names = [f.name for f in model.frames]
    for key in ("left_ankle", "right_ankle", "left_hip", "right_hip", "trunk"):
        frame = getattr(frames, key)
        if not model.existFrame(frame):
            raise ProblemError(source, f"robot.frames.{key}",
                               f"{frame!r} is not a frame of the URDF; its frames are: "
                               + ", ".join(names))
    if q_neutral is None:
        q, residual = standing_pose(model, frames, foot.ankle_height, hip_height)
        if residual > 1e-6:
            height = "its start pose" if hip_height is None else f"{hip_height:g} m"
            raise ProblemError(source, "robot.com_height",
                               f"no standing pose of the URDF biped puts the hips at "
                               f"{height} with both feet flat (residual {residual:.2e})")
    else:
        q = np.asarray(q_neutral, dtype=float)
        if q.shape != (model.nq,):
            raise ValueError(f"q_neutral must have shape ({model.nq},), got {q.shape}")
    kind = SolePoints.CORNERS if frames.sole_points is SolePoints.MODEL else frames.sole_points
    left, point_names = sole_points(foot, Side.LEFT, kind)
    right, _ = sole_points(foot, Side.RIGHT, kind)
    return WholeBodyModel(
        name=name, model=model, urdf=text, left_ankle=frames.left_ankle,
        right_ankle=frames.right_ankle, left_hip=frames.left_hip, right_hip=frames.right_hip,
        trunk=frames.trunk, sole_left=left, sole_right=right, sole_point_names=point_names,
        q_neutral=q, description=f"URDF biped read from {source}")


SEED_MODELS = {
    RobotModel.SEED000_WAP2: seed000_wap2,
    RobotModel.SEED001_BIPED12: seed001_biped12,
    RobotModel.SEED002_BIPED14: seed002_biped14,
}
"""The seed models by their ``robot.model`` name."""


def model_for(problem: GaitProblem, source: str | None = None) -> WholeBodyModel:
    """The whole-body model a problem names in ``robot.model``.

    ``source`` names the problem in errors (its file, for a user); default
    ``problem 'NAME'``.

    A seed model stands with its hips at the problem's ``com_height - hip_offset`` and its
    soles on the problem's ``[foot]``; where the problem's mass, CoM height, hip width or
    leg lengths differ from the model's, ``notes`` says so (for a URDF biped too; its leg
    lengths only when it has ``left_knee``). A URDF biped is read from ``robot.urdf`` with the
    frames of ``[robot.frames]``.

    Raises
    ------
    ProblemError
        When ``robot.model`` is ``"none"``, the URDF is missing or unreadable, a frame is not
        in it, or no standing pose puts the hips at the problem's height.

    """
    robot = problem.robot
    source = source or f"problem {problem.name!r}"
    hip_height = robot.com_height - robot.hip_offset
    if robot.model is RobotModel.NONE:
        raise ProblemError(source, "robot.model", "is 'none': name a whole-body model to "
                           "verify with; allowed: " + ", ".join(
                               repr(m.value) for m in RobotModel if m is not RobotModel.NONE))
    if robot.model is RobotModel.URDF:
        if not robot.urdf:
            raise ProblemError(source, "robot.urdf", "is required with robot.model = 'urdf'")
        text = read_urdf(robot.urdf, source)
        built = model_from_urdf(text, robot.frames, problem.foot, hip_height,
                                name=Path(robot.urdf).stem, source=source)
        return WholeBodyModel(**{**built.__dict__, "notes": tuple(_disagreements(problem,
                                                                                 built))})
    built = SEED_MODELS[robot.model](hip_height, problem.foot, robot.frames.sole_points
                                     if robot.frames.sole_points is not SolePoints.MODEL
                                     else _default_sole(robot.model))
    notes = tuple(_disagreements(problem, built))
    return WholeBodyModel(**{**built.__dict__, "notes": built.notes + notes})


def _default_sole(name: RobotModel) -> SolePoints:
    return SolePoints.ABC if name is RobotModel.SEED002_BIPED14 else SolePoints.CORNERS


def standing_summary(wb: WholeBodyModel) -> dict[str, float]:
    """Numbers of ``q_neutral`` to compare with a problem's ``[robot]``.

    Mass [kg]; CoM height, hip height, hip width, hip offset (CoM minus hip height) and the
    left leg's link lengths (hip-knee, knee-ankle) [m].
    """
    model = wb.model
    data = model.createData()
    q = wb.q_neutral
    com = pin.centerOfMass(model, data, q)
    pin.framesForwardKinematics(model, data, q)
    hip_l = data.oMf[model.getFrameId(wb.left_hip)].translation
    hip_r = data.oMf[model.getFrameId(wb.right_hip)].translation
    ankle_l = data.oMf[model.getFrameId(wb.left_ankle)].translation
    knee = model.getJointId("left_knee") if model.existJointName("left_knee") else 0
    out = {"mass": wb.mass, "com_height": float(com[2]),
           "hip_height": float(0.5 * (hip_l[2] + hip_r[2])),
           "hip_width": float(np.linalg.norm(hip_l[:2] - hip_r[:2]))}
    out["hip_offset"] = out["com_height"] - out["hip_height"]
    if knee:
        knee_pos = data.oMi[knee].translation
        out["thigh_length"] = float(np.linalg.norm(knee_pos - hip_l))
        out["shank_length"] = float(np.linalg.norm(ankle_l - knee_pos))
    return out


def _disagreements(problem: GaitProblem, wb: WholeBodyModel) -> list[str]:
    robot = problem.robot
    numbers = standing_summary(wb)
    wanted = {"mass": (robot.mass, 0.01, "kg"), "com_height": (robot.com_height, 1e-3, "m"),
              "hip_width": (robot.hip_width, 1e-6, "m"),
              "hip_offset": (robot.hip_offset, 1e-3, "m"),
              "thigh_length": (robot.thigh_length, 1e-6, "m"),
              "shank_length": (robot.shank_length, 1e-6, "m")}
    notes = []
    for key, (value, tol, unit) in wanted.items():
        if key in numbers and abs(numbers[key] - value) > tol:
            notes.append(f"robot.{key} = {value:g} {unit} but {wb.name} has "
                         f"{numbers[key]:.4f} {unit} standing")
    return notes
