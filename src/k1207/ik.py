"""Redundancy resolution with the augmented Jacobian: IK for (0T7, ψ), self-motion, singularities.

Everything takes an :class:`~k1207.arm.SEWArm` and uses only its public API plus the joint limits
of ``arm.model``, so it serves the K-1207 and any other SEW arm.

The task error at q for a target (R_t, p_t, ψ_t) is the 7-vector, in the rows of J^A = [ω; v; ψ̇]
(all in F_0, velocity point O_ee):

    e = [log(R_t R(q)ᵀ); p_t − p(q); wrap(ψ_t − ψ(q))]

with log the rotation-vector log map (accurate near 0 and π) and wrap into (−π, π]. Its norms
are the residuals: orientation [rad], position [m], ψ [rad].
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ._checks import joint_vector
from .exceptions import SelfMotionDiscontinuity

if TYPE_CHECKING:
    from .arm import ArmState, SEWArm

__all__ = [
    "IKResult",
    "SelfMotionSweep",
    "SingularityReport",
    "reach_bound",
    "reach_interval",
    "rigid_transform",
    "self_motion",
    "singularities",
    "solve_ik",
    "sweep_self_motion",
    "task_error",
]

Array = NDArray[np.float64]

RIGID_TOL = 1e-9  # max |RᵀR − I|, |det R − 1| and |bottom row − (0,0,0,1)| accepted for a target T
MAX_STEP = 0.5  # rad: largest joint step of one LM iteration (keeps the linearisation meaningful)
SLOW_WINDOW = 10  # a run stops when its squared error has not halved over this many iterations
N_SEEDS = 24  # seeds tried when q0 is None (the first is the middle of the limits)
UNDEFINED_NEAR = 1e-5  # margins below this at a failed IK's best q: the reason says ψ is nearly undefined
RANK_TOL = 1e-9  # σ_min/σ_max at or below which a Jacobian counts as rank-deficient
GAIN_TOL = 1e-9  # |J^ψ n| [rad/rad] at or below which the ψ task is dependent (algorithmic)
SCAN_STEP = 0.4  # rad: joint step of the arc-length walk along a self-motion component
SCAN_TOL = 1e-8  # pose residual (m, rad) of the walk's corrector; the final polish reaches tol
SCAN_MAX_STEPS = 1000  # steps of one walk before it gives up
LM_STARTS = 8  # starts that try LM on J^A before the pose-then-walk strategy; later ones only the latter
REACH_GRID = 512  # samples per joint angle of each 2-joint half-chain in :func:`reach_interval`
REACH_DIRECTIONS = 256  # support directions in :func:`reach_interval`
_REACH_CACHE: dict[bytes, tuple[float, float]] = {}


# -- input and small geometry ----------------------------------------------------------------------


def rigid_transform(T: ArrayLike, name: str = "T") -> Array:
    """Return T as a (4, 4) rigid transform with its rotation projected exactly onto SO(3).

    Raises ``ValueError`` unless T is a finite 4×4 matrix with bottom row (0, 0, 0, 1) and a
    rotation block orthonormal with det +1, each within :data:`RIGID_TOL`. The projection (polar
    decomposition) moves R by at most about that tolerance; IK residuals are measured against the
    projected R, which :attr:`IKResult.target` holds.
    """
    raw = np.asarray(T)
    if raw.dtype.kind not in "iuf" or raw.shape != (4, 4):
        raise ValueError(
            f"{name} must be a 4x4 homogeneous transform (metres), got shape {raw.shape}, dtype {raw.dtype}"
        )
    M = raw.astype(np.float64)
    if not np.all(np.isfinite(M)):
        raise ValueError(f"{name} must be finite; NaN or inf at {np.argwhere(~np.isfinite(M)).tolist()[:5]}")
    if np.max(np.abs(M[3] - (0.0, 0.0, 0.0, 1.0))) > RIGID_TOL:
        raise ValueError(f"{name} must have bottom row (0, 0, 0, 1), got {M[3].tolist()}")
    R = M[:3, :3]
    ortho = float(np.max(np.abs(R.T @ R - np.eye(3))))
    det = float(np.linalg.det(R))
    if ortho > RIGID_TOL or abs(det - 1.0) > RIGID_TOL:
        raise ValueError(
            f"{name}[:3, :3] must be a rotation (RᵀR = I, det R = +1 within {RIGID_TOL:g}); "
            f"got max|RᵀR − I| = {ortho:.2e}, det R = {det:.9f}"
        )
    U, _, Vt = np.linalg.svd(R)
    out = np.eye(4)
    out[:3, :3] = U @ Vt
    out[:3, 3] = M[:3, 3]
    return out


def _psi_value(psi: Any) -> float:
    if isinstance(psi, (bool, np.bool_)):
        raise ValueError(f"psi must be a real number (elbow angle in radians), got {psi!r}")
    try:
        value = float(psi)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"psi must be a real number (elbow angle in radians), got {psi!r}") from exc
    if not math.isfinite(value):
        raise ValueError(f"psi must be finite (elbow angle in radians), got {psi!r}")
    return _wrap(value)


def _wrap(angle: float) -> float:
    """angle wrapped into (−π, π]."""
    w = math.remainder(angle, 2 * math.pi)
    return math.pi if w == -math.pi else w


def task_error(st: ArmState, target: Array, psi: float) -> Array:
    """e = [log(R_t Rᵀ); p_t − p; wrap(ψ_t − ψ)] in the rows [ω; v; ψ̇] of J^A (NaN ψ row if undefined)."""
    T = st.end_effector
    e = np.empty(7)
    e[:3] = pin.log3(target[:3, :3] @ T[:3, :3].T)  # rotation vector in F_0, accurate near 0
    e[3:6] = target[:3, 3] - T[:3, 3]
    e[6] = _wrap(psi - float(st.elbow.psi)) if np.isfinite(st.elbow.psi) else np.nan
    return e


def _residuals(e: Array) -> tuple[float, float, float]:
    """(position [m], orientation [rad], ψ [rad]) from a task error."""
    return float(np.linalg.norm(e[3:6])), float(np.linalg.norm(e[:3])), float(abs(e[6]))


def _augmented(st: ArmState) -> Array:
    """J^A = [^0J_ee; J^ψ], rows [ω; v; ψ̇], from an evaluated state."""
    return np.vstack((st.jacobian0, st.elbow_jacobian))


def _error_jacobian(st: ArmState, target: Array) -> Array:
    """−de/dq: J^A with the ω rows mapped by the log's Jacobian (= J^A at the solution, e = 0).

    With M = R_t Rᵀ and Ṙ = ω̃ R, Ṁ = −M ω̃, so d log M / dt = −J_log(M) ω (right Jacobian inverse).
    """
    J = _augmented(st)
    M = target[:3, :3] @ st.end_effector[:3, :3].T
    J[:3] = pin.Jlog3(M) @ J[:3]
    return J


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


def _turn(axis: Array, angles: Array, v: Array) -> Array:
    """Rodrigues: each row of v (N, 3) rotated by its angle (N,) about the unit ``axis``."""
    c, s = np.cos(angles)[:, None], np.sin(angles)[:, None]
    return c * v + s * np.cross(axis, v) + (1 - c) * (v @ axis)[:, None] * axis


def _perp(axis: Array, v: Array) -> float:
    """‖v − (v·a)a‖: the distance of v from the line through 0 along the unit a."""
    return float(np.linalg.norm(v - (v @ axis) * axis))


def _cylindrical(axis: Array, p: Array) -> Array:
    """(N, 2) coordinates (along a, distance from a) of points p (N, 3) about the line through 0 along a."""
    z = p @ axis
    return np.column_stack((z, np.linalg.norm(p - z[:, None] * axis, axis=1)))


def _support(points: Array, directions: Array) -> Array:
    """max over the points of u·x for each unit direction u (rows of ``directions``)."""
    out = np.full(len(directions), -np.inf)
    for chunk in np.array_split(points, max(1, len(points) // 8192)):
        out = np.maximum(out, (chunk @ directions.T).max(axis=0))
    return out


def reach_interval(arm: SEWArm) -> tuple[Array, float, float]:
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

    Other models (not 7 revolute joints in a chain) get (0, :func:`reach_bound`). Cached per geometry.
    """
    model = arm.model
    origin, loose = reach_bound(arm)
    frame = model.frames[model.getFrameId(arm.end_effector)]
    axes = _revolute_axes(model)
    if axes is None or frame.parentJoint != 7:
        return origin, 0.0, loose
    delta = float(np.linalg.norm(frame.placement.translation))  # |p_ee − W|, fixed in link 7
    P = [None] + [model.jointPlacements[j] for j in range(1, 8)]
    key = b"".join(P[j].homogeneous.tobytes() + axes[j - 1].tobytes() for j in range(1, 8))
    if key not in _REACH_CACHE:
        _REACH_CACHE[key] = _reach_w(P, axes)
    r_lo, r_hi = _REACH_CACHE[key]
    return origin, max(0.0, r_lo - delta), min(loose, r_hi + delta)


