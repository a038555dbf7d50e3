"""Per-configuration building blocks over the chain data (k1207.chain), inlined into every kernel.

Frames are kept as F[k] = (x̂, ŷ, ẑ, O) of joint frame k in the world (F[0] = the world), shape
(8, 4, 3): F[k, c, j] is component j of column c of ^0T_k.
"""

from __future__ import annotations

import numpy as np

from .._numba import cross, inline
from ..chain import FRAME_ROW, HEADER, JOINT_ROW
from ..sew._formula import geometry, psi_jacobian_column
from ..sew.base import G_DEFINED, G_E, G_W
from ._trig import cos_sin_block

__all__ = [
    "cos_sin_q",
    "elbow_jacobian",
    "frame_origin",
    "frame_parent",
    "frame_pose",
    "frame_rotation_row",
    "jacobian",
    "joint_frames",
    "sew_geometry",
]

_FRAMES0 = HEADER + 7 * JOINT_ROW  # first frame row in the packed chain


@inline
def cos_sin_q(q, X, C, S):  # type: ignore[no-untyped-def]
    """C, S = cos q, sin q for one configuration (q of any stride; X (7,) scratch for a contiguous
    copy); False if q is not 7 finite numbers.

    One finiteness test for all 7 (q_i − q_i is NaN for NaN and ±inf, and a sum with a NaN is
    NaN) and the vectorised :func:`cos_sin_block` on the copy: the same bits as a batch row.
    """
    if q.shape[0] != 7:
        return False
    bad = 0.0
    for i in range(7):
        X[i] = q[i]
        bad += q[i] - q[i]
    if bad != 0.0:  # NaN unless every q_i is finite
        return False
    cos_sin_block(X, C, S)
    return True


@inline
def joint_frames(chain, C, S, F):  # type: ignore[no-untyped-def]
    """^0J_k for k = 0 … 7 into F (eq. 1 for a general chain): ^0J_j = ^0J_{j-1} P_j Rot_z(q_j).

    C, S hold cos q, sin q. A placement rotation that is a signed permutation (every D-H twist a
    multiple of 90°, as in Table 1) costs a column shuffle instead of a 3×3 product.
    """
    for c in range(4):
        for j in range(3):
            F[0, c, j] = 0.0
    F[0, 0, 0] = 1.0
    F[0, 1, 1] = 1.0
    F[0, 2, 2] = 1.0
    for i in range(1, 8):
        c, s = C[i - 1], S[i - 1]
        base = HEADER + (i - 1) * JOINT_ROW
        perm = chain[base + 12] != 0.0
        k0, k1, k2 = int(chain[base + 13]), int(chain[base + 14]), int(chain[base + 15])
        s0, s1, s2 = chain[base + 16], chain[base + 17], chain[base + 18]
        for j in range(3):
            x, y, z, o = F[i - 1, 0, j], F[i - 1, 1, j], F[i - 1, 2, j], F[i - 1, 3, j]
            if perm:  # column m of ^0R_{i-1} P_R is ±column k_m of ^0R_{i-1}
                m0, m1, m2 = s0 * F[i - 1, k0, j], s1 * F[i - 1, k1, j], s2 * F[i - 1, k2, j]
            else:  # columns of ^0R_{i-1} P_R (P_R row-major at base)
                m0 = x * chain[base] + y * chain[base + 3] + z * chain[base + 6]
                m1 = x * chain[base + 1] + y * chain[base + 4] + z * chain[base + 7]
                m2 = x * chain[base + 2] + y * chain[base + 5] + z * chain[base + 8]
            F[i, 0, j] = c * m0 + s * m1  # Rot_z(q_i)
            F[i, 1, j] = c * m1 - s * m0
            F[i, 2, j] = m2
            F[i, 3, j] = o + x * chain[base + 9] + y * chain[base + 10] + z * chain[base + 11]


