"""The compiled IK loop: Newton / Levenberg–Marquardt on J^A in one numba function per solve.

Every iteration calls ``k1207.kernels.task_jacobian`` (0T_ee, J^A = [^0J_ee; J^ψ] rows [ω; v; ψ̇]
at O_ee in F_0, and ψ) on the arm's chain data, so every arm the kernels take (the K-1207, the
zero-offset arm, the Panda, any 7R URDF) runs the same code. The task error is the one of
:mod:`k1207.ik.task`:

    e = [log(R_t Rᵀ); p_t − p; wrap(ψ_t − ψ)]

with log the rotation-vector log map (accurate near 0 and near π, :func:`_log3`), and the step
solves J_e dq = e with J_e = J^A whose ω rows are mapped by the right Jacobian inverse of the log
(:func:`_jlog3`, the same map as ``pinocchio.Jlog3`` in the Python path):

* a Newton step (LU with partial pivoting of the 7×7 J_e) when it lowers ‖e‖²; otherwise
  Levenberg–Marquardt, (J_eᵀJ_e + μ I) dq = J_eᵀ e by Cholesky, μ raised ×10 until ‖e‖² drops;
* the step capped at :data:`MAX_STEP` rad per joint, then **projected onto the joint limits**
  (joints whose range spans ≥ 2π wrapped into [lower, lower + 2π), the others clamped);
* success only when every residual (orientation rad, position m, ψ rad) ≤ tol, evaluated at the
  returned q after its last step; one polishing Newton step after convergence, tried only while
  some residual exceeds ``polish`` (:data:`POLISH` · tol: below that the margin under tol is
  already a hundredfold, far above the rounding of an independent forward kinematics), is kept
  only if it lowers ‖e‖².

:func:`solve_many` runs the loop from several starts (stopping at the first success).
:func:`solve_rows`, the one entry point called from Python (numba loads one compiled library on the
first call), checks each target, runs the loop from q0 and, without q0 or after it failed, from the
nearest entries of the arm's seed table; it takes the arm as one packed vector (:func:`pack_arm`:
few arguments, a cheap call) and releases the GIL, so batches run on a thread pool.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._numba import inline, jit, jit_nogil
from ..angles import wrap_angle
from ..kernels import OK, task_jacobian
from ..kernels._chain import cos_sin_q, joint_frames, sew_geometry
from ..sew._formula import EVERYTHING
from ..sew.base import G_P_NORM, G_SIZE

__all__ = [
    "CONVERGED",
    "MAX_STEP",
    "NOT_CONVERGED",
    "OUT_SIZE",
    "POLISH",
    "STALLED",
    "UNDEFINED_AT_START",
    "evaluate_task",
    "lu_solve",
    "nearest",
    "pack_arm",
    "prepare",
    "solve_many",
    "solve_rows",
]

MAX_STEP = 0.5  # rad: largest joint step of one iteration (as the Python path)
SLOW_WINDOW = 10  # a run stops when ‖e‖² has not halved over this many iterations
POLISH = 0.01  # the polishing step runs only while a residual exceeds POLISH · tol (1e-14 at the default tol)
CONVERGED, NOT_CONVERGED, STALLED, UNDEFINED_AT_START = 0, 1, 2, 3
BAD_Q0 = 6  # solve_rows' row code for a q0 that is not 7 finite numbers (prepare's codes are 0–5)

# one output row of solve_rows: [code, q (7), ori, pos, |dψ|, iterations, starts tried, loop code,
# ‖p‖ at q, info (3; for a feasible target: distance of p and of W, task evaluations), target (4×4 row-major)]
O_CODE, O_Q, O_RES, O_P_NORM, O_INFO, O_TARGET, OUT_SIZE = 0, 1, 8, 14, 15, 18, 34
# per-call options of solve_rows
OPT_USE_Q0, OPT_RESTARTS, OPT_K_NEAR, OPT_TOL, OPT_MAX_ITER, OPT_FILL, OPT_K_WIDE, OPT_POLISH, OPT_SIZE = range(9)
TABLE_COLUMNS = 20  # seed table entry (a column): q (7), then the features [p (3), R row-major (9), ψ] of 0T_ee(q)

_inline = inline
_plain = jit  # called, not inlined: compiled once per library, not at every call site
_kernel = jit_nogil


def pack_arm(
    chain: Any,
    sew: Any,
    lower: Any,
    upper: Any,
    wrap: Any,
    origin: Any,
    w_lo: float,
    w_hi: float,
    delta: float,
    offset: Any,
    w_pos: float,
    w_psi: float,
    rigid_tol: float,
) -> Any:
    """One float64 vector of everything :func:`solve_rows` needs of an arm (one argument to pass).

    Layout: [len(chain), len(sew), chain, sew, lower (7), upper (7), wrap (7, 0/1), O (3), w_lo,
    w_hi, δ, t (3), w_pos, w_psi, rigid_tol] (:func:`_unpack`).
    """
    chain, sew = np.asarray(chain, dtype=np.float64), np.asarray(sew, dtype=np.float64)
    return np.concatenate(
        (
            [len(chain), len(sew)],
            chain,
            sew,
            np.asarray(lower, dtype=np.float64),
            np.asarray(upper, dtype=np.float64),
            np.asarray(wrap, dtype=np.float64),
            np.asarray(origin, dtype=np.float64),
            [w_lo, w_hi, delta],
            np.asarray(offset, dtype=np.float64),
            [w_pos, w_psi, rigid_tol],
        )
    ).astype(np.float64)


@_inline
def _unpack(P):  # type: ignore[no-untyped-def]
    """The views of :func:`pack_arm`'s vector: chain, sew, lower, upper, wrap, bounds [O, w_lo, w_hi, δ], t, weights."""
    nc, ns = int(P[0]), int(P[1])
    b = 2 + nc + ns
    return (P[2 : 2 + nc], P[2 + nc : b], P[b : b + 7], P[b + 7 : b + 14], P[b + 14 : b + 21],
            P[b + 21 : b + 27], P[b + 27 : b + 30], P[b + 30 : b + 33])  # fmt: skip


