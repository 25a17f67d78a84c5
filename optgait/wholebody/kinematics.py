"""Forward kinematics, CoM and frame Jacobians of many configurations at once (NumPy).

Pinocchio evaluates one configuration per call; called from Python for each of the 1,601
samples of a 10 ms walk, the call overhead is most of the whole-body IK's time.  This
module evaluates a whole trajectory with a few NumPy operations per joint, for the models
optgait builds and loads: a free-flyer root and revolute joints (Pinocchio's ``RX``,
``RY``, ``RZ`` and ``RevoluteUnaligned``).  :func:`batch_kinematics` returns ``None`` for
any other model, whose callers keep the per-configuration path.

Conventions are Pinocchio's: ``q = (base position, base quaternion (x, y, z, w), joint
angles)``, the free flyer's velocity is its twist in the base frame (linear, angular), and
Jacobians are ``LOCAL_WORLD_ALIGNED`` (world axes, about the frame's origin).  The tests
compare every quantity with Pinocchio's to 1e-11.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

Array = NDArray[np.float64]
Index = NDArray[np.bool_] | NDArray[np.int64]
"""Configurations selected from a :class:`Poses`: a mask or indices."""

_AXES = {"JointModelRX": (1.0, 0.0, 0.0), "JointModelRY": (0.0, 1.0, 0.0),
         "JointModelRZ": (0.0, 0.0, 1.0)}


def _skew(r: Array) -> Array:
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


@dataclass(frozen=True)
class Poses:
    """World placements of every joint and of the requested frames at M configurations.

    Joint-major arrays: ``rotation[j]`` is joint ``j``'s (M, 3, 3), contiguous, so that a
    child's product reads its parent's without a copy and :meth:`take` is one indexing per
    array.
    """

    rotation: Array
    """(njoints, M, 3, 3) rotations (0: the universe)."""
    position: Array
    """(njoints, M, 3) origins [m]."""
    frame_rotation: dict[int, Array]
    """Per requested frame id, (M, 3, 3)."""
    frame_position: dict[int, Array]
    """Per requested frame id, (M, 3) [m]."""
    com: Array
    """(M, 3) whole-body centre of mass [m]."""
    body_moment: Array
    """(njoints, M, 3) mass times CoM of each joint's body [kg m]."""
    axes: Array
    """(njoints, M, 3) world axis of each revolute joint (0 for the universe and the free
    flyer)."""

    def take(self, index: Index) -> Poses:
        """The poses of the configurations ``index`` selects."""
        return Poses(rotation=self.rotation[:, index], position=self.position[:, index],
                     frame_rotation={f: r[index] for f, r in self.frame_rotation.items()},
                     frame_position={f: p[index] for f, p in self.frame_position.items()},
                     com=self.com[index], body_moment=self.body_moment[:, index],
                     axes=self.axes[:, index])


