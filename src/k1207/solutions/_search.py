"""The global search over (q2, q6): every self-motion loop of a pose crosses its grid (compiled).

For an arm whose axes 1 and 3 meet for every q2 (at A on axis 1) and axes 5 and 7 meet for every
q6 (at B on axis 7) — the K-1207, its zero-offset arm and the Panda — fixing (q2, q6) leaves
closed forms (docs/every-solution.md):

* |A − B| depends on q4 alone (q1, q3 turn about axes through A, q5, q7 about axes through B):
  q4 = β ± acos κ, two branches;
* q1, q3 take B − A to its target (two rotations about axes meeting at A): two branches;
* q5, q7 must then take z7's direction to the target's, which is possible only when
  e = k5 · (R_d k7) − k5 · k7 vanishes (a rotation about k5 keeps the projection on k5).

So on each of the four branches the self-motion of the pose is the zero set of the scalar e(q2,
q6): its sign changes along the edges of a grid over the (q2, q6) torus — or over the arcs of the
joint limits, for the loops through them — give a point of every loop whose projection crosses a
grid line. Each is refined along its edge to the root (Illinois) and
returned as a full configuration.
"""

from __future__ import annotations

import numpy as np

from .._numba import inline, jit_nogil
from ..chain import FRAME_ROW, HEADER, JOINT_ROW

__all__ = [
    "COL",
    "ROW",
    "axis_gaps",
    "boundary_point",
    "col_data",
    "e_at",
    "dip",
    "edge_ends",
    "edge_point",
    "domain_values",
    "grid_residuals",
    "crest",
    "island",
    "node",
    "node_at",
    "down",
    "ray_root",
    "row_data",
    "up",
]

ROW = 24  # A (3), k1 (3), k3 (3), R of J4 at q1 = q3 = q4 = 0 (9), its origin (3), a0 = A in it (3)
COL = 22  # B4 (3), B_ee (3), k5 (3), k7 (3) in J4, R_4ee (9), k5 · k7
_PARALLEL = 1e-10  # 1 − (k_i · k_j)²: axes closer to parallel than this do not define a meeting point


@inline
def _placement(chain, j, P):  # type: ignore[no-untyped-def]
    """P_{j+1} (the fixed placement before joint j + 1) into P (4, 4)."""
    b = HEADER + j * JOINT_ROW
    for r in range(3):
        for c in range(3):
            P[r, c] = chain[b + 3 * r + c]
        P[r, 3] = chain[b + 9 + r]
    P[3, 0], P[3, 1], P[3, 2], P[3, 3] = 0.0, 0.0, 0.0, 1.0


@inline
def _mul(A, B, C):  # type: ignore[no-untyped-def]
    """C = A B for homogeneous transforms (4, 4); C must not be A or B."""
    for r in range(3):
        for c in range(4):
            C[r, c] = A[r, 0] * B[0, c] + A[r, 1] * B[1, c] + A[r, 2] * B[2, c]
        C[r, 3] += A[r, 3]
    C[3, 0], C[3, 1], C[3, 2], C[3, 3] = 0.0, 0.0, 0.0, 1.0


@inline
def _rot_z(A, t):  # type: ignore[no-untyped-def]
    """A ← A Rot_z(t), in place."""
    c, s = np.cos(t), np.sin(t)
    for r in range(3):
        x, y = A[r, 0], A[r, 1]
        A[r, 0] = c * x + s * y
        A[r, 1] = -s * x + c * y


@inline
def _meeting(o1, k1, o2, k2, out):  # type: ignore[no-untyped-def]
    """The point of line (o1, k1) nearest line (o2, k2) into out; False when they are parallel."""
    b = k1[0] * k2[0] + k1[1] * k2[1] + k1[2] * k2[2]
    den = 1.0 - b * b
    if den < _PARALLEL:
        return False
    w0, w1, w2 = o1[0] - o2[0], o1[1] - o2[1], o1[2] - o2[2]
    d = k1[0] * w0 + k1[1] * w1 + k1[2] * w2
    e = k2[0] * w0 + k2[1] * w1 + k2[2] * w2
    s = (b * e - d) / den
    for i in range(3):
        out[i] = o1[i] + s * k1[i]
    return True


@inline
def _shoulder_frames(chain, q2, J1, J3, J4):  # type: ignore[no-untyped-def]
    """Joint frames 1, 3, 4 at q = (0, q2, 0, 0, …)."""
    P = np.empty((4, 4))
    J2 = np.empty((4, 4))
    _placement(chain, 0, J1)  # J1 = P1 at q1 = 0
    _placement(chain, 1, P)
    _mul(J1, P, J2)
    _rot_z(J2, q2)
    _placement(chain, 2, P)
    _mul(J2, P, J3)
    _placement(chain, 3, P)
    _mul(J3, P, J4)


@inline
def _wrist_frames(chain, q6, H5, H7, He):  # type: ignore[no-untyped-def]
    """Joint frames 5, 7 and the end effector in joint frame 4, at q5 = q7 = 0 and q6."""
    P = np.empty((4, 4))
    H6 = np.empty((4, 4))
    _placement(chain, 4, H5)
    _placement(chain, 5, P)
    _mul(H5, P, H6)
    _rot_z(H6, q6)
    _placement(chain, 6, P)
    _mul(H6, P, H7)
    f = int(chain[0]) - 1  # the end effector (its parent joint is 7: checked by the caller)
    b = HEADER + 7 * JOINT_ROW + f * FRAME_ROW
    for i in range(3):
        for j in range(3):
            P[i, j] = chain[b + 1 + 3 * i + j]
        P[i, 3] = chain[b + 10 + i]
    _mul(H7, P, He)


