"""Tracing whole self-motion loops, compiled: arc-length continuation from every grid seed.

A loop is the null curve of J^ee at a fixed pose. From a point, the predictor steps h along the
unit null vector t (kept continuous: t_new · t > 0), bent by the change of t over the last step
(q + h t + h²/2 dt/ds, dt/ds taken across t: second order, so the corrector needs a Newton step
fewer); the corrector is Newton on the pose with t as the seventh row, so that the new point q'
keeps t · (q' − q) = h (pseudo-arc-length: the plane on which :func:`segment_root` finds its point
at σ = h); a step is refused and halved when Newton does not reach :data:`TOL` or t turns by more
than acos :data:`TURN_COS`. A loop is closed when the start lies ahead within one step.
:func:`grid_loops`, :func:`side_seeds` and :func:`add_seeds` run the grid search of :mod:`._search`
and trace a loop from every seed that is not already on a traced loop.
"""

from __future__ import annotations

import numpy as np

from .._numba import inline, jit_nogil
from ..angles import wrap_angle
from ..ik.compiled import evaluate_task, lu_solve
from ._search import (
    COL,
    ROW,
    boundary_point,
    col_data,
    crest,
    dip,
    edge_ends,
    edge_point,
    island,
    node,
    row_data,
)

__all__ = [
    "BAD_START",
    "CAP",
    "CLOSED",
    "UNDEFINED",
    "SEED_TOL",
    "STUCK",
    "TOL",
    "TURN_COS",
    "add_seeds",
    "grid_loops",
    "side_seeds",
    "polish",
    "segment_root",
    "trace",
    "winding",
]

TOL = 1e-13  # pose residual (rad, m) of every traced point (Newton reaches ~1e-15)
TURN_COS = 0.95  # a step whose null direction turns by more than acos(0.95) ≈ 18° is halved
SEED_TOL = 1e-9  # rad, m: a seed farther than this from the pose is not traced (a root of e at a jump of e)
H_MIN = 1e-9  # rad: a loop whose step falls below this is reported stuck (a singular pose)
NEWTON_ITER = 8
NEIGHBOURS = 40  # rows of the same loop next to a row (steps may shrink near sharp turns)
PROJECT_ITER = 40  # Newton steps of a safety-net start onto the pose
POLISH_ITER = 4  # Newton steps on (pose, ψ) from a crossing of ψ found on a loop
POLISH_FROM = 1e-6  # a crossing farther than this from (pose, ψ) is not polished (left to the caller's check)
CLOSED, CAP, STUCK, BAD_START, UNDEFINED = 0, 1, 2, 3, 4


@inline
def _correct(chain, sew, Tt, q, t, T, JA, M, e, rv, W, piv, dq, jpsi):  # type: ignore[no-untyped-def]
    """Newton on the pose from q (in place) with t as the 7th row; returns (ok, ψ, iterations).

    On success J^ψ at q is in jpsi and JA holds the pose rows there.
    """
    for it in range(NEWTON_ITER + 1):
        ok, _f, ori, pos, _dpsi = evaluate_task(chain, sew, q, Tt, 0.0, T, JA, M, e, rv)
        if not ok:
            return False, np.nan, it
        if ori <= TOL and pos <= TOL:
            for j in range(7):
                jpsi[j] = JA[6, j]
            return True, -e[6], it
        if it == NEWTON_ITER:
            break
        for j in range(7):
            JA[6, j] = t[j]
        e[6] = 0.0
        if not lu_solve(JA, e, dq, W, piv):
            return False, np.nan, it
        for j in range(7):
            q[j] += dq[j]
    return False, np.nan, NEWTON_ITER


@inline
def _tangent(JA, ref, out, W, piv, rhs):  # type: ignore[no-untyped-def]
    """The unit null vector of JA's pose rows, with ref as the 7th row (so out · ref > 0)."""
    for j in range(7):
        JA[6, j] = ref[j]
        rhs[j] = 0.0
    rhs[6] = 1.0
    if not lu_solve(JA, rhs, out, W, piv):
        return False
    n = 0.0
    for j in range(7):
        n += out[j] * out[j]
    n = np.sqrt(n)
    for j in range(7):
        out[j] /= n
    return True


