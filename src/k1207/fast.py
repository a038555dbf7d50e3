"""Compiled (numba) kinematics for a modified-D-H 7R arm whose twists α are 0 or ±90°.

The kernels follow the paper's own recipe: the link iteration eq. (1) with every α a multiple of
90°, so ^0R_{i-1} Rot_x(α_{i-1}) is a permutation of the columns of ^0R_{i-1} with sign flips and
each link update costs two 3-vector blends (no 4×4 product); the Jacobian columns eq. (7), ψ
(eq. 6) and J^ψ (eq. 20) are read off the iteration. :mod:`k1207.elbow` and the Pinocchio backend
of :class:`k1207.arm.SEWArm` stay the readable references; tests compare every kernel with both.

Parameters travel in one float array (:func:`pack`) so a single call passes few arguments.
Single-call kernels return a status (0 ok, :data:`BAD_Q`, :data:`UNDEFINED`) and let the Python
wrapper raise; batch kernels write NaN into ψ and J^ψ rows where ψ is undefined.
"""

from __future__ import annotations

import logging

import numpy as np
from numba import njit
from numpy.typing import NDArray

from .elbow import ElbowTolerances

__all__ = ["BAD_Q", "OK", "UNDEFINED", "load", "pack"]

Array = NDArray[np.float64]

# error_model="numpy": a float division by zero gives inf/NaN (as in numpy), never an exception
_jit = njit(cache=True, error_model="numpy")
_inline = njit(cache=True, error_model="numpy", inline="always")
# batch kernels release the GIL, so callers may split a batch over threads
_jit_nogil = njit(cache=True, error_model="numpy", nogil=True)

OK, BAD_Q, UNDEFINED = 0, 1, 2

# layout of the parameter vector
_CODE, _A, _D, _V, _TOL, _SEW, _SIZE = 0, 7, 14, 21, 24, 26, 29


def pack(table: Array, vertical: Array, tolerances: ElbowTolerances, sew: tuple[int, int, int] = (1, 4, 7)) -> Array:
    """The parameter vector of the kernels from a (7, 3) D-H table (α_{i-1} [rad], a_{i-1}, d_i).

    Raises ``ValueError`` if an α is not 0 or ±90° (to 1e-12 rad) or ``sew`` is not three link
    indices 0 … 7.
    """
    table = np.asarray(table, dtype=np.float64)
    if table.shape != (7, 3) or not np.all(np.isfinite(table)):
        raise ValueError(f"D-H table must be a finite (7, 3) array, got shape {table.shape}")
    quarter = table[:, 0] / (np.pi / 2)
    code = np.round(quarter)
    if np.any(np.abs(quarter - code) > 1e-12) or np.any(np.abs(code) > 1):
        raise ValueError(f"fast kernels need every twist α in {{0, +90°, -90°}}, got {np.rad2deg(table[:, 0])} deg")
    if len(sew) != 3 or not all(0 <= int(k) <= 7 for k in sew):
        raise ValueError(f"sew must be three link indices 0…7, got {sew!r}")
    prm = np.zeros(_SIZE)
    prm[_CODE:_A] = code
    prm[_A:_D] = table[:, 1]
    prm[_D:_V] = table[:, 2]
    prm[_V:_TOL] = vertical
    prm[_TOL:_SEW] = tolerances.collinear, tolerances.vertical
    prm[_SEW:_SIZE] = sew
    return prm


# -- sin and cos together --------------------------------------------------------------------
# libm's sin and cos cost ~11 ns each here and dominated the kernels; one shared argument
# reduction (Cody–Waite, fdlibm's three-part π/2) and fdlibm's minimax polynomials on
# [−π/4, π/4] give both in a few ns, within a few ulp of libm (tested against numpy). Beyond
# |θ| = 2^19·π/2 the kernels fall back to libm.

