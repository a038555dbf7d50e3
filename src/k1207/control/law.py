"""The control law of configuration control, compiled: task error, σ_min, prioritised damped least squares, limits.

One call maps (q, 0T_ee(q), ψ(q), J^A(q)) and the desired (T_d, ψ_d, twist_d, ψ̇_d) to joint rates q̇.
Every array is in the rows of J^A = [^0J_ee; J^ψ]: [ω; v; ψ̇] (ω, v of O_ee in F_0; Pinocchio's
order is [v; ω]).

Configuration control (Seraji 1989) with feedback: ẋ_r = ẋ_d + K e, e = [log(R_d Rᵀ); p_d − p;
wrap(ψ_d − ψ)] (the task error of :func:`k1207.ik.task_error`), and q̇ = J^A⁻¹ ẋ_r away from
singularities. The solution is computed in the task-priority form (Nakamura, Hanafusa and
Yoshikawa, "Task-priority based redundancy control of robot manipulators", IJRR 6(2), 1987,
eq. 19) with damped least squares at both levels (Nakamura and Hanafusa 1986)::

    q̇_ee = J_ee^# ẋ_r,ee,            J_ee^# = J_eeᵀ (J_ee J_eeᵀ + λ_ee² I)⁻¹
    r    = J^ψ (I − J_ee^# J_ee)       (the ψ row in the null space of J^ee; ‖r‖ = |J^ψ n| at full rank)
    q̇_ψ  = rᵀ (ẋ_r,ψ − J^ψ q̇_ee) / (r rᵀ + λ_ψ²)
    q̇    = q̇_ee + q̇_ψ

With λ_ee = λ_ψ = 0 and J^A regular this is exactly J^A⁻¹ ẋ_r (the unique q̇ meeting both rows).
It is the limit of Seraji and Colbaugh's weighted damped least squares, q̇ = (J^Aᵀ W_e J^A +
W_v)⁻¹ J^Aᵀ W_e ẋ_r ("Improved configuration control for redundant robots", J. Robotic Systems
7(6), 1990), when the end-effector weights in W_e dominate the ψ weight: the end-effector task is
kept and, near an algorithmic singularity (a fold of ψ: r → 0 with J^ee of full rank), only the
ψ task gives way. The damping follows the schedule of Nakamura and Hanafusa / Maciejewski and
Klein, λ² = λ_max² (1 − (σ/ε)²) for σ < ε, else 0: λ_ψ on σ = σ_min(J^A), λ_ee on σ_min(J^ee).
Both are continuous at σ = ε, where the law is the exact inverse. λ_ψ² also carries μ, adapted
by the trust-region rule of Levenberg–Marquardt (Moré 1978) applied to the motion that happened
since the last call: ×4 when J^ψ(q_prev)(q − q_prev) failed to predict the change of ψ
(actual/predicted < 1/4), ×½ when it held (> 3/4), ×0.998 when the motion was too small to
judge. (Judging the measured motion, not the commanded one, keeps a lagging plant from
triggering it.) Without it a step can jump across a fold every period (ψ is
not linear over one step there) and the rates chatter at their limits.

Limits: the bounds lo ≤ q̇ ≤ hi combine the velocity limits and the position limits seen as rate
bounds (q_min − q)/dt, (q_max − q)/dt. q̇_ee is scaled by the largest s_ee ∈ [0, 1] that fits
(uniform scaling of the end-effector task: it keeps its direction and falls behind), then q̇_ψ
(computed from the scaled q̇_ee) by the largest s_ψ ∈ [0, 1] that still fits, so the ψ task
gives way first. A final clamp only acts when q is already outside its position limits.

σ_min(J^A) and the SVD of J^eeᵀ come from one-sided Jacobi SVDs (Hestenes) warm-started with the
right singular vectors of the previous call: one or two sweeps along a trajectory.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..angles import wrap_angle
from ..kernels import BAD_Q as K_BAD_Q
from ..kernels import task_jacobian

__all__ = [
    "BAD_INPUT",
    "BAD_Q",
    "BAD_TARGET",
    "DAMPED",
    "EE_SCALED",
    "INFO_SIZE",
    "OUT_SIZE",
    "PRM_SIZE",
    "STATE_SIZE",
    "POSITION_LIMIT",
    "PSI_SCALED",
    "PSI_UNDEFINED",
    "VELOCITY_LIMIT",
    "control_law",
    "initial_state",
    "law1",
    "log3",
    "pack",
    "rigid_ok",
    "step1",
    "track1",
    "task_error",
]

_jit = njit(cache=True, nogil=True, error_model="numpy")
_inline = njit(cache=True, nogil=True, error_model="numpy", inline="always")

# step flags (bits)
DAMPED = 1  # σ_min(J^A) or σ_min(J^ee) < ε: λ_ψ or λ_ee > 0
VELOCITY_LIMIT = 2  # a velocity limit bounded q̇
POSITION_LIMIT = 4  # a position limit (as a rate bound) bounded q̇
EE_SCALED = 8  # the end-effector part of q̇ was scaled down (s_ee < 1)
PSI_SCALED = 16  # the ψ part of q̇ was scaled down (s_ψ < 1)
PSI_UNDEFINED = 32  # ψ undefined at q: the ψ row is dropped, only the end-effector task runs

BAD_TARGET = -1  # returned instead of flags: T_d is not a rigid transform
RIGID_TOL = 1e-9  # as k1207.ik.RIGID_TOL: max |R_dᵀR_d − I| and |bottom row − (0, 0, 0, 1)|

# layout of the output vector one call fills: q̇ (7), then the info entries
I_SIGMA, I_SIGMA_EE, I_LAMBDA_PSI, I_LAMBDA_EE, I_GAIN, I_SEE, I_SPSI, I_POS, I_ROT, I_PSI = range(10)
INFO_SIZE = 10
OUT_SIZE = 7 + INFO_SIZE
# layout of the parameter vector (pack)
P_GAIN, P_QMIN, P_QMAX, P_VMAX, P_EPS, P_LAMBDA, PRM_SIZE = 0, 7, 14, 21, 28, 29, 30

_PRED_MIN = 1e-9  # rad: predicted ψ changes below this say nothing about the linear model
_MU_MIN = 1e-8  # first value of μ, and below which it drops to 0
_MU_RELAX = 0.998  # factor on μ per step whose predicted ψ change is below _PRED_MIN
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
    e[6] = wrap_angle(psi_d - psi)


@_inline
def jacobi_svd(A, V, B, sigma):
    """One-sided Jacobi SVD of A (m, n): A V = B with orthogonal columns, σ_k = ‖B[:, k]‖ into sigma (n,).

    V (n, n) holds the starting guess (the previous call's V, or I) and is updated in place.
    Returns the number of sweeps.
    """
    m, n = A.shape
    for i in range(m):
        for j in range(n):
            acc = 0.0
            for k in range(n):
                acc += A[i, k] * V[k, j]
            B[i, j] = acc
    sweeps = 0
    while sweeps < _JACOBI_SWEEPS:
        sweeps += 1
        rotated = False
        for p in range(n - 1):
            for r in range(p + 1, n):
                alpha, beta, gamma = 0.0, 0.0, 0.0
                for k in range(m):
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
                for k in range(m):
                    bp, br = B[k, p], B[k, r]
                    B[k, p], B[k, r] = c * bp - s * br, s * bp + c * br
                for k in range(n):
                    vp, vr = V[k, p], V[k, r]
                    V[k, p], V[k, r] = c * vp - s * vr, s * vp + c * vr
        if not rotated:
            break
    for k in range(n):
        acc = 0.0
        for i in range(m):
            acc += B[i, k] * B[i, k]
        sigma[k] = np.sqrt(acc)
    return sweeps


@_inline
def _schedule(sigma, epsilon, lambda_max):
    """λ² = λ_max² (1 − (σ/ε)²) for σ < ε, else 0 (Nakamura–Hanafusa / Maciejewski–Klein)."""
    if sigma >= epsilon:
        return 0.0
    rho = sigma / epsilon
    return lambda_max * lambda_max * (1.0 - rho * rho)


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


@_jit  # not inlined: law1, step1 and track1 call one compiled copy (compiles in a third of the time)
def control_law(q, T, psi, JA, Td, psi_d, twist_d, psidot_d, dt, prm, state, W, out):
    """Joint rates q̇ for one step into out[:7]; returns the step flags (bits DAMPED … PSI_UNDEFINED).

    q, T = 0T_ee(q), psi = ψ(q) (NaN if undefined), JA = J^A(q) rows [ω; v; ψ̇] (7, 7; NaN last row
    if ψ is undefined); Td (4, 4), psi_d, twist_d (6,) = [ω_d; v_d], psidot_d: the desired task and
    its feedforward; prm (PRM_SIZE,) from :func:`pack`: gain K [1/s], q_min, q_max, v_max, ε, λ_max;
    state (STATE_SIZE,): the Jacobi warm starts (updated); W (SCRATCH_SIZE,): scratch. out[7:] gets
    the info entries I_SIGMA … I_PSI: σ_min(J^A), σ_min(J^ee), λ_ψ², λ_ee², ‖r‖, s_ee, s_ψ and the
    errors ‖p_d − p‖ [m], ‖log(R_d Rᵀ)‖ [rad], |wrap(ψ_d − ψ)| [rad] at q.
    """
    gain = prm[P_GAIN : P_GAIN + 7]
    q_lo = prm[P_QMIN : P_QMIN + 7]
    q_hi = prm[P_QMAX : P_QMAX + 7]
    v_max = prm[P_VMAX : P_VMAX + 7]
    epsilon, lambda_max = prm[P_EPS], prm[P_LAMBDA]
    qdot = out[0:7]
    info = out[7:OUT_SIZE]
    VA = state[0:49].reshape((7, 7))
    VE = state[49:85].reshape((6, 6))
    e = W[0:7]
    B = W[7:56].reshape((7, 7))
    sig = W[56:63]
    C = W[63:105].reshape((7, 6))  # J^eeᵀ
    BE = W[105:147].reshape((7, 6))
    r = W[147:154]
    u_ee = W[154:161]
    lo = W[161:168]
    hi = W[168:175]
    M3 = W[175:184].reshape((3, 3))
    zero = W[184:191]
    x_ee = W[191:197]
    task_error(T, psi, Td, psi_d, M3, e)
    flags = 0
    defined = psi == psi
    smin = np.nan
    if defined:
        jacobi_svd(JA, VA, B, sig)
        smin = sig[0]
        for k in range(1, 7):
            smin = min(smin, sig[k])
    else:
        flags |= PSI_UNDEFINED
    for i in range(7):
        for j in range(6):
            C[i, j] = JA[j, i]
    jacobi_svd(C, VE, BE, sig)  # J^eeᵀ VE = BE, so J^ee = VE BEᵀ and J^ee J^eeᵀ = VE Σ² VEᵀ
    smin_ee = sig[0]
    for k in range(1, 6):
        smin_ee = min(smin_ee, sig[k])
    lam_ee = _schedule(smin_ee, epsilon, lambda_max)
    # trust-region adaptation of the ψ damping (Levenberg–Marquardt, the rule of Moré 1978): compare
    # the ψ change that J^ψ(q_prev) predicts for the motion since the last call with the change that
    # happened. Near a fold ψ is not linear over one step and a step can jump across it (chattering):
    # μ grows by 4 while the prediction fails (ratio < 1/4) and halves while it holds (ratio > 3/4).
    mu = state[S_MU]
    pred = 0.0  # J^ψ(q_prev) (q − q_prev): the change of ψ the linear model predicts for the motion made
    for i in range(7):
        pred += state[S_J + i] * (q[i] - state[S_Q + i])
    if defined and state[S_PSI] == state[S_PSI] and abs(pred) > _PRED_MIN:
        ratio = wrap_angle(psi - state[S_PSI]) / pred
        if ratio < 0.25:
            mu = max(4.0 * mu, _MU_MIN)
        elif ratio > 0.75:
            mu = 0.5 * mu if mu > _MU_MIN else 0.0
    elif mu > 0.0:  # a step too small to judge: relax slowly, so that μ cannot freeze ψ at a fold
        mu = _MU_RELAX * mu if mu > _MU_MIN else 0.0
    state[S_MU] = mu
    lam_psi = _schedule(smin, epsilon, lambda_max) + mu if defined else 0.0
    if lam_ee > 0.0 or lam_psi > 0.0:
        flags |= DAMPED
    for i in range(6):
        x_ee[i] = twist_d[i] + gain[i] * e[i]  # ẋ_r, end-effector rows
    x_psi = psidot_d + gain[6] * e[6] if defined else 0.0
    # q̇_ee = J_ee^# ẋ_r,ee = Σ_k BE_k (VE_kᵀ ẋ) / (σ_k² + λ_ee²); r = J^ψ − Σ_k (J^ψ·BE_k) BE_k / (σ_k² + λ_ee²)
    for i in range(7):
        u_ee[i] = 0.0
        r[i] = JA[6, i] if defined else 0.0
    for k in range(6):
        d = sig[k] * sig[k] + lam_ee
        if d == 0.0:
            continue
        c_ee = 0.0
        for i in range(6):
            c_ee += VE[i, k] * x_ee[i]
        c_r = 0.0
        if defined:
            for i in range(7):
                c_r += JA[6, i] * BE[i, k]
        c_ee /= d
        c_r /= d
        for i in range(7):
            u_ee[i] += BE[i, k] * c_ee
            if defined:
                r[i] -= BE[i, k] * c_r
    r2 = 0.0
    for i in range(7):
        r2 += r[i] * r[i]
    # limits as rate bounds
    for i in range(7):
        hi[i] = min(v_max[i], (q_hi[i] - q[i]) / dt)
        lo[i] = max(-v_max[i], (q_lo[i] - q[i]) / dt)
        zero[i] = 0.0
    s_ee, j_ee = _fit(zero, u_ee, lo, hi)
    for i in range(7):
        u_ee[i] *= s_ee
    # q̇_ψ = rᵀ (ẋ_r,ψ − J^ψ q̇_ee) / (r rᵀ + λ_ψ²), from the scaled q̇_ee
    u_psi = W[197:204]
    f = 0.0
    if defined and r2 + lam_psi > 0.0:
        acc = x_psi
        for i in range(7):
            acc -= JA[6, i] * u_ee[i]
        f = acc / (r2 + lam_psi)
    for i in range(7):
        u_psi[i] = r[i] * f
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
    state[S_PSI] = psi
    for i in range(7):
        state[S_Q + i] = q[i]
        state[S_J + i] = JA[6, i] if defined else 0.0
    for j in (j_ee, j_psi):
        if j >= 0:
            if abs(qdot[j]) >= v_max[j] * (1.0 - 1e-12):
                flags |= VELOCITY_LIMIT
            else:
                flags |= POSITION_LIMIT
    info[I_SIGMA] = smin
    info[I_SIGMA_EE] = smin_ee
    info[I_LAMBDA_PSI] = lam_psi
    info[I_LAMBDA_EE] = lam_ee
    info[I_GAIN] = np.sqrt(r2) if defined else np.nan
    info[I_SEE] = s_ee
    info[I_SPSI] = s_psi
    info[I_POS] = np.sqrt(e[3] * e[3] + e[4] * e[4] + e[5] * e[5])
    info[I_ROT] = np.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
    info[I_PSI] = abs(e[6]) if defined else np.nan
    return flags


SCRATCH_SIZE = 204
# state: Jacobi warm starts V of J^A (7, 7) and of J^eeᵀ (6, 6), then the last call's ψ, μ (the
# adaptive part of λ_ψ²), q and J^ψ
S_PSI, S_MU, S_Q, S_J, STATE_SIZE = 85, 86, 87, 94, 101


@_jit
def law1(q, T, psi, JA, Td, psi_d, twist_d, psidot_d, dt, prm, state, out):
    """:func:`control_law` as one compiled call (its own scratch), for arms evaluated outside numba.

    Returns the flags, or BAD_TARGET (−1) if Td is not a rigid transform within RIGID_TOL.
    """
    if not rigid_ok(Td):
        return BAD_TARGET
    W = np.empty(SCRATCH_SIZE)
    return control_law(q, T, psi, JA, Td, psi_d, twist_d, psidot_d, dt, prm, state, W, out)


def initial_state():
    """The warm start of a fresh controller: both V = I."""
    state = np.empty(STATE_SIZE)
    state[0:49] = np.eye(7).reshape(-1)
    state[49:85] = np.eye(6).reshape(-1)
    state[S_PSI], state[S_MU] = np.nan, 0.0
    state[S_Q : S_Q + 7] = 0.0
    state[S_J : S_J + 7] = 0.0
    return state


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
    """σ of every A (N, m, k) by the Jacobi SVD from V = I into sigma (N, k); for the tests."""
    k = A.shape[2]
    V, B = np.empty((k, k)), np.empty((A.shape[1], k))
    for n in range(A.shape[0]):
        V[:] = 0.0
        for i in range(k):
            V[i, i] = 1.0
        jacobi_svd(A[n], V, B, sigma[n])


# -- fused with the kinematics: one compiled call per step, one per trajectory -------------------

BAD_Q = -2  # returned instead of flags: q is not 7 finite numbers
BAD_INPUT = -3  # returned instead of flags: twist_d not 6 finite numbers, ψ_d or ψ̇_d not finite, dt ≤ 0
_KIN = 16 + 49  # scratch for 0T_ee (4, 4) and J^A (7, 7)


@_inline
def _step_into(chain, sew, q, Td, psi_d, twist_d, psidot_d, dt, prm, state, W, out):
    """k1207.kernels.task_jacobian at q, then :func:`control_law`; returns (flags or BAD_Q, ψ(q))."""
    T = W[SCRATCH_SIZE : SCRATCH_SIZE + 16].reshape((4, 4))
    JA = W[SCRATCH_SIZE + 16 : SCRATCH_SIZE + _KIN].reshape((7, 7))
    status, psi = task_jacobian(chain, sew, q, T, JA)
    if status == K_BAD_Q:
        return BAD_Q, psi
    return control_law(q, T, psi, JA, Td, psi_d, twist_d, psidot_d, dt, prm, state, W, out), psi


@_jit
def step1(chain, sew, q, Td, psi_d, twist_d, psidot_d, dt, prm, state, out):
    """One control step of a compiled arm (``arm.compiled.chain``, ``.sew``) as one call.

    Returns the flags, BAD_TARGET, BAD_Q or BAD_INPUT; out as in :func:`control_law`.
    """
    if not rigid_ok(Td):
        return BAD_TARGET
    if twist_d.shape[0] != 6 or not (abs(psi_d) < np.inf and abs(psidot_d) < np.inf and dt > 0.0):
        return BAD_INPUT
    for i in range(6):
        if not abs(twist_d[i]) < np.inf:
            return BAD_INPUT
    W = np.empty(SCRATCH_SIZE + _KIN)
    flags, _ = _step_into(chain, sew, q, Td, psi_d, twist_d, psidot_d, dt, prm, state, W, out)
    return flags


@_jit
def track1(chain, sew, q0, Td, psi_d, twist_d, psidot_d, dts, prm, state, Q, out, psi, flags):
    """The whole loop q[k+1] = q[k] + dt_k q̇[k] for a compiled arm; Td (N, 4, 4) already validated.

    Fills Q (N, 7), out (N, OUT_SIZE), psi (N,) = ψ(q[k]), flags (N,); returns −1, or the index of
    the first step whose q was bad (the rows from it on are not written).
    """
    W = np.empty(SCRATCH_SIZE + _KIN)
    q = q0.copy()
    for k in range(Td.shape[0]):
        for i in range(7):
            Q[k, i] = q[i]
        f, p = _step_into(chain, sew, q, Td[k], psi_d[k], twist_d[k], psidot_d[k], dts[k], prm, state, W, out[k])
        if f == BAD_Q:
            return k
        flags[k] = f
        psi[k] = p
        for i in range(7):
            q[i] += dts[k] * out[k, i]
    return -1