@inline
def _scratch():  # type: ignore[no-untyped-def]
    return (
        np.empty((4, 4)),
        np.empty((7, 7)),
        np.empty((3, 3)),
        np.empty(7),
        np.empty(3),
        np.empty((7, 7)),
        np.empty(7, dtype=np.int64),
        np.empty(7),
        np.empty(7),
    )


@jit_nogil
def trace(chain, sew, Tt, q0, h_max, P, PSI, G, TAN, S):  # type: ignore[no-untyped-def]
    """The loop through q0 into P (K, 7), ψ into PSI, dψ/ds into G, t into TAN, arc length into S.

    Starts along increasing ψ (or along any null direction at a fold). Returns (n, status):
    CLOSED (the segment from P[n − 1] back to P[0] closes it), CAP (K rows were not enough), STUCK
    (steps fell below H_MIN: a singular pose), BAD_START (q0 not on the pose), UNDEFINED (ψ undefined
    at q0).
    """
    T, JA, M, e, rv, W, piv, dq, jpsi = _scratch()
    t, tn, rhs = np.empty(7), np.empty(7), np.empty(7)
    q = q0.copy()
    # the first direction: J^A t = e7 (ψ increasing), else any of the unit rows that works
    ok, _f, ori, pos, _dpsi = evaluate_task(chain, sew, q, Tt, 0.0, T, JA, M, e, rv)
    if not ok:  # q is not 7 finite numbers, or ψ is undefined there
        return 0, UNDEFINED
    if ori > SEED_TOL or pos > SEED_TOL:  # not a point of this pose's self-motion
        return 0, BAD_START
    for j in range(7):
        rhs[j] = 0.0
    rhs[6] = 1.0
    if lu_solve(JA, rhs, t, W, piv):
        n = np.sqrt(np.sum(t * t))
        t /= n
    else:
        for k in range(7):
            rhs[:] = 0.0
            rhs[k] = 1.0
            if _tangent(JA, rhs, t, W, piv, tn):
                break
    ok, psi, _ = _correct(chain, sew, Tt, q, t, T, JA, M, e, rv, W, piv, dq, jpsi)
    if not ok or not _tangent(JA, t, tn, W, piv, rhs):
        return 0, BAD_START
    t[:] = tn
    cap = P.shape[0]
    P[0] = q
    PSI[0], G[0], S[0] = psi, np.dot(jpsi, t), 0.0
    TAN[0] = t
    n = 1
    h = h_max
    arc = 0.0
    qp = np.empty(7)
    bend = np.zeros(7)  # dt/ds over the last step: the predictor's second-order term (one Newton step fewer)
    while n < cap:
        # the bend is taken across t only, so that the corrector's plane is the one at h along t, as it
        # is for segment_root's points (its point at σ = h is the next row)
        along = np.dot(bend, t)
        for j in range(7):
            qp[j] = q[j] + h * t[j] + 0.5 * h * h * (bend[j] - along * t[j])
        ok, psi, its = _correct(chain, sew, Tt, qp, t, T, JA, M, e, rv, W, piv, dq, jpsi)
        if ok:
            ok = _tangent(JA, t, tn, W, piv, rhs) and np.dot(tn, t) >= TURN_COS
        if not ok:
            h *= 0.5
            if h < H_MIN:
                return n, STUCK
            continue
        # closed when the start lies within this step: ahead of q, behind qp, met in the same direction
        d2, ahead, behind = 0.0, 0.0, 0.0
        for j in range(7):
            d = wrap_angle(P[0, j] - q[j])
            d2 += d * d
            ahead += d * t[j]
            behind += wrap_angle(P[0, j] - qp[j]) * tn[j]
        if arc > 2.5 * h_max and ahead > 0.0 and behind <= 0.0 and d2 <= (1.1 * h) ** 2 and np.dot(TAN[0], t) > 0.0:
            return n, CLOSED
        arc += h
        P[n] = qp
        PSI[n], G[n], S[n] = psi, np.dot(jpsi, tn), arc
        TAN[n] = tn
        n += 1
        for j in range(7):
            bend[j] = (tn[j] - t[j]) / h
        q[:] = qp
        t[:] = tn
        if its <= 2:
            h = min(h * 1.5, h_max)
    return n, CAP