_INV_PIO2 = 6.36619772367581382433e-01
_PIO2_1, _PIO2_2, _PIO2_3 = 1.57079632673412561417e00, 6.07710050630396597660e-11, 2.02226624871116645580e-21
_PIO2_3T = 8.47842766036889956997e-32
_REDUCE_MAX = 823549.6654  # 2^19 · π/2: n·_PIO2_k stays exact (33-bit constants, n < 2^20)
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11


@_inline
def _cos_sin_poly(x):
    """(cos x, sin x) for |x| < _REDUCE_MAX, branch-free so that loops over it vectorise."""
    n = np.rint(x * _INV_PIO2)
    r = ((x - n * _PIO2_1) - n * _PIO2_2) - n * _PIO2_3 - n * _PIO2_3T
    z = r * r
    w = z * z
    v = z * r
    sin_r = r + v * (_S1 + z * (_S2 + z * (_S3 + z * _S4) + z * w * (_S5 + z * _S6)))  # fdlibm k_sin
    poly = z * (_C1 + z * (_C2 + z * _C3)) + w * w * (_C4 + z * (_C5 + z * _C6))
    hz = 0.5 * z
    one_minus = 1.0 - hz
    cos_r = one_minus + (((1.0 - one_minus) - hz) + z * poly)  # fdlibm k_cos
    # quadrant k = n mod 4: (cos, sin) = (c, s), (−s, c), (−c, −s), (s, −c); selects and exact
    # sign flips instead of branches, which random angles would mispredict
    k = np.int64(n) & 3
    odd = (k & 1) == 1
    c = sin_r if odd else cos_r
    s = cos_r if odd else sin_r
    return c * (1.0 - 2.0 * (((k + 1) >> 1) & 1)), s * (1.0 - 2.0 * (k >> 1))


@_inline
def cos_sin(x):
    """(cos x, sin x) for finite x, within a few ulp of libm."""
    if abs(x) < _REDUCE_MAX:
        return _cos_sin_poly(x)
    return np.cos(x), np.sin(x)


@_inline
def _cos_sin_block(x, C, S):
    """C, S = cos x, sin x elementwise over flat arrays; the same bits as :func:`cos_sin`."""
    for k in range(x.shape[0]):
        C[k], S[k] = _cos_sin_poly(x[k])
    for k in range(x.shape[0]):
        if not abs(x[k]) < _REDUCE_MAX:
            C[k], S[k] = np.cos(x[k]), np.sin(x[k])


@_jit
def _cos_sin_array(x, out):
    """(cos, sin) of every element of x into out (n, 2), scalar path; for the tests."""
    for k in range(x.shape[0]):
        out[k, 0], out[k, 1] = cos_sin(x[k])


@_jit
def _cos_sin_vector(x, C, S):
    """Block path of the batch kernels; for the tests."""
    _cos_sin_block(x, C, S)


# -- per-configuration building blocks (inlined into every kernel) -------------------------------


@_inline
def _chain(prm, C, S, F):
    """Eq. (1) from cos θ_i = C[i-1], sin θ_i = S[i-1]: F[k] = (x̂_k, ŷ_k, ẑ_k, O_k) of ^0T_k in F_0."""
    _chain_from(prm, C, S, F, 0)


@_inline
def _chain_from(prm, C, S, F, base):
    """Eq. (1) from link ``base`` on: F[k] = frame k in F_base for k = base … 7 (F[base] = identity)."""
    for k in range(4):
        for j in range(3):
            F[base, k, j] = 0.0
    F[base, 0, 0] = 1.0
    F[base, 1, 1] = 1.0
    F[base, 2, 2] = 1.0
    for i in range(base + 1, 8):
        c, s = C[i - 1], S[i - 1]
        code = prm[_CODE + i - 1]
        a, d = prm[_A + i - 1], prm[_D + i - 1]
        for j in range(3):
            x, y, z, o = F[i - 1, 0, j], F[i - 1, 1, j], F[i - 1, 2, j], F[i - 1, 3, j]
            # columns 2, 3 of ^0R_{i-1} Rot_x(α_{i-1}): a permutation with a sign flip
            if code == 0.0:
                u, v = y, z
            elif code == 1.0:
                u, v = z, -y
            else:
                u, v = -z, y
            F[i, 0, j] = c * x + s * u  # Rot_z(θ_i)
            F[i, 1, j] = c * u - s * x
            F[i, 2, j] = v
            F[i, 3, j] = o + a * x + d * v  # Trans_x(a_{i-1}), Trans_z(d_i)


