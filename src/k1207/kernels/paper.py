"""The paper's closed-form route to ^0J_7 for the K-1207, compiled: ^3J_3 (eq. 12), eq. 8, ^0R_3 (eq. 15).

Section 3 of the paper claims that ^3J_3 in closed form is the cheap way to the Jacobian; this
module keeps that route measurable (benchmarks/kinematics.py) and checkable (k1207 validate)
against the generic chain kernels. It takes Table 1's structure: every twist 0 or ±90°.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .._numba import cross as _cross
from .._numba import inline as _inline
from .._numba import jit as _jit
from .._numba import jit_nogil as _jit_nogil
from ._trig import cos_sin, cos_sin_block

__all__ = ["TABLE1_CODES", "j07_route1", "j07_route_batch", "j33_batch", "pack"]

Array = NDArray[np.float64]
OK = 0
_BLOCK = 256  # rows whose cos/sin are computed together

# layout of the parameter vector: twist codes α/90°, a_{i-1}, d_i
_CODE, _A, _D, _SIZE = 0, 7, 14, 21


def pack(table: Array) -> Array:
    """The route's parameter vector from a (7, 3) D-H table (α_{i-1} [rad], a_{i-1}, d_i).

    Raises ``ValueError`` if an α is not 0 or ±90° (to 1e-12 rad).
    """
    table = np.asarray(table, dtype=np.float64)
    if table.shape != (7, 3) or not np.all(np.isfinite(table)):
        raise ValueError(f"D-H table must be a finite (7, 3) array, got shape {table.shape}")
    quarter = table[:, 0] / (np.pi / 2)
    code = np.round(quarter)
    if np.any(np.abs(quarter - code) > 1e-12) or np.any(np.abs(code) > 1):
        raise ValueError(f"the ^3J_3 route needs every twist α in {{0, +90°, -90°}}, got {np.rad2deg(table[:, 0])} deg")
    prm = np.zeros(_SIZE)
    prm[_CODE:_A] = code
    prm[_A:_D] = table[:, 1]
    prm[_D:_SIZE] = table[:, 2]
    return prm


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
def j33_batch(Q, prm, out):
    """^3J_3 (eq. 12) for every row of Q; out (N, 6, 7)."""
    C, S = np.empty((_BLOCK, 7)), np.empty((_BLOCK, 7))
    for start in range(0, Q.shape[0], _BLOCK):
        stop = min(Q.shape[0], start + _BLOCK)
        cos_sin_block(Q[start:stop].reshape(-1), C.reshape(-1), S.reshape(-1))
        for n in range(start, stop):
            _j33(prm, C[n - start], S[n - start], out[n])


@_jit_nogil
def j07_route_batch(Q, prm, out):
    """^0J_7 by the 3J3 route for every row of Q; out (N, 6, 7)."""
    F, J33 = np.empty((8, 4, 3)), np.empty((6, 7))
    C, S = np.empty((_BLOCK, 7)), np.empty((_BLOCK, 7))
    for start in range(0, Q.shape[0], _BLOCK):
        stop = min(Q.shape[0], start + _BLOCK)
        cos_sin_block(Q[start:stop].reshape(-1), C.reshape(-1), S.reshape(-1))
        for n in range(start, stop):
            _j07_via_j33(prm, C[n - start], S[n - start], F, J33, out[n])


@_jit
def j07_route1(q, prm, out):
    """^0J_7 by the 3J3 route for one q (validated by the caller), for timing against the iteration."""
    CS, F, J33 = np.empty((2, 7)), np.empty((8, 4, 3)), np.empty((6, 7))
    for i in range(7):
        CS[0, i], CS[1, i] = cos_sin(q[i])
    _j07_via_j33(prm, CS[0], CS[1], F, J33, out)
    return OK
