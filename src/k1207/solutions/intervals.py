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

from ..angles import wrap, wrap_angles
from ..ik.limits import JointLimits
from ..ik.task import rigid_transform
from . import _trace
from .every import LIMIT_TOL, cuts_nothing, inside_limits, limit_margins
from .loops import GRID, MAX_STEP, SelfMotionLoop, kernel_data, pose_loops

if TYPE_CHECKING:
    from ..arm import SEWArm

__all__ = ["MERGE_TOL", "feasible_psi", "merge_intervals", "psi_intervals"]

Array = NDArray[np.float64]

MERGE_TOL = 1e-12  # rad: intervals that overlap or touch to within this are merged


def _limit_crossing(
    chain: Array, sew: Array, Tt: Array, loop: SelfMotionLoop, k: int, limits: JointLimits, margins: Array
) -> tuple[float, float]:
    """(σ past row k, ψ) where the segment from row k (one end inside the limits, the other not) meets a
    limit, the crossing nearest its inside end; ``margins``: :func:`~.every.limit_margins` of the loop's rows."""
    k2 = (k + 1) % len(loop.q)
    h = loop.segment_length(k)
    ma, mb = margins[k], margins[k2]
    inside_a = bool(np.all(ma >= 0))
    best_sigma, best_psi = None, np.nan
    q = np.empty(7)
    for j in np.flatnonzero((ma >= 0) != (mb >= 0)):
        # the limit crossed: the one the joint is nearer at the outside end
        qo = loop.q[k2 if inside_a else k, j]
        lo, hi = limits.lower[j], limits.upper[j]
        target = lo if abs(wrap(qo - lo)) < abs(wrap(qo - hi)) else hi
        fa, fb = wrap(float(loop.q[k, j] - target)), wrap(float(loop.q[k2, j] - target))
        if abs(fa if inside_a else fb) <= LIMIT_TOL:  # the inside row lies on the limit (as inside_limits
            # takes it: a seed on a box grid's line at the limit, to rounding): the arc ends at that row
            sigma, psi = (0.0, float(loop.psi[k])) if inside_a else (float(h), float(loop.psi[k2]))
        elif (fa > 0) == (fb > 0):
            continue
        else:
            ok, sigma, psi = _trace.segment_root(
                chain, sew, Tt, loop.q[k], loop.tangent[k], 0.0, h, 1, j, target, fa, fb, q
            )
            if not ok:
                continue
        # the arc ends at the crossing nearest its inside end
        if best_sigma is None or (sigma < best_sigma if inside_a else sigma > best_sigma):
            best_sigma, best_psi = sigma, psi
    if best_sigma is None:  # the joint changed side by rounding only: the outside row itself is the end
        return (float(h), float(loop.psi[k2])) if inside_a else (0.0, float(loop.psi[k]))
    return float(best_sigma), float(best_psi)


def feasible_psi(
    chain: Array, sew: Array, Tt: Array, loop: SelfMotionLoop, limits: JointLimits
) -> list[tuple[float, float]]:
    """ψ covered by the loop's arcs inside the limits, as unwrapped (lo, hi) with hi − lo ≤ 2π."""
    K = len(loop.q)
    inside = inside_limits(loop.q, limits)
    if not inside.any():
        return []
    dpsi = wrap_angles(np.diff(np.append(loop.psi, loop.psi[0])))  # ψ increments, segment by segment
    folds = loop.fold_segments() if len(loop.folds) else {}
    if inside.all():
        if loop.winding != 0:
            return [(-np.pi, np.pi)]
        unwrapped = loop.psi[0] + np.concatenate(([0.0], np.cumsum(dpsi[:-1])))
        ext = [*unwrapped, *(unwrapped[k] + wrap_angles(p - loop.psi[k]) for k, fs in folds.items() for _, p in fs)]
        return [(float(min(ext)), float(max(ext)))]
    # the arcs: runs of inside rows, found from an outside row on (so that every run is met whole)
    order = (int(np.flatnonzero(~inside)[0]) + np.arange(K)) % K
    ins = inside[order]
    firsts = np.flatnonzero(ins[1:] & ~ins[:-1]) + 1  # row 0 is outside: no run starts there, and …
    lasts = np.flatnonzero(ins & ~np.append(ins[1:], False))  # … the last run ends before it
    margins = limit_margins(loop.q, limits)
    out = []
    for a, b in zip(firsts.tolist(), lasts.tolist(), strict=True):
        rows = order[a : b + 1]  # the arc's rows, in order along the loop
        k_in, k_out = int(order[a - 1]), int(rows[-1])  # the segments where it enters and leaves the limits
        sigma_in, psi_in = _limit_crossing(chain, sew, Tt, loop, k_in, limits, margins)
        sigma_out, psi_end = _limit_crossing(chain, sew, Tt, loop, k_out, limits, margins)
        # ψ unwrapped along the arc: from the entry crossing, then segment by segment
        psi_first = psi_in + wrap(float(loop.psi[rows[0]]) - psi_in)
        unwrapped = psi_first + np.concatenate(([0.0], np.cumsum(dpsi[rows[:-1]])))
        ext = [psi_in, float(unwrapped.min()), float(unwrapped.max())]
        ext += [psi_in + wrap(p - psi_in) for s_f, p in folds.get(k_in, []) if s_f > sigma_in]
        for i, k in enumerate(rows[:-1].tolist()):
            ext += [float(unwrapped[i]) + wrap(p - float(loop.psi[k])) for _, p in folds.get(k, [])]
        base, psi_k = float(unwrapped[-1]), float(loop.psi[k_out])
        ext += [base + wrap(p - psi_k) for s_f, p in folds.get(k_out, []) if s_f < sigma_out]
        ext.append(base + wrap(psi_end - psi_k))
        lo = min(ext)
        out.append((lo, min(max(ext), lo + 2 * np.pi)))
    return out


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
    pieces: list[tuple[float, float]] = []
    # where every configuration is inside the limits, a loop along which ψ winds covers every ψ: the
    # search may stop there, whatever the pose's other loops are
    found = pose_loops(arm, Tt, grid, max_step, loops, within_limits=True, until_winding=cuts_nothing(limits))
    for loop in found:
        pieces += feasible_psi(chain, sew, Tt, loop, limits)
    return merge_intervals(pieces)