@jit_nogil
def segment_root(chain, sew, Tt, qk, tk, lo, hi, kind, j, target, fa, fb, q):  # type: ignore[no-untyped-def]
    """The point at arc length σ ∈ (lo, hi) past qk along tk where f(σ) = 0 (Illinois), into q.

    The point at σ is the corrector's from qk + σ tk (the tracer's own step), f is dψ/ds (kind 0:
    a fold), wrap(q_j − target) (kind 1: a joint limit) or wrap(ψ − target) (kind 2); fa, fb are f
    at lo and hi, of opposite signs. Returns (ok, σ, ψ).
    """
    T, JA, M, e, rv, W, piv, dq, jpsi = _scratch()
    tn, rhs = np.empty(7), np.empty(7)
    flo, fhi = fa, fb
    side = 0
    sigma, psi = lo, np.nan
    for _ in range(100):
        sigma = (lo * fhi - hi * flo) / (fhi - flo)
        for i in range(7):
            q[i] = qk[i] + sigma * tk[i]
        ok, psi, _ = _correct(chain, sew, Tt, q, tk, T, JA, M, e, rv, W, piv, dq, jpsi)
        if not ok:
            return False, sigma, psi
        if kind == 0:
            if not _tangent(JA, tk, tn, W, piv, rhs):
                return False, sigma, psi
            f = np.dot(jpsi, tn)
        elif kind == 1:
            f = wrap_angle(q[j] - target)
        else:
            f = wrap_angle(psi - target)
        if f == 0.0 or hi - lo < 1e-13:
            break
        if (f > 0.0) == (fhi > 0.0):
            hi, fhi = sigma, f
            if side == 1:
                flo *= 0.5
            side = 1
        else:
            lo, flo = sigma, f
            if side == -1:
                fhi *= 0.5
            side = -1
    return True, sigma, psi


@jit_nogil
def polish(chain, sew, Tt, psi, q):  # type: ignore[no-untyped-def]
    """Newton on (pose, ψ = psi) from q (in place), while the largest residual falls; returns it.

    A crossing of ψ found by :func:`segment_root` is exact in arc length σ (to 1e-13), so its ψ is
    off by up to 1e-13 · |dψ/ds|, more than 1e-12 where ψ turns fast along the loop; J^A is regular
    there (away from folds), and the Newton steps take it to rounding (~1e-15).
    """
    T, JA, M, e, rv, W, piv, dq, _ = _scratch()
    best = np.inf
    qb = q.copy()
    for it in range(POLISH_ITER + 1):
        ok, _f, ori, pos, dpsi = evaluate_task(chain, sew, q, Tt, psi, T, JA, M, e, rv)
        if not ok:
            break
        worst = max(ori, pos, dpsi)
        if not worst < best or (it == 0 and worst > POLISH_FROM):
            best = min(best, worst)
            break
        best = worst
        qb[:] = q
        if worst <= 1e-15 or it == POLISH_ITER or not lu_solve(JA, e, dq, W, piv):
            break
        for j in range(7):
            q[j] += dq[j]
    q[:] = qb
    return best


@inline
def _project(chain, sew, Tt, q, T, JA, M, e, rv, W, piv, dq):  # type: ignore[no-untyped-def]
    """Newton from q (in place) onto the pose Tt holding ψ (J^A with ψ̇ = 0), steps capped at 0.5 rad."""
    for _ in range(PROJECT_ITER):
        ok, _f, ori, pos, _dpsi = evaluate_task(chain, sew, q, Tt, 0.0, T, JA, M, e, rv)
        if not ok:
            return False
        if ori <= TOL and pos <= TOL:
            return True
        e[6] = 0.0
        if not lu_solve(JA, e, dq, W, piv):
            return False
        n = np.sqrt(np.sum(dq * dq))
        scale = 1.0 if n <= 0.5 else 0.5 / n
        for j in range(7):
            q[j] += scale * dq[j]
    return False


@inline
def _cell(q, n2, n6):  # type: ignore[no-untyped-def]
    i = int(np.floor((wrap_angle(q[1]) + np.pi) * n2 / (2.0 * np.pi))) % n2
    j = int(np.floor((wrap_angle(q[5]) + np.pi) * n6 / (2.0 * np.pi))) % n6
    return i, j