# -- small dense linear algebra on 7×7 (no allocation, no LAPACK call) -------------------------------


@_inline
def lu_solve(A, b, x, W, piv):  # type: ignore[no-untyped-def]
    """x = A⁻¹ b for A (7, 7) by LU with partial pivoting (A copied into W); False if singular."""
    n = 7
    scale = 0.0
    for i in range(n):
        piv[i] = i
        for j in range(n):
            W[i, j] = A[i, j]
            if abs(A[i, j]) > scale:
                scale = abs(A[i, j])
        x[i] = b[i]
    if not scale > 0.0:
        return False
    for k in range(n):
        p = k
        best = abs(W[k, k])
        for i in range(k + 1, n):
            if abs(W[i, k]) > best:
                best = abs(W[i, k])
                p = i
        if not best > 1e-14 * scale:
            return False
        if p != k:
            for j in range(n):
                W[k, j], W[p, j] = W[p, j], W[k, j]
            x[k], x[p] = x[p], x[k]
        for i in range(k + 1, n):
            f = W[i, k] / W[k, k]
            if f != 0.0:
                for j in range(k + 1, n):
                    W[i, j] -= f * W[k, j]
                x[i] -= f * x[k]
    for i in range(n - 1, -1, -1):
        s = x[i]
        for j in range(i + 1, n):
            s -= W[i, j] * x[j]
        x[i] = s / W[i, i]
    return True


@_inline
def _damped_solve(J, e, mu, x, W, g):  # type: ignore[no-untyped-def]
    """x = (JᵀJ + μ I)⁻¹ Jᵀ e by Cholesky (μ > 0 keeps it positive definite); False if it breaks down."""
    n = 7
    for i in range(n):
        s = 0.0
        for k in range(n):
            s += J[k, i] * e[k]
        g[i] = s
        for j in range(i + 1):
            s = 0.0
            for k in range(n):
                s += J[k, i] * J[k, j]
            W[i, j] = s
        W[i, i] += mu
    for j in range(n):
        d = W[j, j]
        for k in range(j):
            d -= W[j, k] * W[j, k]
        if not d > 0.0:
            return False
        d = np.sqrt(d)
        W[j, j] = d
        for i in range(j + 1, n):
            s = W[i, j]
            for k in range(j):
                s -= W[i, k] * W[j, k]
            W[i, j] = s / d
    for i in range(n):  # L y = g
        s = g[i]
        for k in range(i):
            s -= W[i, k] * x[k]
        x[i] = s / W[i, i]
    for i in range(n - 1, -1, -1):  # Lᵀ x = y
        s = x[i]
        for k in range(i + 1, n):
            s -= W[k, i] * x[k]
        x[i] = s / W[i, i]
    return True