@_inline
def _scratch():
    """One allocation for a single call: frames F (8, 4, 3), cos/sin C, S (7,), eq. 20 rows G (6,)."""
    W = np.empty(116)
    return W[:96].reshape((8, 4, 3)), W[96:103], W[103:110], W[110:116]


@_inline
def _chain1(q, prm, F, C, S):
    """The chain for one q, checking its length and finiteness: False if q is bad."""
    if q.shape[0] != 7:
        return False
    for i in range(7):
        if q[i] - q[i] != 0.0:  # NaN or ±inf
            return False
        C[i], S[i] = cos_sin(q[i])
    _chain(prm, C, S, F)
    return True


@_inline
def _homogeneous(F, k, T):
    """^0T_k as a 4×4 matrix into T."""
    for j in range(3):
        for col in range(4):
            T[j, col] = F[k, col, j]
        T[3, j] = 0.0
    T[3, 3] = 1.0


@_inline
def _jacobian(F, a, r, J):
    """^rJ_a, rows [ω; v] (eq. 7): column i = [ẑ_i; ẑ_i × (O_a − O_i)], represented in F_r."""
    for i in range(1, 8):
        zx, zy, zz = F[i, 2, 0], F[i, 2, 1], F[i, 2, 2]
        px, py, pz = F[a, 3, 0] - F[i, 3, 0], F[a, 3, 1] - F[i, 3, 1], F[a, 3, 2] - F[i, 3, 2]
        vx, vy, vz = zy * pz - zz * py, zz * px - zx * pz, zx * py - zy * px
        if r == 0:
            J[0, i - 1], J[1, i - 1], J[2, i - 1] = zx, zy, zz
            J[3, i - 1], J[4, i - 1], J[5, i - 1] = vx, vy, vz
        else:
            for m in range(3):  # ^rR_0 = (^0R_r)ᵀ: rows are the axes of F_r
                ex, ey, ez = F[r, m, 0], F[r, m, 1], F[r, m, 2]
                J[m, i - 1] = ex * zx + ey * zy + ez * zz
                J[3 + m, i - 1] = ex * vx + ey * vy + ez * vz