def _reach_w(P: list[Any], axes: list[Array]) -> tuple[float, float]:
    """(r_min, r_max) of ‖O_7 − O_1‖ for joint placements P[1..7] and axes (see :func:`reach_interval`)."""
    n = REACH_GRID
    h = 2 * np.pi / n
    a, b = np.meshgrid(np.arange(n) * h - np.pi, np.arange(n) * h - np.pi, indexing="ij")
    a, b = a.reshape(-1), b.reshape(-1)
    # O_1 in the frame of joint 4 before its rotation: A = P_4⁻¹ X_3(b)ᵀ P_3⁻¹ X_2(a)ᵀ P_2⁻¹·0
    A = _turn(axes[1], -a, np.broadcast_to(P[2].inverse().translation, (len(a), 3)))
    A = _turn(axes[2], -b, (A - P[3].translation) @ P[3].rotation)
    A = (A - P[4].translation) @ P[4].rotation
    # O_7 in the frame of joint 4 after its rotation: B = P_5 X_5(a) P_6 X_6(b) P_7·0
    B = _turn(axes[5], b, np.broadcast_to(P[7].translation, (len(a), 3)))
    B = _turn(axes[4], a, B @ P[6].rotation.T + P[6].translation)
    B = B @ P[5].rotation.T + P[5].translation
    t = [None] + [P[j].translation for j in range(1, 8)]
    a4 = axes[3]
    cA, cB = _cylindrical(a4, A), _cylindrical(a4, B)
    L2 = _perp(axes[1], P[2].inverse().translation)
    L3 = _perp(axes[2], P[3].inverse().translation) + float(np.linalg.norm(t[2]))
    L6 = _perp(axes[5], t[7])
    L5 = _perp(axes[4], t[6]) + float(np.linalg.norm(t[7]))
    eps = (L2 + L3 + L5 + L6) * h / 2 + 1e-9
    K = REACH_DIRECTIONS
    angle = 2 * np.pi * np.arange(K) / K
    U = np.column_stack((np.cos(angle), np.sin(angle)))
    mirrored = cB * (1.0, -1.0)  # (z_B, −ρ_B)
    r_max = float(np.max(_support(cA, U) + _support(mirrored, -U))) / math.cos(math.pi / K) + eps
    separation = float(np.max(-_support(cA, -U) - _support(cB, U)))
    return max(0.0, separation - eps), r_max