# -- the task error -------------------------------------------------------------------------------


@_inline
def _log3(M, r):  # type: ignore[no-untyped-def]
    """r = log(M) (rotation vector) for a rotation M (3, 3), accurate near 0 and π; returns θ = ‖r‖.

    θ = atan2(‖vee(M − Mᵀ)‖/2, (tr M − 1)/2). Away from π, r = vee(M − Mᵀ)/2 · θ/sin θ (series
    1 + θ²/6 near 0). Near π (cos θ < −0.5) the axis comes from the symmetric part
    (M + Mᵀ)/2 − cos θ I = (1 − cos θ) a aᵀ, its sign from vee(M − Mᵀ) = 2 sin θ a.
    """
    v0 = 0.5 * (M[2, 1] - M[1, 2])
    v1 = 0.5 * (M[0, 2] - M[2, 0])
    v2 = 0.5 * (M[1, 0] - M[0, 1])
    s = np.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
    c = 0.5 * (M[0, 0] + M[1, 1] + M[2, 2] - 1.0)
    theta = np.arctan2(s, c)
    if c > -0.5:
        f = 1.0 + theta * theta / 6.0 if s < 1e-8 else theta / s
        r[0], r[1], r[2] = f * v0, f * v1, f * v2
        return theta
    k = 0
    if M[1, 1] > M[k, k]:
        k = 1
    if M[2, 2] > M[k, k]:
        k = 2
    one_c = 1.0 - c
    a0 = 0.5 * (M[0, k] + M[k, 0]) - (c if k == 0 else 0.0)
    a1 = 0.5 * (M[1, k] + M[k, 1]) - (c if k == 1 else 0.0)
    a2 = 0.5 * (M[2, k] + M[k, 2]) - (c if k == 2 else 0.0)
    n = np.sqrt(a0 * a0 + a1 * a1 + a2 * a2)  # = (1 − c)|a_k|
    if not n > 0.0:
        r[0] = r[1] = r[2] = 0.0
        return 0.0
    if a0 * v0 + a1 * v1 + a2 * v2 < 0.0:
        n = -n
    _ = one_c
    f = theta / n
    r[0], r[1], r[2] = f * a0, f * a1, f * a2
    return theta


@_inline
def _jlog3_rows(r, theta, J):  # type: ignore[no-untyped-def]
    """J[:3] ← Jr⁻¹(r) J[:3] with Jr⁻¹(r) = I + ½ r̃ + (1/θ² − (1 + cos θ)/(2θ sin θ)) r̃² (pinocchio.Jlog3)."""
    if theta < 1e-4:
        k = 1.0 / 12.0 + theta * theta / 720.0
    else:
        k = 1.0 / (theta * theta) - (1.0 + np.cos(theta)) / (2.0 * theta * np.sin(theta))
    r0, r1, r2 = r[0], r[1], r[2]
    rr = r0 * r0 + r1 * r1 + r2 * r2
    # r̃² = r rᵀ − |r|² I
    m00 = 1.0 + k * (r0 * r0 - rr)
    m11 = 1.0 + k * (r1 * r1 - rr)
    m22 = 1.0 + k * (r2 * r2 - rr)
    m01, m10 = k * r0 * r1 - 0.5 * r2, k * r0 * r1 + 0.5 * r2
    m02, m20 = k * r0 * r2 + 0.5 * r1, k * r0 * r2 - 0.5 * r1
    m12, m21 = k * r1 * r2 - 0.5 * r0, k * r1 * r2 + 0.5 * r0
    for j in range(7):
        a, b, c = J[0, j], J[1, j], J[2, j]
        J[0, j] = m00 * a + m01 * b + m02 * c
        J[1, j] = m10 * a + m11 * b + m12 * c
        J[2, j] = m20 * a + m21 * b + m22 * c