@_inline
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@_inline
def _elbow(F, prm, G, rows):
    """ψ (eq. 6) and the margins as in :func:`k1207.elbow.elbow_geometry`; if ``rows``, G gets the vectors J^ψ needs.

    Returns (ψ, ‖p‖, ‖ŵ × V̂‖, ‖w‖, defined).
    """
    s, e_, w_ = int(prm[_SEW]), int(prm[_SEW + 1]), int(prm[_SEW + 2])
    Vx, Vy, Vz = prm[_V], prm[_V + 1], prm[_V + 2]
    wx, wy, wz = F[w_, 3, 0] - F[s, 3, 0], F[w_, 3, 1] - F[s, 3, 1], F[w_, 3, 2] - F[s, 3, 2]
    ex, ey, ez = F[e_, 3, 0] - F[s, 3, 0], F[e_, 3, 1] - F[s, 3, 1], F[e_, 3, 2] - F[s, 3, 2]
    w_norm = np.sqrt(wx * wx + wy * wy + wz * wz)
    hx, hy, hz = wx / w_norm, wy / w_norm, wz / w_norm  # ŵ
    we = hx * ex + hy * ey + hz * ez
    px, py, pz = ex - hx * we, ey - hy * we, ez - hz * we  # p = e − ŵ ŵᵀe
    gx, gy, gz = _cross(wx, wy, wz, Vx, Vy, Vz)
    lx, ly, lz = _cross(gx, gy, gz, wx, wy, wz)  # ℓ = (w × V̂) × w
    p_norm = np.sqrt(px * px + py * py + pz * pz)
    l_norm = np.sqrt(lx * lx + ly * ly + lz * lz)
    # W = S (‖w‖ within the collinear tolerance) leaves no line SW: reported as ℓ = 0, as k1207.elbow does
    vertical_margin = l_norm / (w_norm * w_norm) if w_norm > prm[_TOL] else 0.0
    cx, cy, cz = _cross(Vx, Vy, Vz, px, py, pz)
    psi = np.arctan2(hx * cx + hy * cy + hz * cz, Vx * px + Vy * py + Vz * pz)  # eq. 6
    if psi == -np.pi:
        psi = np.pi
    defined = not (p_norm <= prm[_TOL]) and not (w_norm <= prm[_TOL]) and not (vertical_margin <= prm[_TOL + 1])
    if not rows:
        return psi, p_norm, vertical_margin, w_norm, defined
    # row vectors of eq. 20: (ŵ × p̂)/‖p‖ and (V̂ᵀw/‖ℓ‖)(ŵ × ℓ̂) − (ŵᵀe/‖w‖)(ŵ × p̂)/‖p‖
    ax, ay, az = _cross(hx, hy, hz, px / p_norm, py / p_norm, pz / p_norm)
    ax, ay, az = ax / p_norm, ay / p_norm, az / p_norm
    bx, by, bz = _cross(hx, hy, hz, lx / l_norm, ly / l_norm, lz / l_norm)
    f = (Vx * wx + Vy * wy + Vz * wz) / l_norm
    g = we / w_norm
    G[0], G[1], G[2] = ax, ay, az
    G[3], G[4], G[5] = bx * f - ax * g, by * f - ay * g, bz * f - az * g
    return psi, p_norm, vertical_margin, w_norm, defined


@_inline
def _point_velocity(F, k, i):
    """Linear velocity of O_k per unit θ̇_i: ẑ_i × (O_k − O_i) for i ≤ k, else 0 (eqs. 17, 18)."""
    if i > k:
        return 0.0, 0.0, 0.0
    zx, zy, zz = F[i, 2, 0], F[i, 2, 1], F[i, 2, 2]
    px, py, pz = F[k, 3, 0] - F[i, 3, 0], F[k, 3, 1] - F[i, 3, 1], F[k, 3, 2] - F[i, 3, 2]
    return _cross(zx, zy, zz, px, py, pz)


@_inline
def _elbow_jacobian(F, prm, G, defined, out):
    """J^ψ (eq. 20) into out (7,), with E = J_E − J_S and W = J_W − J_S; NaN if ψ is undefined."""
    s, e_, w_ = int(prm[_SEW]), int(prm[_SEW + 1]), int(prm[_SEW + 2])
    for i in range(1, 8):
        if not defined:
            out[i - 1] = np.nan
            continue
        sx, sy, sz = _point_velocity(F, s, i)
        ex, ey, ez = _point_velocity(F, e_, i)
        wx, wy, wz = _point_velocity(F, w_, i)
        out[i - 1] = (
            G[0] * (ex - sx)
            + G[1] * (ey - sy)
            + G[2] * (ez - sz)
            + (G[3] * (wx - sx) + G[4] * (wy - sy) + G[5] * (wz - sz))
        )


# -- single-configuration kernels: status return, output passed in -----------------------------


@_jit
def _fk1(q, prm, out):
    F, C, S, _ = _scratch()
    if not _chain1(q, prm, F, C, S):
        return BAD_Q
    _homogeneous(F, 7, out)
    return OK


@_jit
def _links1(q, prm, out):
    F, C, S, _ = _scratch()
    if not _chain1(q, prm, F, C, S):
        return BAD_Q
    for k in range(8):
        _homogeneous(F, k, out[k])
    return OK


@_jit
def _jacobian1(q, prm, a, r, out):
    F, C, S, _ = _scratch()
    if not _chain1(q, prm, F, C, S):
        return BAD_Q
    _jacobian(F, a, r, out)
    return OK