@inline
def _on_grid(q, gx, n2, n6):  # type: ignore[no-untyped-def]
    """Whether q's (q2, q6) lies among the grid's nodes (always, on a periodic axis; the pad excluded).

    A loop through a point outside them reaches the grid only across the edges of its outer lines; a
    closed loop that crosses them crosses one of their edges an odd number of times (an edge seed),
    unless it crosses each edge it meets an even number of times, and such a loop is then found only
    by a start that lands on it among the nodes.
    """
    if gx[2] == 0.0 and np.remainder(q[1] - gx[0], 2.0 * np.pi) > (n2 - 2) * gx[1]:
        return False
    return not (gx[5] == 0.0 and np.remainder(q[5] - gx[3], 2.0 * np.pi) > (n6 - 2) * gx[4])


@inline
def _wrapped(i, n):  # type: ignore[no-untyped-def]
    """i mod n for −n ≤ i < 2n (cells around a cell: reach < n) without an integer division."""
    return i + n if i < 0 else (i - n if i >= n else i)


@inline
def _within(q, P, k, near2):  # type: ignore[no-untyped-def]
    """Whether row k of P lies within √near2 of q (each joint difference wrapped), stopping at the first
    joint that is too far: these checks run for every bucketed row near every seed and traced row."""
    d2 = 0.0
    for m in (0, 2, 4, 6, 3, 1, 5):  # the bucket already matches q2, q6 (joints 1, 5) to a few cells
        d = q[m] - P[k, m]
        if not -np.pi <= d < np.pi:  # rows are not wrapped: a loop may turn a joint through 2π
            d = wrap_angle(d)
        d2 += d * d
        if not d2 <= near2:  # also NaN
            return False
    return True


@inline
def _reach(near, n):  # type: ignore[no-untyped-def]
    """The bucket cells each way along an axis of n cells that hold every row within ``near`` of a point
    (|Δq2|, |Δq6| ≤ near)."""
    return int(np.ceil(near * n / (2.0 * np.pi)))


@inline
def _known(q, P, head, nxt, n2, n6, near):  # type: ignore[no-untyped-def]
    """Whether a traced point lies within ``near`` of q (wrapped)."""
    i, j = _cell(q, n2, n6)
    reach2, reach6 = _reach(near, n2), _reach(near, n6)
    near2 = near * near
    for di in range(-reach2, reach2 + 1):
        row = _wrapped(i + di, n2) * n6
        for dj in range(-reach6, reach6 + 1):
            k = head[row + _wrapped(j + dj, n6)]
            while k >= 0:
                if _within(q, P, k, near2):
                    return True
                k = nxt[k]
    return False


@inline
def _crowded(q, k, first, P, head, nxt, n2, n6, near):  # type: ignore[no-untyped-def]
    """Whether a bucketed row other than row k's neighbours on its own loop (rows first …) lies within near."""
    i, j = _cell(q, n2, n6)
    reach2, reach6 = _reach(near, n2), _reach(near, n6)
    near2 = near * near
    for di in range(-reach2, reach2 + 1):
        row = _wrapped(i + di, n2) * n6
        for dj in range(-reach6, reach6 + 1):
            m = head[row + _wrapped(j + dj, n6)]
            while m >= 0:
                own = m >= first
                if not (own and (k - m < NEIGHBOURS or m - first < NEIGHBOURS)) and _within(q, P, m, near2):
                    return True
                m = nxt[m]
    return False


@inline
def _add(chain, sew, Tt, q, h_max, P, PSI, G, TAN, S, starts, status, head, nxt, n2, n6, loops, rows):  # type: ignore[no-untyped-def]
    """Trace the loop through q unless it is known; returns the new (loops, rows) (-1 loops: full).

    A trace that comes back near its own earlier rows or near another loop has jumped between two
    loops that nearly touch (a near-singular pose): it is dropped and traced again with a quarter of
    the step, twice at most.
    """
    if _known(q, P, head, nxt, n2, n6, 0.75 * h_max):
        return loops, rows
    if loops + 1 >= starts.shape[0] or rows >= P.shape[0]:
        return -1, rows
    h = h_max
    for attempt in range(3):
        n, st = trace(chain, sew, Tt, q, h, P[rows:], PSI[rows:], G[rows:], TAN[rows:], S[rows:])
        if n == 0:
            if st == UNDEFINED:  # a point of the pose where ψ is undefined: its loop cannot be traced
                status[status.shape[0] - 1] += 1
            return loops, rows
        clean = True
        for k in range(rows, rows + n):
            if attempt < 2 and _crowded(P[k], k, rows, P, head, nxt, n2, n6, 0.3 * h):
                clean = False
            ci, cj = _cell(P[k], n2, n6)
            nxt[k] = head[ci * n6 + cj]
            head[ci * n6 + cj] = k
            if not clean:
                for m in range(k, rows - 1, -1):  # take this trace's rows out again, last in first out
                    ci, cj = _cell(P[m], n2, n6)
                    head[ci * n6 + cj] = nxt[m]
                break
        if clean:
            status[loops] = st
            starts[loops + 1] = rows + n
            return loops + 1, rows + n
        h *= 0.25
    return loops, rows