@_plain
def _task(chain, sew, q, T, JA):  # type: ignore[no-untyped-def]
    """k1207.kernels.task_jacobian, compiled once for the loop and the seed table (a smaller library to load)."""
    return task_jacobian(chain, sew, q, T, JA)


@_plain
def _p_norm(chain, sew, q):  # type: ignore[no-untyped-def]
    """‖p‖ at q (m): the distance of E from the line SW, as ``arm.margins(q)["p_norm"]`` (NaN for a bad q)."""
    F = np.empty((8, 4, 3))
    G = np.empty(G_SIZE)
    C, S, X = np.empty(7), np.empty(7), np.empty(7)
    if not cos_sin_q(q, X, C, S):
        return np.nan
    joint_frames(chain, C, S, F)
    sew_geometry(chain, sew, F, G, EVERYTHING)  # ‖p‖ is stored only with every entry
    return G[G_P_NORM]


@_plain
def evaluate_task(chain, sew, q, Tt, psi_t, T, JA, M, e, rv):  # type: ignore[no-untyped-def]
    """e at q and, in JA, the error Jacobian J_e (−de/dq); returns (ok, ‖e‖², ori, pos, |dψ|)."""
    status, psi = _task(chain, sew, q, T, JA)
    if status != OK:
        return False, np.inf, np.inf, np.inf, np.inf
    for i in range(3):
        for j in range(3):
            M[i, j] = Tt[i, 0] * T[j, 0] + Tt[i, 1] * T[j, 1] + Tt[i, 2] * T[j, 2]  # R_t Rᵀ
    theta = _log3(M, rv)
    e[0], e[1], e[2] = rv[0], rv[1], rv[2]
    e[3], e[4], e[5] = Tt[0, 3] - T[0, 3], Tt[1, 3] - T[1, 3], Tt[2, 3] - T[2, 3]
    e[6] = wrap_angle(psi_t - psi)
    _jlog3_rows(rv, theta, JA)
    f = 0.0
    for i in range(7):
        f += e[i] * e[i]
    pos = np.sqrt(e[3] * e[3] + e[4] * e[4] + e[5] * e[5])
    return True, f, theta, pos, abs(e[6])


@_inline
def _project(q, lower, upper, wrap):  # type: ignore[no-untyped-def]
    two_pi = 2.0 * np.pi
    for j in range(7):
        if wrap[j] != 0:
            q[j] = lower[j] + (q[j] - lower[j]) % two_pi
        if q[j] < lower[j]:
            q[j] = lower[j]
        elif q[j] > upper[j]:
            q[j] = upper[j]