# -- joint limits ------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Limits:
    lower: Array
    upper: Array
    wrap: NDArray[np.bool_]  # revolute with a range ≥ 2π: wrap into [lower, lower + 2π)
    clamp: NDArray[np.bool_]  # finite range otherwise: clamp

    @classmethod
    def of(cls, arm: SEWArm) -> _Limits:
        model = arm.model
        lo = np.array(model.lowerPositionLimit, dtype=np.float64)
        hi = np.array(model.upperPositionLimit, dtype=np.float64)
        finite = np.isfinite(lo) & np.isfinite(hi) & (hi - lo < 1e300)
        revolute = np.zeros(7, dtype=bool)
        for j in range(1, model.njoints):
            joint = model.joints[j]
            name = joint.shortname()
            if joint.nq == 1 and name.startswith("JointModelR") and "Unbounded" not in name:
                revolute[joint.idx_q] = True
        wrap = finite & revolute & (hi - lo >= 2 * np.pi - 1e-3)  # ±π, also when written with few digits
        return cls(lo, hi, wrap, finite & ~wrap)

    def project(self, q: Array) -> Array:
        q = q.copy()
        w = self.wrap
        q[w] = self.lower[w] + np.mod(q[w] - self.lower[w], 2 * np.pi)
        c = self.clamp | self.wrap  # clip after wrapping too: a range just short of 2π loses a sliver
        q[c] = np.clip(q[c], self.lower[c], self.upper[c])
        return q

    def difference(self, a: Array, b: Array) -> Array:
        """a − b, (…, 7), with the wrapped joints' differences taken into [−π, π)."""
        d = a - b
        d[..., self.wrap] = np.remainder(d[..., self.wrap] + np.pi, 2 * np.pi) - np.pi
        return d

    def seeds(self, count: int) -> Array:
        lo = np.where(self.wrap | self.clamp, self.lower, -np.pi)
        hi = np.where(self.wrap | self.clamp, self.upper, np.pi)
        rng = np.random.default_rng(1207)  # deterministic seeds
        first = self.project(0.5 * (lo + hi))
        return np.vstack((first, rng.uniform(lo, hi, size=(count - 1, 7))))


# -- IK --------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class IKResult:
    """Outcome of :func:`solve_ik`.

    ``success`` is True only when every residual is ≤ ``tol``; otherwise ``q`` is the best
    configuration found (or None when none could be evaluated) and ``reason`` says why.
    Residuals: position [m], orientation [rad] (angle of R_t R(q)ᵀ), ψ [rad]; inf when unknown.
    """

    q: Array | None
    success: bool
    iterations: int
    position_residual: float
    orientation_residual: float
    psi_residual: float
    reason: str
    tol: float
    target: Array = field(repr=False)
    psi: float = 0.0
    seeds_tried: int = 0

    @property
    def max_residual(self) -> float:
        return max(self.position_residual, self.orientation_residual, self.psi_residual)

    def as_dict(self) -> dict[str, Any]:
        return {
            "q": None if self.q is None else self.q.tolist(),
            "success": self.success,
            "iterations": self.iterations,
            "position_residual": self.position_residual,
            "orientation_residual": self.orientation_residual,
            "psi_residual": self.psi_residual,
            "reason": self.reason,
            "tol": self.tol,
            "psi": self.psi,
            "seeds_tried": self.seeds_tried,
        }


@dataclass
class _Run:
    q: Array | None
    e: Array
    iterations: int
    reason: str

    @property
    def merit(self) -> float:
        return float(self.e @ self.e) if np.all(np.isfinite(self.e)) else math.inf


def _rank(run: _Run, tol: float) -> tuple[bool, float]:
    """Order of preference among failed runs: the pose reached first, then the smaller error."""
    pose_missed = not (np.all(np.isfinite(run.e)) and max(_residuals(run.e)[:2]) <= tol)
    return pose_missed, run.merit


def _margins(arm: SEWArm, g: Any) -> dict[str, float]:
    """The ψ margins of ``arm.sew`` as floats, without the ``defined`` flag."""
    return {k: float(v) for k, v in arm.sew.margins(g).items() if k != "defined"}


def _valid(st: ArmState) -> bool:
    return bool(np.isfinite(st.elbow.psi)) and bool(np.all(np.isfinite(st.elbow_jacobian)))


def _converged(e: Array, tol: float) -> bool:
    return bool(np.all(np.isfinite(e))) and max(_residuals(e)) <= tol


def _polish(arm: SEWArm, run: _Run, target: Array, psi: float, project: Any) -> _Run:
    """One more Newton step after convergence, kept only if it lowers the error (to rounding level)."""
    assert run.q is not None
    try:
        st = arm.state(run.q)
        q = project(run.q + np.linalg.solve(_error_jacobian(st, target), run.e))
    except np.linalg.LinAlgError:
        return run
    st = arm.state(q)
    if not _valid(st):
        return run
    e = task_error(st, target, psi)
    return _Run(q, e, run.iterations + 1, run.reason) if float(e @ e) < run.merit else run


