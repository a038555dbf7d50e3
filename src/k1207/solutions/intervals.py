"""ψ ranges under joint limits: :func:`psi_intervals`.

Along each loop the configurations inside the limits form arcs; an arc ends where a joint meets a
limit (bisected on the loop to rounding by the tracer's corrector). On an arc ψ is continuous, so
the ψ it covers is [min, max] of ψ at the arc's ends and at its folds (the only interior extrema;
in the segments where the arc enters and leaves, those on its side of the limit crossing), or the
whole circle when ψ turns fully along it. The union over all loops, split at ±π and merged,
is every ψ with a configuration of the pose inside the limits.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..angles import wrap
from ..ik.limits import JointLimits
from ..ik.task import rigid_transform
from . import _walk
from .every import cuts_nothing, limit_margins
from .loops import GRID, MAX_STEP, LoopStack, SelfMotionLoop, kernel_data, pose_stack, stack

if TYPE_CHECKING:
    from ..arm import SEWArm

__all__ = ["MERGE_TOL", "feasible_pieces", "feasible_psi", "merge_intervals", "psi_intervals"]

Array = NDArray[np.float64]

MERGE_TOL = 1e-12  # rad: intervals that overlap or touch to within this are merged


def feasible_psi(
    chain: Array, sew: Array, Tt: Array, loop: SelfMotionLoop, limits: JointLimits
) -> list[tuple[float, float]]:
    """ψ covered by the loop's arcs inside the limits, as unwrapped (lo, hi) with hi − lo ≤ 2π."""
    return feasible_pieces(chain, sew, Tt, [loop], limits)


def feasible_pieces(
    chain: Array, sew: Array, Tt: Array, loops: Sequence[SelfMotionLoop], limits: JointLimits
) -> list[tuple[float, float]]:
    """:func:`feasible_psi` of each loop, loop after loop, in one compiled walk (:func:`~._walk.feasible_arcs`)."""
    return _feasible(chain, sew, Tt, stack(loops), limits) if loops else []


def _feasible(chain: Array, sew: Array, Tt: Array, st: LoopStack, limits: JointLimits) -> list[tuple[float, float]]:
    """:func:`feasible_pieces` of the stacked loops."""
    out = np.empty((len(st.S) // 2 + len(st), 2))  # each arc has an outside row after it
    n = _walk.feasible_arcs(
        chain, sew, Tt, st.P, st.PSI, st.TAN, st.S, st.first, st.lengths, st.winding,
        st.fold_s, st.fold_psi, st.fold_first, limit_margins(st.P, limits), limits.lower, limits.upper, out,
    )  # fmt: skip
    if n < 0:  # more arcs than rows allow: the loops are not what the tracer gives
        raise ValueError("these loops have more arcs inside the limits than their rows allow")
    return [(float(lo), float(hi)) for lo, hi in out[:n]]


def merge_intervals(pieces: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """Unwrapped (lo, hi) pieces as the sorted, merged list on [−π, π] (a piece across ±π split in two)."""
    flat: list[tuple[float, float]] = []
    for lo, hi in pieces:
        if hi - lo >= 2 * np.pi - MERGE_TOL:
            flat.append((-np.pi, np.pi))
            continue
        a = wrap(lo)
        b = a + (hi - lo)
        if b > np.pi:
            flat += [(a, np.pi), (-np.pi, b - 2 * np.pi)]
        else:
            flat.append((a, b))
    flat.sort()
    merged: list[tuple[float, float]] = []
    for lo, hi in flat:
        if merged and lo <= merged[-1][1] + MERGE_TOL:
            merged[-1] = (merged[-1][0], max(merged[-1][1], hi))
        else:
            merged.append((lo, hi))
    return merged


def psi_intervals(
    arm: SEWArm,
    T: ArrayLike,
    grid: int = GRID,
    max_step: float = MAX_STEP,
    loops: Sequence[SelfMotionLoop] | None = None,
) -> list[tuple[float, float]]:
    """Every ψ for which a configuration of pose T inside the joint limits exists: sorted, merged
    (lo, hi) with −π ≤ lo < hi ≤ π (an interval across ±π is split in two); ends exact to 1e-9 rad
    (joint-limit crossings and folds bisected on the loop). Empty when T is out of reach.
    ``loops``: the pose's loops from ``arm.self_motion_loops(T)``, not traced again (as in :func:`ik_all`).
    On an arm whose joints all turn fully the search stops at the first loop along which ψ winds (every
    ψ is then reachable), so a pose where a later loop could not be traced may still get an answer."""
    Tt = rigid_transform(T)
    chain, sew = kernel_data(arm)
    limits = JointLimits.of(arm)
    # where every configuration is inside the limits, a loop along which ψ winds covers every ψ: the
    # search may stop there, whatever the pose's other loops are
    st = pose_stack(arm, Tt, grid, max_step, loops, within_limits=True, until_winding=cuts_nothing(limits))
    return merge_intervals(_feasible(chain, sew, Tt, st, limits))