@_plain
def _lm(chain, sew, Tt, psi_t, q, lower, upper, wrap, tol, max_iter, polish, res, S):  # type: ignore[no-untyped-def]
    """The loop from q (changed in place to the best q); res ← [ori, pos, |dψ|, iterations, evaluations]; a code.

    After convergence the polishing Newton step is tried only while a residual exceeds ``polish``.
    """
    T, JA, JT, M, W = S[0], S[1], S[2], S[3], S[4]
    e, et, rv, dq, qt, g = S[5, 0], S[5, 1], S[5, 2], S[5, 3], S[5, 4], S[5, 5]
    piv = np.empty(7, dtype=np.int64)
    history = np.empty(max_iter + 1)
    _project(q, lower, upper, wrap)
    ok, f, ori, pos, dpsi = evaluate_task(chain, sew, q, Tt, psi_t, T, JA, M, e, rv)
    res[0], res[1], res[2], res[3], res[4] = ori, pos, dpsi, 0.0, 1.0
    if not ok:
        return UNDEFINED_AT_START
    history[0] = f
    mu = 0.0
    polished = False
    for it in range(1, max_iter + 1):
        res[3] = it - 1
        if ori <= tol and pos <= tol and dpsi <= tol:
            if polished or max(ori, max(pos, dpsi)) <= polish:
                return CONVERGED
            polished = True  # one more Newton step, kept only if it lowers ‖e‖² (to rounding level)
            if lu_solve(JA, e, dq, W, piv):
                for j in range(7):
                    qt[j] = q[j] + dq[j]
                _project(qt, lower, upper, wrap)
                ok2, f2, o2, p2, d2 = evaluate_task(chain, sew, qt, Tt, psi_t, T, JT, M, et, rv)
                res[4] += 1.0
                if ok2 and f2 < f and o2 <= tol and p2 <= tol and d2 <= tol:
                    for j in range(7):
                        q[j] = qt[j]
                    res[0], res[1], res[2], res[3] = o2, p2, d2, it
            return CONVERGED
        scale = 0.0
        for i in range(7):
            for j in range(7):
                scale += JA[i, j] * JA[i, j]
        scale /= 7.0  # ~ mean σ²: the units of μ
        accepted = False
        while not accepted:
            if mu == 0.0:
                solved = lu_solve(JA, e, dq, W, piv)
            else:
                solved = _damped_solve(JA, e, mu, dq, W, g)
            if solved:
                big = 0.0
                for j in range(7):
                    if abs(dq[j]) > big:
                        big = abs(dq[j])
                if not big < np.inf:
                    solved = False
                elif big > MAX_STEP:
                    for j in range(7):
                        dq[j] *= MAX_STEP / big
            ok2 = False
            f2 = np.inf
            if solved:
                for j in range(7):
                    qt[j] = q[j] + dq[j]
                _project(qt, lower, upper, wrap)
                ok2, f2, o2, p2, d2 = evaluate_task(chain, sew, qt, Tt, psi_t, T, JT, M, et, rv)
                res[4] += 1.0
            if ok2 and f2 < f:
                accepted = True
                for j in range(7):
                    q[j] = qt[j]
                for i in range(7):
                    e[i] = et[i]
                    for j in range(7):
                        JA[i, j] = JT[i, j]
                f, ori, pos, dpsi = f2, o2, p2, d2
                res[0], res[1], res[2] = ori, pos, dpsi
                mu = 0.0 if mu < 1e-12 * scale else mu / 10.0
            else:
                mu = max(10.0 * mu, 1e-9 * scale)
                if mu > 1e6 * scale:
                    res[3] = it
                    return CONVERGED if (ori <= tol and pos <= tol and dpsi <= tol) else STALLED
        history[it] = f
        if (
            it >= SLOW_WINDOW
            and f > 0.5 * history[it - SLOW_WINDOW]
            and not (ori <= tol and pos <= tol and dpsi <= tol)
        ):
            res[3] = it
            return STALLED
    res[3] = max_iter
    return CONVERGED if (ori <= tol and pos <= tol and dpsi <= tol) else NOT_CONVERGED


@_inline
def _scratch():  # type: ignore[no-untyped-def]
    return np.empty((6, 7, 7))


@_inline
def _better(code, res, best_code, best):  # type: ignore[no-untyped-def]
    """A run beats the best so far: converged first, then the pose reached, then the smaller error."""
    if best_code < 0:
        return True
    if (code == CONVERGED) != (best_code == CONVERGED):
        return code == CONVERGED
    return (
        res[0] * res[0] + res[1] * res[1] + res[2] * res[2] < best[0] * best[0] + best[1] * best[1] + best[2] * best[2]
    )


@_kernel
def solve_many(chain, sew, Tt, psi_t, starts, lower, upper, wrap, tol, max_iter, polish, q_out, res_out, evals):  # type: ignore[no-untyped-def]
    """Runs from each row of ``starts`` (K, 7) in order until one converges (``polish``: :func:`_lm`).

    q_out (7,) ← the best q; res_out (6,) ← [ori, pos, |dψ|, total iterations, starts tried, code];
    evals[0] += the evaluations of the task (what a solve costs: one each).
    """
    S = _scratch()
    q = np.empty(7)
    res = np.empty(5)
    best_code = -1
    total = 0.0
    tried = 0
    for k in range(starts.shape[0]):
        for j in range(7):
            q[j] = starts[k, j]
        code = _lm(chain, sew, Tt, psi_t, q, lower, upper, wrap, tol, max_iter, polish, res, S)
        evals[0] += res[4]
        tried += 1
        total += res[3]
        if code != UNDEFINED_AT_START and _better(code, res, best_code, res_out):
            best_code = code
            for j in range(7):
                q_out[j] = q[j]
            res_out[0], res_out[1], res_out[2] = res[0], res[1], res[2]
        if code == CONVERGED:
            break
    res_out[3], res_out[4], res_out[5] = total, tried, best_code
    return best_code


