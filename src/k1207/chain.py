"""A serial chain of 7 revolute joints as data: what the compiled kernels evaluate.

Built from any Pinocchio model (a URDF with its locked joints already folded into fixed
placements by ``pinocchio.buildReducedModel``). Each joint j = 1 … 7 gets a frame J_j whose z axis
is the joint axis and whose origin is on it, so one joint's motion is Rot_z(q_j) in that frame:

    ^0J_j = ^0J_{j-1} · P_j · Rot_z(q_j),     ^0J_0 = identity (the model's world frame),

with P_j fixed. Every frame the arm reads (link frames, S, E, W, the end effector) is a fixed
placement X_f in the frame of its parent joint: ^0T_f = ^0J_{k(f)} X_f. For the K-1207's URDF the
joint frames are exactly the D-H frames F_j and P_j is eq. 1's ^{j-1}T_j at θ_j = 0.

:func:`chain_from_model` refuses, with :class:`~k1207.exceptions.ModelNotSupported` saying why, any
model that is not this (a prismatic joint, joints not in one chain); the arm then evaluates
through Pinocchio.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from .exceptions import ModelNotSupported

__all__ = ["FRAME_ROW", "HEADER", "JOINT_ROW", "Chain", "chain_from_model"]

Array = NDArray[np.float64]

# layout of Chain.packed: header, then 7 joint rows, then one row per frame
HEADER = 4  # [number of frames F, index of S, of E, of W]; the end effector is frame F − 1
JOINT_ROW = 19  # P_j: rotation row-major (9), translation (3), signed-permutation flag, indices (3), signs (3)
FRAME_ROW = 13  # parent joint k (0 = world), X_f rotation row-major (9), translation (3)
N_JOINTS = 7
_AXIS_TOL = 1e-12  # a joint whose motion is not a pure rotation to this accuracy is refused


@dataclass(frozen=True)
class Chain:
    """Joint placements P_j (7, 4, 4), frames X_f (F, 4, 4) with their parent joints, and roles.

    ``frames`` lists the link frames first, then S, E, W and the end effector (the last row):
    ``frames[:n_links]`` are the arm's link frames (``point``/``frame`` indices), and
    ``shoulder``, ``elbow``, ``wrist``, ``end_effector`` are row indices.
    """

    placements: Array
    frames: Array
    parents: NDArray[np.int64]
    n_links: int

    @property
    def shoulder(self) -> int:
        return self.n_links

    @property
    def elbow(self) -> int:
        return self.n_links + 1

    @property
    def wrist(self) -> int:
        return self.n_links + 2

    @property
    def end_effector(self) -> int:
        return self.n_links + 3

    @property
    def packed(self) -> Array:
        """One float64 vector (layout :data:`HEADER`, :data:`JOINT_ROW`, :data:`FRAME_ROW`) for the kernels."""
        F = len(self.frames)
        out = np.empty(HEADER + N_JOINTS * JOINT_ROW + F * FRAME_ROW)
        out[:HEADER] = F, self.shoulder, self.elbow, self.wrist
        joints = out[HEADER : HEADER + N_JOINTS * JOINT_ROW].reshape(N_JOINTS, JOINT_ROW)
        joints[:, :9] = self.placements[:, :3, :3].reshape(N_JOINTS, 9)
        joints[:, 9:12] = self.placements[:, :3, 3]
        for j, P in enumerate(self.placements):
            perm = _signed_permutation(P[:3, :3])
            if perm is not None:
                joints[j, 12] = 1.0
                joints[j, 13:16], joints[j, 16:19] = perm
            else:
                joints[j, 12:] = 0.0
        rows = out[HEADER + N_JOINTS * JOINT_ROW :].reshape(F, FRAME_ROW)
        rows[:, 0] = self.parents
        rows[:, 1:10] = self.frames[:, :3, :3].reshape(F, 9)
        rows[:, 10:] = self.frames[:, :3, 3]
        return out


def _signed_permutation(R: Array) -> tuple[Array, Array] | None:
    """(k, s) with column m of R equal to s_m e_{k_m}, when R is exactly a signed permutation."""
    k = np.argmax(np.abs(R), axis=0)
    s = R[k, np.arange(3)]
    P = np.zeros((3, 3))
    P[k, np.arange(3)] = s
    if len(set(k.tolist())) == 3 and np.all(np.abs(s) == 1.0) and np.array_equal(P, R):
        return k.astype(np.float64), s
    return None


def _snap(R: Array) -> Array:
    """R with entries within 1e-15 of 0 or ±1 made exact: cos(π/2) = 6e-17 from a URDF's rpy is rounding."""
    out = R.copy()
    for v in (0.0, 1.0, -1.0):
        out[np.abs(R - v) <= 1e-15] = v
    return out