class BatchKinematics:
    """Kinematics of one model's trajectory; build with :func:`batch_kinematics`."""

    def __init__(self, model: pin.Model, frames: Sequence[int]) -> None:
        self.model = model
        self.nq, self.nv = model.nq, model.nv
        self.njoints = model.njoints
        self.parents = [int(model.parents[j]) for j in range(model.njoints)]
        self.idx_q = [int(model.joints[j].idx_q) for j in range(model.njoints)]
        self.idx_v = [int(model.joints[j].idx_v) for j in range(model.njoints)]
        self.axis: list[Array] = [np.zeros(3), np.zeros(3)]
        # per joint, R0, R0 K, R0 K^2 and p0: its rotation R0 (I + s K + (1 - c) K^2) and
        # origin in its parent's frame (K the cross-product matrix of its axis)
        self.local: list[tuple[Array, Array, Array, Array]] = []
        self.coordinate: list[tuple[int, int, int, float] | None] = []
        for j in range(model.njoints):
            placement = model.jointPlacements[j]
            r0, p0 = np.asarray(placement.rotation), np.asarray(placement.translation)
            if j >= 2:
                joint = model.joints[j]
                axis = np.asarray(_AXES.get(joint.shortname())
                                  or joint.extract().axis, dtype=float)
                axis = axis / np.linalg.norm(axis)
                k = _skew(axis)
                self.axis.append(axis)
                self.local.append((r0, r0 @ k, r0 @ k @ k, p0))
                # an axis along +-x, y or z turns two columns only: (k, a, b, sign)
                along = np.flatnonzero(np.abs(axis) > 1.0 - 1e-15)
                self.coordinate.append(
                    None if len(along) != 1 else
                    (int(along[0]), (int(along[0]) + 1) % 3, (int(along[0]) + 2) % 3,
                     float(np.sign(axis[along[0]]))))
            else:
                self.local.append((r0, np.zeros((3, 3)), np.zeros((3, 3)), p0))
                self.coordinate.append(None)
        self.aligned = [bool(np.array_equal(r0, np.eye(3))) for r0, *_ in self.local]
        self.mass = np.array([float(model.inertias[j].mass) for j in range(model.njoints)])
        self.mass[0] = 0.0  # the universe's body does not move
        self.lever = [np.asarray(model.inertias[j].lever, dtype=float)
                      for j in range(model.njoints)]
        self.total_mass = float(self.mass.sum())
        # which joints sit off their parent's origin, which bodies' CoM off their joint's
        self.offset = [bool(np.any(p0)) for *_, p0 in self.local]
        self.centred = [not np.any(lever) for lever in self.lever]
        self.frames = {int(f): (int(model.frames[f].parentJoint),
                                np.asarray(model.frames[f].placement.rotation),
                                np.asarray(model.frames[f].placement.translation))
                       for f in frames}
        # each frame's [rotation | translation] in its joint's frame, for one product
        self.frame_placement = {f: np.hstack([r, p[:, None]])
                                for f, (_, r, p) in self.frames.items()}
        self.frame_at_joint = {f: bool(np.array_equal(r, np.eye(3)) and not np.any(p))
                               for f, (_, r, p) in self.frames.items()}
        # the free flyer at the universe's origin, unrotated: its pose is q's own
        self.root_at_origin = (self.parents[1] == 0 and self.aligned[1]
                               and not np.any(self.local[1][3]))
        self.supports = [list(int(i) for i in model.supports[j])
                         for j in range(model.njoints)]
        # the subtree of each joint (itself and its descendants), for the CoM Jacobian
        self.subtree: list[list[int]] = [[] for _ in range(model.njoints)]
        for j in range(model.njoints):
            for i in self.supports[j]:
                self.subtree[i].append(j)
        self.subtree_mass = np.array([self.mass[s].sum() for s in self.subtree])
        self._columns_cache: dict[tuple[tuple[int, ...], tuple[int, ...]],
                                  tuple[list[int], list[int] | slice]] = {}

    def poses(self, q: Array) -> Poses:
        """Placements of every joint and requested frame, and the CoM, at ``q`` (M, nq)."""
        m = len(q)
        nj = self.njoints
        rot = np.empty((nj, m, 3, 3))
        rot[0] = np.eye(3)
        pos = np.zeros((nj, m, 3))
        moment = np.zeros((nj, m, 3))
        axes = np.zeros((nj, m, 3))
        angles = np.ascontiguousarray(q[:, 7:].T)
        sin, cos = np.sin(angles), np.cos(angles)  # all joint angles at once, (joints, M)
        for j in range(1, nj):
            parent = self.parents[j]
            rp = rot[parent].reshape(3 * m, 3)
            rj = rot[j]
            flat = rj.reshape(3 * m, 3)  # a view: the products are written into rot[j]
            r0, rk, rkk, p0 = self.local[j]
            if j == 1 and self.root_at_origin:  # the values of 0 + I q and I R(quat)
                pos[j] = q[:, :3]
                rj[:] = quaternion_matrix(q[:, 3:7])
                self._moment(j, pos, flat, moment)
                continue
            if self.offset[j]:
                pos[j] = pos[parent] + (rp @ p0).reshape(m, 3)
            else:  # at its parent's origin: the value of pos[parent] + R_p 0
                pos[j] = pos[parent]
            coordinate = self.coordinate[j]
            if j == 1:  # the free flyer: base position and quaternion
                self._joint_axes(j, rp, flat)
                pos[j] += np.einsum("nij,nj->ni", rj, q[:, :3])
                rj[:] = rj @ quaternion_matrix(q[:, 3:7])
            elif coordinate is not None:  # R_p R0 R_k(theta): columns a, b turn
                i = self.idx_q[j] - 7
                k, a, b, sign = coordinate
                if self.aligned[j]:  # R_p's columns, read in place
                    base = rot[parent]
                    rj[:, :, k] = base[:, :, k]
                    ca, cb = base[:, :, a], base[:, :, b]
                else:
                    np.matmul(rp, r0, out=flat)
                    ca, cb = rj[:, :, a].copy(), rj[:, :, b].copy()
                c, sn = cos[i][:, None], sign * sin[i][:, None]
                rj[:, :, a] = c * ca + sn * cb
                rj[:, :, b] = c * cb - sn * ca
                axes[j] = sign * rj[:, :, k]  # R e_k: a column
            else:
                self._joint_axes(j, rp, flat)
                i = self.idx_q[j] - 7
                rj += (sin[i][:, None, None] * (rp @ rk).reshape(m, 3, 3)
                       + (1.0 - cos[i])[:, None, None] * (rp @ rkk).reshape(m, 3, 3))
                axes[j] = rj @ self.axis[j]
            self._moment(j, pos, flat, moment)
        frame_rot, frame_pos = {}, {}
        for f, (joint, _, _) in self.frames.items():
            if self.frame_at_joint[f]:  # the values of R [I | 0] and p + R 0
                frame_rot[f], frame_pos[f] = rot[joint], pos[joint]
                continue
            prod = (rot[joint].reshape(3 * m, 3) @ self.frame_placement[f]).reshape(m, 3, 4)
            frame_rot[f] = prod[:, :, :3]
            frame_pos[f] = pos[joint] + prod[:, :, 3]
        return Poses(rotation=rot, position=pos, frame_rotation=frame_rot,
                     frame_position=frame_pos, com=moment.sum(axis=0) / self.total_mass,
                     body_moment=moment, axes=axes)

    def _joint_axes(self, j: int, rp: Array, flat: Array) -> None:
        """``flat`` (3 M, 3) = ``R_p R0``, joint ``j``'s frame before its own motion.

        A copy of ``R_p`` where the joint frame's axes are its parent's (``R0 = I``).
        """
        if self.aligned[j]:
            np.copyto(flat, rp)
        else:
            np.matmul(rp, self.local[j][0], out=flat)

    def _moment(self, j: int, pos: Array, flat: Array, moment: Array) -> None:
        """``moment[j]``, zero on entry: mass times the CoM of joint ``j``'s body.

        The same values as ``m (p + R c)`` without the products that give exact zeros: a
        massless body's stays 0, a body with its CoM at the joint's origin is ``m p``.
        """
        mass = self.mass[j]
        if not mass:
            return
        if self.centred[j]:
            np.multiply(mass, pos[j], out=moment[j])
        else:
            moment[j] = mass * (pos[j] + (flat @ self.lever[j]).reshape(len(pos[j]), 3))

    def point_jacobian(self, poses: Poses, point: Array, joint: int,
                       columns: Sequence[int], index: Index | None = None,
                       rows: str = "both", out: Array | None = None) -> Array:
        """(M, 6, len(columns)) LWA Jacobian of a point (M, 3) fixed to ``joint``'s body.

        ``columns`` are velocity indices, the free flyer's six first; those of joints that
        do not support ``joint`` are 0.  ``index``: only these of the poses' configurations
        (``point`` is given for all of them), without :meth:`Poses.take`'s copies.
        ``rows``: ``"linear"`` or ``"angular"`` for only those three rows ((M, 3,
        len(columns))).  ``out``: the array to fill, of that shape and zero where the
        Jacobian is (a view into a caller's stacked Jacobian saves a copy).
        """
        sel = slice(None) if index is None else index
        point = point[sel]
        linear, angular = rows in ("both", "linear"), rows in ("both", "angular")
        if rows not in ("both", "linear", "angular"):
            raise ValueError(f"rows must be 'both', 'linear' or 'angular', got {rows!r}")
        if out is None:
            out = np.zeros((len(point), 6 if rows == "both" else 3, len(columns)))
        lin = out[:, :3] if linear else None
        ang = (out[:, 3:] if rows == "both" else out) if angular else None
        if 1 in self.supports[joint]:
            r1 = poses.rotation[1][sel]
            if lin is not None:
                lin[:, :, :3] = r1
                _base_angular(r1, point - poses.position[1][sel], lin[:, :, 3:6])
            if ang is not None:
                ang[:, :, 3:6] = r1
        joints, cols = self._columns(self.supports[joint], columns)
        if joints:
            rows_k = _rows(joints, index)
            axes = poses.axes[rows_k]  # (k, M, 3)
            if lin is not None:
                _cross_columns(axes, point[None] - poses.position[rows_k], lin, cols)
            if ang is not None:
                ang[:, :, cols] = axes.transpose(1, 2, 0)
        return out

    def frame_jacobian(self, poses: Poses, frame: int, columns: Sequence[int],
                       index: Index | None = None, rows: str = "both",
                       out: Array | None = None) -> Array:
        """(M, 6, len(columns)) LWA Jacobian of a requested frame.

        ``index``, ``rows``, ``out``: as :meth:`point_jacobian`'s.
        """
        return self.point_jacobian(poses, poses.frame_position[frame], self.frames[frame][0],
                                   columns, index, rows, out)

    def com_jacobian(self, poses: Poses, columns: Sequence[int],
                     index: Index | None = None) -> Array:
        """(M, 3, len(columns)) Jacobian of the CoM (Pinocchio's ``jacobianCenterOfMass``).

        ``index``: as :meth:`point_jacobian`'s.
        """
        sel = slice(None) if index is None else index
        com = poses.com[sel]
        out = np.zeros((len(com), 3, len(columns)))
        r1 = poses.rotation[1][sel]
        out[:, :, :3] = r1
        _base_angular(r1, com - poses.position[1][sel], out[:, :, 3:6])
        joints, cols = self._columns(range(2, self.njoints), columns)
        if joints:
            moment = poses.body_moment[:, sel].copy()
            for j in range(self.njoints - 1, 1, -1):  # each subtree's, leaves first
                moment[self.parents[j]] += moment[j]
            # mass of each subtree times (its CoM - the joint's origin), over the total mass
            rows_k = _rows(joints, index)
            lever = (moment[joints] - self.subtree_mass[joints, None, None]
                     * poses.position[rows_k]) / self.total_mass
            _cross_columns(poses.axes[rows_k], lever, out, cols)
        return out

    def _columns(self, joints: Sequence[int], columns: Sequence[int]
                 ) -> tuple[list[int], list[int] | slice]:
        """The revolute ``joints`` whose velocity index is in ``columns``, and its position.

        The positions as a slice where they are consecutive (a view to write, not a scatter).
        """
        key = (tuple(joints), tuple(columns))
        cached = self._columns_cache.get(key)
        if cached is not None:
            return cached
        if list(columns[:6]) != list(range(6)):
            raise ValueError("the free flyer's six velocity columns must come first")
        where = {c: i for i, c in enumerate(columns)}
        found = [j for j in joints if j >= 2 and self.idx_v[j] in where]
        cols = [where[self.idx_v[j]] for j in found]
        result: tuple[list[int], list[int] | slice] = (
            found, slice(cols[0], cols[-1] + 1)
            if cols and cols == list(range(cols[0], cols[-1] + 1)) else cols)
        self._columns_cache[key] = result
        return result