@jit_nogil
def winding(PSI, a, b):  # type: ignore[no-untyped-def]
    """The winding number in ψ of the closed loop of rows a … b − 1: its wrapped ψ increments, the
    closing one included, sum to 2π times it (to rounding)."""
    total = 0.0
    for k in range(a, b):
        total += wrap_angle(PSI[k + 1 if k + 1 < b else a] - PSI[k])
    return int(np.rint(total / (2.0 * np.pi)))


@jit_nogil
def grid_loops(chain, sew, Tt, gx, n_grid, h_max, E, P, PSI, G, TAN, S, starts, status, head, nxt, until_winding):  # type: ignore[no-untyped-def]
    """The loops of the pose Tt through a sign change of e on an edge of the grid ``gx``, from the grid's
    residuals E (:func:`~._search.grid_residuals`: the whole torus, or an arc on an axis).

    Traced rows are bucketed on an n_grid × n_grid grid over the torus (``head`` (n_grid², ) and ``nxt``
    (rows,), all −1 at first), to tell whether a seed lies on a known loop: an edge's root is
    estimated first, and found exactly only when no traced row is near the estimate. Loops go one
    after another into P, PSI, G, TAN, S (rows starts[k] … starts[k + 1] − 1, status of loop k in
    status[k]; the last entry of status counts seeds on the pose where ψ is undefined, whose loops
    could not be traced). Returns (loops, rows, wound); loops is −1 when the arrays filled up.
    :func:`add_seeds` then traces the loops through the seeds of :func:`side_seeds` not on these.
    With ``until_winding`` the search stops at the first closed loop along which ψ winds (``wound``): on
    an arm whose joints all turn fully, every ψ of the pose is then reachable, whatever the other loops are.
    """
    n2, n6 = E.shape[0], E.shape[1]
    nb = n_grid
    r, c, q = np.empty(ROW), np.empty(COL), np.empty(7)
    loops, rows = 0, 0
    starts[0] = 0
    status[status.shape[0] - 1] = 0
    for i in range(n2):
        for j in range(n6):
            for b in range(4):
                for along in range(2):
                    edge, ea, eb = edge_ends(E, gx, i, j, along, b)
                    if not edge or np.isnan(ea) or np.isnan(eb) or (ea > 0.0) == (eb > 0.0):
                        continue
                    if edge_point(chain, Tt, E, gx, i, j, along, b, False, r, c, q) and _known(
                        q, P, head, nxt, nb, nb, 0.75 * h_max
                    ):
                        continue
                    if not edge_point(chain, Tt, E, gx, i, j, along, b, True, r, c, q):
                        continue
                    before = loops
                    loops, rows = _add(
                        chain, sew, Tt, q, h_max, P, PSI, G, TAN, S, starts, status, head, nxt, nb, nb, loops, rows
                    )
                    if loops < 0:
                        return loops, rows, False
                    new_closed = until_winding and loops > before and status[before] == CLOSED
                    if new_closed and winding(PSI, starts[before], rows) != 0:
                        return loops, rows, True
    return loops, rows, False


@inline
def _append(Q, k, q):  # type: ignore[no-untyped-def]
    """Q with q as its row k (Q doubled when full)."""
    if k >= Q.shape[0]:
        grown = np.empty((2 * Q.shape[0], 7))
        grown[:k] = Q[:k]
        Q = grown
    Q[k] = q
    return Q