@_jit
def _psi1(q, prm):
    """ψ, or NaN for a bad q or an undefined ψ (the wrapper tells which)."""
    F, C, S, G = _scratch()
    if not _chain1(q, prm, F, C, S):
        return np.nan
    psi, _, _, _, defined = _elbow(F, prm, G, False)
    return psi if defined else np.nan


@_jit
def _elbow_jacobian1(q, prm, out):
    F, C, S, G = _scratch()
    if not _chain1(q, prm, F, C, S):
        return BAD_Q
    _, _, _, _, defined = _elbow(F, prm, G, True)
    _elbow_jacobian(F, prm, G, defined, out)
    return OK if defined else UNDEFINED


@_jit
def _augmented1(q, prm, a, r, out):
    F, C, S, G = _scratch()
    if not _chain1(q, prm, F, C, S):
        return BAD_Q
    _jacobian(F, a, r, out)
    _, _, _, _, defined = _elbow(F, prm, G, True)
    _elbow_jacobian(F, prm, G, defined, out[6])
    return OK if defined else UNDEFINED


# -- batch kernel: q (N, 7) already validated, NaN where ψ is undefined ------------------------

FRAMES, END_EFFECTOR, JACOBIAN, ELBOW, ELBOW_JACOBIAN, AUGMENTED = 1, 2, 4, 8, 16, 32
_BLOCK = 1024  # rows whose cos/sin are computed together (vectorised), 114 KiB of scratch


@_jit_nogil
def _batch(Q, prm, a, r, what, frames, ee, jac, psi, margins, jpsi):
    """Row n of each output requested by the bits of ``what``; unrequested outputs may be empty.

    frames (N, 8, 4, 4); ee (N, 4, 4); jac (N, 6 or 7, 7) = ^rJ_a [ω; v], with J^ψ as row 6 if
    AUGMENTED; psi (N,), margins (N, 3) = (‖p‖, ‖ŵ × V̂‖, ‖w‖); jpsi (N, 7).
    """
    F = np.empty((8, 4, 3))
    G = np.empty(6)
    C = np.empty((_BLOCK, 7))
    S = np.empty((_BLOCK, 7))
    n_rows = Q.shape[0]
    rows = (what & (ELBOW_JACOBIAN | AUGMENTED)) != 0
    for start in range(0, n_rows, _BLOCK):
        stop = min(n_rows, start + _BLOCK)
        _cos_sin_block(Q[start:stop].reshape(-1), C.reshape(-1), S.reshape(-1))
        for n in range(start, stop):
            _chain(prm, C[n - start], S[n - start], F)
            if what & FRAMES:
                for k in range(8):
                    _homogeneous(F, k, frames[n, k])
            if what & END_EFFECTOR:
                _homogeneous(F, 7, ee[n])
            if what & (JACOBIAN | AUGMENTED):
                _jacobian(F, a, r, jac[n])
            if what & (ELBOW | ELBOW_JACOBIAN | AUGMENTED):
                value, p_norm, vertical_margin, w_norm, defined = _elbow(F, prm, G, rows)
                if what & ELBOW:
                    psi[n] = value if defined else np.nan
                    margins[n, 0], margins[n, 1], margins[n, 2] = p_norm, vertical_margin, w_norm
                if what & ELBOW_JACOBIAN:
                    _elbow_jacobian(F, prm, G, defined, jpsi[n])
                if what & AUGMENTED:
                    _elbow_jacobian(F, prm, G, defined, jac[n, 6])


# -- the 3J3 route (eqs. 8, 11-16), for the paper's claim; Table 1's twists only --------------

TABLE1_CODES = (0.0, -1.0, 1.0, -1.0, 1.0, -1.0, 1.0)  # α_{i-1} / 90° in Table 1


