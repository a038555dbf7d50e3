"""IK for (0T_ee, ψ): Levenberg–Marquardt on J^A from seeds, a self-motion walk to ψ, honest results."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._checks import joint_vector
from .continuation import SCAN_STEP, Scan, branch_flips, scan
from .limits import JointLimits
from .reach import reach_interval
from .task import (
    RANK_TOL,
    converged,
    error_jacobian,
    flag,
    margins_of,
    positive_int,
    positive_real,
    psi_value,
    residuals,
    rigid_transform,
    state_valid,
    task_error,
    uncertified_psi,
)

if TYPE_CHECKING:
    from ..arm import SEWArm

__all__ = ["IKResult", "LM_STARTS", "MAX_STEP", "N_SEEDS", "SLOW_WINDOW", "UNDEFINED_NEAR", "solve_ik"]

Array = NDArray[np.float64]

MAX_STEP = 0.5  # rad: largest joint step of one LM iteration (keeps the linearisation meaningful)
SLOW_WINDOW = 10  # a run stops when its squared error has not halved over this many iterations
N_SEEDS = 24  # seeds tried when q0 is None (the first is the middle of the limits)
UNDEFINED_NEAR = 1e-5  # margins below this at a failed IK's best q: the reason says ψ is nearly undefined
LM_STARTS = 8  # starts that try LM on J^A before the pose-then-walk strategy; later ones only the latter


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

    @classmethod
    def of(
        cls,
        q: Array | None,
        success: bool,
        iterations: int,
        position_residual: float,
        orientation_residual: float,
        psi_residual: float,
        reason: str,
        tol: float,
        target: Array,
        psi: float,
        seeds_tried: int,
    ) -> IKResult:
        """``IKResult(...)`` with the same fields, built without the frozen dataclass's eleven
        ``object.__setattr__`` calls (about 2 µs: a sizeable part of a compiled solve)."""
        r = object.__new__(cls)
        object.__setattr__(r, "__dict__", {
            "q": q, "success": success, "iterations": iterations, "position_residual": position_residual,
            "orientation_residual": orientation_residual, "psi_residual": psi_residual, "reason": reason,
            "tol": tol, "target": target, "psi": psi, "seeds_tried": seeds_tried,
        })  # fmt: skip
        return r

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
    pose_missed = not (np.all(np.isfinite(run.e)) and max(residuals(run.e)[:2]) <= tol)
    return pose_missed, run.merit


def _polish(arm: SEWArm, run: _Run, target: Array, psi: float, project: Any) -> _Run:
    """One more Newton step after convergence, kept only if it lowers the error (to rounding level)."""
    assert run.q is not None
    try:
        st = arm.state(run.q)
        q = project(run.q + np.linalg.solve(error_jacobian(st, target), run.e))
    except np.linalg.LinAlgError:
        return run
    st = arm.state(q)
    if not state_valid(st):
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
    limits: JointLimits | None,
    pose_only: bool = False,
) -> _Run:
    """Levenberg–Marquardt on J^A dq = e from q (projected onto the limits when given).

    ``pose_only`` drops the ψ row: the 6×7 pose task alone (minimum-norm steps), whose basins of
    convergence are wider; :func:`_pose_then_psi` then reaches ψ along the self-motion.
    """
    m = 6 if pose_only else 7
    project = limits.project if limits is not None else (lambda x: x)

    def done(e: Array) -> bool:
        return converged(e, tol) if not pose_only else max(residuals(e)[:2]) <= tol

    q = project(q)
    st = arm.state(q)
    if not state_valid(st):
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
        U, s, Vt = np.linalg.svd(error_jacobian(st, target)[:m], full_matrices=False)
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
            e_try = task_error(st_try, target, psi) if state_valid(st_try) else np.full(7, np.nan)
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


def _pose_then_psi(
    arm: SEWArm,
    q: Array,
    target: Array,
    psi: float,
    tol: float,
    max_iter: int,
    limits: JointLimits,
    scans: list[Scan],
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
    component = scan(arm, pose.q, target, psi, limits)
    if component.hit is not None:
        final = _lm(arm, component.hit, target, psi, tol, 10, limits)
        return _Run(final.q, final.e, pose.iterations + final.iterations, final.reason)
    scans.append(component)
    return _Run(pose.q, pose.e, pose.iterations, f"pose reached; self-motion psi range {component.describe()}")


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
    alone followed by :func:`scan`, an arc-length walk along the pose's self-motion component to ψ.
    When a walked component misses ψ, the :func:`branch_flips` of its configuration are the next
    seeds. A position outside :func:`reach_interval` is rejected before any iteration.

    Joint limits of ``arm.model`` are honoured where finite: revolute joints whose range spans
    ≥ 2π are wrapped into it, other joints clamped. Never raises for an unreachable target:
    ``success`` is False and ``reason`` says why. Raises ``ValueError`` for malformed input.
    """
    target = rigid_transform(T)
    psi_t = psi_value(psi)
    tol = positive_real(tol, "tol", "success threshold per residual, metres and radians")
    max_iter = positive_int(max_iter, "max_iter", "LM iterations per seed")
    seeds = positive_int(seeds, "seeds", "number of deterministic seeds")
    restarts = flag(restarts, "restarts", "whether the seeds follow a failed q0")
    limits = JointLimits.of(arm)
    if q0 is None:
        starts = limits.seeds(int(seeds))
    else:
        starts = joint_vector(q0, 7, name="q0")[None, :]
        if restarts:
            starts = np.vstack((starts, limits.seeds(int(seeds))))

    def result(run: _Run | None, reason: str, iterations: int, tried: int) -> IKResult:
        e = run.e if run is not None else np.full(7, np.inf)
        res = tuple(r if math.isfinite(r) else math.inf for r in residuals(e))
        ok = run is not None and run.q is not None and max(res) <= tol
        if ok:
            assert run is not None and run.q is not None
            why = uncertified_psi(arm, run.q, tol)
            ok, reason = not why, why or reason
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
    scans: list[Scan] = []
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
            if best is not None and converged(best.e, tol):
                return result(best, "converged", total, tried)
        if scans and not flipped:  # the pose is reached, not ψ: the other branches come next
            pending[:0] = list(branch_flips(scans[0].samples[0]))
            flipped = True
    if best is None:
        return result(None, "psi is undefined at every seed", total, tried)
    pos, ori, dpsi = residuals(best.e)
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
    margins = margins_of(arm, g)  # p_norm and vertical_margin (conventional) or singular_margin (stereographic)
    if min(margins.values()) < UNDEFINED_NEAR:
        shown = ", ".join(f"{k} = {v:.1e}" for k, v in margins.items())
        why += (
            f"; psi is nearly undefined at the best configuration ({shown}): S, E, W collinear or W on the "
            "SEW angle's singular set (the vertical through S, or the stereographic singular half-line) has no psi"
        )
    return result(best, why, total, tried)