@inline
def _gap(o1, k1, o2, k2):  # type: ignore[no-untyped-def]
    """Distance between two lines (0 when they meet; inf when parallel)."""
    n0, n1, n2 = k1[1] * k2[2] - k1[2] * k2[1], k1[2] * k2[0] - k1[0] * k2[2], k1[0] * k2[1] - k1[1] * k2[0]
    nn = np.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
    if nn < 1e-6:
        return np.inf
    return abs((o2[0] - o1[0]) * n0 + (o2[1] - o1[1]) * n1 + (o2[2] - o1[2]) * n2) / nn


@jit_nogil
def axis_gaps(chain, q2, q6):  # type: ignore[no-untyped-def]
    """(distance of axes 1 and 3 at q2, of axes 5 and 7 at q6): both 0 for an arm the search takes."""
    J1, J3, J4 = np.empty((4, 4)), np.empty((4, 4)), np.empty((4, 4))
    _shoulder_frames(chain, q2, J1, J3, J4)
    H5, H7, He = np.empty((4, 4)), np.empty((4, 4)), np.empty((4, 4))
    _wrist_frames(chain, q6, H5, H7, He)
    return _gap(J1[:3, 3], J1[:3, 2], J3[:3, 3], J3[:3, 2]), _gap(H5[:3, 3], H5[:3, 2], H7[:3, 3], H7[:3, 2])


@jit_nogil
def row_data(chain, q2, r):  # type: ignore[no-untyped-def]
    """Everything of (q2) the nodes need, into r (ROW,); False where axes 1 and 3 are parallel."""
    J1, J3, J4 = np.empty((4, 4)), np.empty((4, 4)), np.empty((4, 4))
    _shoulder_frames(chain, q2, J1, J3, J4)
    A = r[0:3]
    if not _meeting(J1[:3, 3], J1[:3, 2], J3[:3, 3], J3[:3, 2], A):
        return False
    for i in range(3):
        r[3 + i] = J1[i, 2]
        r[6 + i] = J3[i, 2]
        for j in range(3):
            r[9 + 3 * i + j] = J4[i, j]
        r[18 + i] = J4[i, 3]
    for i in range(3):  # a0 = R4ᵀ (A − o4)
        r[21 + i] = _local_coord(J4, i, A)
    return True


@inline
def _local_coord(M, i, p):  # type: ignore[no-untyped-def]
    """(Rᵀ (p − o))_i for the transform M."""
    return M[0, i] * (p[0] - M[0, 3]) + M[1, i] * (p[1] - M[1, 3]) + M[2, i] * (p[2] - M[2, 3])


@jit_nogil
def col_data(chain, q6, c):  # type: ignore[no-untyped-def]
    """Everything of (q6) the nodes need, in the frame J4 (q5 = q7 = 0), into c (COL,)."""
    H5, H7, He = np.empty((4, 4)), np.empty((4, 4)), np.empty((4, 4))
    _wrist_frames(chain, q6, H5, H7, He)
    B4 = c[0:3]
    if not _meeting(H7[:3, 3], H7[:3, 2], H5[:3, 3], H5[:3, 2], B4):
        return False
    for i in range(3):
        c[3 + i] = _local_coord(He, i, B4)
        c[6 + i] = H5[i, 2]
        c[9 + i] = H7[i, 2]
        for j in range(3):
            c[12 + 3 * i + j] = He[i, j]
    c[21] = c[6] * c[9] + c[7] * c[10] + c[8] * c[11]
    return True


@inline
def _angle(k0, k1, k2, p0, p1, p2, c0, c1, c2):  # type: ignore[no-untyped-def]
    """θ with Rot(k, θ) p = c (subproblem 1; p and c have equal projections on k)."""
    x0, x1, x2 = p1 * c2 - p2 * c1, p2 * c0 - p0 * c2, p0 * c1 - p1 * c0
    kp = k0 * p0 + k1 * p1 + k2 * p2
    kc = k0 * c0 + k1 * c1 + k2 * c2
    return np.arctan2(k0 * x0 + k1 * x1 + k2 * x2, p0 * c0 + p1 * c1 + p2 * c2 - kp * kc)


@inline
def _rodrigues(k0, k1, k2, t, R):  # type: ignore[no-untyped-def]
    """R = Rot(k, t) for a unit k."""
    c, s = np.cos(t), np.sin(t)
    v = 1.0 - c
    R[0, 0], R[0, 1], R[0, 2] = c + k0 * k0 * v, k0 * k1 * v - k2 * s, k0 * k2 * v + k1 * s
    R[1, 0], R[1, 1], R[1, 2] = k1 * k0 * v + k2 * s, c + k1 * k1 * v, k1 * k2 * v - k0 * s
    R[2, 0], R[2, 1], R[2, 2] = k2 * k0 * v - k1 * s, k2 * k1 * v + k0 * s, c + k2 * k2 * v


@inline
def _turn(k0, k1, k2, cs, sn, v0, v1, v2):  # type: ignore[no-untyped-def]
    """Rot(k, θ) v for a unit k, from cos θ and sin θ (Rodrigues)."""
    kv = (k0 * v0 + k1 * v1 + k2 * v2) * (1.0 - cs)
    return (
        v0 * cs + (k1 * v2 - k2 * v1) * sn + k0 * kv,
        v1 * cs + (k2 * v0 - k0 * v2) * sn + k1 * kv,
        v2 * cs + (k0 * v1 - k1 * v0) * sn + k2 * kv,
    )


@inline
def _cos_sin(k0, k1, k2, p0, p1, p2, c0, c1, c2):  # type: ignore[no-untyped-def]
    """cos θ, sin θ of the turn about k taking p to c (equal norms and projections on k)."""
    kp = k0 * p0 + k1 * p1 + k2 * p2
    n2 = p0 * p0 + p1 * p1 + p2 * p2 - kp * kp  # |p⊥|²
    if n2 <= 0.0:
        return 1.0, 0.0
    x0, x1, x2 = p1 * c2 - p2 * c1, p2 * c0 - p0 * c2, p0 * c1 - p1 * c0
    return (p0 * c0 + p1 * c1 + p2 * c2 - kp * kp) / n2, (k0 * x0 + k1 * x1 + k2 * x2) / n2