def _lm(
    arm: SEWArm,
    q: Array,
    target: Array,
    psi: float,
    tol: float,
    max_iter: int,
    limits: _Limits | None,
    pose_only: bool = False,
) -> _Run:
    """Levenberg–Marquardt on J^A dq = e from q (projected onto the limits when given).

    ``pose_only`` drops the ψ row: the 6×7 pose task alone (minimum-norm steps), whose basins of
    convergence are wider; :func:`_pose_then_psi` then reaches ψ along the self-motion.
    """
    m = 6 if pose_only else 7
    project = limits.project if limits is not None else (lambda x: x)

    def done(e: Array) -> bool:
        return _converged(e, tol) if not pose_only else max(_residuals(e)[:2]) <= tol

    q = project(q)
    st = arm.state(q)
    if not _valid(st):
        return _Run(None, np.full(7, np.nan), 0, "psi undefined at the seed")
    e = task_error(st, target, psi)
    f = float(e[:m] @ e[:m])
    mu = 0.0  # Marquardt damping (added to σ²); 0 = Newton
    stall = 0
    history = [f]
    for it in range(1, max_iter + 1):
        if done(e):
            run = _Run(q, e, it - 1, "converged")
            return run if pose_only else _polish(arm, run, target, psi, project)
        U, s, Vt = np.linalg.svd(_error_jacobian(st, target)[:m], full_matrices=False)
        floor = (1e-6 * s[0]) ** 2 if s[-1] < RANK_TOL * s[0] else 0.0  # singular J^A: never divide by ~0
        accepted = False
        while not accepted:
            damp = mu + floor
            dq = Vt.T @ ((s / (s * s + damp)) * (U.T @ e[:m]))
            norm = float(np.max(np.abs(dq)))
            if norm > MAX_STEP:
                dq *= MAX_STEP / norm
            q_try = project(q + dq)
            st_try = arm.state(q_try)
            e_try = task_error(st_try, target, psi) if _valid(st_try) else np.full(7, np.nan)
            f_try = float(e_try[:m] @ e_try[:m]) if np.all(np.isfinite(e_try)) else math.inf
            if f_try < f or (f_try == f and done(e_try)):
                accepted = True
                stall = stall + 1 if f - f_try <= 1e-12 * f else 0
                q, st, e, f = q_try, st_try, e_try, f_try
                mu = 0.0 if mu < 1e-12 else mu / 10
            else:
                mu = max(10 * mu, 1e-9 * s[0] ** 2)
                if mu > 1e6 * s[0] ** 2:
                    reason = "converged" if done(e) else "stalled: no step reduces the error (local minimum)"
                    return _Run(q, e, it, reason)
        history.append(f)
        slow = it >= SLOW_WINDOW and f > 0.5 * history[-SLOW_WINDOW - 1]
        if (stall >= 5 or slow) and not done(e):
            return _Run(q, e, it, "stalled: the error stopped decreasing (local minimum)")
    return _Run(q, e, max_iter, "converged" if done(e) else f"no convergence in max_iter = {max_iter}")


@dataclass
class _Scan:
    """What an arc-length walk along one self-motion component of the target pose found."""

    samples: Array  # (k, 7) configurations on the component, ≤ SCAN_STEP apart along it
    psi_lo: float  # range of ψ visited, unwrapped from the start's ψ [rad]
    psi_hi: float
    complete: bool  # both ends accounted for: the walk closed the loop, or stopped at clamped joint limits
    stops: tuple[str, ...]
    hit: Array | None  # a configuration near (target, ψ_t) found on the way, to be polished

    def describe(self) -> str:
        if self.psi_hi - self.psi_lo >= 2 * np.pi:
            return "all psi"
        return f"[{_wrap(self.psi_lo):.6f}, {_wrap(self.psi_lo) + self.psi_hi - self.psi_lo:.6f}] rad (mod 2π)"


def _pose_correct(arm: SEWArm, q: Array, target: Array) -> tuple[Array, ArmState, bool]:
    """Gauss–Newton with minimum-norm steps on the pose error alone (the 6×7 task), to SCAN_TOL."""
    for _ in range(8):
        st = arm.state(q)
        e = task_error(st, target, 0.0)
        if max(_residuals(e)[:2]) <= SCAN_TOL:
            return q, st, _valid(st)
        q = q + np.linalg.lstsq(_error_jacobian(st, target)[:6], e[:6], rcond=None)[0]
    return q, st, False