@_plain
def _fill_table(chain, sew, table):  # type: ignore[no-untyped-def]
    """table[7:, n] ← [p (3), R row-major (9), ψ] of 0T_ee(table[:7, n]) (ψ NaN where undefined)."""
    T = np.empty((4, 4))
    JA = np.empty((7, 7))
    q = np.empty(7)
    for n in range(table.shape[1]):
        for j in range(7):
            q[j] = table[j, n]
        status, psi = _task(chain, sew, q, T, JA)
        for i in range(3):
            table[7 + i, n] = T[i, 3]
            for j in range(3):
                table[10 + 3 * i + j, n] = T[i, j]
        table[19, n] = psi if status == OK else np.nan


@_kernel
def nearest(feat, Tt, psi_t, w_pos, w_psi, out):  # type: ignore[no-untyped-def]
    """out (K,) ← indices of the K table entries nearest to (T_t, ψ_t), nearest first; feat (13, N).

    Distance² = w_pos ‖p − p_t‖² + ‖R − R_t‖²_F / 8 + w_psi wrap(ψ − ψ_t)² (entries with NaN ψ never chosen).
    One feature at a time over all entries (contiguous, so the loops vectorise), then one selection pass:
    a row-by-row scan took ~70 µs, a solve's worth, on the 4096 entries.
    """
    N, K = feat.shape[1], out.shape[0]
    dist = np.empty(N)
    p0, p1, p2 = Tt[0, 3], Tt[1, 3], Tt[2, 3]
    for n in range(N):
        a0, a1, a2 = feat[0, n] - p0, feat[1, n] - p1, feat[2, n] - p2
        dist[n] = w_pos * (a0 * a0 + a1 * a1 + a2 * a2)
    for i in range(3):
        for j in range(3):
            r, row = Tt[i, j], 3 + 3 * i + j
            for n in range(N):
                b = feat[row, n] - r
                dist[n] += 0.125 * b * b
    two_pi = 2.0 * np.pi
    for n in range(N):
        a = feat[12, n] - psi_t  # both in [−π, π]: one turn at most wraps it (NaN ψ stays NaN)
        a = a - two_pi if a > np.pi else a
        a = a + two_pi if a < -np.pi else a
        dist[n] += w_psi * a * a
    d = np.full(K, np.inf)
    for n in range(N):
        s = dist[n]
        if not s < d[K - 1]:  # also for NaN
            continue
        k = K - 1
        while k > 0 and d[k - 1] > s:
            d[k] = d[k - 1]
            out[k] = out[k - 1]
            k -= 1
        d[k] = s
        out[k] = n