@jit_nogil
def side_seeds(chain, sew, Tt, gx, E, D, starts_q):  # type: ignore[no-untyped-def]
    """The seeds on the pose Tt that need no traced loop to be found (so they are found on another
    thread while :func:`grid_loops` traces): (Q (K, 7), K), in the order :func:`add_seeds` takes them.

    In order: dips of e at nodes (a loop crossing no edge: :func:`~._search.dip`). Roots of e between a
    defined node and the edge of its branch's domain (loops near a workspace boundary, which may cross
    no edge with both ends defined). Then the islands of a branch domain between the nodes: a loop
    there lies where e is small on the pair of branches glued along the island's shore; each branch's
    configuration at the island's top (:func:`~._search.island`; on the pose but for e) projected onto
    the pose by Newton lands on such a loop, and is kept also when it lands outside a grid over arcs
    (its loop may still pass through them; the caller keeps what it needs). Last, as a safety net for
    loops the grid cannot see (inside one cell next to a branch's domain edge, near a singular pose,
    where axes 5, 7 turn parallel), each row of ``starts_q`` (S, 7) projected onto the pose by Newton,
    kept when it lands among the grid's nodes (:func:`_on_grid`: otherwise its loop enters the grid
    across the outer lines' edges, where an edge seed finds it unless it crosses each edge it meets an
    even number of times).
    """
    n2, n6 = E.shape[0], E.shape[1]
    r, c, q = np.empty(ROW), np.empty(COL), np.empty(7)
    Tsc, JA, M, e, rv, W, piv, dq, _ = _scratch()
    Q = np.empty((64 + starts_q.shape[0], 7))
    k = 0
    for i in range(n2):  # dips of e at nodes: loops crossing no edge
        for j in range(n6):
            for b in range(4):
                if not np.isnan(E[i, j, b]) and dip(chain, Tt, E, gx, i, j, b, r, c, q):
                    Q = _append(Q, k, q)
                    k += 1
    for i in range(n2):
        for j in range(n6):
            for b in range(4):
                for along in range(2):
                    edge, ea, eb = edge_ends(E, gx, i, j, along, b)
                    if not edge or np.isnan(ea) == np.isnan(eb):  # a domain edge has one end defined
                        continue
                    if boundary_point(chain, Tt, E, D, gx, i, j, along, b, r, c, q):
                        Q = _append(Q, k, q)
                        k += 1
    for i in range(n2):
        for j in range(n6):
            for kind in range(3):
                for along in range(2):
                    if not crest(D, i, j, along, kind):
                        continue
                    found, x2, x6 = island(chain, Tt, D, gx, i, j, along, kind, r, c)
                    if not found or not (row_data(chain, x2, r) and col_data(chain, x6, c)):
                        continue
                    for b in range(4):
                        if (kind == 1 and b >= 2) or (kind == 2 and b < 2):
                            continue  # (q1, q3) islands belong to one q4 branch
                        ok, _e = node(r, c, Tt, 1.0 - 2.0 * (b >> 1), 1.0 - 2.0 * (b & 1), True, q)
                        q[1], q[5] = x2, x6
                        if ok and _project(chain, sew, Tt, q, Tsc, JA, M, e, rv, W, piv, dq):
                            Q = _append(Q, k, q)
                            k += 1
    for m in range(starts_q.shape[0]):
        q[:] = starts_q[m]
        if _project(chain, sew, Tt, q, Tsc, JA, M, e, rv, W, piv, dq) and _on_grid(q, gx, n2, n6):
            Q = _append(Q, k, q)
            k += 1
    return Q, k


@jit_nogil
def add_seeds(chain, sew, Tt, n_grid, h_max, Q, n_seeds, P, PSI, G, TAN, S, starts, status, head, nxt, loops, rows):  # type: ignore[no-untyped-def]
    """Trace the loop through each of the first ``n_seeds`` rows of Q (:func:`side_seeds`) not on a
    traced loop, after :func:`grid_loops` (its buffers and its (loops, rows)); returns the new (loops, rows)."""
    for k in range(n_seeds):
        loops, rows = _add(
            chain, sew, Tt, Q[k], h_max, P, PSI, G, TAN, S, starts, status, head, nxt, n_grid, n_grid, loops, rows
        )
        if loops < 0:
            break
    return loops, rows