def _walk(
    arm: SEWArm, q0: Array, target: Array, psi_t: float, limits: _Limits, sign: float
) -> tuple[list[Array], list[float], str, Array | None]:
    """Arc-length continuation from q0 along ``sign`` × the null vector of J^ee, whatever ψ does.

    Predictor along the unit null vector (kept continuous), corrector :func:`_pose_correct`; the
    step halves when the corrector fails, moves more than half a step, the null direction turns,
    ψ is undefined or a clamped joint limit is crossed (so a walk ends within 1e-6 rad of a
    limit). Folds of ψ (algorithmic singularities) are passed. Stops when the walk comes back to
    q0 (wrapped joints taken mod 2π), crosses ψ_t (returning the interpolated q),
    or at a clamped joint limit, a kinematic singularity, a failed corrector or SCAN_MAX_STEPS.
    Returns (samples, unwrapped ψ of each, why it stopped, hit or None).
    """
    st = arm.state(q0)
    q, psi = q0, float(st.elbow.psi)
    samples, psis = [q0], [psi]
    t = sign * _null_direction(st.jacobian0)[0]
    h, travelled = SCAN_STEP, 0.0
    for _ in range(SCAN_MAX_STEPS):
        n, rank = _null_direction(st.jacobian0)
        if rank <= RANK_TOL:
            return samples, psis, "kinematic singularity", None
        n = n if n @ t >= 0 else -n
        q_pred = q + h * n
        q_new, st_new, ok = _pose_correct(arm, q_pred, target)
        ok = ok and np.linalg.norm(q_new - q_pred) <= 0.5 * h and abs(_null_direction(st_new.jacobian0)[0] @ n) > 0.5
        if not ok:
            h /= 2
            if h < 1e-6:
                return samples, psis, "continuation failed (psi undefined or a singular point)", None
            continue
        if np.any(limits.clamp & ((q_new < limits.lower) | (q_new > limits.upper))):
            h /= 2  # close in on the limit: the ψ range visited ends within 1e-6 rad of it
            if h < 1e-6:
                return samples, psis, "joint limit", None
            continue
        psi_new = psi + _wrap(float(st_new.elbow.psi) - psi)
        lo, hi = min(psi, psi_new), max(psi, psi_new)
        crossing = psi_t + 2 * np.pi * math.ceil((lo - psi_t) / (2 * np.pi))
        if crossing <= hi:  # ψ_t (mod 2π) lies on this step: interpolate
            frac = (crossing - psi) / (psi_new - psi) if psi_new != psi else 0.0
            return samples, psis, "psi reached", q + frac * (q_new - q)
        travelled += float(np.linalg.norm(q_new - q))
        d = limits.difference(q0, q_new)
        q, st, psi, t = q_new, st_new, psi_new, n
        samples.append(q)
        psis.append(psi)
        if travelled > 3 * SCAN_STEP and np.linalg.norm(d) < SCAN_STEP:
            return samples, psis, "closed", None
        h = min(1.5 * h, SCAN_STEP)
    return samples, psis, f"no closure in {SCAN_MAX_STEPS} steps", None


def _scan(arm: SEWArm, q0: Array, target: Array, psi_t: float, limits: _Limits) -> _Scan:
    """Walk the self-motion component through q0 (at the target pose): first the way ψ heads to ψ_t."""
    st = arm.state(q0)
    n = _null_direction(st.jacobian0)[0]
    first = math.copysign(1.0, float(st.elbow_jacobian @ n) * _wrap(psi_t - float(st.elbow.psi)))
    samples, psis, stops = [], [], []
    for sign in (first, -first):
        s, p, why, hit = _walk(arm, q0, target, psi_t, limits, sign)
        samples += s
        psis += p
        stops.append(why)
        if hit is not None or why == "closed":
            break
    complete = stops[0] == "closed" or stops == ["joint limit", "joint limit"]
    return _Scan(np.array(samples), min(psis), max(psis), complete, tuple(stops), hit)


def _branch_flips(q: Array) -> Array:
    """The 7 other shoulder/elbow/wrist branches of q: (7, 7) seeds.

    Flips (q_i + π, −q_{i+1}, q_{i+2} + π) of the joint triples (1, 2, 3), (3, 4, 5), (5, 6, 7)
    and their compositions. For the zero-offset K-1207 they keep 0T7 and ψ exactly (tested); for
    arms with offsets they are seeds near the corresponding branches of the pose's self-motion.
    """
    out = []
    for mask in range(1, 8):
        f = q.copy()
        for bit, i in enumerate((0, 2, 4)):
            if mask >> bit & 1:
                f[i : i + 3] = f[i] + np.pi, -f[i + 1], f[i + 2] + np.pi
        out.append(f)
    return np.array(out)


def _pose_then_psi(
    arm: SEWArm,
    q: Array,
    target: Array,
    psi: float,
    tol: float,
    max_iter: int,
    limits: _Limits,
    scans: list[_Scan],
) -> _Run:
    """Second strategy: solve the pose alone, then walk its self-motion component to ψ, then polish.

    A component already in ``scans`` (the pose reached within SCAN_STEP of one of its samples) is
    not walked again; a new one is appended.
    """
    pose = _lm(arm, q, target, psi, tol, max_iter, limits, pose_only=True)
    if pose.q is None or pose.reason != "converged":
        return pose
    for seen in scans:
        if np.min(np.linalg.norm(limits.difference(seen.samples, pose.q), axis=1)) < SCAN_STEP:
            return _Run(pose.q, pose.e, pose.iterations, f"pose reached; self-motion psi range {seen.describe()}")
    scan = _scan(arm, pose.q, target, psi, limits)
    if scan.hit is not None:
        final = _lm(arm, scan.hit, target, psi, tol, 10, limits)
        return _Run(final.q, final.e, pose.iterations + final.iterations, final.reason)
    scans.append(scan)
    return _Run(pose.q, pose.e, pose.iterations, f"pose reached; self-motion psi range {scan.describe()}")


