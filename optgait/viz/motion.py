"""The whole-body walk of an output directory, as rigid links moving over sampled times.

:func:`load_motion` reads a verified output directory of ``optgait solve`` (or ``optgait
verify``) and nothing else: the model from the URDF copied there, the joint trajectory and the
ZMPs from ``wholebody.npz``, the footholds, soles and contacts from ``solution.npz`` and the
frame names from the problem in ``report.json``.  It runs Pinocchio's forward kinematics and
centre of mass on the stored configurations; it solves nothing.  The views
(:mod:`optgait.viz.scene`, :mod:`optgait.viz.gif`) draw a :class:`Motion` and compute nothing
of the walk themselves.

Links are the URDF links that a moving joint carries (one per Pinocchio joint, the free-flyer
root's included); each is drawn as bones from its joint to the joints it carries, in the
link's own frame, so one rigid transform per link and sample moves it.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from enum import Enum
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from optgait.errors import ProblemError
from optgait.geometry import support_runs
from optgait.solution import Solution
from optgait.wholebody.verify import WHOLEBODY_NPZ

Array = NDArray[np.float64]

HEAVY_SHARE = 0.2
"""A link carrying at least this share of the total mass is also drawn as a ball at its CoM
(a balance weight, a trunk)."""
SHORTEST_BONE_M = 1e-4
"""Bones shorter than this are not drawn (joints stacked at one point, e.g. a hip's yaw,
roll and pitch) [m]."""
_KEYS = ("t", "q", "zmp_wholebody", "zmp_planned", "contact_left", "contact_right",
         "sole_points_left", "sole_points_right", "urdf")


class Side(str, Enum):
    """Which part of the body a bone belongs to (it decides its colour)."""

    LEFT = "left"
    RIGHT = "right"
    BODY = "body"


def side_of(name: str) -> Side:
    """``left`` / ``right`` by a joint's or link's name prefix, else the body."""
    if name.startswith("left"):
        return Side.LEFT
    if name.startswith("right"):
        return Side.RIGHT
    return Side.BODY


@dataclass(frozen=True)
class Bone:
    """A segment fixed in one link's frame."""

    link: int
    """Index of the link (in :attr:`Motion.links`) that carries it."""
    start: Array
    """(3,) first end in the link's frame [m]."""
    end: Array
    """(3,) second end in the link's frame [m]."""
    side: Side
    """Left leg, right leg or the rest of the body."""
    name: str
    """The joint or frame it leads to."""


@dataclass(frozen=True)
class Mass:
    """A heavy link's centre of mass (see :data:`HEAVY_SHARE`)."""

    link: int
    """Index of the link in :attr:`Motion.links`."""
    centre: Array
    """(3,) CoM in the link's frame [m]."""
    mass: float
    """Mass [kg]."""


@dataclass(frozen=True)
class Foot:
    """A foot's sole polygon, carried by its ankle's link."""

    link: int
    """Index of the ankle's link in :attr:`Motion.links`."""
    sole: Array
    """(M, 3) sole polygon in that link's frame, counter-clockwise seen from above [m]."""
    footholds: list[Array]
    """(M, 2) outlines of the planned footholds on the ground, in stepping order [m]."""


@dataclass(frozen=True)
class Motion:
    """Everything a view of the walk draws, at ``N`` sample times."""

    name: str
    """The problem's name."""
    model: str
    """The whole-body model's name."""
    verdict: str
    """The whole-body verdict (``verified`` or ``not verified``)."""
    t: Array
    """(N,) sample times [s]."""
    links: tuple[str, ...]
    """URDF names of the moving links."""
    placements: Array
    """(N, L, 4, 4) world pose of each link's frame at each sample."""
    bones: tuple[Bone, ...]
    """Segments of the links."""
    masses: tuple[Mass, ...]
    """Heavy links."""
    left: Foot
    """The left foot."""
    right: Foot
    """The right foot."""
    com: Array
    """(N, 3) whole-body CoM of the stored configurations [m]."""
    com_planned: Array
    """(N, 3) CoM of the plan [m]."""
    zmp_planned: Array
    """(N, 2) ZMP of the plan [m]."""
    zmp_wholebody: Array
    """(N, 2) ZMP of the whole-body model [m]."""
    contact_left: NDArray[np.bool_]
    """(N,) left foot on the ground."""
    contact_right: NDArray[np.bool_]
    """(N,) right foot on the ground."""
    supports: list[Array]
    """Distinct support polygons (K, 2) of the walk, counter-clockwise [m]."""
    support_index: NDArray[np.int64]
    """(N,) index into :attr:`supports` of each sample's polygon (-1: no foot down)."""

    @property
    def n(self) -> int:
        """Number of samples."""
        return len(self.t)

    def sampled(self, stride: int) -> Motion:
        """Every ``stride``-th sample, the last one always kept."""
        if stride <= 1:
            return self
        index = np.arange(0, self.n, stride)
        if index[-1] != self.n - 1:
            index = np.append(index, self.n - 1)
        per_sample = ("t", "placements", "com", "com_planned", "zmp_planned",
                      "zmp_wholebody", "contact_left", "contact_right", "support_index")
        return dataclasses.replace(self, **{k: getattr(self, k)[index] for k in per_sample})

    def world(self, link: int, points: Array) -> Array:
        """(N, P, 3) world positions of ``points`` (P, 3) fixed in ``link``'s frame."""
        pose = self.placements[:, link]
        return np.einsum("nij,pj->npi", pose[:, :3, :3], points) + pose[:, None, :3, 3]

    def bone_ends(self) -> Array:
        """(N, B, 2, 3) world ends of every bone at every sample [m]."""
        return np.stack([self.world(b.link, np.stack([b.start, b.end]))
                         for b in self.bones], axis=1)

    def sole(self, foot: Foot) -> Array:
        """(N, M, 3) world sole polygon of ``foot`` at every sample [m]."""
        return self.world(foot.link, foot.sole)

    def phase(self, k: int) -> str:
        """What is on the ground at sample ``k``, in words."""
        left, right = bool(self.contact_left[k]), bool(self.contact_right[k])
        if left and right:
            return "double support"
        if left or right:
            return f"{'left' if left else 'right'} single support"
        return "flight"


