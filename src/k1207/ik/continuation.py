"""Continuation along the self-motion of a pose: one predictor–corrector path, folds bisected.

Everything here walks the same path (:class:`Path`): the null space of J^ee at a fixed pose, by
pseudo-arc-length (predictor along the unit null vector, kept continuous; corrector Newton on the
pose with the arc-length constraint as a seventh row). ψ is a smooth function along that path;
its folds (extrema: J^ψ n changes sign, det J^A = 0 with J^ee of full rank) are bracketed by the
sign of J^ψ n at the ends of every step and bisected, never stepped over. Two clients:

* :func:`walk` / :func:`scan` — the IK solver's arc-length walk of a whole component to ψ_t;
* :func:`self_motion` — rows at prescribed ψ, stopping at folds (default) or through them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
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
    flag,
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
    "FOLD_TOL",
    "MAX_STEP_BOUND",
    "PATH_TOL",
    "SCAN_MAX_STEPS",
    "SCAN_STEP",
    "SCAN_TOL",
    "Path",
    "PathPoint",
    "PathStop",
    "Scan",
    "branch_flips",
    "correct",
    "pose_correct",
    "scan",
    "self_motion",
    "walk",
]

Array = NDArray[np.float64]

SCAN_STEP = 0.4  # rad: largest joint step of the IK walk along a self-motion component
SCAN_TOL = 1e-8  # pose residual (m, rad) of :func:`pose_correct`
PATH_TOL = 1e-13  # pose residual (m, rad) of every point of a :class:`Path` (Newton reaches ~1e-15)
FOLD_TOL = 1e-10  # rad: a bisected fold's ψ is within this of the true extremum (bound, see _bisect_fold)
MAX_STEP_BOUND = 1.0  # rad: largest ``max_step`` of :func:`self_motion` (beyond it a predictor step can land
# on another branch of the self-motion, whose corrector then converges there: 3 rad was seen to jump)
SCAN_MAX_STEPS = 1000  # steps of one walk before it gives up
TURN_COS = 0.95  # a step is refused when the null direction turns by more than acos(0.95) ≈ 18° over it
# (with 0.8 and a corrector allowed half a step, a walk was seen to switch to a neighbouring component)
H_MIN = 1e-7  # rad: steps are halved down to this (relative to the largest step) before the path gives up


def _wrap_all(d: Array) -> Array:
    """Joint differences taken into [−π, π) (closure of a loop: every joint of a 7R arm is revolute)."""
    return np.remainder(d + np.pi, 2 * np.pi) - np.pi


@dataclass
class PathPoint:
    """A point of the self-motion path: q on the pose (≤ PATH_TOL), its ψ (unwrapped along the path),
    the unit null vector n of J^ee oriented along the direction of travel, and gain = J^ψ n = dψ/ds."""

    q: Array
    st: ArmState = field(repr=False)
    psi: float
    n: Array
    gain: float


class PathStop(Exception):
    """The path cannot go on (kinematic singularity, ψ undefined, joint limit, failed corrector)."""

    def __init__(self, reason: str, at: PathPoint) -> None:
        self.reason, self.at = reason, at
        super().__init__(reason)


class Path:
    """Predictor–corrector continuation along the self-motion of ``target`` (shared by every client).

    :meth:`step` advances by pseudo-arc-length σ ≤ ``h_max`` along the current unit tangent n
    (the null vector of J^ee, its sign kept continuous: n_new·n > 0). The corrector solves the
    bordered system [J^ee; nᵀ] dq = [e_pose; σ − nᵀ(q − q_a)] (7×7, regular wherever J^ee has
    full rank, also at folds of ψ) to PATH_TOL. A step is halved when the corrector fails, moves
    more than a quarter step, n turns by more than acos(TURN_COS), a clamped joint limit is crossed,
    or the cubic Hermite interpolant of ψ on the step turns twice inside it (two folds that the
    end signs cannot see). A sign change of dψ/dσ between the ends brackets a fold, which
    :meth:`step` bisects and returns.
    """

    def __init__(self, arm: SEWArm, q: Array, target: Array, limits: JointLimits, h_max: float, orient: Array | None):
        self.arm, self.target, self.limits, self.h_max = arm, target, limits, h_max
        st = arm.state(q)
        n, rank = null_direction(st.jacobian0)
        if rank <= RANK_TOL or not state_valid(st):
            raise PathStop("kinematic singularity (J^ee rank-deficient) or psi undefined at the start", None)  # type: ignore[arg-type]
        if orient is not None and n @ orient < 0:
            n = -n
        self.point = PathPoint(q, st, float(st.elbow.psi), n, float(st.elbow_jacobian @ n))
        self.h = h_max
        self.travelled = 0.0
        self.failure = ""  # why the last :meth:`at` failed ("" if it did not or for no named reason)

    def reverse(self) -> None:
        """Travel the other way from the current point."""
        p = self.point
        self.point = PathPoint(p.q, p.st, p.psi, -p.n, -p.gain)

    def at(self, base: PathPoint, sigma: float) -> PathPoint | None:
        """The path point at pseudo-arc-length σ from ``base`` (None if the corrector fails)."""
        q = base.q + sigma * base.n
        self.failure = ""
        for _ in range(10):
            st = self.arm.state(q)
            if not state_valid(st):
                self.failure = "continuation failed (psi undefined on the way)"
                return None
            e = task_error(st, self.target, 0.0)
            if not np.all(np.isfinite(e[:6])):
                return None
            if max(residuals(e)[:2]) <= PATH_TOL:
                n, rank = null_direction(st.jacobian0)
                if rank <= RANK_TOL:
                    self.failure = "kinematic singularity"
                    return None
                n = n if n @ base.n >= 0 else -n
                psi = base.psi + wrap(float(st.elbow.psi) - base.psi)
                return PathPoint(q, st, psi, n, float(st.elbow_jacobian @ n))
            A = np.vstack((error_jacobian(st, self.target)[:6], base.n))
            rhs = np.append(e[:6], sigma - base.n @ (q - base.q))
            try:
                q = q + np.linalg.solve(A, rhs)
            except np.linalg.LinAlgError:
                return None
        return None

    @staticmethod
    def slope(base: PathPoint, p: PathPoint) -> float:
        """dψ/dσ at p, σ the arc length projected on base.n (the parameter of a step from base)."""
        return p.gain / float(p.n @ base.n)

    def step(self) -> tuple[PathPoint, PathPoint, float, tuple[PathPoint, float] | None]:
        """One accepted step: (a, b, σ_b, fold) with fold = (point, σ) of a bisected fold inside, or None."""
        a = self.point
        h_min = H_MIN * self.h_max
        reason = ""
        while True:
            h = self.h
            b = self.at(a, h)
            ok = (
                b is not None
                and np.linalg.norm(b.q - (a.q + h * a.n)) <= 0.25 * h
                and float(b.n @ a.n) >= TURN_COS
                and not _hidden_turns(a.psi, a.gain, b.psi, self.slope(a, b), h)
            )
            reason = self.failure or "continuation failed (psi undefined, a singular point or a corrector failure)"
            if (
                ok
                and b is not None
                and np.any(self.limits.clamp & ((b.q < self.limits.lower) | (b.q > self.limits.upper)))
            ):
                ok, reason = False, "joint limit"  # close in on the limit: the path ends within h_min of it
            if ok and b is not None:
                break
            self.h = h / 2
            if self.h < h_min:
                raise PathStop(reason, a)
        fold = None
        g_b = self.slope(a, b)
        if a.gain * g_b < 0:
            fold = self._bisect_fold(a, b, h)
        self.point = b
        self.travelled += float(np.linalg.norm(b.q - a.q))
        self.h = min(1.5 * h, self.h_max)
        return a, b, h, fold

    def _bisect_fold(self, a: PathPoint, b: PathPoint, h: float) -> tuple[PathPoint, float] | None:
        """Bisect dψ/dσ on (0, h) to the extremum of ψ.

        Stops when (σ_hi − σ_lo)·max|dψ/dσ| at the ends ≤ FOLD_TOL: near a simple fold dψ/dσ is
        monotone, so ψ varies by at most that over the bracket and the extremal end's ψ is the
        fold value within FOLD_TOL.
        """
        lo, hi, p_lo, p_hi = 0.0, h, a, b
        g_lo, g_hi = a.gain, self.slope(a, b)
        for _ in range(200):
            if (hi - lo) * max(abs(g_lo), abs(g_hi)) <= FOLD_TOL or hi - lo <= 1e-15:
                break
            mid = 0.5 * (lo + hi)
            p = self.at(a, mid)
            if p is None:
                return None
            g = self.slope(a, p)
            if g * g_lo > 0:
                lo, p_lo, g_lo = mid, p, g
            else:
                hi, p_hi, g_hi = mid, p, g
        rising = a.gain > 0  # ψ rises up to the fold: the fold is a maximum
        if (p_lo.psi >= p_hi.psi) == rising:
            return p_lo, lo
        return p_hi, hi

    def locate(
        self, a: PathPoint, lo: float, p_lo: PathPoint, hi: float, p_hi: PathPoint, goal: float, tol: float
    ) -> PathPoint | None:
        """The path point between σ = lo and hi (ψ monotone there) with ψ = goal (unwrapped) within tol.

        Illinois regula falsi on σ, bisection when it stalls.
        """
        f_lo, f_hi = p_lo.psi - goal, p_hi.psi - goal
        for p, f in ((p_lo, f_lo), (p_hi, f_hi)):
            if abs(f) <= tol:
                return p
        side = 0
        for k in range(200):
            if k % 4 == 3 or f_hi == f_lo:
                mid = 0.5 * (lo + hi)
            else:
                mid = hi - f_hi * (hi - lo) / (f_hi - f_lo)
                if not lo < mid < hi:
                    mid = 0.5 * (lo + hi)
            m = self.at(a, mid)
            if m is None:
                return None
            f = m.psi - goal
            if abs(f) <= tol or hi - lo <= 1e-16:
                return m
            if f * f_lo > 0:
                lo, f_lo = mid, f
                if side == -1:
                    f_hi /= 2
                side = -1
            else:
                hi, f_hi = mid, f
                if side == 1:
                    f_lo /= 2
                side = 1
        return None


def _hidden_turns(psi_a: float, g_a: float, psi_b: float, g_b: float, h: float) -> bool:
    """True when the cubic Hermite interpolant of ψ on (0, h) (values and slopes at both ends) has
    two turning points inside while the end slopes agree in sign: a pair of folds the step hides."""
    if g_a * g_b < 0 or h <= 1e-4:
        return False
    d, m0, m1 = psi_b - psi_a, g_a * h, g_b * h
    c2, c1, c0 = -6 * d + 3 * m0 + 3 * m1, 6 * d - 4 * m0 - 2 * m1, m0  # dH/dt = c2 t² + c1 t + c0, t ∈ (0, 1)
    if c2 == 0:
        return False
    disc = c1 * c1 - 4 * c2 * c0
    if disc <= 0:
        return False
    r = np.array([(-c1 - math.sqrt(disc)) / (2 * c2), (-c1 + math.sqrt(disc)) / (2 * c2)])
    return bool(np.all((r > 0) & (r < 1)))


def _polish_row(arm: SEWArm, p: PathPoint, target: Array, psi: float) -> Array:
    """Newton steps on J^A from a located path point, each kept only while it lowers the error
    (to rounding level: a row then no longer depends on where the step pattern put the bracket)."""
    q, e = p.q, task_error(p.st, target, psi)
    for _ in range(3):
        try:
            q_try = q + np.linalg.solve(error_jacobian(arm.state(q), target), e)
        except np.linalg.LinAlgError:
            break
        if float(np.linalg.norm(q_try - q)) > 1e-6:
            break  # near a fold J^A is nearly singular: do not let Newton leave the path point
        st = arm.state(q_try)
        if not state_valid(st):
            break
        e_try = task_error(st, target, psi)
        if not float(e_try @ e_try) < float(e @ e):
            break
        q, e = q_try, e_try
    return q


def _segments(
    a: PathPoint, b: PathPoint, h: float, fold: tuple[PathPoint, float] | None
) -> list[tuple[float, PathPoint, float, PathPoint]]:
    """The pieces (σ_lo, p_lo, σ_hi, p_hi) of a step on which ψ is monotone."""
    if fold is None:
        return [(0.0, a, h, b)]
    f, s = fold
    return [(0.0, a, s, f), (s, f, h, b)]


def _crossing(psi_from: float, psi_to: float, goal: float) -> float | None:
    """The first ψ ≡ goal (mod 2π) met going from psi_from to psi_to (unwrapped), excluding psi_from."""
    if psi_to == psi_from:
        return None
    if psi_to > psi_from:
        c = goal + 2 * np.pi * math.floor((psi_from - goal) / (2 * np.pi) + 1.0)
        if c - 2 * np.pi > psi_from:
            c -= 2 * np.pi
        return c if c <= psi_to else None
    c = goal + 2 * np.pi * math.ceil((psi_from - goal) / (2 * np.pi) - 1.0)
    if c + 2 * np.pi < psi_from:
        c += 2 * np.pi
    return c if c >= psi_to else None


def _passes(path: Path, a: PathPoint, h: float, q0: Array, n0: Array) -> bool:
    """True when the step of length h from a goes through q0 (joints mod 2π) in the direction n0
    it left q0 in: the loop has closed.

    Checked exactly, not by proximity: the path point at the projection σ of q0 on the step must be
    q0 to 1e-6 rad (a neighbouring component passing close by does not count), travelling along n0
    (arriving against n0 would be the path retracing itself).
    """
    d = _wrap_all(q0 - a.q)
    sigma = float(d @ a.n)
    if not (0.0 <= sigma <= h and np.linalg.norm(d) <= 2 * h):
        return False
    p = path.at(a, sigma)
    return p is not None and float(np.linalg.norm(_wrap_all(p.q - q0))) <= 1e-6 and float(p.n @ n0) > 0


@dataclass
class Scan:
    """What an arc-length walk along one self-motion component of the target pose found."""

    samples: Array  # (k, 7) configurations on the component, ≤ SCAN_STEP apart along it, folds included
    psi_lo: float  # range of ψ visited, unwrapped from the start's ψ [rad]; folds bisected, so exact to FOLD_TOL
    psi_hi: float
    complete: bool  # both ends accounted for: the walk closed the loop, or stopped at clamped joint limits
    stops: tuple[str, ...]
    hit: Array | None  # a configuration near (target, ψ_t) found on the way, to be polished
    folds: tuple[float, ...] = ()  # ψ at the folds passed (unwrapped like psi_lo, psi_hi)

    def describe(self) -> str:
        if self.psi_hi - self.psi_lo >= 2 * np.pi:
            return "all psi"
        return f"[{wrap(self.psi_lo):.9f}, {wrap(self.psi_lo) + self.psi_hi - self.psi_lo:.9f}] rad (mod 2π)"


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
) -> tuple[list[Array], list[float], str, Array | None, list[float]]:
    """Arc-length continuation (:class:`Path`) from q0 along ``sign`` × the null vector of J^ee.

    q0 must be on the pose (to SCAN_TOL; it is first corrected onto the path). Stops when the
    walk comes round past q0 (joints mod 2π), meets ψ_t (mod 2π; returning that point of the
    path, within 1e-10 rad of ψ_t), or at a clamped joint limit (within 1e-6·SCAN_STEP of it), a
    kinematic singularity, a failed corrector or SCAN_MAX_STEPS. Folds of ψ are bisected and
    passed: ψ_t between the last sample and a fold is found. Returns (samples, unwrapped ψ of
    each, why it stopped, hit or None, ψ of the folds passed); folds are among the samples.
    """
    st0 = arm.state(q0)
    orient = sign * null_direction(st0.jacobian0)[0]
    try:
        path = Path(arm, q0, target, limits, SCAN_STEP, orient)
        start = path.at(path.point, 0.0)  # onto the path to PATH_TOL
        if start is None:
            raise PathStop("continuation failed (corrector at the start)", path.point)
        path.point = start
    except PathStop as stop:
        return [q0], [float(st0.elbow.psi)], stop.reason, None, []
    samples, psis = [start.q], [start.psi]
    folds: list[float] = []
    for _ in range(SCAN_MAX_STEPS):
        try:
            a, b, h, fold = path.step()
        except PathStop as stop:
            return samples, psis, stop.reason, None, folds
        for lo, p_lo, hi, p_hi in _segments(a, b, h, fold):
            c = _crossing(p_lo.psi, p_hi.psi, psi_t)
            if c is not None:
                hit = path.locate(a, lo, p_lo, hi, p_hi, c, 1e-10)
                if hit is not None:
                    return samples, psis, "psi reached", hit.q, folds
        if fold is not None:
            samples.append(fold[0].q)
            psis.append(fold[0].psi)
            folds.append(fold[0].psi)
        samples.append(b.q)
        psis.append(b.psi)
        if path.travelled > 2 * SCAN_STEP and _passes(path, a, h, start.q, start.n):
            return samples, psis, "closed", None, folds  # this step went through q0: the loop is covered
    return samples, psis, f"no closure in {SCAN_MAX_STEPS} steps", None, folds


def scan(arm: SEWArm, q0: Array, target: Array, psi_t: float, limits: JointLimits) -> Scan:
    """Walk the self-motion component through q0 (at the target pose): first the way ψ heads to ψ_t."""
    st = arm.state(q0)
    n = null_direction(st.jacobian0)[0]
    first = math.copysign(1.0, float(st.elbow_jacobian @ n) * wrap(psi_t - float(st.elbow.psi)))
    samples: list[Array] = []
    psis: list[float] = []
    folds: list[float] = []
    stops: list[str] = []
    for sign in (first, -first):
        s, p, why, hit, f = walk(arm, q0, target, psi_t, limits, sign)
        samples += s
        psis += p
        folds += f
        stops.append(why)
        if hit is not None or why == "closed":
            break
    complete = stops[0] == "closed" or stops == ["joint limit", "joint limit"]
    return Scan(np.array(samples), min(psis), max(psis), complete, tuple(stops), hit, tuple(folds))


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
    through_folds: bool = False,
) -> Array:
    """Follow the self-motion of 0T_ee(q) by continuation to each ψ in ``psis``, in order.

    The path is :class:`Path` (pseudo-arc-length along the null space of J^ee, joint steps of at
    most ``max_step`` rad); every fold of ψ on it (an extremum of ψ, J^ψ n = 0, det J^A = 0 with
    J^ee of full rank) is bracketed and bisected to FOLD_TOL, never stepped over. Each row is the
    path point where ψ meets the target (regula falsi on the arc length), polished by Newton on
    J^A if needed: same 0T_ee as q and the requested ψ within ``tol`` (position m, orientation
    rad, ψ rad). Returns (len(psis), 7) continuous joint angles (not wrapped into the limits).

    Sequence semantics. A target within ``tol`` of the current ψ (mod 2π) is the current point.

    * ``through_folds=False`` (default): each target is reached from the previous row (the first
      from q) the short way round, |Δψ| ≤ π, moving along the path in the direction in which ψ
      moves towards it; a fold met before the target raises.
    * ``through_folds=True``: the direction of travel along the loop is fixed once, by the first
      target (the direction in which ψ moves towards it the short way round), and never reversed.
      Each target is the next point along the loop, in that direction, at which ψ ≡ target (mod
      2π): the path goes through folds (ψ turns back and the walk goes on), so a sweep continues
      although ψ turns back, and a target may be met only after ψ has turned twice. A target that
      ψ does not take on the whole loop raises.

    ``max_step`` must lie in (0, :data:`MAX_STEP_BOUND`] = (0, 1] rad and ``tol`` be positive, both
    finite real numbers (``ValueError`` otherwise): a larger step can jump to another branch.

    Raises :class:`k1207.SelfMotionDiscontinuity` (rows reached so far attached) instead of
    jumping branches: at a fold of ψ (default mode; ``psi_reached`` is then the bisected fold
    value), a kinematic singularity (J^ee loses rank), ψ undefined on the way, a clamped joint
    limit met, a corrector that fails even at tiny steps, or (``through_folds``) a target ψ not
    taken on the loop. ``ElbowAngleUndefined`` when ψ(q) itself is undefined.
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
    through_folds = flag(through_folds, "through_folds", "whether to follow the loop through folds of psi")
    limits = JointLimits.of(arm)
    target = arm.fk(q)
    psi_start = arm.elbow_angle(q)  # raises ElbowAngleUndefined when ψ(q) is undefined
    rows: list[Array] = []
    path: Path | None = None
    cur_q, cur_psi = q, float(psi_start)
    max_steps = int(SCAN_MAX_STEPS * max(1.0, SCAN_STEP / max_step))

    def stop(reason: str, psi_at: float, q_at: Array) -> SelfMotionDiscontinuity:
        return SelfMotionDiscontinuity(reason, psi_reached=wrap(psi_at), q_reached=q_at.copy(), rows=np.array(rows))

    def path_stop(exc: PathStop, goal: float) -> SelfMotionDiscontinuity:
        at = exc.at
        where = f"psi = {wrap(at.psi):.9f} rad" if at is not None else f"psi = {cur_psi:.9f} rad"
        what = {
            "joint limit": f"a joint limit is crossed at {where}",
            "kinematic singularity": f"kinematic singularity at {where} (J^ee rank-deficient)",
        }.get(exc.reason, f"{exc.reason} near {where} even with joint steps of {H_MIN * max_step:.1e} rad")
        return stop(
            f"{what}; psi = {goal:.6f} rad not reached",
            at.psi if at is not None else cur_psi,
            at.q if at is not None else cur_q,
        )

    for psi_goal in psis_arr:
        goal = float(psi_goal)
        remaining = wrap(goal - wrap(cur_psi))
        if abs(remaining) <= tol:
            rows.append(cur_q.copy())
            continue
        direction = math.copysign(1.0, remaining)
        if path is None:
            try:
                path = Path(arm, cur_q, target, limits, max_step, None)
            except PathStop:
                raise stop(
                    f"kinematic singularity at psi = {cur_psi:.6f} rad (J^ee rank-deficient)", cur_psi, cur_q
                ) from None
            if path.point.gain * direction < 0:
                path.reverse()
            fixed = through_folds
        elif not fixed and path.point.gain * direction < 0:
            path.reverse()  # ψ reverses on purpose: walk the path backwards
        if not through_folds and abs(path.point.gain) <= GAIN_TOL:
            raise stop(
                f"psi has a turning point on the self-motion manifold at psi = {cur_psi:.9f} rad "
                f"(algorithmic singularity, |J^psi n| = {abs(path.point.gain):.2e}); "
                f"psi = {goal:.6f} rad is not reachable on this branch by continuation",
                cur_psi,
                cur_q,
            )
        goal_unwrapped = path.point.psi + remaining  # the short way round (default mode)
        search_start, search_n, travelled0 = path.point.q, path.point.n, path.travelled
        found: PathPoint | None = None
        for _ in range(max_steps):
            try:
                a, b, h, fold = path.step()
            except PathStop as exc:
                raise path_stop(exc, goal) from None
            for lo, p_lo, hi, p_hi in _segments(a, b, h, fold):
                if through_folds:
                    c = _crossing(p_lo.psi, p_hi.psi, goal)
                else:
                    c = goal_unwrapped if min(p_lo.psi, p_hi.psi) <= goal_unwrapped <= max(p_lo.psi, p_hi.psi) else None
                if c is not None:
                    found = path.locate(a, lo, p_lo, hi, p_hi, c, tol)
                    if found is None:
                        raise stop(f"continuation failed locating psi = {goal:.6f} rad", a.psi, a.q)
                    break
                if not through_folds and p_hi is not b:  # a fold before the target: stop there
                    raise stop(
                        f"psi has a turning point on the self-motion manifold at psi = {wrap(p_hi.psi):.9f} rad "
                        f"(a fold of psi, algorithmic singularity, bisected); psi = {goal:.6f} rad is not reachable "
                        "on this branch by continuation",
                        p_hi.psi,
                        p_hi.q,
                    )
            if found is not None:
                break
            if not through_folds and fold is None and a.gain * path.slope(a, b) < 0:
                raise stop(f"psi turned back near psi = {wrap(a.psi):.9f} rad (fold not bisected)", a.psi, a.q)
            if path.travelled - travelled0 > 2 * max_step and _passes(path, a, h, search_start, search_n):
                raise stop(
                    f"psi = {goal:.6f} rad is not taken on this self-motion loop (walked round the whole loop "
                    f"through its folds from psi = {wrap(cur_psi):.6f} rad)",
                    b.psi,
                    b.q,
                )
        if found is None:
            raise stop(f"psi = {goal:.6f} rad not reached in {max_steps} steps", path.point.psi, path.point.q)
        row = _polish_row(arm, found, target, goal)
        if not converged(task_error(arm.state(row), target, goal), tol):
            polished, ok = correct(arm, row, target, goal, tol)
            if not ok or np.linalg.norm(polished - found.q) > 1e-6:
                raise stop(f"the corrector could not reach psi = {goal:.6f} rad to tol = {tol:g}", found.psi, found.q)
            row = polished
        path.point = found
        cur_q, cur_psi = row, found.psi
        rows.append(row.copy())
    return np.array(rows).reshape(len(psis_arr), 7)
