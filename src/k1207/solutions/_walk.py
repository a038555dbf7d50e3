"""Walking traced loops, compiled: their folds (:func:`folds`), the crossings of ψ (:func:`crossings`)
and the ψ covered inside the joint limits (:func:`feasible_arcs`), over every loop of a pose at once;
where configurations lie against the joint limits (:func:`representatives`, :func:`limit_margins`,
:func:`entering`).

The loops come stacked, one after another, as :func:`~.loops.stack` gives them: rows P, ψ, tangents,
arc lengths; loop i is rows ``first[i]`` … ``first[i + 1] − 1``, its folds ``fold_first[i]`` …
``fold_first[i + 1] − 1`` (arc lengths and ψ, in order along the loop). Every root between two rows is
found by :func:`~._trace.segment_root`, on the plane where the next row lies (docs/every-solution.md).
"""

from __future__ import annotations

import numpy as np

from .._numba import inline, jit_nogil
from ..angles import wrap_angle
from ..ik.compiled import evaluate_task
from ._trace import polish, segment_root

__all__ = [
    "LIMIT_TOL",
    "crossings",
    "entering",
    "feasible_arcs",
    "folds",
    "limit_margins",
    "representatives",
    "residuals",
]

LIMIT_TOL = 1e-12  # rad: a joint this far past a limit (rounding of a bisected end) counts as at it
_CUTS = 18  # the ends of a segment's monotone pieces of ψ: its two rows and up to 16 folds


@inline
def _representative(x, lower):  # type: ignore[no-untyped-def]
    """x moved by a multiple of 2π into [lower − LIMIT_TOL, lower − LIMIT_TOL + 2π): a joint up to
    LIMIT_TOL below its lower limit stays by it, as one up to LIMIT_TOL above its upper limit does."""
    start = lower - LIMIT_TOL
    return start + (x - start) % (2.0 * np.pi)


@jit_nogil
def representatives(Q, lower, bounded, out):  # type: ignore[no-untyped-def]
    """Each bounded joint of Q (M, 7) moved by a multiple of 2π next to its lower limit (as
    :func:`_representative`) into out (M, 7); the others copied."""
    for m in range(Q.shape[0]):
        for j in range(7):
            out[m, j] = _representative(Q[m, j], lower[j]) if bounded[j] else Q[m, j]


@jit_nogil
def limit_margins(Q, lower, upper, bounded, out):  # type: ignore[no-untyped-def]
    """Per joint of Q (M, 7) into out: the signed distance inside its limits (< 0 outside: minus the
    distance to the nearer limit, going either way round), modulo 2π; ≥ 0 up to LIMIT_TOL past a limit
    (on it); +inf when the joint is not bounded; NaN for a NaN joint."""
    for m in range(Q.shape[0]):
        for j in range(7):
            if not bounded[j]:
                out[m, j] = np.inf
                continue
            rep = _representative(Q[m, j], lower[j])
            if rep <= upper[j] + LIMIT_TOL:
                out[m, j] = max(min(rep - lower[j], upper[j] - rep), 0.0)
            elif rep > upper[j] + LIMIT_TOL:
                out[m, j] = -min(rep - upper[j], lower[j] + 2.0 * np.pi - rep)
            else:
                out[m, j] = np.nan


@jit_nogil
def entering(P, S, first, lengths, lower, upper, narrow, out):  # type: ignore[no-untyped-def]
    """Whether a point of each stacked loop can lie inside the limits, into out (loops,): some row is within
    two of the loop's longest segments of every ``narrow`` limit (a joint moves along a segment by at most
    the segment's arc length, which the tracer keeps within a few percent of the step between its rows)."""
    for i in range(first.shape[0] - 1):
        a, b = first[i], first[i + 1]
        reach = lengths[i] - S[b - 1]  # the closing segment too
        for r in range(a, b - 1):
            reach = max(reach, S[r + 1] - S[r])
        reach *= 2.0
        out[i] = False
        for r in range(a, b):
            near = True
            for j in range(7):
                width = upper[j] - lower[j]
                if not narrow[j] or width + reach >= 2.0 * np.pi:  # a gap no row can miss
                    continue
                rep = _representative(P[r, j], lower[j]) - lower[j]  # in [−LIMIT_TOL, 2π − LIMIT_TOL)
                if not (rep <= width + reach or rep >= 2.0 * np.pi - reach):
                    near = False
                    break
            if near:
                out[i] = True
                break