def solve_ik(
    arm: SEWArm,
    T: ArrayLike,
    psi: float,
    q0: ArrayLike | None = None,
    tol: float = 1e-12,
    max_iter: int = 50,
    seeds: int = N_SEEDS,
    restarts: bool = True,
) -> IKResult:
    """Joint angles q with 0T_ee(q) = T and ψ(q) = psi: Levenberg–Marquardt on the 7×7 J^A.

    Args:
        T: target 0T_ee, (4, 4) in metres (see :func:`rigid_transform` for what is accepted).
        psi: target elbow angle [rad] (wrapped into (−π, π]).
        q0: initial guess (7,). When it fails (a local minimum) and ``restarts`` is True, the
            ``seeds`` deterministic seeds follow; None tries only those. The best run is kept.
        tol: success threshold for each residual (m, rad, rad).
        max_iter: LM iterations per seed.
        seeds: number of deterministic seeds (the middle of the limits, then uniform draws).

    Each start (the first LM_STARTS) runs LM on J^A; then, from the same start, LM on the pose
    alone followed by :func:`_scan`, an arc-length walk along the pose's self-motion component to ψ.
    When a walked component misses ψ, the :func:`_branch_flips` of its configuration are the next
    seeds. A position outside :func:`reach_interval` is rejected before any iteration.

    Joint limits of ``arm.model`` are honoured where finite: revolute joints whose range spans
    ≥ 2π are wrapped into it, other joints clamped. Never raises for an unreachable target:
    ``success`` is False and ``reason`` says why. Raises ``ValueError`` for malformed input.
    """
    target = rigid_transform(T)
    psi_t = _psi_value(psi)
    if not (isinstance(tol, (int, float)) and math.isfinite(tol) and tol > 0):
        raise ValueError(f"tol must be a positive finite number, got {tol!r}")
    if not (isinstance(max_iter, (int, np.integer)) and max_iter >= 1):
        raise ValueError(f"max_iter must be a positive integer, got {max_iter!r}")
    if not (isinstance(seeds, (int, np.integer)) and seeds >= 1):
        raise ValueError(f"seeds must be a positive integer, got {seeds!r}")
    limits = _Limits.of(arm)
    if q0 is None:
        starts = limits.seeds(int(seeds))
    else:
        starts = joint_vector(q0, 7, name="q0")[None, :]
        if restarts:
            starts = np.vstack((starts, limits.seeds(int(seeds))))

    def result(run: _Run | None, reason: str, iterations: int, tried: int) -> IKResult:
        e = run.e if run is not None else np.full(7, np.inf)
        res = tuple(r if math.isfinite(r) else math.inf for r in _residuals(e))
        ok = run is not None and run.q is not None and max(res) <= tol
        return IKResult(
            q=None if run is None else run.q,
            success=bool(ok),
            iterations=iterations,
            position_residual=res[0],
            orientation_residual=res[1],
            psi_residual=res[2],
            reason="converged" if ok else reason,
            tol=float(tol),
            target=target,
            psi=psi_t,
            seeds_tried=tried,
        )

    origin, r_min, r_max = reach_interval(arm)
    distance = float(np.linalg.norm(target[:3, 3] - origin))
    if not r_min <= distance <= r_max:
        return result(
            None,
            f"unreachable: the target position is {distance:.6f} m from the first joint's origin, outside "
            f"the interval [{r_min:.6f}, {r_max:.6f}] m that bounds every end-effector position (reach_interval)",
            0,
            0,
        )
    best: _Run | None = None
    total = 0
    scans: list[_Scan] = []
    pending = list(starts)
    tried, flipped = 0, False
    while pending:
        start = pending.pop(0)
        tried += 1
        for walk in (False, True) if tried <= LM_STARTS else (True,):
            if walk:
                run = _pose_then_psi(arm, start, target, psi_t, tol, max_iter, limits, scans)
            else:
                run = _lm(arm, start, target, psi_t, tol, max_iter, limits)
            total += run.iterations
            if run.q is not None and (best is None or _rank(run, tol) < _rank(best, tol)):
                best = run
            if best is not None and _converged(best.e, tol):
                return result(best, "converged", total, tried)
        if scans and not flipped:  # the pose is reached, not ψ: the other branches come next
            pending[:0] = list(_branch_flips(scans[0].samples[0]))
            flipped = True
    if best is None:
        return result(None, "psi is undefined at every seed", total, tried)
    pos, ori, dpsi = _residuals(best.e)
    if scans:
        walked = "; ".join(
            f"{s.describe()} ({'whole component' if s.complete else 'walks stopped: ' + ', '.join(s.stops)})"
            for s in scans
        )
        why = (
            f"psi not reached: the pose is reached, but psi = {psi_t:.6f} rad is outside the psi range of each "
            f"of the {len(scans)} self-motion component(s) of the pose found from {tried} seed(s), walked end "
            f"to end by arc-length continuation (within the joint limits): {walked}; other components may exist"
        )
    elif max(pos, ori) <= tol:
        why = (
            f"the pose was reached but not psi = {psi_t:.6f} rad (closest |dpsi| = {dpsi:.3e} rad): "
            "psi is likely outside the range the self-motion manifold (within the joint limits) reaches; "
            f"best: {best.reason}"
        )
    else:
        why = (
            f"no configuration found within tol = {tol:g} from {tried} seed(s); best: {best.reason}; "
            "the target is probably outside the workspace within the joint limits (or needs another seed)"
        )
    assert best.q is not None
    g = arm.state(best.q).elbow
    margins = _margins(arm, g)  # p_norm and vertical_margin (conventional) or singular_margin (stereographic)
    if min(margins.values()) < UNDEFINED_NEAR:
        shown = ", ".join(f"{k} = {v:.1e}" for k, v in margins.items())
        why += (
            f"; psi is nearly undefined at the best configuration ({shown}): S, E, W collinear or W on the "
            "SEW angle's singular set (the vertical through S, or the stereographic singular half-line) has no psi"
        )
    return result(best, why, total, tried)


# -- self-motion -------------------------------------------------------------------------------------


def _null_direction(J: Array) -> tuple[Array, float]:
    """Unit n with J n = 0 for a 6×7 J, and σ_6/σ_1 (0 when J is rank-deficient)."""
    _, s, Vt = np.linalg.svd(J)
    return Vt[-1], float(s[-1] / s[0])