@inline
def frame_parent(chain, f):  # type: ignore[no-untyped-def]
    return int(chain[_FRAMES0 + f * FRAME_ROW])


@inline
def frame_origin(chain, F, f):  # type: ignore[no-untyped-def]
    """Origin of frame f in the world: O_k + ^0R_k t_f."""
    base = _FRAMES0 + f * FRAME_ROW
    k = int(chain[base])
    t0, t1, t2 = chain[base + 10], chain[base + 11], chain[base + 12]
    return (
        F[k, 3, 0] + F[k, 0, 0] * t0 + F[k, 1, 0] * t1 + F[k, 2, 0] * t2,
        F[k, 3, 1] + F[k, 0, 1] * t0 + F[k, 1, 1] * t1 + F[k, 2, 1] * t2,
        F[k, 3, 2] + F[k, 0, 2] * t0 + F[k, 1, 2] * t1 + F[k, 2, 2] * t2,
    )


@inline
def frame_pose(chain, F, f, T):  # type: ignore[no-untyped-def]
    """^0T_f (4, 4) into T: ^0J_k X_f."""
    base = _FRAMES0 + f * FRAME_ROW
    k = int(chain[base])
    for j in range(3):
        x, y, z = F[k, 0, j], F[k, 1, j], F[k, 2, j]
        for c in range(3):
            T[j, c] = x * chain[base + 1 + c] + y * chain[base + 4 + c] + z * chain[base + 7 + c]
        T[j, 3] = F[k, 3, j] + x * chain[base + 10] + y * chain[base + 11] + z * chain[base + 12]
        T[3, j] = 0.0
    T[3, 3] = 1.0


@inline
def frame_rotation_row(chain, F, f, m):  # type: ignore[no-untyped-def]
    """Column m of ^0R_f (= row m of ^fR_0): the m-th axis of frame f in the world."""
    base = _FRAMES0 + f * FRAME_ROW
    k = int(chain[base])
    a, b, c = chain[base + 1 + m], chain[base + 4 + m], chain[base + 7 + m]
    return (
        F[k, 0, 0] * a + F[k, 1, 0] * b + F[k, 2, 0] * c,
        F[k, 0, 1] * a + F[k, 1, 1] * b + F[k, 2, 1] * c,
        F[k, 0, 2] * a + F[k, 1, 2] * b + F[k, 2, 2] * c,
    )


@inline
def jacobian(chain, F, a, r, J):  # type: ignore[no-untyped-def]
    """^rJ_a into J (6, 7), rows [ω; v] (eq. 7): column i = [ẑ_i; ẑ_i × (O_a − O_i)] for the joints
    that move the end effector (0 for the others), represented in frame r (r < 0: the world).

    a and r are frame rows of the chain; the velocity is that of an end-effector-fixed frame
    instantaneously at O_a.
    """
    n_frames = int(chain[0])
    moving = frame_parent(chain, n_frames - 1)  # the end effector's joint
    px, py, pz = frame_origin(chain, F, a)
    if r >= 0:
        e00, e01, e02 = frame_rotation_row(chain, F, r, 0)
        e10, e11, e12 = frame_rotation_row(chain, F, r, 1)
        e20, e21, e22 = frame_rotation_row(chain, F, r, 2)
    for i in range(1, 8):
        if i > moving:
            for m in range(6):
                J[m, i - 1] = 0.0
            continue
        zx, zy, zz = F[i, 2, 0], F[i, 2, 1], F[i, 2, 2]
        vx, vy, vz = cross(zx, zy, zz, px - F[i, 3, 0], py - F[i, 3, 1], pz - F[i, 3, 2])
        if r < 0:
            J[0, i - 1], J[1, i - 1], J[2, i - 1] = zx, zy, zz
            J[3, i - 1], J[4, i - 1], J[5, i - 1] = vx, vy, vz
        else:  # ^rR_0 = (^0R_r)ᵀ: its rows are the axes of frame r
            J[0, i - 1] = e00 * zx + e01 * zy + e02 * zz
            J[1, i - 1] = e10 * zx + e11 * zy + e12 * zz
            J[2, i - 1] = e20 * zx + e21 * zy + e22 * zz
            J[3, i - 1] = e00 * vx + e01 * vy + e02 * vz
            J[4, i - 1] = e10 * vx + e11 * vy + e12 * vz
            J[5, i - 1] = e20 * vx + e21 * vy + e22 * vz