@_kernel
def prepare(T, out, origin, w_lo, w_hi, offset, delta, rigid_tol, info):  # type: ignore[no-untyped-def]
    """Check a target T (4, 4) and project its rotation onto SO(3) into out; then the reach bounds.

    Returns 0 (fine), 1 (not finite), 2 (bottom row), 3 (not a rotation within rigid_tol),
    4 (position outside [max(0, w_lo − δ), w_hi + δ]: unreachable), 5 (the wrist point p − R t
    outside [w_lo, w_hi]: orientation not reachable). info (3,) ← the measured quantity.
    The projection is two Newton steps of the polar iteration R ← (R + R⁻ᵀ)/2, which from
    ‖RᵀR − I‖ ≤ 1e-9 reach the orthonormal polar factor to rounding (quadratic convergence).
    """
    for i in range(4):
        for j in range(4):
            if not np.isfinite(T[i, j]):
                return 1
    b = max(max(abs(T[3, 0]), abs(T[3, 1])), max(abs(T[3, 2]), abs(T[3, 3] - 1.0)))
    info[0] = b
    if b > rigid_tol:
        return 2
    worst = 0.0
    for i in range(3):
        for j in range(3):
            s = T[0, i] * T[0, j] + T[1, i] * T[1, j] + T[2, i] * T[2, j] - (1.0 if i == j else 0.0)
            worst = max(worst, abs(s))
    det = (
        T[0, 0] * (T[1, 1] * T[2, 2] - T[1, 2] * T[2, 1])
        - T[0, 1] * (T[1, 0] * T[2, 2] - T[1, 2] * T[2, 0])
        + T[0, 2] * (T[1, 0] * T[2, 1] - T[1, 1] * T[2, 0])
    )
    info[0], info[1] = worst, det
    if worst > rigid_tol or abs(det - 1.0) > rigid_tol:
        return 3
    R = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            R[i, j] = T[i, j]
    for _ in range(2):
        # R⁻ᵀ = cofactor(R) / det R
        c00 = R[1, 1] * R[2, 2] - R[1, 2] * R[2, 1]
        c01 = R[1, 2] * R[2, 0] - R[1, 0] * R[2, 2]
        c02 = R[1, 0] * R[2, 1] - R[1, 1] * R[2, 0]
        c10 = R[0, 2] * R[2, 1] - R[0, 1] * R[2, 2]
        c11 = R[0, 0] * R[2, 2] - R[0, 2] * R[2, 0]
        c12 = R[0, 1] * R[2, 0] - R[0, 0] * R[2, 1]
        c20 = R[0, 1] * R[1, 2] - R[0, 2] * R[1, 1]
        c21 = R[0, 2] * R[1, 0] - R[0, 0] * R[1, 2]
        c22 = R[0, 0] * R[1, 1] - R[0, 1] * R[1, 0]
        d = R[0, 0] * c00 + R[0, 1] * c01 + R[0, 2] * c02
        R[0, 0], R[0, 1], R[0, 2] = 0.5 * (R[0, 0] + c00 / d), 0.5 * (R[0, 1] + c01 / d), 0.5 * (R[0, 2] + c02 / d)
        R[1, 0], R[1, 1], R[1, 2] = 0.5 * (R[1, 0] + c10 / d), 0.5 * (R[1, 1] + c11 / d), 0.5 * (R[1, 2] + c12 / d)
        R[2, 0], R[2, 1], R[2, 2] = 0.5 * (R[2, 0] + c20 / d), 0.5 * (R[2, 1] + c21 / d), 0.5 * (R[2, 2] + c22 / d)
    for i in range(3):
        for j in range(3):
            out[i, j] = R[i, j]
        out[i, 3] = T[i, 3]
        out[3, i] = 0.0
    out[3, 3] = 1.0
    dist = 0.0
    wdist = 0.0
    for i in range(3):
        a = T[i, 3] - origin[i]
        dist += a * a
        w = a - (R[i, 0] * offset[0] + R[i, 1] * offset[1] + R[i, 2] * offset[2])
        wdist += w * w
    dist, wdist = np.sqrt(dist), np.sqrt(wdist)
    info[0], info[1], info[2] = dist, wdist, 0.0
    if dist < w_lo - delta or dist > w_hi + delta:
        return 4
    if delta > 0.0 and (wdist < w_lo or wdist > w_hi):
        return 5
    return 0