def _correct(arm: SEWArm, q: Array, target: Array, psi: float, tol: float) -> tuple[Array, bool]:
    """A few undamped Newton steps on J^A towards (target, ψ); no limits (continuation stays continuous)."""
    for _ in range(12):
        st = arm.state(q)
        if not _valid(st):
            return q, False
        e = task_error(st, target, psi)
        if _converged(e, tol):
            return q, True
        try:
            q = q + np.linalg.solve(_error_jacobian(st, target), e)
        except np.linalg.LinAlgError:
            return q, False
    return q, False


def self_motion(
    arm: SEWArm,
    q: ArrayLike,
    psis: ArrayLike,
    max_step: float = 0.05,
    tol: float = 1e-12,
) -> Array:
    """Follow the self-motion manifold of 0T_ee(q) by continuation to each ψ in ``psis``, in order.

    Each target is reached from the previous one (the first from q) the short way round,
    |Δψ| ≤ π, in steps of at most ``max_step`` rad in joint space: predictor along the null space
    of J^ee, corrector Newton on J^A. Returns (len(psis), 7) continuous joint angles (not wrapped
    into the limits), every row with the same 0T_ee as q and the requested ψ within ``tol``
    (position m, orientation rad, ψ rad).

    Raises :class:`k1207.SelfMotionDiscontinuity` (rows reached so far attached) instead of
    jumping branches: at a turning point of ψ along the manifold (an algorithmic singularity,
    J^ψ n → 0), a kinematic singularity (J^ee loses rank), ψ undefined on the way, a clamped joint
    limit crossed, or a corrector that fails even at tiny steps. ``ElbowAngleUndefined`` when ψ(q)
    itself is undefined.
    """
    q = joint_vector(q, 7)
    raw = np.asarray(psis)
    if raw.dtype.kind not in "iuf" or raw.ndim > 1:
        raise ValueError(
            f"psis must be a 1-D sequence of elbow angles in radians, got shape {raw.shape}, dtype {raw.dtype}"
        )
    psis_arr = raw.astype(np.float64).reshape(-1)
    if not np.all(np.isfinite(psis_arr)):
        raise ValueError("psis must be finite elbow angles in radians")
    if not (math.isfinite(max_step) and max_step > 0):
        raise ValueError(f"max_step must be a positive number of radians, got {max_step!r}")
    limits = _Limits.of(arm)
    target = arm.fk(q)
    psi_cur = arm.elbow_angle(q)  # raises ElbowAngleUndefined when ψ(q) is undefined
    rows: list[Array] = []
    tangent: Array | None = None  # unit joint-space direction of the last step
    heading = 1.0  # sign of dψ along the path so far
    h_min = 1e-7 * max_step

    def stop(reason: str) -> SelfMotionDiscontinuity:
        return SelfMotionDiscontinuity(reason, psi_reached=psi_cur, q_reached=q.copy(), rows=np.array(rows))

    for psi_goal in psis_arr:
        remaining = _wrap(float(psi_goal) - psi_cur)
        h = max_step
        if tangent is not None and remaining != 0.0 and math.copysign(1.0, remaining) != heading:
            tangent = -tangent  # ψ reverses on purpose: walk the manifold backwards
        heading = math.copysign(1.0, remaining) if remaining != 0.0 else heading
        while remaining != 0.0:
            st = arm.state(q)
            n, rank = _null_direction(st.jacobian0)
            if rank <= RANK_TOL:
                raise stop(f"kinematic singularity at psi = {psi_cur:.6f} rad (J^ee rank-deficient)")
            if tangent is not None and n @ tangent < 0:
                n = -n  # keep the orientation of the path in joint space continuous
            gain = float(st.elbow_jacobian @ n)  # dψ/ds along the unit null direction
            direction = math.copysign(1.0, remaining)
            if abs(gain) <= GAIN_TOL:
                raise stop(
                    f"psi has a turning point on the self-motion manifold at psi = {psi_cur:.9f} rad "
                    f"(algorithmic singularity, |J^psi n| = {abs(gain):.2e}); "
                    f"psi = {float(psi_goal):.6f} rad is not reachable on this branch by continuation"
                )
            if tangent is not None and gain * direction < 0 and n @ tangent > 0:
                raise stop(
                    f"psi turned back along the manifold near psi = {psi_cur:.9f} rad (algorithmic singularity "
                    f"crossed); psi = {float(psi_goal):.6f} rad is not reachable on this branch by continuation"
                )
            t = n * math.copysign(1.0, gain * direction)  # unit tangent along which ψ moves towards the goal
            dpsi = direction * min(abs(remaining), h * abs(gain))
            q_pred = q + t * (abs(dpsi) / abs(gain))
            psi_next = _wrap(psi_cur + dpsi)
            q_new, ok = _correct(arm, q_pred, target, psi_next, tol)
            if ok:
                n_new, _ = _null_direction(arm.state(q_new).jacobian0)
                ok = np.linalg.norm(q_new - q_pred) <= 0.5 * h and abs(n_new @ t) > 0.5
            if not ok:
                h /= 2
                if h < h_min:
                    raise stop(f"continuation failed near psi = {psi_cur:.9f} rad even with joint steps of {h:.1e} rad")
                continue
            if np.any(limits.clamp & ((q_new < limits.lower) | (q_new > limits.upper))):
                raise stop(f"a joint limit is crossed at psi = {psi_next:.6f} rad")
            q, psi_cur, tangent = q_new, psi_next, t
            remaining = 0.0 if abs(dpsi) == abs(remaining) else remaining - dpsi
            h = min(1.5 * h, max_step)
        rows.append(q.copy())
    return np.array(rows).reshape(len(psis_arr), 7)


# -- singularities -----------------------------------------------------------------------------------


