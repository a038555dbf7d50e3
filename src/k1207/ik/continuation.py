"""Continuation along the self-motion manifold of a pose: :func:`self_motion` and the IK walk.

Both follow the null space of J^ee: :func:`self_motion` to prescribed ψ values (predictor along the
null vector, corrector Newton on J^A), :func:`walk` by arc length whatever ψ does (corrector on
the pose alone), used by the IK solver to find ψ on a component.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._checks import joint_vector
from ..exceptions import SelfMotionDiscontinuity
from .limits import JointLimits
from .task import (
    GAIN_TOL,
    RANK_TOL,
    converged,
    error_jacobian,
    null_direction,
    positive_real,
    residuals,
    state_valid,
    task_error,
    wrap,
)

if TYPE_CHECKING:
    from ..arm import ArmState, SEWArm

__all__ = [
    "MAX_STEP_BOUND",
    "SCAN_MAX_STEPS",
    "SCAN_STEP",
    "SCAN_TOL",
    "Scan",
    "branch_flips",
    "correct",
    "pose_correct",
    "scan",
    "self_motion",
    "walk",
]

Array = NDArray[np.float64]

SCAN_STEP = 0.4  # rad: joint step of the arc-length walk along a self-motion component
SCAN_TOL = 1e-8  # pose residual (m, rad) of the walk's corrector; the final polish reaches tol
MAX_STEP_BOUND = 1.0  # rad: largest ``max_step`` of :func:`self_motion` (beyond it a predictor step can land
# on another branch of the self-motion, whose corrector then converges there: 3 rad was seen to jump)
SCAN_MAX_STEPS = 1000  # steps of one walk before it gives up


@dataclass
class Scan:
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
        return f"[{wrap(self.psi_lo):.6f}, {wrap(self.psi_lo) + self.psi_hi - self.psi_lo:.6f}] rad (mod 2π)"


def pose_correct(arm: SEWArm, q: Array, target: Array) -> tuple[Array, ArmState, bool]:
    """Gauss–Newton with minimum-norm steps on the pose error alone (the 6×7 task), to SCAN_TOL."""
    for _ in range(8):
        st = arm.state(q)
        e = task_error(st, target, 0.0)
        if max(residuals(e)[:2]) <= SCAN_TOL:
            return q, st, state_valid(st)
        q = q + np.linalg.lstsq(error_jacobian(st, target)[:6], e[:6], rcond=None)[0]
    return q, st, False


def walk(
    arm: SEWArm, q0: Array, target: Array, psi_t: float, limits: JointLimits, sign: float
) -> tuple[list[Array], list[float], str, Array | None]:
    """Arc-length continuation from q0 along ``sign`` × the null vector of J^ee, whatever ψ does.

    Predictor along the unit null vector (kept continuous), corrector :func:`pose_correct`; the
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
    t = sign * null_direction(st.jacobian0)[0]
    h, travelled = SCAN_STEP, 0.0
    for _ in range(SCAN_MAX_STEPS):
        n, rank = null_direction(st.jacobian0)
        if rank <= RANK_TOL:
            return samples, psis, "kinematic singularity", None
        n = n if n @ t >= 0 else -n
        q_pred = q + h * n
        q_new, st_new, ok = pose_correct(arm, q_pred, target)
        ok = ok and np.linalg.norm(q_new - q_pred) <= 0.5 * h and abs(null_direction(st_new.jacobian0)[0] @ n) > 0.5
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
        psi_new = psi + wrap(float(st_new.elbow.psi) - psi)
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


def scan(arm: SEWArm, q0: Array, target: Array, psi_t: float, limits: JointLimits) -> Scan:
    """Walk the self-motion component through q0 (at the target pose): first the way ψ heads to ψ_t."""
    st = arm.state(q0)
    n = null_direction(st.jacobian0)[0]
    first = math.copysign(1.0, float(st.elbow_jacobian @ n) * wrap(psi_t - float(st.elbow.psi)))
    samples, psis, stops = [], [], []
    for sign in (first, -first):
        s, p, why, hit = walk(arm, q0, target, psi_t, limits, sign)
        samples += s
        psis += p
        stops.append(why)
        if hit is not None or why == "closed":
            break
    complete = stops[0] == "closed" or stops == ["joint limit", "joint limit"]
    return Scan(np.array(samples), min(psis), max(psis), complete, tuple(stops), hit)


def branch_flips(q: Array) -> Array:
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


def correct(arm: SEWArm, q: Array, target: Array, psi: float, tol: float) -> tuple[Array, bool]:
    """A few undamped Newton steps on J^A towards (target, ψ); no limits (continuation stays continuous)."""
    for _ in range(12):
        st = arm.state(q)
        if not state_valid(st):
            return q, False
        e = task_error(st, target, psi)
        if converged(e, tol):
            return q, True
        try:
            q = q + np.linalg.solve(error_jacobian(st, target), e)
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
    ``max_step`` must lie in (0, :data:`MAX_STEP_BOUND`] = (0, 1] rad and ``tol`` be positive, both
    finite real numbers (``ValueError`` otherwise): a larger step can jump to another branch.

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
    max_step = positive_real(max_step, "max_step", "largest joint step in radians", upper=MAX_STEP_BOUND)
    tol = positive_real(tol, "tol", "residual per task row, metres and radians")
    limits = JointLimits.of(arm)
    target = arm.fk(q)
    psi_cur = arm.elbow_angle(q)  # raises ElbowAngleUndefined when ψ(q) is undefined
    rows: list[Array] = []
    tangent: Array | None = None  # unit joint-space direction of the last step
    heading = 1.0  # sign of dψ along the path so far
    h_min = 1e-7 * max_step

    def stop(reason: str) -> SelfMotionDiscontinuity:
        return SelfMotionDiscontinuity(reason, psi_reached=psi_cur, q_reached=q.copy(), rows=np.array(rows))

    for psi_goal in psis_arr:
        remaining = wrap(float(psi_goal) - psi_cur)
        h = max_step
        if tangent is not None and remaining != 0.0 and math.copysign(1.0, remaining) != heading:
            tangent = -tangent  # ψ reverses on purpose: walk the manifold backwards
        heading = math.copysign(1.0, remaining) if remaining != 0.0 else heading
        while remaining != 0.0:
            st = arm.state(q)
            n, rank = null_direction(st.jacobian0)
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
            psi_next = wrap(psi_cur + dpsi)
            q_new, ok = correct(arm, q_pred, target, psi_next, tol)
            if ok:
                n_new, _ = null_direction(arm.state(q_new).jacobian0)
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