@inline
def _rotate_j4(r, c4, s4, v0, v1, v2):  # type: ignore[no-untyped-def]
    """R4⁰ Rot_z(q4) v, R4⁰ the rotation of J4 at q1 = q3 = q4 = 0 (in r)."""
    x, y = c4 * v0 - s4 * v1, s4 * v0 + c4 * v1
    return (
        r[9] * x + r[10] * y + r[11] * v2,
        r[12] * x + r[13] * y + r[14] * v2,
        r[15] * x + r[16] * y + r[17] * v2,
    )


@inline
def _q4_setup(r, c, Tt):  # type: ignore[no-untyped-def]
    """κ = cos(q4 − β) and β's cos, sin, where |a0 − Rot_z(q4) B4| = |B − A| (ok False: no real q4);
    also p' = B − A in the world (B is fixed in the end-effector frame, so the target places it)."""
    Bx = Tt[0, 0] * c[3] + Tt[0, 1] * c[4] + Tt[0, 2] * c[5] + Tt[0, 3]
    By = Tt[1, 0] * c[3] + Tt[1, 1] * c[4] + Tt[1, 2] * c[5] + Tt[1, 3]
    Bz = Tt[2, 0] * c[3] + Tt[2, 1] * c[4] + Tt[2, 2] * c[5] + Tt[2, 3]
    px, py, pz = Bx - r[0], By - r[1], Bz - r[2]
    d2 = px * px + py * py + pz * pz
    a0x, a0y, a0z = r[21], r[22], r[23]
    b4x, b4y, b4z = c[0], c[1], c[2]
    ruv = np.hypot(b4x, b4y) * np.hypot(a0x, a0y)
    if ruv < 1e-15:
        return False, 0.0, 0.0, 0.0, px, py, pz
    kappa = (0.5 * (a0x * a0x + a0y * a0y + a0z * a0z + b4x * b4x + b4y * b4y + b4z * b4z - d2) - a0z * b4z) / ruv
    # β = angle(a0_xy) − angle(B4_xy)
    return (
        abs(kappa) <= 1.0,
        kappa,
        (a0x * b4x + a0y * b4y) / ruv,
        (b4x * a0y - b4y * a0x) / ruv,
        px,
        py,
        pz,
    )


@jit_nogil
def node(r, c, Tt, s4, s13, full, q):  # type: ignore[no-untyped-def]
    """e at one (q2, q6) on branch (s4, s13) ∈ {±1}²; q1, q3, q4 (and q5, q7 when ``full``) into q.

    Returns (defined, e); undefined where a branch has no real solution there.
    """
    ok, kappa, cb, sb, px, py, pz = _q4_setup(r, c, Tt)
    if not ok:
        return False, np.nan
    root = s4 * np.sqrt(max(0.0, 1.0 - kappa * kappa))  # q4 = β ± acos κ
    return _branch(r, c, Tt, cb * kappa - sb * root, sb * kappa + cb * root, px, py, pz, s13, full, q)


@inline
def _middle(r, p0, p1, p2, px, py, pz):  # type: ignore[no-untyped-def]
    """Subproblem 2 for Rot(k1, q1) Rot(k3, q3) p = p': (k1·k3, 1 − (k1·k3)², α, β, g²); the middle vector
    is α k1 + β k3 ± √(g²/den) k1 × k3, real where g² ≥ 0 (g² NaN when the axes are parallel)."""
    k10, k11, k12, k30, k31, k32 = r[3], r[4], r[5], r[6], r[7], r[8]
    c13 = k10 * k30 + k11 * k31 + k12 * k32
    den = 1.0 - c13 * c13
    if den < _PARALLEL:
        return c13, den, 0.0, 0.0, np.nan
    x1 = k10 * px + k11 * py + k12 * pz
    x3 = k30 * p0 + k31 * p1 + k32 * p2
    al = (x1 - c13 * x3) / den
    be = (x3 - c13 * x1) / den
    return c13, den, al, be, (p0 * p0 + p1 * p1 + p2 * p2) - (al * al + be * be + 2.0 * al * be * c13)


@inline
def _p_shoulder(r, c, c4, sn4):  # type: ignore[no-untyped-def]
    """p = B − A at q1 = q3 = 0, for cos q4, sin q4."""
    p0, p1, p2 = _rotate_j4(r, c4, sn4, c[0], c[1], c[2])
    return p0 + r[18] - r[0], p1 + r[19] - r[1], p2 + r[20] - r[2]


@inline
def _g2_of(r, c, cb, sb, kappa, root, s4, px, py, pz):  # type: ignore[no-untyped-def]
    """g² of the (q1, q3) subproblem on the q4 branch s4."""
    c4, sn4 = cb * kappa - sb * s4 * root, sb * kappa + cb * s4 * root
    p0, p1, p2 = _p_shoulder(r, c, c4, sn4)
    return _middle(r, p0, p1, p2, px, py, pz)[4]


@inline
def domain_values(r, c, Tt):  # type: ignore[no-untyped-def]
    """(1 − κ², g² for s4 = +1, g² for s4 = −1) at one (q2, q6): the branches exist where these are ≥ 0
    (q4 real where the first is; (q1, q3) real where g² of its s4 is). NaN where a value is not defined."""
    ok, kappa, cb, sb, px, py, pz = _q4_setup(r, c, Tt)
    if not ok:
        return (1.0 - kappa * kappa if abs(kappa) > 1.0 else np.nan), np.nan, np.nan
    root = np.sqrt(max(0.0, 1.0 - kappa * kappa))
    return (
        1.0 - kappa * kappa,
        _g2_of(r, c, cb, sb, kappa, root, 1.0, px, py, pz),
        _g2_of(r, c, cb, sb, kappa, root, -1.0, px, py, pz),
    )


