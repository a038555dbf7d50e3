"""Every configuration of (0T_ee, ψ) inside the joint limits: :func:`ik_all`.

Each loop of :func:`~k1207.solutions.loops.self_motion_loops` meets ψ = ψ_t where ψ along it
crosses ψ_t; between two rows ψ is monotone once the loop's folds are inserted, so every crossing
lies in one segment and is found there by the tracer's own corrector (Illinois on σ), then polished
by Newton on (pose, ψ) to rounding: one compiled walk over all the loops (:func:`~._walk.crossings`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..angles import wrap, wrap_angles
from ..exceptions import IncompleteSearch, ModelNotSupported
from ..ik.limits import JointLimits
from ..ik.task import rigid_transform
from . import _walk
from ._walk import LIMIT_TOL
from .loops import (
    GRID,
    MAX_STEP,
    LoopStack,
    SelfMotionLoop,
    box_fraction,
    kernel_data,
    limits_box,
    pose_loops,
    pose_stack,
    stack,
)

if TYPE_CHECKING:
    from ..arm import SEWArm

__all__ = [
    "DUPLICATE_TOL",
    "LIMIT_TOL",
    "complete_ik",
    "crossings",
    "crossings_on",
    "cuts_nothing",
    "ik_all",
    "inside_limits",
    "into_limits",
    "limit_margins",
    "may_enter_limits",
    "search_is_cheap",
    "solutions_at",
    "takes_arm",
]

Array = NDArray[np.float64]

CHEAP_FRACTION = 0.25  # the search over a (q2, q6) box of at most this part of the torus: ≲ 4 ms (search_is_cheap)
DUPLICATE_TOL = 1e-9  # rad: two solutions closer than this (modulo 2π per joint) are one


def crossings(chain: Array, sew: Array, Tt: Array, loop: SelfMotionLoop, psi: float) -> list[Array]:
    """Every configuration of the loop with ψ = psi (any joint values; limits not applied)."""
    return crossings_on(chain, sew, Tt, [loop], psi)


def crossings_on(chain: Array, sew: Array, Tt: Array, loops: Sequence[SelfMotionLoop], psi: float) -> list[Array]:
    """Every configuration with ψ = psi on the loops, loop after loop (as :func:`crossings` of each), found
    over all of them in one compiled walk (:func:`~._walk.crossings`)."""
    if not loops:
        return []
    return list(_crossings(chain, sew, Tt, stack(loops), None, psi))


def _crossings(chain: Array, sew: Array, Tt: Array, st: LoopStack, walk: NDArray[np.bool_] | None, psi: float) -> Array:
    """(M, 7): every configuration with ψ = psi on the stacked loops i with walk[i] (None: all of them)."""
    Q = np.empty((2 * len(st.S) + len(st.fold_s), 7))  # a row at psi, or a crossing per piece of a segment
    walk = np.ones(len(st), dtype=bool) if walk is None else walk
    n = _walk.crossings(
        chain, sew, Tt, st.P, st.PSI, st.TAN, st.S, st.first, st.lengths, st.fold_s, st.fold_psi, st.fold_first,
        walk, psi, Q,
    )  # fmt: skip
    if n == -2:  # not a loop of the tracer (it puts one fold at most in a segment)
        raise ValueError("a segment of these loops has more than 16 folds")
    if n < 0:  # the buffer holds a row or a crossing per piece of every segment: cannot happen
        raise RuntimeError("more crossings of psi than the loops' segments have pieces")
    return Q[:n]


def _rows(Q: Array) -> Array:
    """Q (…, 7) as float64 rows (M, 7), C-contiguous, for the compiled limit kernels."""
    X = np.asarray(Q, dtype=np.float64)
    if X.ndim == 0 or X.shape[-1] != 7:
        raise ValueError(f"configurations must have 7 joint values in their last axis, got shape {X.shape}")
    return np.ascontiguousarray(X.reshape(-1, 7))


def _bounded(limits: JointLimits) -> NDArray[np.bool_]:
    return limits.wrap | limits.clamp


def inside_limits(Q: Array, limits: JointLimits) -> NDArray[np.bool_]:
    """For each row of Q (…, 7): can every joint be moved by a multiple of 2π into its limits (to
    :data:`LIMIT_TOL` past either, the rounding of a bisected end)? (Every :func:`limit_margins` ≥ 0.)"""
    return np.all(limit_margins(Q, limits) >= 0.0, axis=-1)


def into_limits(Q: Array, limits: JointLimits) -> Array:
    """Each row of Q (…, 7) with every joint moved by a multiple of 2π into its limits (rows that
    :func:`inside_limits` accepts, a joint past a limit by rounding put on it; unlimited joints wrapped
    into (−π, π])."""
    rows = _rows(Q)
    rep = np.empty_like(rows)
    bounded = _bounded(limits)
    _walk.representatives(rows, limits.lower, bounded, rep)
    out = np.where(bounded, np.clip(rep, limits.lower, limits.upper), wrap_angles(rows))
    return out.reshape(np.shape(Q))


def limit_margins(Q: Array, limits: JointLimits) -> Array:
    """Per joint of Q (…, 7), the signed distance inside its limits (< 0 outside: minus the distance to the
    nearer limit, going either way round), modulo 2π; +inf when the joint is unbounded. A joint that
    :func:`inside_limits` takes as inside (up to :data:`LIMIT_TOL` past a limit) has a margin ≥ 0."""
    rows = _rows(Q)
    out = np.empty_like(rows)
    _walk.limit_margins(rows, limits.lower, limits.upper, _bounded(limits), out)
    return out.reshape(np.shape(Q))


def _narrow(limits: JointLimits) -> NDArray[np.bool_]:
    """The joints whose limits span less than a full turn."""
    return _bounded(limits) & (limits.upper - limits.lower < 2 * np.pi)


def cuts_nothing(limits: JointLimits) -> bool:
    """Whether every configuration lies inside the limits (modulo 2π): every joint turns fully."""
    return not _narrow(limits).any()


def may_enter_limits(loop: SelfMotionLoop, limits: JointLimits) -> bool:
    """Whether a point of the loop can lie inside the limits (:func:`~._walk.entering`)."""
    return bool(_entering(stack([loop]), limits)[0])


def _entering(st: LoopStack, limits: JointLimits) -> NDArray[np.bool_]:
    """:func:`may_enter_limits` of each stacked loop."""
    out = np.ones(len(st), dtype=bool)
    narrow = _narrow(limits)
    if narrow.any():  # else every joint turns fully: every point is inside
        _walk.entering(st.P, st.S, st.first, st.lengths, limits.lower, limits.upper, narrow, out)
    return out


def solutions_at(arm: SEWArm, loops: list[SelfMotionLoop], Tt: Array, psi: float, tol: float) -> Array:
    """Distinct configurations in the joint limits with ψ = psi over ``loops``, sorted, (M, 7)."""
    limits = JointLimits.of(arm)
    st = stack(loops)
    return _solutions(arm, st, _entering(st, limits), limits, Tt, psi, tol)


def _screened(loops: Sequence[SelfMotionLoop], limits: JointLimits) -> list[SelfMotionLoop]:
    """The loops that :func:`may_enter_limits`."""
    if not loops or cuts_nothing(limits):
        return list(loops)
    return [lp for lp, keep in zip(loops, _entering(stack(loops), limits), strict=True) if keep]


def _solutions_on(
    arm: SEWArm, loops: list[SelfMotionLoop], limits: JointLimits, Tt: Array, psi: float, tol: float
) -> Array:
    """:func:`solutions_at` over loops already screened by :func:`may_enter_limits`."""
    return _solutions(arm, stack(loops), None, limits, Tt, psi, tol)


def _solutions(
    arm: SEWArm,
    st: LoopStack,
    walk: NDArray[np.bool_] | None,
    limits: JointLimits,
    Tt: Array,
    psi: float,
    tol: float,
) -> Array:
    """:func:`solutions_at` over the stacked loops i with walk[i] (None: all of them)."""
    chain, sew = kernel_data(arm)
    Q = _crossings(chain, sew, Tt, st, walk, psi)
    if not len(Q):
        return np.empty((0, 7))
    Q = into_limits(Q[inside_limits(Q, limits)], limits)
    res = np.empty(len(Q))
    _walk.residuals(chain, sew, Tt, psi, Q, res)  # of the rows as returned (moved into the limits)
    Q = Q[res <= tol]
    # distinct modulo 2π: a row is kept unless an earlier kept row lies within DUPLICATE_TOL of it
    near = np.max(np.abs(wrap_angles(Q[:, None, :] - Q[None, :, :])), axis=2) <= DUPLICATE_TOL
    keep = np.zeros(len(Q), dtype=bool)
    for i in range(len(Q)):
        keep[i] = not np.any(near[i, :i] & keep[:i])
    Q = Q[keep]
    return Q[np.lexsort(Q.T[::-1])]


def ik_all(
    arm: SEWArm,
    T: ArrayLike,
    psi: float,
    tol: float = 1e-12,
    grid: int = GRID,
    max_step: float = MAX_STEP,
    loops: Sequence[SelfMotionLoop] | None = None,
) -> Array:
    """Every distinct configuration inside the joint limits with pose T and elbow angle ψ, (M, 7).

    Each row's residuals (orientation, position, ψ) are ≤ ``tol``; rows are sorted
    lexicographically; joints are given inside their limits (full-turn joints in [lower, lower + 2π),
    unlimited joints in (−π, π]); solutions equal modulo 2π per joint appear once. M = 0 when none.
    ``loops``: the pose's loops from ``arm.self_motion_loops(T)``, to reuse over many ψ at one pose
    (the search is most of a call); all of them, or the solutions on the others are not returned.
    """
    Tt = rigid_transform(T)
    psi_t = float(psi)
    if not np.isfinite(psi_t):
        raise ValueError(f"psi must be a finite angle in radians, got {psi!r}")
    if not (isinstance(tol, (int, float)) and 0 < tol < 1e-3):
        raise ValueError(f"tol must be in (0, 1e-3), got {tol!r}")
    st = pose_stack(arm, Tt, grid, max_step, loops, within_limits=True)
    limits = JointLimits.of(arm)
    return _solutions(arm, st, _entering(st, limits), limits, Tt, float(wrap_angles(psi_t)), float(tol))


def takes_arm(arm: SEWArm) -> bool:
    """Whether the every-solution search can take ``arm`` (the compiled kernels and axes 1, 3 and 5, 7 meeting)."""
    try:
        kernel_data(arm)
    except ModelNotSupported:
        return False
    return True


def search_is_cheap(arm: SEWArm) -> bool:
    """Whether a failed ``arm.ik`` should ask the search instead of its wide starts (which cost ≈ 5 ms when
    they fail, a median of ≈ 3 ms when they succeed): when the limits' (q2, q6) box covers at most
    :data:`CHEAP_FRACTION` of the torus, the search costs ≈ 1.5 ms + that fraction × 11 ms (measured:
    docs/ik-benchmark.md). Reads the limits only (no kernels loaded)."""
    return box_fraction(limits_box(arm)) <= CHEAP_FRACTION


def complete_ik(
    arm: SEWArm, target: Array, psi: float, q0: Array | None, tol: float
) -> tuple[Array | None, tuple[float, float, float], str] | None:
    """What ``arm.ik`` does when its compiled starts fail: the solution of ``ik_all`` nearest q0 (the first
    without q0), or why none exists (no loop: out of reach; ψ outside :func:`psi_intervals`). None when
    the search does not take this arm or this pose (the Python solver then tries)."""
    from .intervals import feasible_psi, merge_intervals

    inf3 = (np.inf, np.inf, np.inf)
    try:
        loops = pose_loops(arm, target, within_limits=True)
    except (ModelNotSupported, IncompleteSearch):
        return None
    if not loops and any(arc is not None for arc in limits_box(arm)):
        # no loop through the limits' (q2, q6) box: whether or not the pose has loops elsewhere (a
        # search of the whole torus would tell, for ≈ 12 ms), none of its configurations is inside
        return None, inf3, "no configuration of this pose lies inside the joint limits"
    chain, sew = kernel_data(arm)
    if not loops:
        return None  # no loop at all: let the Python solver say why (reach, orientation)
    psi_w = float(wrap_angles(psi))
    limits = JointLimits.of(arm)
    loops = _screened(loops, limits)  # the others have no row inside the limits
    Q = _solutions_on(arm, loops, limits, target, psi_w, tol)
    if len(Q):
        q, res = _nearest(arm, Q, target, psi_w, q0)
        return q, res, "converged"
    pieces = [feasible_psi(chain, sew, target, lp, limits) for lp in loops]
    intervals = merge_intervals([p for ps in pieces for p in ps])
    loops = [lp for lp, ps in zip(loops, pieces, strict=True) if ps]  # those with configurations inside the limits
    if not intervals:
        return None, inf3, "no configuration of this pose lies inside the joint limits"
    shown = ", ".join(f"[{lo:.6f}, {hi:.6f}]" for lo, hi in intervals)
    why = f"psi = {psi_w:.6f} rad is outside the feasible psi range of this pose inside the joint limits: {shown}"
    # the best configuration: one at the feasible ψ nearest the target ψ (just inside its interval end)
    ends = [(abs(wrap(end - psi_w)), end + 1e-9 * into) for lo, hi in intervals for end, into in ((lo, 1), (hi, -1))]
    for _, end in sorted(ends):
        Q = _solutions_on(arm, loops, limits, target, wrap(end), 1e-9)
        if len(Q):
            q, (pos, ori, _) = _nearest(arm, Q, target, psi_w, q0)
            return q, (pos, ori, abs(float(wrap_angles(arm.elbow_angle(q) - psi_w)))), why
    return None, inf3, why


def _nearest(
    arm: SEWArm, Q: Array, target: Array, psi: float, q0: Array | None
) -> tuple[Array, tuple[float, float, float]]:
    """The row of Q nearest q0 (the first without q0) and its (position, orientation, ψ) residuals."""
    k = 0 if q0 is None else int(np.argmin(np.abs(wrap_angles(Q - q0)).max(axis=1)))
    q = Q[k]
    T = arm.fk(q)
    R = target[:3, :3].T @ T[:3, :3]
    ori = float(0.5 * np.linalg.norm([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]))
    pos = float(np.linalg.norm(T[:3, 3] - target[:3, 3]))
    return q, (pos, ori, abs(float(wrap_angles(arm.elbow_angle(q) - psi))))