def _read_npz(path: Path) -> dict[str, Any]:
    if not path.is_file():
        raise ProblemError(str(path.parent), "", f"has no {WHOLEBODY_NPZ}: the gait was not "
                           "verified (run optgait verify DIR, or solve with a robot.model)")
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
    except (OSError, ValueError) as exc:
        raise ProblemError(str(path), "", f"cannot read it ({exc})") from None
    missing = [k for k in _KEYS if k not in arrays]
    if missing:
        raise ProblemError(str(path), missing[0], "missing (written by optgait verify since "
                           "0.1; re-run optgait verify DIR)")
    return arrays


def _link_frames(model: pin.Model) -> list[int]:
    """For joints 1 .. njoints-1, the frame of the URDF link each carries."""
    frames = []
    for j in range(1, model.njoints):
        bodies = [f for f, frame in enumerate(model.frames)
                  if frame.parentJoint == j and frame.type == pin.FrameType.BODY]
        joint = [f for f, frame in enumerate(model.frames)
                 if frame.parentJoint == j and frame.type == pin.FrameType.JOINT]
        frames.append(bodies[0] if bodies else joint[0])
    return frames


def _frame(model: pin.Model, name: str, field: str, source: str) -> int:
    if not model.existFrame(name):
        raise ProblemError(source, field, f"frame {name!r} is not in the model's URDF")
    return int(model.getFrameId(name))


def _runs(mask: NDArray[np.bool_]) -> list[int]:
    """First sample of each run of True."""
    mask = np.asarray(mask, dtype=bool)
    return [int(k) for k in np.flatnonzero(mask & ~np.concatenate([[False], mask[:-1]]))]


def _supports(solution: Solution) -> tuple[list[Array], NDArray[np.int64]]:
    """Distinct support polygons of the plan and each sample's index into them.

    The sole points on the ground at each sample (a rolling foot's edge), from the planned
    ankle poses (``optgait.geometry.support_runs``).
    """
    polygons: list[Array] = []
    keys: dict[tuple[float, ...], int] = {}
    index = np.full(len(solution.t), -1, dtype=np.int64)
    for first, end, vertices in support_runs([solution.contact_left, solution.contact_right],
                                             solution.foot_points()):
        key = tuple(np.round(vertices.ravel(), 6))
        if key not in keys:
            keys[key] = len(polygons)
            polygons.append(vertices)
        index[first:end] = keys[key]
    return polygons, index