def _rows(joints: list[int], index: Index | None
          ) -> tuple[NDArray[np.intp], NDArray[np.intp]] | list[int]:
    """The rows of ``joints`` at the configurations ``index`` of a joint-major array.

    One gather, not all configurations first and then the selection.
    """
    if index is None:
        return joints
    sel = np.flatnonzero(index) if index.dtype == np.bool_ else np.asarray(index, np.intp)
    return np.asarray(joints, np.intp)[:, None], sel[None, :]


def cross(a: Array, b: Array) -> Array:
    """``np.cross(a, b)`` of arrays (..., 3), by its component formulas.

    The same products and differences as NumPy's, hence the same bits, without its axis
    handling (most of its time for short vectors).
    """
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    np.subtract(a1 * b2, a2 * b1, out=out[..., 0])
    np.subtract(a2 * b0, a0 * b2, out=out[..., 1])
    np.subtract(a0 * b1, a1 * b0, out=out[..., 2])
    return out


def _cross_columns(a: Array, b: Array, out: Array, cols: list[int] | slice) -> None:
    """``out[:, :, cols] = np.cross(a, b).transpose(1, 2, 0)`` for ``a``, ``b`` (k, M, 3)."""
    out[:, :, cols] = cross(a, b).transpose(1, 2, 0)