def _axis_frame(axis: Array) -> Array:
    """A rotation whose third column is the unit ``axis``; exact (a signed permutation) for ±x, ±y, ±z."""
    k = int(np.argmax(np.abs(axis)))
    if abs(abs(axis[k]) - 1.0) == 0.0:  # a coordinate axis: permute exactly
        z = np.zeros(3)
        z[k] = np.sign(axis[k])
        x = np.zeros(3)
        x[(k + 1) % 3] = 1.0
        return np.column_stack((x, np.cross(z, x), z))
    helper = np.eye(3)[int(np.argmin(np.abs(axis)))]
    x = np.cross(helper, axis)
    x /= np.linalg.norm(x)
    return np.column_stack((x, np.cross(axis, x), axis))


def _joint_axis(model: pin.Model, data: pin.Data, j: int) -> Array:
    """Unit axis of joint j in its own frame, or ModelNotSupported if it is not one revolute dof."""
    joint = model.joints[j]
    name = joint.shortname()
    if joint.nq != 1 or joint.nv != 1 or not name.startswith(("JointModelR", "JointModelRevolute")):
        raise ModelNotSupported(
            f"joint {model.names[j]!r} is a {name} (nq = {joint.nq}): the kernels take revolute joints"
        )
    q = pin.neutral(model)
    q[joint.idx_q] += 1.0
    pin.forwardKinematics(model, data, q)
    motion = model.jointPlacements[j].inverse() * data.liMi[j]  # the joint's own motion at 1 rad
    w = pin.log3(motion.rotation)
    if np.linalg.norm(motion.translation) > _AXIS_TOL or abs(np.linalg.norm(w) - 1.0) > 1e-9:
        raise ModelNotSupported(f"joint {model.names[j]!r} does not rotate about an axis through its origin")
    return np.asarray(w / np.linalg.norm(w), dtype=np.float64)


def chain_from_model(model: pin.Model, link_frames: Sequence[int], sew: Sequence[int], end_effector: int) -> Chain:
    """The chain of a 7-DOF Pinocchio model; frames are Pinocchio frame ids (link frames, then S, E, W).

    Raises :class:`~k1207.exceptions.ModelNotSupported` unless the model is 7 one-dof revolute
    joints, each the child of the previous.
    """
    if model.njoints != N_JOINTS + 1:
        raise ModelNotSupported(f"the kernels take 7 joints in a chain, the model has {model.njoints - 1}")
    for j in range(2, N_JOINTS + 1):
        if model.parents[j] != j - 1:
            raise ModelNotSupported(
                f"joint {model.names[j]!r} is not a child of {model.names[j - 1]!r}: the joints are not one chain"
            )
    data = model.createData()
    align = [np.eye(3)]  # A_j: the joint frame J_j = (Pinocchio's joint frame) · A_j
    placements = np.zeros((N_JOINTS, 4, 4))
    for j in range(1, N_JOINTS + 1):
        A = _axis_frame(_joint_axis(model, data, j))
        M = model.jointPlacements[j].homogeneous
        P = np.eye(4)
        P[:3, :3] = _snap(align[j - 1].T @ M[:3, :3] @ A)  # P_j = A_{j-1}ᵀ M_j A_j
        P[:3, 3] = align[j - 1].T @ M[:3, 3]
        placements[j - 1] = P
        align.append(A)
    ids = [*link_frames, *sew, end_effector]
    frames = np.zeros((len(ids), 4, 4))
    parents = np.zeros(len(ids), dtype=np.int64)
    for row, i in enumerate(ids):
        f = model.frames[i]
        k = int(f.parentJoint)
        X = f.placement.homogeneous
        frames[row] = np.eye(4)
        frames[row, :3, :3] = _snap(align[k].T @ X[:3, :3])
        frames[row, :3, 3] = align[k].T @ X[:3, 3]
        parents[row] = k
    return Chain(placements, frames, parents, len(link_frames))