def load_motion(directory: str | Path) -> Motion:
    """The walk stored in a verified output directory.

    Raises:
        ProblemError: (exit code 2) the directory, ``report.json`` or ``solution.npz`` is
            missing or unreadable, there is no ``wholebody.npz`` (the gait was not
            verified), or its arrays do not fit the URDF beside it.

    """
    from optgait.wholebody.urdf import build_model
    from optgait.wholebody.verify_command import read_directory

    directory = Path(directory)
    problem, solution, report = read_directory(directory)
    npz_path = directory / WHOLEBODY_NPZ
    arrays = _read_npz(npz_path)
    urdf_path = directory / str(arrays["urdf"])
    try:
        text = urdf_path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ProblemError(str(urdf_path), "", f"cannot read the model's URDF "
                           f"({exc.strerror or type(exc).__name__})") from None
    model = build_model(text, str(urdf_path), "urdf")
    q = np.asarray(arrays["q"], dtype=float)
    t = np.asarray(arrays["t"], dtype=float)
    if q.ndim != 2 or q.shape != (len(t), model.nq):
        raise ProblemError(str(npz_path), "q", f"has shape {q.shape}; the URDF beside it needs "
                           f"({len(t)}, {model.nq})")
    if len(solution.t) != len(t):
        raise ProblemError(str(npz_path), "t", f"has {len(t)} samples, solution.npz "
                           f"{len(solution.t)}: they are not from the same solve")
    frames = problem.robot.frames
    source = str(directory / "report.json")
    ankle_frames = (_frame(model, frames.left_ankle, "robot.frames.left_ankle", source),
                    _frame(model, frames.right_ankle, "robot.frames.right_ankle", source))

    link_frames = _link_frames(model)
    data = model.createData()
    placements = np.empty((len(t), len(link_frames), 4, 4))
    com = np.empty((len(t), 3))
    for k, qk in enumerate(q):
        com[k] = pin.centerOfMass(model, data, qk)  # also runs the forward kinematics
        pin.updateFramePlacements(model, data)
        for i, f in enumerate(link_frames):
            placements[k, i] = data.oMf[f].homogeneous

    def in_link(i: int, point_in_joint: Array) -> Array:
        """A point given in joint ``i + 1``'s frame, in its link's frame."""
        return np.asarray(model.frames[link_frames[i]].placement.actInv(point_in_joint))

    bones = []
    for i in range(len(link_frames)):
        origin = in_link(i, np.zeros(3))
        for j in range(2, model.njoints):
            if model.parents[j] == i + 1:
                end = in_link(i, model.jointPlacements[j].translation)
                if np.linalg.norm(end - origin) >= SHORTEST_BONE_M:
                    bones.append(Bone(i, origin, end, side_of(model.names[j]),
                                      model.names[j]))
    total = sum(inertia.mass for inertia in model.inertias)
    masses = tuple(Mass(j - 1, in_link(j - 1, model.inertias[j].lever),
                        float(model.inertias[j].mass))
                   for j in range(1, model.njoints)
                   if model.inertias[j].mass >= HEAVY_SHARE * total)
    for heavy in masses:  # a rod to the mass (a balance weight's, a trunk's), attached
        origin = in_link(heavy.link, np.zeros(3))
        if np.linalg.norm(heavy.centre - origin) >= SHORTEST_BONE_M:
            bones.append(Bone(heavy.link, origin, heavy.centre, Side.BODY,
                              f"{model.names[heavy.link + 1]}_mass"))

    feet = []
    for side, frame, points, outline, ankle, contact in (
            (Side.LEFT, ankle_frames[0], arrays["sole_points_left"], solution.sole_left,
             solution.ankle_left, solution.contact_left & (solution.pitch_left == 0.0)),
            (Side.RIGHT, ankle_frames[1], arrays["sole_points_right"], solution.sole_right,
             solution.ankle_right, solution.contact_right & (solution.pitch_right == 0.0))):
        link = int(model.frames[frame].parentJoint) - 1
        height = float(np.mean(np.asarray(points, dtype=float)[:, 2]))  # sole plane
        in_ankle = np.column_stack([outline, np.full(len(outline), height)])
        ankle_pose = model.frames[frame].placement
        sole = np.array([in_link(link, ankle_pose.act(p)) for p in in_ankle])
        ankle_origin = in_link(link, ankle_pose.translation)
        bones.append(Bone(link, ankle_origin, sole.mean(axis=0), side, f"{side.value}_sole"))
        footholds = [ankle[k, :2] + outline for k in _runs(contact)]
        feet.append(Foot(link, sole, footholds))

    supports, support_index = _supports(solution)
    verification = report.get("verification")
    verdict = str(verification.get("verdict", "")) if isinstance(verification, dict) else ""
    contact_left = np.asarray(arrays["contact_left"], dtype=bool)
    contact_right = np.asarray(arrays["contact_right"], dtype=bool)
    return Motion(
        name=problem.name, model=urdf_path.stem, verdict=verdict, t=t,
        links=tuple(model.frames[f].name for f in link_frames), placements=placements,
        bones=tuple(bones), masses=masses, left=feet[0], right=feet[1], com=com,
        com_planned=np.asarray(arrays.get("com_planned", solution.com), dtype=float),
        zmp_planned=np.asarray(arrays["zmp_planned"], dtype=float),
        zmp_wholebody=np.asarray(arrays["zmp_wholebody"], dtype=float),
        contact_left=contact_left, contact_right=contact_right, supports=supports,
        support_index=support_index)