def _base_angular(r1: Array, lever: Array, out: Array) -> None:
    """Fill ``out`` (M, 3, 3): a point's velocity per base-frame rate, at ``lever`` from it.

    Column c: (R1 e_c) x lever, i.e. -[lever]x R1.
    """
    out[:] = cross(r1.transpose(0, 2, 1), lever[:, None, :]).transpose(0, 2, 1)


BLOCK = 2048
"""Configurations :func:`blocks` hands out at once: the arrays of :meth:`BatchKinematics.poses`
(2048 x 16 x 9 doubles for a 15-joint model: 2.4 MB) then stay in the cache."""


def blocks(n: int) -> list[slice]:
    """Consecutive slices of at most :data:`BLOCK` of ``range(n)``."""
    return [slice(first, min(first + BLOCK, n)) for first in range(0, n, BLOCK)]


@dataclass(frozen=True)
class TrajectoryPoses:
    """:meth:`BatchKinematics.poses` of a whole trajectory, block by block (:func:`blocks`).

    Evaluated once per verification and read by everything that needs the kinematics of
    the same joint trajectory (torques, CoM, hips), each as if it had evaluated them itself.
    """

    batch: BatchKinematics
    """The kinematics, with the frames every reader asks for."""
    parts: tuple[tuple[slice, Poses], ...]
    """The configurations of each block and their poses."""

    def com(self) -> Array:
        """(N, 3) whole-body CoM [m]."""
        return np.concatenate([poses.com for _, poses in self.parts])

    def frame_position(self, frame: int) -> Array:
        """(N, 3) origin of a requested frame [m]."""
        return np.concatenate([poses.frame_position[frame] for _, poses in self.parts])