@_kernel
def solve_rows(P, table, Ts, psis, q0s, opts, out, lo, hi):  # type: ignore[no-untyped-def]
    """Rows lo … hi−1 of a solve: the single call is the row of a batch of one (the same bits).

    P: the arm (:func:`pack_arm`); table (20, K): seed configurations and their features, one per column; Ts (N, 4, 4),
    psis (N,), q0s (N, 7) (unused without ``use_q0``); opts (:data:`OPT_SIZE`,) = [use_q0, restarts,
    k_near, tol, max_iter, fill, k_wide, polish (× tol)]; out (N, :data:`OUT_SIZE`) ← per row [code, q, ori, pos, |dψ|,
    iterations, starts tried, loop code, ‖p‖ at q, info (3), target (16)]. When the ``k_near``
    nearest entries all fail, the loop tries the next ones up to the ``k_wide`` nearest.

    With ``fill`` the table's feature columns are computed first (one entry point: one compiled
    library to load). Per row: :func:`prepare` the target (code 0 = feasible, 6 = q0 not finite);
    then the loop from q0s[n] alone (when ``use_q0``); then, if that failed and ``restarts`` (or
    without q0), from the ``k_near`` table entries nearest to the target (:func:`nearest`).
    """
    chain, sew, lower, upper, wrap, bounds, offset, weights = _unpack(P)
    use_q0, restarts = opts[OPT_USE_Q0] != 0.0, opts[OPT_RESTARTS] != 0.0
    k_near, tol, max_iter = int(opts[OPT_K_NEAR]), opts[OPT_TOL], int(opts[OPT_MAX_ITER])
    k_wide = max(k_near, int(opts[OPT_K_WIDE]))
    polish = opts[OPT_POLISH] * tol
    evals = np.zeros(1)
    if opts[OPT_FILL] != 0.0:
        _fill_table(chain, sew, table)
    feat = table[7:]
    origin = bounds[:3]
    idx = np.zeros(k_near, dtype=np.int64)
    starts = np.empty((k_near, 7))
    q2, r2 = np.empty(7), np.empty(6)
    one = np.empty((1, 7))
    q1, r1 = np.empty(7), np.empty(6)
    target = np.empty((4, 4))
    for n in range(lo, hi):
        row = out[n]
        code = prepare(
            Ts[n], target, origin, bounds[3], bounds[4], offset, bounds[5], weights[2], row[O_INFO : O_INFO + 3]
        )
        if code == 0 and use_q0:
            for j in range(7):
                if not np.isfinite(q0s[n, j]):
                    code = BAD_Q0
        row[O_CODE] = code
        for i in range(4):
            for j in range(4):
                row[O_TARGET + 4 * i + j] = target[i, j] if code == 0 or code >= 4 else Ts[n, i, j]  # 4–6: projected
        q_out, res_out = row[O_Q : O_Q + 7], row[O_RES : O_RES + 6]
        row[O_P_NORM] = np.nan
        if code != 0:
            for j in range(7):
                q_out[j] = np.nan
            res_out[0] = res_out[1] = res_out[2] = np.inf
            res_out[3] = res_out[4] = 0.0
            res_out[5] = -1.0
            continue
        psi_t = psis[n]
        evals[0] = 0.0
        first = False
        done = False
        if use_q0:
            for j in range(7):
                one[0, j] = q0s[n, j]
            solve_many(chain, sew, target, psi_t, one, lower, upper, wrap, tol, max_iter, polish, q1, r1, evals)
            if r1[5] == CONVERGED or not restarts:
                for j in range(7):
                    q_out[j] = q1[j]
                for j in range(6):
                    res_out[j] = r1[j]
                done = True
            first = True
        if not done:
            nearest(feat, target, psi_t, weights[0], weights[1], idx)
            for k in range(k_near):
                for j in range(7):
                    starts[k, j] = table[j, idx[k]]
            solve_many(
                chain, sew, target, psi_t, starts, lower, upper, wrap, tol, max_iter, polish, q_out, res_out, evals
            )
            if res_out[5] != CONVERGED and k_wide > k_near:  # the next nearest entries, before any Python
                wide = np.zeros(k_wide, dtype=np.int64)
                nearest(feat, target, psi_t, weights[0], weights[1], wide)
                more = np.empty((k_wide - k_near, 7))
                for k in range(k_near, k_wide):
                    for j in range(7):
                        more[k - k_near, j] = table[j, wide[k]]
                solve_many(chain, sew, target, psi_t, more, lower, upper, wrap, tol, max_iter, polish, q2, r2, evals)
                total, tried = res_out[3] + r2[3], res_out[4] + r2[4]
                if r2[5] >= 0 and _better(r2[5], r2, res_out[5], res_out):
                    for j in range(7):
                        q_out[j] = q2[j]
                    for j in range(6):
                        res_out[j] = r2[j]
                res_out[3], res_out[4] = total, tried
            if first:
                keep_first = (
                    res_out[5] != CONVERGED
                    and r1[5] >= 0
                    and (
                        res_out[5] < 0
                        or r1[0] ** 2 + r1[1] ** 2 + r1[2] ** 2 < res_out[0] ** 2 + res_out[1] ** 2 + res_out[2] ** 2
                    )
                )
                total, tried = r1[3] + res_out[3], r1[4] + res_out[4]
                if keep_first:
                    for j in range(7):
                        q_out[j] = q1[j]
                    for j in range(6):
                        res_out[j] = r1[j]
                res_out[3], res_out[4] = total, tried
        row[O_INFO + 2] = evals[0]
        if res_out[5] >= 0:
            row[O_P_NORM] = _p_norm(chain, sew, q_out)