@inline
def _branch(r, c, Tt, c4, sn4, px, py, pz, s13, full, q):  # type: ignore[no-untyped-def]
    """e and (when ``full``) q1, q3, q4, q5, q7 on one branch, given cos q4, sin q4 and p'."""
    p0, p1, p2 = _p_shoulder(r, c, c4, sn4)
    # q1, q3: Rot(k1, q1) Rot(k3, q3) p = p' (subproblem 2: the middle vector v)
    k10, k11, k12, k30, k31, k32 = r[3], r[4], r[5], r[6], r[7], r[8]
    c13, den, al, be, g2 = _middle(r, p0, p1, p2, px, py, pz)  # noqa: RUF059 (c13 unused here)
    if not g2 >= 0.0:  # also NaN: axes 1 and 3 parallel
        return False, np.nan
    ga = s13 * np.sqrt(g2 / den)
    n0, n1, n2 = k11 * k32 - k12 * k31, k12 * k30 - k10 * k32, k10 * k31 - k11 * k30
    v0 = al * k10 + be * k30 + ga * n0
    v1 = al * k11 + be * k31 + ga * n1
    v2 = al * k12 + be * k32 + ga * n2
    cs3, sn3 = _cos_sin(k30, k31, k32, p0, p1, p2, v0, v1, v2)
    cs1, sn1 = _cos_sin(k10, k11, k12, v0, v1, v2, px, py, pz)
    # e = k5 · (R_d k7) − k5 · k7, with R_d k7 = R_t R_4eeᵀ k7_4 and k5 = R1 R3 R4 k5_4
    w0 = c[12] * c[9] + c[15] * c[10] + c[18] * c[11]
    w1 = c[13] * c[9] + c[16] * c[10] + c[19] * c[11]
    w2 = c[14] * c[9] + c[17] * c[10] + c[20] * c[11]
    wt0 = Tt[0, 0] * w0 + Tt[0, 1] * w1 + Tt[0, 2] * w2
    wt1 = Tt[1, 0] * w0 + Tt[1, 1] * w1 + Tt[1, 2] * w2
    wt2 = Tt[2, 0] * w0 + Tt[2, 1] * w1 + Tt[2, 2] * w2
    a0, a1, a2 = _rotate_j4(r, c4, sn4, c[6], c[7], c[8])
    a0, a1, a2 = _turn(k30, k31, k32, cs3, sn3, a0, a1, a2)
    k50, k51, k52 = _turn(k10, k11, k12, cs1, sn1, a0, a1, a2)
    e = k50 * wt0 + k51 * wt1 + k52 * wt2 - c[21]
    if not full:
        return True, e
    q[0], q[2], q[3] = np.arctan2(sn1, cs1), np.arctan2(sn3, cs3), np.arctan2(sn4, c4)
    # q5 turns k7 (at q5 = 0) onto R_d k7; q7 is what is left of R_d about k7
    a0, a1, a2 = _rotate_j4(r, c4, sn4, c[9], c[10], c[11])
    a0, a1, a2 = _turn(k30, k31, k32, cs3, sn3, a0, a1, a2)
    k70, k71, k72 = _turn(k10, k11, k12, cs1, sn1, a0, a1, a2)
    cs5, sn5 = _cos_sin(k50, k51, k52, k70, k71, k72, wt0, wt1, wt2)
    q[4] = np.arctan2(sn5, cs5)
    # u ⟂ k7 (at q5 = 0): where the end effector takes u_e = R_4eeᵀ R4ᵀ R3ᵀ R1ᵀ u at q5 = q7 = 0
    # and where the target takes it, R_t u_e; q7 turns Rot(k5, q5) u onto R_t u_e about Rot(k5, q5) k7
    ax = 0 if abs(k70) <= abs(k71) and abs(k70) <= abs(k72) else (1 if abs(k71) <= abs(k72) else 2)
    u0, u1, u2 = (0.0, -k72, k71) if ax == 0 else ((k72, 0.0, -k70) if ax == 1 else (-k71, k70, 0.0))
    b0, b1, b2 = _turn(k10, k11, k12, cs1, -sn1, u0, u1, u2)
    b0, b1, b2 = _turn(k30, k31, k32, cs3, -sn3, b0, b1, b2)
    b0, b1, b2 = _unrotate_j4(r, c4, sn4, b0, b1, b2)
    ue0 = c[12] * b0 + c[15] * b1 + c[18] * b2
    ue1 = c[13] * b0 + c[16] * b1 + c[19] * b2
    ue2 = c[14] * b0 + c[17] * b1 + c[20] * b2
    t0 = Tt[0, 0] * ue0 + Tt[0, 1] * ue1 + Tt[0, 2] * ue2
    t1 = Tt[1, 0] * ue0 + Tt[1, 1] * ue1 + Tt[1, 2] * ue2
    t2 = Tt[2, 0] * ue0 + Tt[2, 1] * ue1 + Tt[2, 2] * ue2
    m0, m1, m2 = _turn(k50, k51, k52, cs5, sn5, u0, u1, u2)
    k0, k1, k2 = _turn(k50, k51, k52, cs5, sn5, k70, k71, k72)
    cs7, sn7 = _cos_sin(k0, k1, k2, m0, m1, m2, t0, t1, t2)
    q[6] = np.arctan2(sn7, cs7)
    return True, e


@inline
def _unrotate_j4(r, c4, s4, v0, v1, v2):  # type: ignore[no-untyped-def]
    """(R4⁰ Rot_z(q4))ᵀ v."""
    x = r[9] * v0 + r[12] * v1 + r[15] * v2
    y = r[10] * v0 + r[13] * v1 + r[16] * v2
    z = r[11] * v0 + r[14] * v1 + r[17] * v2
    return c4 * x + s4 * y, -s4 * x + c4 * y, z