@_inline
def _j33(prm, C, S, J):
    """^3J_3 (eq. 12), rows [ω; v], from the closed forms; the Table 1 α pattern and lengths in prm.

    The printed eq. 12 has (a2 C2 + a1) S5 in row 4 of column 1; the tests show it is S3.
    """
    a1, a2, a3, a4, a5, a6 = prm[_A + 1], prm[_A + 2], prm[_A + 3], prm[_A + 4], prm[_A + 5], prm[_A + 6]
    d3, d5 = prm[_D + 2], prm[_D + 4]
    C2, C3, C4, C5, C6 = C[1], C[2], C[3], C[4], C[5]
    S2, S3, S4, S5, S6 = S[1], S[2], S[3], S[4], S[5]
    r = d3 * S2 + a2 * C2 + a1
    J[0, 0], J[1, 0], J[2, 0] = -S2 * C3, S2 * S3, C2
    J[3, 0], J[4, 0], J[5, 0] = d3 * S2 * S3 + (a2 * C2 + a1) * S3, r * C3, 0.0
    J[0, 1], J[1, 1], J[2, 1], J[3, 1], J[4, 1], J[5, 1] = S3, C3, 0.0, d3 * C3, -d3 * S3, -a2
    J[0, 2], J[1, 2], J[2, 2], J[3, 2], J[4, 2], J[5, 2] = 0.0, 0.0, 1.0, 0.0, 0.0, 0.0
    J[0, 3], J[1, 3], J[2, 3], J[3, 3], J[4, 3], J[5, 3] = 0.0, 1.0, 0.0, 0.0, 0.0, a3
    J[0, 4], J[1, 4], J[2, 4], J[3, 4], J[4, 4], J[5, 4] = S4, 0.0, C4, 0.0, -a3 * C4 - a4, 0.0
    J[0, 5], J[1, 5], J[2, 5] = -C4 * S5, C5, S4 * S5
    J[3, 5] = S4 * (a4 * C5 + a5) - d5 * C4 * C5
    J[4, 5] = -S5 * (a3 * S4 + d5)
    J[5, 5] = C4 * (a4 * C5 + a5) + C5 * (d5 * S4 + a3)
    J[0, 6], J[1, 6], J[2, 6] = C4 * C5 * S6 + S4 * C6, S5 * S6, C4 * C6 - S4 * C5 * S6
    J[3, 6] = S5 * (C4 * (a5 * C6 - d5 * S6 + a6) + a4 * S4 * S6)
    J[4, 6] = C5 * (S6 * (a3 * S4 + d5) - a6) - (a5 * C5 + a4 + a3 * C4) * C6
    J[5, 6] = S5 * ((a4 * C4 * S6 + a3 * S6) + S4 * (d5 * S6 - a5 * C6 - a6))


@_inline
def _j07_via_j33(prm, C, S, F, J33, J):
    """^0J_7 by the 3J3 route: eq. 12, then eq. 8 with ^3P_7 from links 4 … 7 in F_3, then ^0R_3 (eq. 15)."""
    _j33(prm, C, S, J33)
    _chain_from(prm, C, S, F, 3)  # F[7, 3] = ^3O_7
    px, py, pz = F[7, 3, 0], F[7, 3, 1], F[7, 3, 2]
    C1, C2, C3, S1, S2, S3 = C[0], C[1], C[2], S[0], S[1], S[2]
    R00, R01, R02 = C1 * C2 * C3 - S1 * S3, -C1 * C2 * S3 - S1 * C3, C1 * S2  # eq. 15
    R10, R11, R12 = C1 * S3 + S1 * C2 * C3, C1 * C3 - S1 * C2 * S3, S1 * S2
    R20, R21, R22 = -S2 * C3, S2 * S3, C2
    for i in range(7):
        wx, wy, wz = J33[0, i], J33[1, i], J33[2, i]
        cx, cy, cz = _cross(wx, wy, wz, px, py, pz)
        vx, vy, vz = J33[3, i] + cx, J33[4, i] + cy, J33[5, i] + cz  # v_7 = v_3 + ω × (O_7 − O_3)
        J[0, i] = R00 * wx + R01 * wy + R02 * wz
        J[1, i] = R10 * wx + R11 * wy + R12 * wz
        J[2, i] = R20 * wx + R21 * wy + R22 * wz
        J[3, i] = R00 * vx + R01 * vy + R02 * vz
        J[4, i] = R10 * vx + R11 * vy + R12 * vz
        J[5, i] = R20 * vx + R21 * vy + R22 * vz


