"""Kernels for chains with Table 1's structure: every D-H twist ±90° (the K-1207), S, E, W on joints 1, 4, 7.

The generic kernels (k1207.kernels._chain) read each joint's placement from the chain at run time
and keep the frames in memory; here the structure is fixed in the code, so the frames are values,
the ±90° placements are sign flips and swaps, and the batch kernel evaluates :data:`LANES` rows
side by side (one loop over the rows for every step, which LLVM turns into AVX2 instructions, four
rows per instruction). Link lengths, signs of the twists, ψ's convention and tolerances are still
data. Every quantity is the generic kernels' expression term for term, with the terms that the
structure makes exact zeros left out (x + 0·y is x): rows agree with the generic single calls bit
for bit (signed zeros aside).

:func:`fits` says whether a packed chain has the structure; the evaluator then uses
:func:`augmented_batch` for ``augmented_jacobian(Q)`` at the end effector in the world and
:func:`psi1` for a single ``elbow_angle(q)``.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

from .._numba import cross, inline, jit, jit_nogil
from ..chain import FRAME_ROW, HEADER, JOINT_ROW
from ..sew import conventional, stereographic
from ..sew._formula import FROM_PRM, PSI, ROWS, geometry_values, psi_jacobian_entry
from ..sew.base import DEFINED, P_CODE
from ._chain import cos_sin_q
from ._stack import stack_buffer
from ._stream import store_fence, store_stream
from ._trig import cos_sin_block

__all__ = ["LANES", "STREAM_MIN_ROWS", "augmented_batch", "fits", "on_last_joint", "psi1"]

LANES = 32  # rows evaluated side by side (a multiple of the 4 AVX2 lanes, scratch 18 KB on the stack)
_B = LANES
_SCRATCH = 70 * LANES  # q, cos q, sin q (7 LANES each), J^A (49 LANES): a literal for stack_buffer
# a J^A output of this many rows (8 MB) or more is written with streaming stores: it would
# evict a quarter of a 32 MB last-level cache, and beyond the cache each ordinary store costs a
# read of the line first (measured: 49 → 23 ns/row to write a touched 39 MB output)
STREAM_MIN_ROWS = (8 << 20) // (49 * 8)
_FRAMES0 = HEADER + 7 * JOINT_ROW
_SHOULDER, _ELBOW, _WRIST, _LAST = 1, 4, 7, 7  # the joints that carry S, E, W and the end effector


def fits(packed: NDArray[np.float64]) -> bool:
    """Whether a packed chain (k1207.chain) has the structure these kernels assume.

    Joint 1's placement rotation is the identity; joints 2 … 7 rotate by Rot_x(±90°) (a D-H twist
    of ±90°: columns x̂, ±ẑ, ∓ŷ of the previous frame, exactly); S, E, W and the end effector are
    the origins of joints 1, 4, 7, 7 (frames with no offset).
    """
    joints = packed[HEADER:_FRAMES0].reshape(7, JOINT_ROW)
    if not np.array_equal(joints[0, :9], np.eye(3).ravel()):
        return False
    for row in joints[1:]:
        k, s = row[13:16], row[16:19]
        if row[12] != 1.0 or not np.array_equal(k, (0.0, 2.0, 1.0)) or s[0] != 1.0 or s[1] != -s[2]:
            return False
    frames = packed[_FRAMES0:].reshape(-1, FRAME_ROW)
    roles = ((int(packed[1]), _SHOULDER), (int(packed[2]), _ELBOW), (int(packed[3]), _WRIST), (len(frames) - 1, _LAST))
    return all(frames[f, 0] == joint and not np.any(frames[f, 10:13]) for f, joint in roles)


def on_last_joint(packed: NDArray[np.float64], frame: int) -> bool:
    """Whether a frame row of the chain is the origin of joint 7 (the end effector's point)."""
    row = packed[_FRAMES0 + frame * FRAME_ROW : _FRAMES0 + (frame + 1) * FRAME_ROW]
    return bool(row[0] == _LAST and not np.any(row[10:13]))


@inline
def _params(chain):  # type: ignore[no-untyped-def]
    """The data the structure leaves: each joint's translation t_j and the twists' signs (s_1, s_2)."""
    b = HEADER
    t1 = (chain[b + 9], chain[b + 10], chain[b + 11])
    b += JOINT_ROW
    t2, g2 = (chain[b + 9], chain[b + 10], chain[b + 11]), (chain[b + 17], chain[b + 18])
    b += JOINT_ROW
    t3, g3 = (chain[b + 9], chain[b + 10], chain[b + 11]), (chain[b + 17], chain[b + 18])
    b += JOINT_ROW
    t4, g4 = (chain[b + 9], chain[b + 10], chain[b + 11]), (chain[b + 17], chain[b + 18])
    b += JOINT_ROW
    t5, g5 = (chain[b + 9], chain[b + 10], chain[b + 11]), (chain[b + 17], chain[b + 18])
    b += JOINT_ROW
    t6, g6 = (chain[b + 9], chain[b + 10], chain[b + 11]), (chain[b + 17], chain[b + 18])
    b += JOINT_ROW
    t7, g7 = (chain[b + 9], chain[b + 10], chain[b + 11]), (chain[b + 17], chain[b + 18])
    return (t1, t2, t3, t4, t5, t6, t7), (g2, g3, g4, g5, g6, g7)


@inline
def _origin(x, y, z, o, t):  # type: ignore[no-untyped-def]
    """O_i = O_{i-1} + ^0R_{i-1} t_i, in _chain.joint_frames' order of terms."""
    return (
        ((o[0] + x[0] * t[0]) + y[0] * t[1]) + z[0] * t[2],
        ((o[1] + x[1] * t[0]) + y[1] * t[1]) + z[1] * t[2],
        ((o[2] + x[2] * t[0]) + y[2] * t[1]) + z[2] * t[2],
    )


@inline
def _first(c, s, t):  # type: ignore[no-untyped-def]
    """Joint frame 1: ^0R_1 = Rot_z(q_1) (identity placement rotation), O_1 = t_1."""
    x = (c * 1.0 + s * 0.0, c * 0.0 + s * 1.0, c * 0.0 + s * 0.0)
    y = (c * 0.0 - s * 1.0, c * 1.0 - s * 0.0, c * 0.0 - s * 0.0)
    return x, y, (0.0, 0.0, 1.0), (t[0], t[1], t[2])


@inline
def _next(c, s, x, y, z, o, t, g):  # type: ignore[no-untyped-def]
    """Joint frame i from frame i − 1 (eq. 1): placement Rot_x(±90°), whose columns are x̂, g_1 ẑ,
    g_2 ŷ of frame i − 1, then Rot_z(q_i) (as _chain.joint_frames computes it)."""
    m1 = (g[0] * z[0], g[0] * z[1], g[0] * z[2])
    m2 = (g[1] * y[0], g[1] * y[1], g[1] * y[2])
    xi = (c * x[0] + s * m1[0], c * x[1] + s * m1[1], c * x[2] + s * m1[2])
    yi = (c * m1[0] - s * x[0], c * m1[1] - s * x[1], c * m1[2] - s * x[2])
    return xi, yi, m2, _origin(x, y, z, o, t)


@inline
def _lever_jpsi(row_e, row_w, z, a, b):  # type: ignore[no-untyped-def]
    """One entry of J^ψ: ė = ẑ × a, ẇ = ẑ × b (_chain.elbow_jacobian's levers)."""
    dE0, dE1, dE2 = cross(z[0], z[1], z[2], a[0], a[1], a[2])
    dW0, dW1, dW2 = cross(z[0], z[1], z[2], b[0], b[1], b[2])
    return psi_jacobian_entry(row_e, row_w, dE0, dE1, dE2, dW0, dW1, dW2)


@inline
def _diff(A, O):  # type: ignore[no-untyped-def]
    return A[0] - O[0], A[1] - O[1], A[2] - O[2]


@inline
def _put_column(OUT, col, L, z, p, o):  # type: ignore[no-untyped-def]
    """Column col of ^0J_7 (eq. 7): [ẑ_i; ẑ_i × (O_7 − O_i)], row r at OUT[(7 r + col) B + L]."""
    v0, v1, v2 = cross(z[0], z[1], z[2], p[0] - o[0], p[1] - o[1], p[2] - o[2])
    OUT[col * _B + L] = z[0]
    OUT[(7 + col) * _B + L] = z[1]
    OUT[(14 + col) * _B + L] = z[2]
    OUT[(21 + col) * _B + L] = v0
    OUT[(28 + col) * _B + L] = v1
    OUT[(35 + col) * _B + L] = v2


@inline
def _pass(C, S, OUT, t, g, sew, conv):  # type: ignore[no-untyped-def]
    """J^A of LANES rows: cos, sin of joint j at C, S[j B + L]; J^A (7, 7) row-major at OUT[k B + L].

    One loop over the rows with no branch that differs between them (``conv`` is a literal):
    LLVM evaluates it four rows per instruction.
    """
    for L in range(_B):
        x1, y1, z1, o1 = _first(C[L], S[L], t[0])
        x2, y2, z2, o2 = _next(C[_B + L], S[_B + L], x1, y1, z1, o1, t[1], g[0])
        x3, y3, z3, o3 = _next(C[2 * _B + L], S[2 * _B + L], x2, y2, z2, o2, t[2], g[1])
        x4, y4, z4, o4 = _next(C[3 * _B + L], S[3 * _B + L], x3, y3, z3, o3, t[3], g[2])
        x5, y5, z5, o5 = _next(C[4 * _B + L], S[4 * _B + L], x4, y4, z4, o4, t[4], g[3])
        x6, y6, z6, o6 = _next(C[5 * _B + L], S[5 * _B + L], x5, y5, z5, o5, t[5], g[4])
        _, _, z7, o7 = _next(C[6 * _B + L], S[6 * _B + L], x6, y6, z6, o6, t[6], g[5])
        _put_column(OUT, 0, L, z1, o7, o1)
        _put_column(OUT, 1, L, z2, o7, o2)
        _put_column(OUT, 2, L, z3, o7, o3)
        _put_column(OUT, 3, L, z4, o7, o4)
        _put_column(OUT, 4, L, z5, o7, o5)
        _put_column(OUT, 5, L, z6, o7, o6)
        _put_column(OUT, 6, L, z7, o7, o7)
        # ψ's rows from S = O_1, E = O_4, W = O_7; J^ψ (eq. 20) with _chain.elbow_jacobian's levers
        _, case, w, e, row_e, row_w, _, _, _, _, _, _, _, _, _ = geometry_values(
            sew, conv, o1[0], o1[1], o1[2], o4[0], o4[1], o4[2], o7[0], o7[1], o7[2], ROWS
        )
        nan = case != DEFINED
        zero = (0.0, 0.0, 0.0)
        j1 = _lever_jpsi(row_e, row_w, z1, e, w)
        j2 = _lever_jpsi(row_e, row_w, z2, _diff(o4, o2), _diff(o7, o2))
        j3 = _lever_jpsi(row_e, row_w, z3, _diff(o4, o3), _diff(o7, o3))
        j4 = _lever_jpsi(row_e, row_w, z4, _diff(o4, o4), _diff(o7, o4))
        j5 = _lever_jpsi(row_e, row_w, z5, zero, _diff(o7, o5))
        j6 = _lever_jpsi(row_e, row_w, z6, zero, _diff(o7, o6))
        j7 = _lever_jpsi(row_e, row_w, z7, zero, _diff(o7, o7))
        OUT[42 * _B + L] = np.nan if nan else j1
        OUT[43 * _B + L] = np.nan if nan else j2
        OUT[44 * _B + L] = np.nan if nan else j3
        OUT[45 * _B + L] = np.nan if nan else j4
        OUT[46 * _B + L] = np.nan if nan else j5
        OUT[47 * _B + L] = np.nan if nan else j6
        OUT[48 * _B + L] = np.nan if nan else j7


@inline
def _sew_at(prm):  # type: ignore[no-untyped-def]
    return HEADER + 7 * JOINT_ROW + int(prm[0]) * FRAME_ROW


@jit_nogil
def augmented_batch(Q, prm, out, stream):  # type: ignore[no-untyped-def]
    """J^A = [^0J_7; J^ψ] (N, 7, 7) at the end effector in the world for validated Q (N, 7), ψ's
    row NaN where ψ is undefined; prm is the arm vector of a chain that :func:`fits`. ``stream``:
    write ``out`` with streaming stores (an output larger than the caches, k1207.kernels._stream)."""
    chain, sew = prm, prm[_sew_at(prm) :]
    t, g = _params(chain)
    conv = sew[P_CODE]
    W = numba.carray(stack_buffer(_SCRATCH), (_SCRATCH,))
    X, C, S, OUT = W[: 7 * _B], W[7 * _B : 14 * _B], W[14 * _B : 21 * _B], W[21 * _B :]
    n = Q.shape[0]
    flat = out.reshape(-1)  # row-major (N, 7, 7): J^A of row n at 49 n … 49 n + 48
    for start in range(0, n, _B):
        m = min(_B, n - start)
        for j in range(7):  # joint-major, so that each step of _pass reads consecutive rows
            for L in range(m):
                X[j * _B + L] = Q[start + L, j]
            for L in range(m, _B):
                X[j * _B + L] = 0.0
        cos_sin_block(X, C, S)  # elementwise: the same bits as a single call's
        if conv == conventional.CODE:  # each known convention fixed in its own pass (it vectorises)
            _pass(C, S, OUT, t, g, sew, conventional.CODE)
        elif conv == stereographic.CODE:
            _pass(C, S, OUT, t, g, sew, stereographic.CODE)
        else:  # any other: the formula's own switch on the parameter vector
            _pass(C, S, OUT, t, g, sew, FROM_PRM)
        for L in range(m):
            row = (start + L) * 49
            if stream:
                for k in range(49):
                    store_stream(flat, row + k, OUT[k * _B + L])
            else:
                for k in range(49):
                    flat[row + k] = OUT[k * _B + L]
    if stream:
        store_fence()


@jit
def psi1(q, prm):  # type: ignore[no-untyped-def]
    """ψ of one q from joint frames 1 … 6 and O_7 only; NaN for a bad q or an undefined ψ."""
    chain, sew = prm, prm[_sew_at(prm) :]
    CS = numba.carray(stack_buffer(21), (21,))
    if not cos_sin_q(q, CS[14:21], CS[:7], CS[7:14]):
        return np.nan
    t, g = _params(chain)
    C, S = CS[:7], CS[7:14]
    x1, y1, z1, o1 = _first(C[0], S[0], t[0])
    x2, y2, z2, o2 = _next(C[1], S[1], x1, y1, z1, o1, t[1], g[0])
    x3, y3, z3, o3 = _next(C[2], S[2], x2, y2, z2, o2, t[2], g[1])
    x4, y4, z4, o4 = _next(C[3], S[3], x3, y3, z3, o3, t[3], g[2])
    x5, y5, z5, o5 = _next(C[4], S[4], x4, y4, z4, o4, t[4], g[3])
    x6, y6, z6, o6 = _next(C[5], S[5], x5, y5, z5, o5, t[5], g[4])
    o7 = _origin(x6, y6, z6, o6, t[6])  # W = O_7: frame 7's rotation is not needed
    psi, case, _, _, _, _, _, _, _, _, _, _, _, _, _ = geometry_values(
        sew, FROM_PRM, o1[0], o1[1], o1[2], o4[0], o4[1], o4[2], o7[0], o7[1], o7[2], PSI
    )
    return psi if case == DEFINED else np.nan