@inline
def _segment(S, first, last, length, r):  # type: ignore[no-untyped-def]
    """(the row after row r along its loop, the step from r to it): the last row is followed by the first,
    and the closing segment is ``length`` − its arc length."""
    if r < last:
        return r + 1, S[r + 1] - S[r]
    return first, length - S[r]


@jit_nogil
def folds(chain, sew, Tt, P, G, TAN, S, first, lengths, fold_psi, fold_q, fold_s, fold_first):  # type: ignore[no-untyped-def]
    """The folds of each stacked loop (rows and arc lengths, no folds yet): where dψ/ds (G) changes sign
    in a segment, bisected on it by :func:`~._trace.segment_root` so that its ψ is the extremum; ψ, q and
    arc length into fold_psi, fold_q, fold_s (rows: one per segment at most), loop i's folds at
    fold_first[i] … fold_first[i + 1] − 1; returns their count."""
    n = 0
    q = np.empty(7)
    for i in range(first.shape[0] - 1):
        a, b = first[i], first[i + 1]
        fold_first[i] = n
        for r in range(a, b):
            r2, h = _segment(S, a, b - 1, lengths[i], r)
            if (G[r] > 0.0) == (G[r2] > 0.0):
                continue
            ok, sigma, psi = segment_root(chain, sew, Tt, P[r], TAN[r], 0.0, h, 0, 0, 0.0, G[r], G[r2], q)
            if ok:
                fold_psi[n] = psi
                fold_q[n] = q
                fold_s[n] = S[r] + sigma
                n += 1
    fold_first[first.shape[0] - 1] = n
    return n


@jit_nogil
def crossings(chain, sew, Tt, P, PSI, TAN, S, first, lengths, fold_s, fold_psi, fold_first, walk, psi, Q):  # type: ignore[no-untyped-def]
    """Every configuration of the stacked loops i with ``walk[i]`` where ψ = psi into Q (any joint values:
    limits not applied), loop after loop: its rows at psi, then its crossings in order along it. Returns
    their count (−1 when Q is full, −2 when a segment has more folds than it can split at). A segment is
    split at its folds into pieces along which ψ is monotone; each piece whose ends lie on both sides of
    psi (not across the ±π seam) holds one crossing, found by Illinois on the arc length σ and polished
    by Newton on (pose, ψ) to rounding."""
    n = 0
    cap = Q.shape[0]
    q = np.empty(7)
    cut_s, cut_psi = np.empty(_CUTS), np.empty(_CUTS)
    for i in range(first.shape[0] - 1):
        if not walk[i]:
            continue
        a, b = first[i], first[i + 1]
        for r in range(a, b):
            if wrap_angle(PSI[r] - psi) == 0.0:
                if n == cap:
                    return -1
                Q[n] = P[r]
                n += 1
        fp = fold_first[i]
        for r in range(a, b):
            r2, h = _segment(S, a, b - 1, lengths[i], r)
            cuts = 1
            cut_s[0], cut_psi[0] = 0.0, PSI[r]
            while fp < fold_first[i + 1] and (r == b - 1 or fold_s[fp] < S[r + 1]):
                if cuts == _CUTS - 1:
                    return -2
                cut_s[cuts], cut_psi[cuts] = fold_s[fp] - S[r], fold_psi[fp]
                cuts += 1
                fp += 1
            cut_s[cuts], cut_psi[cuts] = h, PSI[r2]
            cuts += 1
            for c in range(cuts - 1):
                fa, fb = wrap_angle(cut_psi[c] - psi), wrap_angle(cut_psi[c + 1] - psi)
                if (fa > 0.0) == (fb > 0.0) or fa == 0.0 or fb == 0.0 or abs(fa - fb) > np.pi:
                    continue
                ok, _, _ = segment_root(chain, sew, Tt, P[r], TAN[r], cut_s[c], cut_s[c + 1], 2, 0, psi, fa, fb, q)
                if ok:
                    if n == cap:
                        return -1
                    polish(chain, sew, Tt, psi, q)  # exact in σ; ψ to rounding
                    Q[n] = q
                    n += 1
    return n