@jit_nogil
def grid_residuals(chain, Tt, gx, E, D, i0, i1):  # type: ignore[no-untyped-def]
    """e on the four branches at the nodes of rows i0 … i1 − 1 of the grid ``gx`` into E (n2, n6, 4), NaN
    where undefined, and the branches' domain values (:func:`domain_values`) into D (n2, n6, 3); rows
    apart are independent (two threads may fill two halves).

    ``gx`` = (first node, spacing, periodic) of q2, then of q6 (:func:`node_at`): a periodic axis
    covers the circle, q = −π + (i + ½) 2π/n (off 0 and π, where axes 1, 3 or 5, 7 may turn parallel);
    an axis that is not covers an arc, and its last node is a pad left undefined (NaN), so that
    stepping from either end of the arc meets an undefined node, never the other end.
    """
    n2, n6 = E.shape[0], E.shape[1]
    rows = np.empty((n2, ROW))
    cols = np.empty((n6, COL))
    rok = np.empty(n2, dtype=np.bool_)
    cok = np.empty(n6, dtype=np.bool_)
    for i in range(i0, i1):
        rok[i] = row_data(chain, node_at(gx, 0, i), rows[i])
    for j in range(n6):
        cok[j] = col_data(chain, node_at(gx, 1, j), cols[j])
    if gx[2] == 0.0:
        rok[n2 - 1] = False
    if gx[5] == 0.0:
        cok[n6 - 1] = False
    E[i0:i1] = np.nan
    D[i0:i1] = np.nan
    qn = np.empty(7)
    for i in range(i0, i1):
        if not rok[i]:
            continue
        for j in range(n6):
            if not cok[j]:
                continue
            D[i, j, 0], D[i, j, 1], D[i, j, 2] = domain_values(rows[i], cols[j], Tt)
            ok, kappa, cb, sb, px, py, pz = _q4_setup(rows[i], cols[j], Tt)
            if not ok:
                continue
            root = np.sqrt(max(0.0, 1.0 - kappa * kappa))
            for b in range(4):
                s4, s13 = 1.0 - 2.0 * (b >> 1), 1.0 - 2.0 * (b & 1)
                c4, sn4 = cb * kappa - sb * s4 * root, sb * kappa + cb * s4 * root
                ok, e = _branch(rows[i], cols[j], Tt, c4, sn4, px, py, pz, s13, False, qn)
                if ok:
                    E[i, j, b] = e


@inline
def node_at(gx, axis, i):  # type: ignore[no-untyped-def]
    """q2 (axis 0) or q6 (axis 1) at node i of the grid gx (:func:`grid_residuals`)."""
    return gx[3 * axis] + i * gx[3 * axis + 1]


@inline
def up(i, n):  # type: ignore[no-untyped-def]
    """(i + 1) mod n for 0 ≤ i < n: the grid's next index without an integer division (a scan does many)."""
    return i + 1 if i + 1 < n else 0


@inline
def down(i, n):  # type: ignore[no-untyped-def]
    """(i − 1) mod n for 0 ≤ i < n."""
    return i - 1 if i > 0 else n - 1


@inline
def edge_ends(E, gx, i, j, along, b):  # type: ignore[no-untyped-def]
    """(is an edge, e_b at node (i, j), e_b at the next node along q2 (0) or q6 (1)): on an axis over an
    arc the last node is the pad, and the step from it to the arc's other end is not an edge."""
    n2, n6 = E.shape[0], E.shape[1]
    pad = (i == n2 - 1 and along == 0 and gx[2] == 0.0) or (j == n6 - 1 and along == 1 and gx[5] == 0.0)
    return not pad, E[i, j, b], (E[up(i, n2), j, b] if along == 0 else E[i, up(j, n6), b])


@inline
def edge_point(chain, Tt, E, gx, i, j, along, b, exact, r, c, q):  # type: ignore[no-untyped-def]
    """The configuration where e = 0 on the edge from node (i, j) along q2 (0) or q6 (1), branch b.

    ``exact``: Illinois regula falsi to the root (a point of the self-motion to rounding);
    otherwise the linear interpolation of e (an estimate, to tell whether a loop is known).
    Returns False when the branch is undefined somewhere on the way.
    """
    h = gx[1] if along == 0 else gx[4]
    q2, q6 = node_at(gx, 0, i), node_at(gx, 1, j)
    _, ea, eb = edge_ends(E, gx, i, j, along, b)
    return _edge_root(chain, Tt, q2, q6, along, h, b, ea, eb, exact, r, c, q)


@inline
def e_at(chain, Tt, q2, q6, b, r, c, q):  # type: ignore[no-untyped-def]
    """e on branch b at any (q2, q6), or NaN where undefined (r, c, q are scratch)."""
    if not (row_data(chain, q2, r) and col_data(chain, q6, c)):
        return np.nan
    ok, f = node(r, c, Tt, 1.0 - 2.0 * (b >> 1), 1.0 - 2.0 * (b & 1), False, q)
    return f if ok else np.nan


@inline
def _line(E, i, j, along, b):  # type: ignore[no-untyped-def]
    """e at the nodes before and after (i, j) along q2 (0) or q6 (1) on branch b (or any grid of values
    with a last index, such as the domain values D and their kind)."""
    n2, n6 = E.shape[0], E.shape[1]
    if along == 0:
        return E[down(i, n2), j, b], E[up(i, n2), j, b]
    return E[i, down(j, n6), b], E[i, up(j, n6), b]


@inline
def _vertex(em, e0, ep, h):  # type: ignore[no-untyped-def]
    """Offset and value of the parabola's vertex through (−h, em), (0, e0), (h, ep); NaN when it does
    not turn toward zero within ±h."""
    c2 = em - 2.0 * e0 + ep
    if not ((c2 > 0.0) == (e0 > 0.0)) or c2 == 0.0:
        return np.nan, np.nan
    t = 0.5 * h * (em - ep) / c2
    if abs(t) > h:
        return np.nan, np.nan
    return t, e0 - (ep - em) ** 2 / (8.0 * c2)


