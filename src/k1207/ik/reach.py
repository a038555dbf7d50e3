"""Rigorous bounds on the distance of the end effector from the first joint's origin."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from .._numba import inline, jit_nogil

if TYPE_CHECKING:
    from ..arm import SEWArm

__all__ = [
    "FAST_DIRECTIONS",
    "FAST_GRID",
    "REACH_DIRECTIONS",
    "REACH_GRID",
    "reach_bound",
    "reach_interval",
    "wrist_interval",
]

Array = NDArray[np.float64]

REACH_GRID = 512  # samples per joint angle of each 2-joint half-chain in :func:`reach_interval`
REACH_DIRECTIONS = 256  # support directions in :func:`reach_interval`
FAST_GRID, FAST_DIRECTIONS = 128, 1024  # the cheap rigorous interval the compiled IK checks first
_REACH_CACHE: dict[bytes, tuple[float, float]] = {}


def reach_bound(arm: SEWArm) -> tuple[Array, float]:
    """(O, r): every end-effector position lies within r metres of O, the origin of the first joint.

    p_ee = O + R_1 t_2 + … + R_7 t_ee with t_i the fixed joint-to-joint translations of the model,
    so ‖p_ee − O‖ ≤ Σ‖t_i‖ (triangle inequality). A rigorous, loose bound, valid for any chain;
    :func:`reach_interval` is tight for chains of 7 revolute joints.
    """
    model = arm.model
    origin = model.jointPlacements[1].translation.copy()
    total = sum(float(np.linalg.norm(model.jointPlacements[j].translation)) for j in range(2, model.njoints))
    ee = model.frames[model.getFrameId(arm.end_effector)]
    total += float(np.linalg.norm(ee.placement.translation))
    return origin, total


def _revolute_axes(model: pin.Model) -> list[Array] | None:
    """Unit axis of each joint in its own frame; None unless the model is a chain of 7 one-dof revolute joints."""
    if model.njoints != 8 or any(model.parents[j] != j - 1 or model.joints[j].nq != 1 for j in range(1, 8)):
        return None
    data = model.createData()
    axes = []
    for j in range(1, 8):
        q = pin.neutral(model)
        q[model.joints[j].idx_q] += 1.0
        pin.forwardKinematics(model, data, q)
        X = model.jointPlacements[j].inverse() * data.liMi[j]  # the joint's own motion at 1 rad
        w = pin.log3(X.rotation)
        if np.linalg.norm(X.translation) > 1e-12 or abs(np.linalg.norm(w) - 1.0) > 1e-9:
            return None  # not a rotation by 1 rad about an axis through the joint origin
        axes.append(w / np.linalg.norm(w))
    return axes


def _perp(axis: Array, v: Array) -> float:
    """‖v − (v·a)a‖: the distance of v from the line through 0 along the unit a."""
    return float(np.linalg.norm(v - (v @ axis) * axis))


@inline
def _turn(ax, c, s, v0, v1, v2):  # type: ignore[no-untyped-def]
    """Rodrigues: v rotated by the angle (cos c, sin s) about the unit axis ax."""
    d = (v0 * ax[0] + v1 * ax[1] + v2 * ax[2]) * (1.0 - c)
    return (
        c * v0 + s * (ax[1] * v2 - ax[2] * v1) + d * ax[0],
        c * v1 + s * (ax[2] * v0 - ax[0] * v2) + d * ax[1],
        c * v2 + s * (ax[0] * v1 - ax[1] * v0) + d * ax[2],
    )


@inline
def _hull(p):  # type: ignore[no-untyped-def]
    """Vertices of the convex hull of points p (N, 2), by Andrew's monotone chain."""
    n = p.shape[0]
    order = np.argsort(p[:, 1].copy(), kind="mergesort")
    xs = np.empty(n)
    for m in range(n):
        xs[m] = p[order[m], 0]
    order = order[np.argsort(xs, kind="mergesort")]  # mergesort is stable: sorted by (x, then y)
    out = np.empty((2 * n + 1, 2))
    k = 0
    for sweep in range(2):
        start = k
        for m in range(n):
            i = order[m] if sweep == 0 else order[n - 1 - m]
            while k >= start + 2:
                ax, ay = out[k - 1, 0] - out[k - 2, 0], out[k - 1, 1] - out[k - 2, 1]
                bx, by = p[i, 0] - out[k - 2, 0], p[i, 1] - out[k - 2, 1]
                if ax * by - ay * bx > 0.0:  # a strict left turn keeps the last vertex
                    break
                k -= 1
            out[k, 0], out[k, 1] = p[i, 0], p[i, 1]
            k += 1
    return out[:k]