@jit_nogil
def residuals(chain, sew, Tt, psi, Q, out):  # type: ignore[no-untyped-def]
    """max(orientation angle rad, position m, |Δψ| rad) of each row of Q (M, 7) against (Tt, psi), into
    out (M,); inf where a joint is not finite or ψ is undefined."""
    T, JA, M, e, rv = np.empty((4, 4)), np.empty((7, 7)), np.empty((3, 3)), np.empty(7), np.empty(3)
    for m in range(Q.shape[0]):
        ok, _f, ori, pos, dpsi = evaluate_task(chain, sew, Q[m], Tt, psi, T, JA, M, e, rv)
        out[m] = max(ori, max(pos, dpsi)) if ok else np.inf


@inline
def _inside(margins, r):  # type: ignore[no-untyped-def]
    for j in range(7):
        if not margins[r, j] >= 0.0:
            return False
    return True


@inline
def _limit_crossing(chain, sew, Tt, P, PSI, TAN, margins, lower, upper, r, r2, h, q):  # type: ignore[no-untyped-def]
    """(σ past row r, ψ) where the segment from row r to row r2 (one inside the limits, the other not)
    meets a limit, the crossing nearest its inside end (``margins``: :func:`~.every.limit_margins` of
    the rows)."""
    inside_a = _inside(margins, r)
    found = False
    best_sigma, best_psi = 0.0, np.nan
    for j in range(7):
        if (margins[r, j] >= 0.0) == (margins[r2, j] >= 0.0):
            continue
        # the limit crossed: the one the joint is nearer at the outside end
        qo = P[r2, j] if inside_a else P[r, j]
        target = lower[j] if abs(wrap_angle(qo - lower[j])) < abs(wrap_angle(qo - upper[j])) else upper[j]
        fa, fb = wrap_angle(P[r, j] - target), wrap_angle(P[r2, j] - target)
        if abs(fa if inside_a else fb) <= LIMIT_TOL:  # the inside row lies on the limit (as inside_limits
            # takes it: a seed on a box grid's line at the limit, to rounding): the arc ends at that row
            sigma, psi = (0.0, PSI[r]) if inside_a else (h, PSI[r2])
        elif (fa > 0.0) == (fb > 0.0):
            continue
        else:
            ok, sigma, psi = segment_root(chain, sew, Tt, P[r], TAN[r], 0.0, h, 1, j, target, fa, fb, q)
            if not ok:
                continue
        if not found or (sigma < best_sigma if inside_a else sigma > best_sigma):
            found, best_sigma, best_psi = True, sigma, psi
    if not found:  # the joint changed side by rounding only: the outside row itself is the end
        return (h, PSI[r2]) if inside_a else (0.0, PSI[r])
    return best_sigma, best_psi