@inline
def dip(chain, Tt, E, gx, i, j, b, r, c, q):  # type: ignore[no-untyped-def]
    """A point of a loop that crosses no grid edge near node (i, j): thin across a grid line, or small
    inside a cell. Such a loop bounds a region where e_b has the other sign, so e_b has an extremum
    there of the other sign: the parabolas along the two grid lines, then the 2-D quadratic through
    the 3×3 stencil, point to it; it is refined (three quadratic steps on exact values at ¼ the
    spacing) and, where e_b changes sign, the root between it and the node goes into q."""
    n2, n6 = E.shape[0], E.shape[1]
    h2, h6 = gx[1], gx[4]
    e0 = E[i, j, b]
    q2n, q6n = node_at(gx, 0, i), node_at(gx, 1, j)
    a_m, a_p = _line(E, i, j, 0, b)
    b_m, b_p = _line(E, i, j, 1, b)
    if np.isnan(a_m) or np.isnan(a_p) or np.isnan(b_m) or np.isnan(b_p):
        return False
    pos = e0 > 0.0
    t2, v2 = _vertex(a_m, e0, a_p, h2) if (a_m > 0.0) == pos and (a_p > 0.0) == pos else (np.nan, np.nan)
    t6, v6 = _vertex(b_m, e0, b_p, h6) if (b_m > 0.0) == pos and (b_p > 0.0) == pos else (np.nan, np.nan)
    # the 2-D stationary point of the stencil's quadratic
    g2, g6 = (a_p - a_m) / (2.0 * h2), (b_p - b_m) / (2.0 * h6)
    H22, H66 = (a_m - 2.0 * e0 + a_p) / (h2 * h2), (b_m - 2.0 * e0 + b_p) / (h6 * h6)
    x1, x2 = E[up(i, n2), up(j, n6), b], E[up(i, n2), down(j, n6), b]
    x3, x4 = E[down(i, n2), up(j, n6), b], E[down(i, n2), down(j, n6), b]
    d2c = d6c = vc = np.nan
    same = (x1 > 0.0) == pos and (x2 > 0.0) == pos and (x3 > 0.0) == pos and (x4 > 0.0) == pos
    one_sign = (a_m > 0.0) == pos and (a_p > 0.0) == pos and (b_m > 0.0) == pos and (b_p > 0.0) == pos
    if same and one_sign:
        H26 = (x1 - x2 - x3 + x4) / (4.0 * h2 * h6)
        det = H22 * H66 - H26 * H26
        if det > 0.0:
            d2c = -(H66 * g2 - H26 * g6) / det
            d6c = -(-H26 * g2 + H22 * g6) / det
            if abs(d2c) <= h2 and abs(d6c) <= h6:
                vc = e0 + 0.5 * (g2 * d2c + g6 * d6c)
    for kind in range(3):  # along q2, along q6, the 2-D point
        if kind == 0:
            d2, d6, v = t2, 0.0, v2
        elif kind == 1:
            d2, d6, v = 0.0, t6, v6
        else:
            d2, d6, v = d2c, d6c, vc
        if np.isnan(v) or ((v > 0.0) == (e0 > 0.0) and abs(v) > 0.25 * abs(e0)):
            continue
        x2q, x6q = q2n + d2, q6n + d6
        step2, step6 = 0.25 * h2, 0.25 * h6
        ex = e_at(chain, Tt, x2q, x6q, b, r, c, q)
        for _ in range(3):
            if np.isnan(ex) or (ex > 0.0) != (e0 > 0.0):
                break
            # a quadratic step on exact values around the current point
            fm2, fp2 = e_at(chain, Tt, x2q - step2, x6q, b, r, c, q), e_at(chain, Tt, x2q + step2, x6q, b, r, c, q)
            fm6, fp6 = e_at(chain, Tt, x2q, x6q - step6, b, r, c, q), e_at(chain, Tt, x2q, x6q + step6, b, r, c, q)
            u2, _ = _vertex(fm2, ex, fp2, step2)
            u6, _ = _vertex(fm6, ex, fp6, step6)
            x2q += 0.0 if np.isnan(u2) else u2
            x6q += 0.0 if np.isnan(u6) else u6
            step2 *= 0.25
            step6 *= 0.25
            ex = e_at(chain, Tt, x2q, x6q, b, r, c, q)
        if np.isnan(ex) or (ex > 0.0) == (e0 > 0.0):
            continue
        # the other sign at (x2q, x6q): walk along q2 from it toward the node's side until e_b is back
        for direction in (-1.0, 1.0):
            t = 0.0
            f_prev = ex
            if not _fixed_axis(chain, x2q, x6q, 0, r, c):
                break
            for _ in range(8):
                t_next = t + direction * 0.25 * h2
                f = _e_along(chain, Tt, x2q, x6q, 0, t_next, b, r, c, q)
                if np.isnan(f):
                    break
                if (f > 0.0) != (f_prev > 0.0):
                    lo = min(t, t_next)
                    fa, fb = (f_prev, f) if direction > 0 else (f, f_prev)
                    if _edge_root(chain, Tt, x2q + lo, x6q, 0, 0.25 * h2, b, fa, fb, True, r, c, q):
                        return True
                    break
                t, f_prev = t_next, f
    return False