@jit_nogil
def _supports(R, t, axes, n, K):  # type: ignore[no-untyped-def]
    """(separation, max_k [h_A(u_k) + h_B'(−u_k)]) of the two sample sets of :func:`_reach_w`.

    R (8, 3, 3), t (8, 3): the joint placements P_j (row j); axes (8, 3): the unit axis of joint j.
    Support functions h(u) = max u·x are taken over the hull vertices of each set (exact: a linear
    function attains its maximum over a finite set at a vertex of its convex hull).
    """
    h = 2.0 * np.pi / n
    cA, cB = np.empty((n * n, 2)), np.empty((n * n, 2))
    a4 = axes[4]
    # P_2⁻¹·0 = −R_2ᵀ t_2
    p0 = -(R[2, 0, 0] * t[2, 0] + R[2, 1, 0] * t[2, 1] + R[2, 2, 0] * t[2, 2])
    p1 = -(R[2, 0, 1] * t[2, 0] + R[2, 1, 1] * t[2, 1] + R[2, 2, 1] * t[2, 2])
    p2 = -(R[2, 0, 2] * t[2, 0] + R[2, 1, 2] * t[2, 1] + R[2, 2, 2] * t[2, 2])
    cs, sn = np.cos(np.arange(n) * h - np.pi), np.sin(np.arange(n) * h - np.pi)
    for i in range(n):
        ca, sa = cs[i], sn[i]
        for k in range(n):
            cb, sb = cs[k], sn[k]
            # O_1 in the frame of joint 4 before its rotation: A = P_4⁻¹ X_3(b)ᵀ P_3⁻¹ X_2(a)ᵀ P_2⁻¹·0
            x0, x1, x2 = _turn(axes[2], ca, -sa, p0, p1, p2)
            x0, x1, x2 = x0 - t[3, 0], x1 - t[3, 1], x2 - t[3, 2]
            y0 = x0 * R[3, 0, 0] + x1 * R[3, 1, 0] + x2 * R[3, 2, 0]
            y1 = x0 * R[3, 0, 1] + x1 * R[3, 1, 1] + x2 * R[3, 2, 1]
            y2 = x0 * R[3, 0, 2] + x1 * R[3, 1, 2] + x2 * R[3, 2, 2]
            x0, x1, x2 = _turn(axes[3], cb, -sb, y0, y1, y2)
            x0, x1, x2 = x0 - t[4, 0], x1 - t[4, 1], x2 - t[4, 2]
            y0 = x0 * R[4, 0, 0] + x1 * R[4, 1, 0] + x2 * R[4, 2, 0]
            y1 = x0 * R[4, 0, 1] + x1 * R[4, 1, 1] + x2 * R[4, 2, 1]
            y2 = x0 * R[4, 0, 2] + x1 * R[4, 1, 2] + x2 * R[4, 2, 2]
            z = y0 * a4[0] + y1 * a4[1] + y2 * a4[2]
            r0, r1, r2 = y0 - z * a4[0], y1 - z * a4[1], y2 - z * a4[2]
            cA[i * n + k, 0], cA[i * n + k, 1] = z, np.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
            # O_7 in the frame of joint 4 after its rotation: B = P_5 X_5(a) P_6 X_6(b) P_7·0
            x0, x1, x2 = _turn(axes[6], cb, sb, t[7, 0], t[7, 1], t[7, 2])
            y0 = R[6, 0, 0] * x0 + R[6, 0, 1] * x1 + R[6, 0, 2] * x2 + t[6, 0]
            y1 = R[6, 1, 0] * x0 + R[6, 1, 1] * x1 + R[6, 1, 2] * x2 + t[6, 1]
            y2 = R[6, 2, 0] * x0 + R[6, 2, 1] * x1 + R[6, 2, 2] * x2 + t[6, 2]
            x0, x1, x2 = _turn(axes[5], ca, sa, y0, y1, y2)
            y0 = R[5, 0, 0] * x0 + R[5, 0, 1] * x1 + R[5, 0, 2] * x2 + t[5, 0]
            y1 = R[5, 1, 0] * x0 + R[5, 1, 1] * x1 + R[5, 1, 2] * x2 + t[5, 1]
            y2 = R[5, 2, 0] * x0 + R[5, 2, 1] * x1 + R[5, 2, 2] * x2 + t[5, 2]
            z = y0 * a4[0] + y1 * a4[1] + y2 * a4[2]
            r0, r1, r2 = y0 - z * a4[0], y1 - z * a4[1], y2 - z * a4[2]
            cB[i * n + k, 0], cB[i * n + k, 1] = z, np.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
    hA, hB = _hull(cA), _hull(cB)
    separation, reach = -np.inf, -np.inf
    for m in range(K):
        u0, u1 = np.cos(2.0 * np.pi * m / K), np.sin(2.0 * np.pi * m / K)
        a_max, a_min = -np.inf, np.inf
        for v in range(hA.shape[0]):
            x = u0 * hA[v, 0] + u1 * hA[v, 1]
            a_max, a_min = max(a_max, x), min(a_min, x)
        b_max, m_max = -np.inf, -np.inf
        for v in range(hB.shape[0]):
            b_max = max(b_max, u0 * hB[v, 0] + u1 * hB[v, 1])
            m_max = max(m_max, -u0 * hB[v, 0] + u1 * hB[v, 1])  # h_B'(−u), B' = {(z, −ρ)}
        separation = max(separation, a_min - b_max)  # −h_A(−u) − h_B(u)
        reach = max(reach, a_max + m_max)
    return separation, reach


