"""The control law of configuration control, compiled: task error, σ_min(J^A), weighted damped least squares, limits.

One call maps (q, 0T_ee(q), ψ(q), J^A(q)) and the desired (T_d, ψ_d, twist_d, ψ̇_d) to joint rates q̇.
Every array is in the rows of J^A = [^0J_ee; J^ψ]: [ω; v; ψ̇] (ω, v of O_ee in F_0; Pinocchio's
order is [v; ω]).

Scheme (H. Seraji and R. Colbaugh, "Improved configuration control for redundant robots",
J. Robotic Systems 7(6):897–928, 1990, eq. of the weighted damped least-squares solution)::

    ẋ_r = ẋ_d + K e                                  (resolved rate with feedback)
    q̇   = (J^Aᵀ W_e J^A + W_v)⁻¹ J^Aᵀ W_e ẋ_r         (weighted damped least squares)

with e = [log(R_d Rᵀ); p_d − p; wrap(ψ_d − ψ)], W_e = diag(1, 1, 1, 1, 1, 1, w_ψ) and W_v = λ² I.
Away from singularities (σ_min(J^A) ≥ ε) w_ψ = 1 and λ = 0, so q̇ = J^A⁻¹ ẋ_r exactly. Below ε,
with ρ = σ_min(J^A)/ε, the damping follows the schedule of Nakamura and Hanafusa (1986) /
Maciejewski and Klein (1988), λ² = λ_max² (1 − ρ²), and the ψ row's weight falls as w_ψ = ρ²,
so near an algorithmic singularity (a fold of ψ, J^ee of full rank) the end-effector rows keep
their weight and the ψ task gives way. Both schedules are continuous at σ_min = ε.

Limits: the bounds lo ≤ q̇ ≤ hi combine the velocity limits and the position limits seen as rate
bounds (q_min − q)/dt, (q_max − q)/dt. q̇ = q̇_ee + q̇_ψ (the solution's part from the end-effector
rows of ẋ_r and from the ψ row); q̇_ee is scaled by the largest s_ee ∈ [0, 1] that fits the bounds
(uniform task scaling: the end effector keeps its direction and falls behind), then q̇_ψ by the
largest s_ψ ∈ [0, 1] that still fits, so the ψ task gives way first. A final clamp only acts when
q is already outside its position limits.

σ_min(J^A) comes from a one-sided Jacobi SVD (Hestenes) warm-started with the right singular
vectors of the previous call, which converges in one or two sweeps along a trajectory.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = [
    "BAD_TARGET",
    "DAMPED",
    "EE_SCALED",
    "INFO_SIZE",
    "OUT_SIZE",
    "PRM_SIZE",
    "POSITION_LIMIT",
    "PSI_SCALED",
    "PSI_UNDEFINED",
    "VELOCITY_LIMIT",
    "control_law",
    "law1",
    "log3",
    "pack",
    "rigid_ok",
    "task_error",
]

_jit = njit(cache=True, nogil=True, error_model="numpy")
_inline = njit(cache=True, nogil=True, error_model="numpy", inline="always")

# step flags (bits)
DAMPED = 1  # σ_min(J^A) < ε: λ > 0 and w_ψ < 1
VELOCITY_LIMIT = 2  # a velocity limit bounded q̇
POSITION_LIMIT = 4  # a position limit (as a rate bound) bounded q̇
EE_SCALED = 8  # the end-effector part of q̇ was scaled down (s_ee < 1)
PSI_SCALED = 16  # the ψ part of q̇ was scaled down (s_ψ < 1)
PSI_UNDEFINED = 32  # ψ undefined at q: the ψ row is dropped (w_ψ = 0, λ = λ_max)

BAD_TARGET = -1  # returned instead of flags: T_d is not a rigid transform
RIGID_TOL = 1e-9  # as k1207.ik.RIGID_TOL: max |R_dᵀR_d − I| and |bottom row − (0, 0, 0, 1)|

# layout of the output vector one call fills: q̇ (7), then the info entries
I_SIGMA, I_LAMBDA2, I_WPSI, I_SEE, I_SPSI, I_POS, I_ROT, I_PSI, INFO_SIZE = 0, 1, 2, 3, 4, 5, 6, 7, 8
OUT_SIZE = 7 + INFO_SIZE
# layout of the parameter vector (pack)
P_GAIN, P_QMIN, P_QMAX, P_VMAX, P_EPS, P_LAMBDA, PRM_SIZE = 0, 7, 14, 21, 28, 29, 30

_JACOBI_TOL = 1e-15  # relative off-orthogonality at which a column pair counts as converged
_JACOBI_SWEEPS = 30


@_inline
def log3(R, out):
    """Rotation vector φ = log(R) (‖φ‖ ≤ π) of a rotation matrix into out (3,); accurate near 0 and π."""
    ax = 0.5 * (R[2, 1] - R[1, 2])
    ay = 0.5 * (R[0, 2] - R[2, 0])
    az = 0.5 * (R[1, 0] - R[0, 1])
    s = np.sqrt(ax * ax + ay * ay + az * az)  # sin θ
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)  # cos θ
    theta = np.arctan2(s, c)
    if c > -0.9:  # θ < 154°: φ = θ/sin θ · axial(R), the ratio by its series near 0
        f = 1.0 + theta * theta / 6.0 + 7.0 * theta**4 / 360.0 if theta < 1e-4 else theta / s
        out[0], out[1], out[2] = f * ax, f * ay, f * az
        return
    # near π: u uᵀ = ((R + Rᵀ)/2 − c I) / (1 − c); the largest diagonal gives u, axial(R) its sign
    d0, d1, d2 = R[0, 0] - c, R[1, 1] - c, R[2, 2] - c
    k = 1.0 - c
    if d0 >= d1 and d0 >= d2:
        ux = np.sqrt(max(d0 / k, 0.0))
        uy = 0.5 * (R[0, 1] + R[1, 0]) / (k * ux)
        uz = 0.5 * (R[0, 2] + R[2, 0]) / (k * ux)
    elif d1 >= d2:
        uy = np.sqrt(max(d1 / k, 0.0))
        ux = 0.5 * (R[0, 1] + R[1, 0]) / (k * uy)
        uz = 0.5 * (R[1, 2] + R[2, 1]) / (k * uy)
    else:
        uz = np.sqrt(max(d2 / k, 0.0))
        ux = 0.5 * (R[0, 2] + R[2, 0]) / (k * uz)
        uy = 0.5 * (R[1, 2] + R[2, 1]) / (k * uz)
    if ux * ax + uy * ay + uz * az < 0.0:
        ux, uy, uz = -ux, -uy, -uz
    n = np.sqrt(ux * ux + uy * uy + uz * uz)
    out[0], out[1], out[2] = theta * ux / n, theta * uy / n, theta * uz / n


@_inline
def rigid_ok(T):
    """T (4, 4) is finite with bottom row (0, 0, 0, 1) and an orthonormal rotation (det +1), within RIGID_TOL."""
    for j in range(4):
        for i in range(4):
            if not abs(T[i, j]) < np.inf:
                return False
    if (
        abs(T[3, 0]) > RIGID_TOL
        or abs(T[3, 1]) > RIGID_TOL
        or abs(T[3, 2]) > RIGID_TOL
        or abs(T[3, 3] - 1.0) > RIGID_TOL
    ):
        return False
    for i in range(3):
        for j in range(3):
            acc = T[0, i] * T[0, j] + T[1, i] * T[1, j] + T[2, i] * T[2, j]
            if abs(acc - (1.0 if i == j else 0.0)) > RIGID_TOL:
                return False
    det = (
        T[0, 0] * (T[1, 1] * T[2, 2] - T[1, 2] * T[2, 1])
        - T[0, 1] * (T[1, 0] * T[2, 2] - T[1, 2] * T[2, 0])
        + T[0, 2] * (T[1, 0] * T[2, 1] - T[1, 1] * T[2, 0])
    )
    return abs(det - 1.0) <= RIGID_TOL


@_inline
def _wrap(a):
    """a wrapped into (−π, π]."""
    w = a - 2.0 * np.pi * np.floor((a + np.pi) / (2.0 * np.pi))  # [−π, π)
    if w <= -np.pi:
        w += 2.0 * np.pi
    return w


@_inline
def task_error(T, psi, Td, psi_d, M, e):
    """e = [log(R_d Rᵀ); p_d − p; wrap(ψ_d − ψ)] into e (7,), the definition of :func:`k1207.ik.task_error`.

    M (3, 3) is scratch. ψ NaN (undefined) gives a NaN last entry.
    """
    for i in range(3):
        for j in range(3):
            M[i, j] = Td[i, 0] * T[j, 0] + Td[i, 1] * T[j, 1] + Td[i, 2] * T[j, 2]  # R_d Rᵀ
    log3(M, e)
    for i in range(3):
        e[3 + i] = Td[i, 3] - T[i, 3]
    e[6] = _wrap(psi_d - psi)


@_inline
def jacobi_svd(A, V, B, sigma):
    """One-sided Jacobi SVD of A (7, 7): A V = B with orthogonal columns, σ_k = ‖B[:, k]‖ into sigma.

    V holds the starting guess (the previous call's V, or I) and is updated in place. Returns the
    number of sweeps.
    """
    n = A.shape[0]
    for i in range(n):
        for j in range(n):
            acc = 0.0
            for k in range(n):
                acc += A[i, k] * V[k, j]
            B[i, j] = acc
    sweeps = 0
    for sweeps in range(1, _JACOBI_SWEEPS + 1):
        rotated = False
        for p in range(n - 1):
            for r in range(p + 1, n):
                alpha, beta, gamma = 0.0, 0.0, 0.0
                for k in range(n):
                    bp, br = B[k, p], B[k, r]
                    alpha += bp * bp
                    beta += br * br
                    gamma += bp * br
                if abs(gamma) <= _JACOBI_TOL * np.sqrt(alpha * beta) or gamma == 0.0:
                    continue
                rotated = True
                zeta = (beta - alpha) / (2.0 * gamma)
                t = (1.0 if zeta >= 0.0 else -1.0) / (abs(zeta) + np.sqrt(1.0 + zeta * zeta))
                c = 1.0 / np.sqrt(1.0 + t * t)
                s = c * t
                for k in range(n):
                    bp, br = B[k, p], B[k, r]
                    B[k, p], B[k, r] = c * bp - s * br, s * bp + c * br
                    vp, vr = V[k, p], V[k, r]
                    V[k, p], V[k, r] = c * vp - s * vr, s * vp + c * vr
        if not rotated:
            break
    for k in range(n):
        acc = 0.0
        for i in range(n):
            acc += B[i, k] * B[i, k]
        sigma[k] = np.sqrt(acc)
    return sweeps


@_inline
def _cholesky_solve2(M, b1, b2):
    """Solve M x = b for the two right-hand sides b1, b2 (7,) in place; M (7, 7) SPD is overwritten by L."""
    n = M.shape[0]
    for j in range(n):
        d = M[j, j]
        for k in range(j):
            d -= M[j, k] * M[j, k]
        d = np.sqrt(d)
        M[j, j] = d
        for i in range(j + 1, n):
            acc = M[i, j]
            for k in range(j):
                acc -= M[i, k] * M[j, k]
            M[i, j] = acc / d
    for b in (b1, b2):
        for i in range(n):  # L y = b
            acc = b[i]
            for k in range(i):
                acc -= M[i, k] * b[k]
            b[i] = acc / M[i, i]
        for i in range(n - 1, -1, -1):  # Lᵀ x = y
            acc = b[i]
            for k in range(i + 1, n):
                acc -= M[k, i] * b[k]
            b[i] = acc / M[i, i]


@_inline
def _fit(base, u, lo, hi):
    """Largest s ∈ [0, 1] with lo ≤ base + s u ≤ hi (bounds with lo ≤ base ≤ hi), and the binding joint (−1 if none)."""
    s = 1.0
    joint = -1
    for i in range(u.shape[0]):
        v = base[i] + u[i]
        if v > hi[i] and u[i] > 0.0:
            c = (hi[i] - base[i]) / u[i]
        elif v < lo[i] and u[i] < 0.0:
            c = (lo[i] - base[i]) / u[i]
        else:
            continue
        if c < s:
            s = c
            joint = i
    return max(s, 0.0), joint


@_inline
def control_law(q, T, psi, JA, Td, psi_d, twist_d, psidot_d, dt, prm, V, W, out):
    """Joint rates q̇ into qdot (7,) for one step; returns the step flags (bits DAMPED … PSI_UNDEFINED).

    q, T = 0T_ee(q), psi = ψ(q) (NaN if undefined), JA = J^A(q) rows [ω; v; ψ̇] (7, 7; NaN last row
    if ψ is undefined); Td (4, 4), psi_d, twist_d (6,) = [ω_d; v_d], psidot_d: the desired task and
    its feedforward; prm (PRM_SIZE,) from :func:`pack`: gain K [1/s], q_min, q_max, v_max, ε, λ_max;
    V (7, 7): the Jacobi warm start (updated); W (SCRATCH_SIZE,): scratch. out (OUT_SIZE,) gets
    q̇ (7) then σ_min(J^A), λ², w_ψ, s_ee, s_ψ and the errors ‖p_d − p‖ [m], ‖log(R_d Rᵀ)‖ [rad],
    |wrap(ψ_d − ψ)| [rad] at q.
    """
    gain = prm[P_GAIN : P_GAIN + 7]
    q_lo = prm[P_QMIN : P_QMIN + 7]
    q_hi = prm[P_QMAX : P_QMAX + 7]
    v_max = prm[P_VMAX : P_VMAX + 7]
    epsilon, lambda_max = prm[P_EPS], prm[P_LAMBDA]
    qdot = out[0:7]
    info = out[7:OUT_SIZE]
    e = W[0:7]
    A = W[7:56].reshape((7, 7))
    B = W[56:105].reshape((7, 7))
    sig = W[105:112]
    u_ee = W[112:119]
    u_psi = W[119:126]
    lo = W[126:133]
    hi = W[133:140]
    M3 = W[140:149].reshape((3, 3))
    task_error(T, psi, Td, psi_d, M3, e)
    flags = 0
    defined = psi == psi
    for i in range(7):
        for j in range(7):
            A[i, j] = JA[i, j]
    if not defined:
        flags |= PSI_UNDEFINED
        for j in range(7):
            A[6, j] = 0.0
        e[6] = 0.0
    jacobi_svd(A, V, B, sig)
    smin = sig[0]
    for k in range(1, 7):
        if sig[k] < smin:
            smin = sig[k]
    # ẋ_r = ẋ_d + K e, split into the end-effector rows and the ψ row
    x_psi = psidot_d + gain[6] * e[6] if defined else 0.0
    if defined and smin >= epsilon:
        lam2, w_psi = 0.0, 1.0
        # q̇ = J^A⁻¹ ẋ_r = V Σ⁻² Bᵀ ẋ_r (B = J^A V = U Σ)
        for i in range(7):
            u_ee[i] = 0.0
            u_psi[i] = 0.0
        for k in range(7):
            c_ee = 0.0
            for i in range(6):
                c_ee += B[i, k] * (twist_d[i] + gain[i] * e[i])
            c_ee /= sig[k] * sig[k]
            c_psi = B[6, k] * x_psi / (sig[k] * sig[k])
            for i in range(7):
                u_ee[i] += V[i, k] * c_ee
                u_psi[i] += V[i, k] * c_psi
    else:
        flags |= DAMPED
        rho = smin / epsilon if defined else 0.0
        w_psi = rho * rho  # Seraji–Colbaugh task weight of the ψ row
        lam2 = lambda_max * lambda_max * (1.0 - rho * rho)  # Nakamura–Maciejewski schedule
        M = B  # reuse: M = J^Aᵀ W_e J^A + λ² I
        for i in range(7):
            for j in range(i, 7):
                acc = 0.0
                for k in range(6):
                    acc += A[k, i] * A[k, j]
                acc += w_psi * A[6, i] * A[6, j]
                M[i, j] = acc
                M[j, i] = acc
            M[i, i] += lam2
        for i in range(7):  # right-hand sides J^Aᵀ W_e ẋ_r, end-effector rows and ψ row
            acc = 0.0
            for k in range(6):
                acc += A[k, i] * (twist_d[k] + gain[k] * e[k])
            u_ee[i] = acc
            u_psi[i] = w_psi * A[6, i] * x_psi
        _cholesky_solve2(M, u_ee, u_psi)
    # limits as rate bounds; remember which kind binds
    for i in range(7):
        vp = (q_hi[i] - q[i]) / dt
        vm = (q_lo[i] - q[i]) / dt
        hi[i] = min(v_max[i], vp)
        lo[i] = max(-v_max[i], vm)
    zero = W[149:156]
    for i in range(7):
        zero[i] = 0.0
    s_ee, j_ee = _fit(zero, u_ee, lo, hi)
    for i in range(7):
        u_ee[i] *= s_ee
    s_psi, j_psi = _fit(u_ee, u_psi, lo, hi)
    for i in range(7):
        qdot[i] = u_ee[i] + s_psi * u_psi[i]
        if qdot[i] > hi[i]:  # only when q is already outside its position limits (or by rounding)
            qdot[i] = hi[i]
        elif qdot[i] < lo[i]:
            qdot[i] = lo[i]
    if s_ee < 1.0:
        flags |= EE_SCALED
    if s_psi < 1.0:
        flags |= PSI_SCALED
    for j in (j_ee, j_psi):
        if j >= 0:
            if abs(qdot[j]) >= v_max[j] * (1.0 - 1e-12):
                flags |= VELOCITY_LIMIT
            else:
                flags |= POSITION_LIMIT
    info[I_SIGMA] = smin if defined else np.nan
    info[I_LAMBDA2] = lam2
    info[I_WPSI] = w_psi
    info[I_SEE] = s_ee
    info[I_SPSI] = s_psi
    info[I_POS] = np.sqrt(e[3] * e[3] + e[4] * e[4] + e[5] * e[5])
    info[I_ROT] = np.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
    info[I_PSI] = abs(e[6]) if defined else np.nan
    return flags


SCRATCH_SIZE = 160


@_jit
def law1(q, T, psi, JA, Td, psi_d, twist_d, psidot_d, dt, prm, V, out):
    """:func:`control_law` as one compiled call (its own scratch), for arms evaluated outside numba.

    Returns the flags, or BAD_TARGET (−1) if Td is not a rigid transform within RIGID_TOL.
    """
    if not rigid_ok(Td):
        return BAD_TARGET
    W = np.empty(SCRATCH_SIZE)
    return control_law(q, T, psi, JA, Td, psi_d, twist_d, psidot_d, dt, prm, V, W, out)


def pack(gain, q_min, q_max, v_max, epsilon, lambda_max):
    """The parameter vector of :func:`control_law` (PRM_SIZE,)."""
    prm = np.empty(PRM_SIZE)
    prm[P_GAIN : P_GAIN + 7] = gain
    prm[P_QMIN : P_QMIN + 7] = q_min
    prm[P_QMAX : P_QMAX + 7] = q_max
    prm[P_VMAX : P_VMAX + 7] = v_max
    prm[P_EPS], prm[P_LAMBDA] = epsilon, lambda_max
    return prm


@_jit
def _log3_array(R, out):
    """log3 of every R (N, 3, 3) into out (N, 3); for the tests."""
    for n in range(R.shape[0]):
        log3(R[n], out[n])


@_jit
def _svd_array(A, sigma):
    """σ of every A (N, 7, 7) by the Jacobi SVD from V = I into sigma (N, 7); for the tests."""
    V, B = np.empty((7, 7)), np.empty((7, 7))
    for n in range(A.shape[0]):
        V[:] = 0.0
        for i in range(7):
            V[i, i] = 1.0
        jacobi_svd(A[n], V, B, sigma[n])