@inline
def boundary_point(chain, Tt, E, D, gx, i, j, along, b, r, c, q):  # type: ignore[no-untyped-def]
    """A root of e_b between the one defined end of an edge and where branch b ends on it, into q.

    A loop near the edge of a branch's domain (where q4 or (q1, q3) stops being real, the branch
    meeting its partner) may cross no edge with both ends defined; but then e_b changes sign between
    the defined end and the domain's edge (:func:`ray_root`). At that edge e_b equals e of the partner
    branch it meets (b ^ 1 where (q1, q3), b ^ 2 where q4 stops being real), so on the path out on b and
    back on the partner e changes sign an odd number of times exactly when e_b and e_partner differ in
    sign at the defined end: only then is the ray searched (the even case, a small loop by the shore
    crossing the path twice, is left to the other seeds and the safety net).
    """
    n2, n6 = E.shape[0], E.shape[1]
    h = gx[1] if along == 0 else gx[4]
    q2, q6 = node_at(gx, 0, i), node_at(gx, 1, j)
    _, ea, eb = edge_ends(E, gx, i, j, along, b)
    forward = np.isnan(eb)
    ia, ja = (i, j) if forward else ((up(i, n2), j) if along == 0 else (i, up(j, n6)))
    fi, fj = (i, j) if not forward else ((up(i, n2), j) if along == 0 else (i, up(j, n6)))
    pos = E[ia, ja, b] > 0.0
    odd = (E[ia, ja, b ^ 1] > 0.0) != pos  # b ^ 1 is defined wherever b is (the same g²)
    if not D[fi, fj, 0] >= 0.0:  # q4 is not real at the far end: b may meet its q4 partner
        e2 = E[ia, ja, b ^ 2]
        odd = odd or np.isnan(e2) or (e2 > 0.0) != pos
    if not odd:
        return False
    if not np.isnan(eb):  # from the neighbour backward
        q2, q6 = (q2 + h, q6) if along == 0 else (q2, q6 + h)
        return ray_root(chain, Tt, q2, q6, along, -h, b, eb, r, c, q)
    return ray_root(chain, Tt, q2, q6, along, h, b, ea, r, c, q)


@inline
def ray_root(chain, Tt, x2, x6, along, span, b, e0, r, c, q):  # type: ignore[no-untyped-def]
    """A root of e_b on the ray from (x2, x6) (where e_b = e0) along q2 (0) or q6 (1) over the signed
    ``span``, up to where branch b ends on it (bisected on definedness to 1e-4 of the span), into q."""
    t_in, t_out, f_in = 0.0, span, e0
    if not _fixed_axis(chain, x2, x6, along, r, c):
        return False
    f_end = _e_along(chain, Tt, x2, x6, along, span, b, r, c, q)
    if np.isnan(f_end):
        for _ in range(14):
            t = 0.5 * (t_in + t_out)
            f = _e_along(chain, Tt, x2, x6, along, t, b, r, c, q)
            if np.isnan(f):
                t_out = t
            else:
                t_in, f_in = t, f
    else:
        t_in, f_in = span, f_end
    if (f_in > 0.0) == (e0 > 0.0):
        return False
    # the segment in increasing q: from the lower end over |t_in|
    lo = min(0.0, t_in)
    flo, fhi = (e0, f_in) if t_in > 0.0 else (f_in, e0)
    a2, a6 = (x2 + lo, x6) if along == 0 else (x2, x6 + lo)
    return _edge_root(chain, Tt, a2, a6, along, abs(t_in), b, flo, fhi, True, r, c, q)


ISLAND_ITER = 16  # Newton steps on the gradient of a domain value toward its maximum
ISLAND_GATE = 0.5  # a crest whose parabola stays below −0.5 |value at the node| is not followed


@inline
def _domain_at(chain, Tt, x2, x6, kind, r, c):  # type: ignore[no-untyped-def]
    """Domain value ``kind`` (:func:`domain_values`) at any (q2, q6); NaN where undefined."""
    if not (row_data(chain, x2, r) and col_data(chain, x6, c)):
        return np.nan
    return _domain_of(r, c, Tt, kind)


@inline
def _domain_of(r, c, Tt, kind):  # type: ignore[no-untyped-def]
    """Domain value ``kind`` (:func:`domain_values`) from a row's and a column's data."""
    d4, gp, gm = domain_values(r, c, Tt)
    return d4 if kind == 0 else (gp if kind == 1 else gm)


@inline
def crest(D, i, j, along, kind):  # type: ignore[no-untyped-def]
    """Whether node (i, j) is where :func:`island` climbs from: domain value ``kind`` < 0 there (and q4 real
    for a (q1, q3) value), a maximum along q2 (0) or q6 (1), with a parabola vertex not far below 0.

    The scan over every node asks this first: out of :func:`island` the test is a few loads (inside it,
    the scan took ≈ 1 ms of a K-1207 search, twenty times as long)."""
    v = D[i, j, kind]
    if not v < 0.0 or (kind > 0 and not D[i, j, 0] >= 0.0):
        return False
    em, ep = _line(D, i, j, along, kind)
    if not (em <= v and ep <= v):  # also NaN
        return False
    c2 = em - 2.0 * v + ep
    return c2 < 0.0 and v - (ep - em) ** 2 / (8.0 * c2) >= -ISLAND_GATE * abs(v)