def reach_interval(
    arm: SEWArm, grid: int = REACH_GRID, directions: int = REACH_DIRECTIONS
) -> tuple[Array, float, float]:
    """(O, r_min, r_max): every end-effector position p has r_min ≤ ‖p − O‖ ≤ r_max, O = origin of joint 1.

    Rigorous and, for chains of 7 revolute joints, tight to a few mm. The argument, with P_j the
    fixed placement of joint j in its parent, X_j(q_j) its rotation about the unit axis a_j through
    its origin, and W = O_7 the origin of joint 7 (on axis 7, so W does not depend on q7):

    * O lies on axis 1, so ‖W − O‖ does not depend on q1. In the frame F of joint 4 before its
      rotation, O is at A(q2, q3) = (P_2 X_2 P_3 X_3 P_4)⁻¹·0 and W at X_4(q4) B(q5, q6) with
      B = P_5 X_5 P_6 X_6 P_7·0. X_4 turns B about a_4, so with cylindrical coordinates about axis 4,
      A ↦ (z_A, ρ_A) and B ↦ (z_B, ρ_B), ‖W − O‖² = (z_A − z_B)² + ρ_A² + ρ_B² − 2ρ_Aρ_B cos φ over
      a full turn φ. Hence r_max = max ‖(z_A, ρ_A) − (z_B, −ρ_B)‖ and r_min ≥ min ‖(z_A, ρ_A) − (z_B, ρ_B)‖,
      distances between two planar sets, each the image of a 2-torus. Joint limits only shrink them.
    * Each set is sampled on a periodic n × n grid (spacing h = 2π/n): every angle is within h/2 of
      a node. ∂A/∂q_j has norm dist(O, axis j) ≤ L_j (L_2 = ‖(P_2⁻¹·0)_⊥a_2‖, L_3 = ‖(P_3⁻¹·0)_⊥a_3‖ +
      ‖t_2‖), likewise for B (L_6 = ‖(t_7)_⊥a_6‖, L_5 = ‖(t_6)_⊥a_5‖ + ‖t_7‖), and the cylindrical
      map is 1-Lipschitz, so every point of a set is within ε = (L_j + L_k)·h/2 of a sample.
    * Distances between the sample sets come from their support functions h(u) = max u·x on K
      directions u_k: for any pair, u·(x − y) over the nearest u_k is ≥ ‖x − y‖ cos(π/K), so
      max ‖x − y‖ ≤ max_k [h_A(u_k) + h_B'(−u_k)] / cos(π/K); and any u separates:
      ‖x − y‖ ≥ −h_A(−u) − h_B(u) for every u (nonzero only when the convex hulls are disjoint).
    * r_max = that bound + ε_A + ε_B, r_min = max(0, separation − ε_A − ε_B), each widened by 1e-9 m
      for rounding. An end effector at a fixed offset δ from W widens the interval by δ.

    Other models (not 7 revolute joints in a chain) get (0, :func:`reach_bound`). Cached per geometry
    and (``grid``, ``directions``), computed by one compiled function (:func:`_supports`): the default
    512 × 512 grid and 256 directions take 0.14–0.24 s once (2 shared cores); :data:`FAST_GRID` and
    :data:`FAST_DIRECTIONS` 5–8 ms, with a wider but still rigorous interval (ε grows like 1/grid).
    """
    origin, w_lo, w_hi, offset = wrist_interval(arm, grid, directions)
    loose = reach_bound(arm)[1]
    if offset is None:
        return origin, 0.0, loose
    delta = float(np.linalg.norm(offset))  # |p_ee − W|, fixed in link 7
    return origin, max(0.0, w_lo - delta), min(loose, w_hi + delta)