@inline
def sew_geometry(chain, sew, F, G, parts):  # type: ignore[no-untyped-def]
    """ψ and its geometry (k1207.sew) from the chain's S, E, W; returns (ψ, defined).

    ``parts``: what to compute (k1207.sew._formula.PSI, ROWS, EVERYTHING), a literal.
    """
    S0, S1, S2 = frame_origin(chain, F, int(chain[1]))
    E0, E1, E2 = frame_origin(chain, F, int(chain[2]))
    W0, W1, W2 = frame_origin(chain, F, int(chain[3]))
    return geometry(sew, S0, S1, S2, E0, E1, E2, W0, W1, W2, G, parts)


@inline
def _lever(cA, cS, d0, d1, d2, A0, A1, A2, S0, S1, S2, O0, O1, O2):  # type: ignore[no-untyped-def]
    """r with ẑ × r = ẋ − ṡ for one joint (eqs. 17, 18): c_A (A − O) − c_S (S − O), where c says
    whether the joint moves the point; d = A − S (from the geometry) when it moves both."""
    if cA and cS:
        return d0, d1, d2
    if cA:
        return A0 - O0, A1 - O1, A2 - O2
    if cS:
        return O0 - S0, O1 - S1, O2 - S2
    return 0.0, 0.0, 0.0


@inline
def elbow_jacobian(chain, F, G, out):  # type: ignore[no-untyped-def]
    """J^ψ (eq. 20) into out (7,); NaN where ψ is undefined.

    Joint i moves a point X of frame f when i ≤ k(f), at ẑ_i × (X − O_i) (eqs. 17, 18), so its
    ė = ẑ_i × r_E and ẇ = ẑ_i × r_W (:func:`_lever`), and J^ψ_i is k1207.sew's one formula of them.
    """
    kS, kE, kW = (
        frame_parent(chain, int(chain[1])),
        frame_parent(chain, int(chain[2])),
        frame_parent(chain, int(chain[3])),
    )
    S0, S1, S2 = frame_origin(chain, F, int(chain[1]))
    E0, E1, E2 = frame_origin(chain, F, int(chain[2]))
    W0, W1, W2 = frame_origin(chain, F, int(chain[3]))
    e0, e1, e2 = G[G_E], G[G_E + 1], G[G_E + 2]
    w0, w1, w2 = G[G_W], G[G_W + 1], G[G_W + 2]
    defined = G[G_DEFINED] != 0.0
    for i in range(1, 8):
        if not defined:
            out[i - 1] = np.nan
            continue
        cS, cE, cW = i <= kS, i <= kE, i <= kW
        z0, z1, z2 = F[i, 2, 0], F[i, 2, 1], F[i, 2, 2]
        O0, O1, O2 = F[i, 3, 0], F[i, 3, 1], F[i, 3, 2]
        a0, a1, a2 = _lever(cE, cS, e0, e1, e2, E0, E1, E2, S0, S1, S2, O0, O1, O2)
        b0, b1, b2 = _lever(cW, cS, w0, w1, w2, W0, W1, W2, S0, S1, S2, O0, O1, O2)
        dE0, dE1, dE2 = cross(z0, z1, z2, a0, a1, a2)
        dW0, dW1, dW2 = cross(z0, z1, z2, b0, b1, b2)
        out[i - 1] = psi_jacobian_column(G, dE0, dE1, dE2, dW0, dW1, dW2)


_ = np