@inline
def island(chain, Tt, D, gx, i, j, along, kind, r, c):  # type: ignore[no-untyped-def]
    """(found, q2, q6): the top of an island of domain value ``kind`` that no grid node sees, climbed to
    from a crest of the value through node (i, j) along q2 (0) or q6 (1).

    A branch pair's domain (q4 real, or (q1, q3) real for one q4 branch) can be an island smaller than
    a cell, often a thin ridge along one axis: its value is < 0 at every node, but a crest crosses the
    grid lines. Such an island carries loops that cross no grid edge (the pair's two branches glued
    along its shore). The node must be a maximum of the value along the line, with a parabola
    vertex not far below 0; Newton on the gradient (central differences) climbs from the vertex to
    the top. Found when the top is ≥ 0 and none of its cell's nodes is (else the grid sees it).
    """
    n2, n6 = D.shape[0], D.shape[1]
    if not crest(D, i, j, along, kind):
        return False, 0.0, 0.0
    v = D[i, j, kind]
    em, ep = _line(D, i, j, along, kind)
    h2, h6 = gx[1], gx[4]
    h = h2 if along == 0 else h6
    c2 = em - 2.0 * v + ep
    t = 0.5 * h * (em - ep) / c2
    x2, x6 = node_at(gx, 0, i), node_at(gx, 1, j)
    o2, o6 = x2, x6
    if along == 0:
        x2 += t
    else:
        x6 += t
    s = 0.125 * min(h2, h6)
    f0 = _domain_at(chain, Tt, x2, x6, kind, r, c)
    if np.isnan(f0):
        return False, 0.0, 0.0
    rs, cs = np.empty((3, ROW)), np.empty((3, COL))  # the stencil's rows x2 − s, x2, x2 + s and columns
    for _ in range(ISLAND_ITER):
        if not (
            row_data(chain, x2 - s, rs[0]) and row_data(chain, x2, rs[1]) and row_data(chain, x2 + s, rs[2])
        ) or not (col_data(chain, x6 - s, cs[0]) and col_data(chain, x6, cs[1]) and col_data(chain, x6 + s, cs[2])):
            break
        fp2, fm2 = _domain_of(rs[2], cs[1], Tt, kind), _domain_of(rs[0], cs[1], Tt, kind)
        fp6, fm6 = _domain_of(rs[1], cs[2], Tt, kind), _domain_of(rs[1], cs[0], Tt, kind)
        fpp, fmm = _domain_of(rs[2], cs[2], Tt, kind), _domain_of(rs[0], cs[0], Tt, kind)
        fpm, fmp = _domain_of(rs[2], cs[0], Tt, kind), _domain_of(rs[0], cs[2], Tt, kind)
        if np.isnan(fp2 + fm2 + fp6 + fm6 + fpp + fmm + fpm + fmp):
            break
        g2, g6 = (fp2 - fm2) / (2.0 * s), (fp6 - fm6) / (2.0 * s)
        H22, H66 = (fp2 - 2.0 * f0 + fm2) / (s * s), (fp6 - 2.0 * f0 + fm6) / (s * s)
        H26 = (fpp - fpm - fmp + fmm) / (4.0 * s * s)
        det = H22 * H66 - H26 * H26
        if H22 < 0.0 and det > 0.0:  # concave: the Newton step to the top
            d2, d6 = -(H66 * g2 - H26 * g6) / det, -(-H26 * g2 + H22 * g6) / det
        else:  # otherwise uphill by one difference step
            gn = np.hypot(g2, g6)
            if not gn > 0.0:
                break
            d2, d6 = s * g2 / gn, s * g6 / gn
        dn = np.hypot(d2, d6)
        if dn > 0.5 * h:
            d2, d6 = 0.5 * h * d2 / dn, 0.5 * h * d6 / dn
        f1 = _domain_at(chain, Tt, x2 + d2, x6 + d6, kind, r, c)
        if not f1 >= f0:  # not uphill (or undefined): the top is reached to the step's resolution
            if s <= 1e-6:
                break
            s *= 0.25
            continue
        x2, x6, f0 = x2 + d2, x6 + d6, f1
        if abs(x2 - o2) > 2.0 * h2 or abs(x6 - o6) > 2.0 * h6:
            return False, 0.0, 0.0
        if dn < 1e-9:
            break
        s = max(min(s, 2.0 * dn), 1e-6)
    if not f0 >= 0.0:
        return False, 0.0, 0.0
    # the grid sees the domain when a node of the top's cell is inside it
    ci = int(np.floor(np.remainder(x2 - gx[0], 2.0 * np.pi) / h2)) % n2
    cj = int(np.floor(np.remainder(x6 - gx[3], 2.0 * np.pi) / h6)) % n6
    for di in range(2):
        for dj in range(2):
            if D[(ci + di) % n2, (cj + dj) % n6, kind] >= 0.0:
                return False, 0.0, 0.0
    return True, x2, x6


@inline
def _edge_root(chain, Tt, q2, q6, along, h, b, ea, eb, exact, r, c, q):  # type: ignore[no-untyped-def]
    """Illinois regula falsi for e = 0 on the edge from (q2, q6) over h along q2 (0) or q6 (1)."""
    s4, s13 = 1.0 - 2.0 * (b >> 1), 1.0 - 2.0 * (b & 1)
    if not _fixed_axis(chain, q2, q6, along, r, c):
        return False
    lo, hi, flo, fhi = 0.0, h, ea, eb
    side = 0
    t = h * ea / (ea - eb)
    for _ in range(80 if exact else 0):
        t = (lo * fhi - hi * flo) / (fhi - flo)
        if not _moving_axis(chain, q2, q6, along, t, r, c):
            return False
        ok, f = node(r, c, Tt, s4, s13, False, q)
        if not ok:
            return False
        if f == 0.0 or hi - lo < 1e-15:
            break
        if (f > 0.0) == (fhi > 0.0):
            hi, fhi = t, f
            if side == 1:
                flo *= 0.5
            side = 1
        else:
            lo, flo = t, f
            if side == -1:
                fhi *= 0.5
            side = -1
        if abs(f) < 1e-15:
            break
    if not _moving_axis(chain, q2, q6, along, t, r, c):
        return False
    ok, f = node(r, c, Tt, s4, s13, True, q)
    q[1], q[5] = (q2 + t, q6) if along == 0 else (q2, q6 + t)
    return ok


@inline
def _fixed_axis(chain, q2, q6, along, r, c):  # type: ignore[no-untyped-def]
    """The data of the axis a line along q2 (0) or q6 (1) keeps fixed: q6's into c, or q2's into r
    (the same at every point of the line, so computed once; False where undefined)."""
    return col_data(chain, q6, c) if along == 0 else row_data(chain, q2, r)


@inline
def _moving_axis(chain, q2, q6, along, t, r, c):  # type: ignore[no-untyped-def]
    """The data of the other axis at t along the line from (q2, q6): q2 + t's into r, or q6 + t's into c."""
    return row_data(chain, q2 + t, r) if along == 0 else col_data(chain, q6 + t, c)


@inline
def _e_along(chain, Tt, q2, q6, along, t, b, r, c, q):  # type: ignore[no-untyped-def]
    """e_b at t along the line from (q2, q6), the fixed axis's data already in r or c (:func:`_fixed_axis`)."""
    if not _moving_axis(chain, q2, q6, along, t, r, c):
        return np.nan
    ok, f = node(r, c, Tt, 1.0 - 2.0 * (b >> 1), 1.0 - 2.0 * (b & 1), False, q)
    return f if ok else np.nan