@dataclass(frozen=True)
class SingularityReport:
    """Singularity measures at q.

    ``manipulability`` = √det(J Jᵀ) of J^ee (eq. 9: independent of velocity point and frame).
    ``sigma_min_ee`` / ``sigma_min_augmented``: smallest singular values of ^0J_ee [ω; v] and of
    J^A = [^0J_ee; J^ψ] (these depend on the point and frame; mixed units rad/rad and m/rad).
    ``psi_gain`` = |J^ψ n|, n the unit null vector of J^ee: the ψ rate per unit self-motion speed
    (rad/rad); |det J^A| = psi_gain · manipulability.
    Classification, first that applies: ``"kinematic"`` when σ_min/σ_max of J^ee ≤ ``rank_tol``;
    ``"psi_undefined"`` when ψ is undefined (margins below ``arm.tolerances``); ``"algorithmic"``
    when psi_gain ≤ ``gain_tol`` (J^A singular with J^ee of full rank); else ``"regular"``.
    """

    q: Array
    manipulability: float
    sigma_min_ee: float
    sigma_min_augmented: float
    psi_gain: float
    margins: dict[str, float]
    psi_defined: bool
    kinematic: bool
    algorithmic: bool
    classification: str
    rank_tol: float
    gain_tol: float

    def as_dict(self) -> dict[str, Any]:
        out = {k: getattr(self, k) for k in self.__dataclass_fields__}
        out["q"] = self.q.tolist()
        return out


def singularities(
    arm: SEWArm, q: ArrayLike, rank_tol: float = RANK_TOL, gain_tol: float = GAIN_TOL
) -> SingularityReport:
    """Manipulability, σ_min of J^ee and J^A, ψ margins and a classification at q (7,)."""
    q = joint_vector(q, 7)
    st = arm.state(q)
    J = st.jacobian0
    s = np.linalg.svd(J, compute_uv=False)
    manipulability = float(np.prod(s))  # eq. 9: √det(J Jᵀ) = σ_1 ⋯ σ_6, accurate also near 0
    kinematic = bool(s[-1] <= rank_tol * s[0])
    g = st.elbow
    margins = _margins(arm, g)
    defined = _valid(st)
    if defined:
        sigma_a = float(np.linalg.svd(_augmented(st), compute_uv=False)[-1])
        n, _ = _null_direction(J)
        gain = float(abs(st.elbow_jacobian @ n))
    else:
        sigma_a = gain = math.nan
    algorithmic = bool(defined and not kinematic and gain <= gain_tol)
    if kinematic:
        label = "kinematic"
    elif not defined:
        label = "psi_undefined"
    elif algorithmic:
        label = "algorithmic"
    else:
        label = "regular"
    return SingularityReport(
        q=q,
        manipulability=manipulability,
        sigma_min_ee=float(s[-1]),
        sigma_min_augmented=sigma_a,
        psi_gain=gain,
        margins=margins,
        psi_defined=defined,
        kinematic=kinematic,
        algorithmic=algorithmic,
        classification=label,
        rank_tol=rank_tol,
        gain_tol=gain_tol,
    )


# -- whole-manifold sweep ------------------------------------------------------------------------------


@dataclass(frozen=True)
class SelfMotionSweep:
    """The self-motion of 0T_ee(q) sampled on a ψ grid over (−π, π], continued both ways from q.

    ``q`` rows are NaN for grid values the continuation could not reach on q's branch, with the
    reasons in ``stopped``; ``manipulability`` and ``sigma_min_augmented`` follow :func:`singularities`.
    """

    start: Array
    psi_start: float
    psis: Array
    q: Array
    manipulability: Array
    sigma_min_augmented: Array
    stopped: tuple[str, ...]

    def as_dict(self) -> dict[str, Any]:
        def listed(a: Array) -> list[Any]:
            return [None if not np.isfinite(v) else float(v) for v in a.reshape(-1)]

        return {
            "start": self.start.tolist(),
            "psi_start": self.psi_start,
            "psis": self.psis.tolist(),
            "q": [listed(row) for row in self.q],
            "manipulability": listed(self.manipulability),
            "sigma_min_augmented": listed(self.sigma_min_augmented),
            "stopped": list(self.stopped),
        }


def sweep_self_motion(arm: SEWArm, q: ArrayLike, n: int = 181, max_step: float = 0.05) -> SelfMotionSweep:
    """:func:`self_motion` from q up to π and down to −π on the grid linspace(−π, π, n)."""
    if not (isinstance(n, (int, np.integer)) and n >= 2):
        raise ValueError(f"n must be an integer >= 2 (number of psi samples), got {n!r}")
    q = joint_vector(q, 7)
    psi0 = arm.elbow_angle(q)
    grid = np.linspace(-np.pi, np.pi, int(n))
    rows = np.full((len(grid), 7), np.nan)
    stopped: list[str] = []
    for mask, order in ((grid >= psi0, 1), (grid < psi0, -1)):
        index = np.flatnonzero(mask)[::order]
        try:
            rows[index] = self_motion(arm, q, grid[index], max_step=max_step)
        except SelfMotionDiscontinuity as exc:
            rows[index[: len(exc.rows)]] = exc.rows
            stopped.append(str(exc))
    manip = np.full(len(grid), np.nan)
    sigma = np.full(len(grid), np.nan)
    for k, row in enumerate(rows):
        if np.all(np.isfinite(row)):
            rep = singularities(arm, row)
            manip[k], sigma[k] = rep.manipulability, rep.sigma_min_augmented
    return SelfMotionSweep(q, float(psi0), grid, rows, manip, sigma, tuple(stopped))