def trajectory_poses(model: pin.Model, frames: Sequence[int],
                     q: Array) -> TrajectoryPoses | None:
    """The poses of every configuration of ``q`` (N, nq), with ``frames`` placed.

    None where :func:`batch_kinematics` does not apply.
    """
    batch = batch_kinematics(model, frames)
    if batch is None:
        return None
    return TrajectoryPoses(batch, tuple((block, batch.poses(np.asarray(q[block], dtype=float)))
                                        for block in blocks(len(q))))


def batch_kinematics(model: pin.Model, frames: Sequence[int]) -> BatchKinematics | None:
    """The batched kinematics of ``model`` with ``frames`` placed, or None if unsupported.

    Supported: joint 1 a free flyer, every other joint revolute with one coordinate.
    """
    if model.njoints < 2 or model.joints[1].shortname() != "JointModelFreeFlyer":
        return None
    for j in range(2, model.njoints):
        name = model.joints[j].shortname()
        if name not in _AXES and name != "JointModelRevoluteUnaligned":
            return None
    return BatchKinematics(model, frames)


def quaternion_matrix(quat: Array) -> Array:
    """Rotation matrices (M, 3, 3) of unit quaternions (M, 4) in Pinocchio's (x, y, z, w)."""
    x, y, z, w = (quat[:, i] for i in range(4))
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
    ], axis=1)


def log3(rotation: Array) -> tuple[Array, Array]:
    """Rotation vectors (M, 3) of rotation matrices (M, 3, 3), and their angles (M,) [rad].

    ``theta = atan2(|w|, (tr R - 1) / 2)`` with ``w`` the axial vector of the antisymmetric
    part (accurate for small angles, unlike ``arccos``); angles near pi are returned too,
    but their axis is inaccurate (callers reject them).
    """
    r = rotation
    w = 0.5 * np.stack([r[:, 2, 1] - r[:, 1, 2], r[:, 0, 2] - r[:, 2, 0],
                        r[:, 1, 0] - r[:, 0, 1]], axis=1)
    sin = np.linalg.norm(w, axis=1)
    cos = 0.5 * (r[:, 0, 0] + r[:, 1, 1] + r[:, 2, 2] - 1.0)
    theta = np.arctan2(sin, cos)
    small = sin < 1e-8
    factor = np.where(small, 1.0 + theta * theta / 6.0, theta / np.where(small, 1.0, sin))
    return w * factor[:, None], theta


def integrate(q: Array, dv: Array) -> Array:
    """Configurations ``q`` (M, nq) moved by velocities ``dv`` (M, nv) over unit time.

    The base: position + R dv_lin, quaternion times exp(dv_ang / 2) (a retraction that
    agrees with Pinocchio's ``integrate`` to first order, which Newton's method needs);
    the joints: plus ``dv``.  The quaternion is normalised.
    """
    out = q.copy()
    quat = q[:, 3:7]
    out[:, :3] += np.einsum("nij,nj->ni", quaternion_matrix(quat), dv[:, :3])
    w = dv[:, 3:6]
    angle = np.linalg.norm(w, axis=1)
    half = 0.5 * angle
    # sin(theta/2)/theta, with its series near 0
    scale = np.where(angle < 1e-8, 0.5 - angle * angle / 48.0,
                     np.sin(half) / np.where(angle < 1e-8, 1.0, angle))
    dx, dy, dz = (w[:, i] * scale for i in range(3))
    dw = np.cos(half)
    x, y, z, qw = (quat[:, i] for i in range(4))
    new = np.stack([qw * dx + x * dw + y * dz - z * dy,
                    qw * dy - x * dz + y * dw + z * dx,
                    qw * dz + x * dy - y * dx + z * dw,
                    qw * dw - x * dx - y * dy - z * dz], axis=1)
    out[:, 3:7] = new / np.linalg.norm(new, axis=1)[:, None]
    out[:, 7:] += dv[:, 6:]
    return out