def wrist_interval(
    arm: SEWArm, grid: int = REACH_GRID, directions: int = REACH_DIRECTIONS
) -> tuple[Array, float, float, Array | None]:
    """(O, w_min, w_max, t): w_min ≤ ‖W − O‖ ≤ w_max for W the origin of joint 7 (:func:`reach_interval`).

    t is the end effector's fixed offset from W in the end-effector frame, so that a target T puts W
    at p_t − R_t t: a target whose W lies outside the interval has an orientation the arm cannot
    take at that position. t is None (and the interval the loose :func:`reach_bound`) for models
    that are not 7 revolute joints in a chain with the end effector on joint 7.
    """
    model = arm.model
    origin, loose = reach_bound(arm)
    frame = model.frames[model.getFrameId(arm.end_effector)]
    axes = _revolute_axes(model)
    if axes is None or frame.parentJoint != 7:
        return origin, 0.0, loose, None
    X = frame.placement
    offset = X.rotation.T @ X.translation  # W = p_ee − R_ee Xᵀ t: the offset in the end-effector frame
    P = [None] + [model.jointPlacements[j] for j in range(1, 8)]
    key = b"".join(P[j].homogeneous.tobytes() + axes[j - 1].tobytes() for j in range(1, 8))
    key += np.array([grid, directions], dtype=np.int64).tobytes()
    if key not in _REACH_CACHE:
        _REACH_CACHE[key] = _reach_w(P, axes, int(grid), int(directions))
    w_lo, w_hi = _REACH_CACHE[key]
    return origin, w_lo, min(loose, w_hi), offset


def _reach_w(P: list[Any], axes: list[Array], n: int, K: int) -> tuple[float, float]:
    """(r_min, r_max) of ‖O_7 − O_1‖ for joint placements P[1..7] and axes (see :func:`reach_interval`)."""
    h = 2 * np.pi / n
    R, t, ax = np.zeros((8, 3, 3)), np.zeros((8, 3)), np.zeros((8, 3))
    for j in range(1, 8):
        R[j], t[j], ax[j] = P[j].rotation, P[j].translation, axes[j - 1]
    separation, support = _supports(R, t, ax, int(n), int(K))
    L2 = _perp(axes[1], P[2].inverse().translation)
    L3 = _perp(axes[2], P[3].inverse().translation) + float(np.linalg.norm(t[2]))
    L6 = _perp(axes[5], t[7])
    L5 = _perp(axes[4], t[6]) + float(np.linalg.norm(t[7]))
    eps = (L2 + L3 + L5 + L6) * h / 2 + 1e-9
    r_max = float(support) / math.cos(math.pi / K) + eps
    return max(0.0, float(separation) - eps), r_max