@jit_nogil
def feasible_arcs(  # type: ignore[no-untyped-def]
    chain, sew, Tt, P, PSI, TAN, S, first, lengths, winding, fold_s, fold_psi, fold_first, margins, lower, upper, out
):
    """The ψ covered by each stacked loop's arcs inside the limits, as unwrapped (lo, hi) with
    hi − lo ≤ 2π into out (N, 2), loop after loop; returns their count (−1 when out is full).

    ``margins`` (rows, 7): :func:`~.every.limit_margins` of the rows (a row is inside when every margin
    is ≥ 0). An arc ends where a joint meets a limit, bisected on its segment; on it ψ is continuous, so
    it covers [min, max] of ψ at its ends and at its folds (in the segments where it enters and leaves,
    those on its side of the limit crossing); a loop inside the limits throughout covers every ψ when ψ
    winds along it.
    """
    n = 0
    cap = out.shape[0]
    q = np.empty(7)
    for i in range(first.shape[0] - 1):
        a, b = first[i], first[i + 1]
        f0, f1 = fold_first[i], fold_first[i + 1]
        outside = -1
        for r in range(a, b):
            if not _inside(margins, r):
                outside = r
                break
        if outside < 0:  # inside throughout
            if n == cap:
                return -1
            if winding[i] != 0:
                out[n, 0], out[n, 1] = -np.pi, np.pi
            else:
                lo, hi, u, fp = np.inf, -np.inf, PSI[a], f0
                for r in range(a, b):
                    lo, hi = min(lo, u), max(hi, u)
                    while fp < f1 and (r == b - 1 or fold_s[fp] < S[r + 1]):
                        p = u + wrap_angle(fold_psi[fp] - PSI[r])
                        lo, hi = min(lo, p), max(hi, p)
                        fp += 1
                    r2, _ = _segment(S, a, b - 1, lengths[i], r)
                    u += wrap_angle(PSI[r2] - PSI[r])
                out[n, 0], out[n, 1] = lo, hi
            n += 1
            continue
        # the arcs: runs of inside rows, met whole from the first outside row on
        K = b - a
        m = 0
        while m < K:
            r = a + (outside - a + m) % K
            if not _inside(margins, r):
                m += 1
                continue
            k_in = a + (outside - a + m - 1) % K  # the segment where the arc enters the limits
            h_in = _segment(S, a, b - 1, lengths[i], k_in)[1]
            sigma_in, psi_in = _limit_crossing(chain, sew, Tt, P, PSI, TAN, margins, lower, upper, k_in, r, h_in, q)
            u = psi_in + wrap_angle(PSI[r] - psi_in)  # ψ unwrapped along the arc
            lo, hi = min(psi_in, u), max(psi_in, u)
            for fp in range(f0, f1):  # folds of the entry segment past the crossing
                if S[k_in] <= fold_s[fp] and (k_in == b - 1 or fold_s[fp] < S[k_in + 1]):
                    if fold_s[fp] - S[k_in] > sigma_in:
                        p = psi_in + wrap_angle(fold_psi[fp] - psi_in)
                        lo, hi = min(lo, p), max(hi, p)
            while True:
                r2, h = _segment(S, a, b - 1, lengths[i], r)
                last = not _inside(margins, r2)
                for fp in range(f0, f1):  # the folds of this segment (before the crossing on the last)
                    if S[r] <= fold_s[fp] and (r == b - 1 or fold_s[fp] < S[r + 1]):
                        if not last:
                            p = u + wrap_angle(fold_psi[fp] - PSI[r])
                            lo, hi = min(lo, p), max(hi, p)
                if last:
                    sigma_out, psi_end = _limit_crossing(
                        chain, sew, Tt, P, PSI, TAN, margins, lower, upper, r, r2, h, q
                    )
                    for fp in range(f0, f1):
                        if S[r] <= fold_s[fp] and (r == b - 1 or fold_s[fp] < S[r + 1]):
                            if fold_s[fp] - S[r] < sigma_out:
                                p = u + wrap_angle(fold_psi[fp] - PSI[r])
                                lo, hi = min(lo, p), max(hi, p)
                    p = u + wrap_angle(psi_end - PSI[r])
                    lo, hi = min(lo, p), max(hi, p)
                    break
                u += wrap_angle(PSI[r2] - PSI[r])
                lo, hi = min(lo, u), max(hi, u)
                r = r2
                m += 1
            if n == cap:
                return -1
            out[n, 0], out[n, 1] = lo, min(hi, lo + 2.0 * np.pi)
            n += 1
            m += 2  # past the arc's last row and the outside row after it
    return n