@_jit_nogil
def _j33_batch(Q, prm, out):
    """^3J_3 (eq. 12) for every row of Q; out (N, 6, 7)."""
    C, S = np.empty((_BLOCK, 7)), np.empty((_BLOCK, 7))
    for start in range(0, Q.shape[0], _BLOCK):
        stop = min(Q.shape[0], start + _BLOCK)
        _cos_sin_block(Q[start:stop].reshape(-1), C.reshape(-1), S.reshape(-1))
        for n in range(start, stop):
            _j33(prm, C[n - start], S[n - start], out[n])


@_jit_nogil
def _j07_route_batch(Q, prm, out):
    """^0J_7 by the 3J3 route for every row of Q; out (N, 6, 7)."""
    F, J33 = np.empty((8, 4, 3)), np.empty((6, 7))
    C, S = np.empty((_BLOCK, 7)), np.empty((_BLOCK, 7))
    for start in range(0, Q.shape[0], _BLOCK):
        stop = min(Q.shape[0], start + _BLOCK)
        _cos_sin_block(Q[start:stop].reshape(-1), C.reshape(-1), S.reshape(-1))
        for n in range(start, stop):
            _j07_via_j33(prm, C[n - start], S[n - start], F, J33, out[n])


@_jit
def _j07_route1(q, prm, out):
    """^0J_7 by the 3J3 route for one q (validated by the caller), for timing against the iteration."""
    CS, F, J33 = np.empty((2, 7)), np.empty((8, 4, 3)), np.empty((6, 7))
    for i in range(7):
        CS[0, i], CS[1, i] = cos_sin(q[i])
    _j07_via_j33(prm, CS[0], CS[1], F, J33, out)
    return OK


# -- compilation: fixed signatures, cached on disk, no compilation at call time -----------------

_V1, _M2, _M3 = "float64[::1]", "float64[:, ::1]", "float64[:, :, ::1]"
_M4 = "float64[:, :, :, ::1]"
_SIGNATURES = {
    _fk1: [f"int64({_V1}, {_V1}, {_M2})"],
    _links1: [f"int64({_V1}, {_V1}, {_M3})"],
    _jacobian1: [f"int64({_V1}, {_V1}, int64, int64, {_M2})"],
    _psi1: [f"float64({_V1}, {_V1})"],
    _elbow_jacobian1: [f"int64({_V1}, {_V1}, {_V1})"],
    _augmented1: [f"int64({_V1}, {_V1}, int64, int64, {_M2})"],
    _batch: [f"void({_M2}, {_V1}, int64, int64, int64, {_M4}, {_M3}, {_M3}, {_V1}, {_M2}, {_M2})"],
}
# test and benchmark kernels (_cos_sin_array, _cos_sin_vector, the 3J3 route) compile on first use
_loaded = False


def load() -> None:
    """Compile (or load from numba's on-disk cache) every kernel for its one signature, once.

    Afterwards the kernels refuse other argument types with ``TypeError`` instead of compiling,
    which the wrappers use as their cheap type check.
    """
    global _loaded
    if _loaded:
        return
    # numba's index of a kernel's cache file is empty when missing or stale (source changed): it will compile
    if not all(getattr(k._cache, "_cache_file", None) and k._cache._cache_file._load_index() for k in _SIGNATURES):
        logging.getLogger(__name__).info("compiling kernels (first use on this machine, about 15 s)…")
    for kernel, signatures in _SIGNATURES.items():
        for signature in signatures:
            kernel.compile(signature)
        kernel.disable_compile()
    _loaded = True
