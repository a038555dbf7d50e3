"""ψ and its Jacobian rows from S, E, W: the one formula every path runs, compiled.

:func:`geometry` is inlined into the chain kernels (k1207.kernels) and run by
:func:`geometry_rows` for the Pinocchio path and the viewer. A convention enters only through its
``reference`` function, chosen by the code in the parameter vector (the one switch to extend
when a convention is added).
"""

from __future__ import annotations

import numpy as np

from .._numba import cross, dot, inline, jit_nogil
from . import conventional, stereographic
from .base import (
    COLLINEAR_CASE,
    DEFINED,
    G_CASE,
    G_D,
    G_DEFINED,
    G_E,
    G_MARGIN,
    G_P,
    G_P_HAT,
    G_P_NORM,
    G_PSI,
    G_ROW_E,
    G_ROW_W,
    G_W,
    G_W_HAT,
    G_W_NORM,
    G_X,
    G_X_HAT,
    MARGIN_CASE,
    P_CODE,
    P_TOL_COLLINEAR,
    P_TOL_MARGIN,
    P_TOL_WRIST,
)

__all__ = [
    "EVERYTHING",
    "FROM_PRM",
    "PSI",
    "ROWS",
    "geometry",
    "geometry_rows",
    "geometry_values",
    "psi_jacobian",
    "psi_jacobian_column",
    "psi_jacobian_entry",
    "psi_jacobian_rows",
]


@inline
def _put(G, k, a, b, c):  # type: ignore[no-untyped-def]
    G[k], G[k + 1], G[k + 2] = a, b, c


# What :func:`geometry` computes and stores (``parts``, a literal at every call site, so that
# LLVM drops the rest): ψ (the atan2 of eq. 6); the entries of G that J^ψ reads (e, w, defined,
# eq. 20's rows); every entry (a SEWGeometry). A batch of J^A or a single J^ψ needs no ψ, a
# single ψ no rows: each saves a third to a half of the formula's cost.
PSI, ROWS, EVERYTHING = 1, 2, 7


@inline
def _eq6(h0, h1, h2, u0, u1, u2, p0, p1, p2):  # type: ignore[no-untyped-def]
    """ψ (eq. 6) in (−π, π] from ŵ, the atan2 reference u (V̂ for the conventional angle) and p."""
    c0, c1, c2 = cross(u0, u1, u2, p0, p1, p2)
    psi = np.arctan2(dot(h0, h1, h2, c0, c1, c2), dot(u0, u1, u2, p0, p1, p2))  # eq. 6 (u = V̂)
    if psi == -np.pi:
        psi = np.pi  # the range is (−π, π]
    return psi


# The convention of :func:`geometry_values`: read from the parameter vector at run time, or fixed
# by the caller (a literal, so that LLVM keeps one branch: a loop over rows then vectorises)
FROM_PRM = -1


@inline
def geometry_values(prm, conv, S0, S1, S2, E0, E1, E2, W0, W1, W2, parts):  # type: ignore[no-untyped-def]
    """Every entry of the geometry from S, E, W as values (nothing stored): the one formula.

    ``conv``: :data:`FROM_PRM`, or the convention's code when the caller knows it. ``parts`` as in
    :func:`geometry`; entries of parts not asked are never used, and LLVM drops them. Returns
    (ψ, case, w, e, row_e, row_w, d, p, x, ŵ, p̂, x̂, ‖p‖, margin, ‖w‖), vectors as 3-tuples.
    """
    w0, w1, w2 = W0 - S0, W1 - S1, W2 - S2  # w = W − S
    e0, e1, e2 = E0 - S0, E1 - S1, E2 - S2  # e = E − S
    w_norm = np.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
    h0, h1, h2 = w0 / w_norm, w1 / w_norm, w2 / w_norm  # ŵ
    we = dot(h0, h1, h2, e0, e1, e2)
    d0, d1, d2 = h0 * we, h1 * we, h2 * we  # d = ŵ(ŵᵀe)
    p0, p1, p2 = e0 - d0, e1 - d1, e2 - d2  # p = (I − ŵŵᵀ)e
    p_norm = np.sqrt(p0 * p0 + p1 * p1 + p2 * p2)
    if conv == conventional.CODE or (conv == FROM_PRM and prm[P_CODE] == conventional.CODE):
        x0, x1, x2, u0, u1, u2, margin, r0, r1, r2 = conventional.reference(prm, w0, w1, w2, w_norm, h0, h1, h2)
    else:
        x0, x1, x2, u0, u1, u2, margin, r0, r1, r2 = stereographic.reference(prm, w0, w1, w2, w_norm, h0, h1, h2)
    psi = _eq6(h0, h1, h2, u0, u1, u2, p0, p1, p2) if parts & PSI else np.nan
    # every parameter read unconditionally: a load inside a branch cannot become a select, which
    # would keep a loop over rows from vectorising
    tol_margin, tol_collinear, tol_wrist = prm[P_TOL_MARGIN], prm[P_TOL_COLLINEAR], prm[P_TOL_WRIST]
    if margin <= tol_margin:
        case = MARGIN_CASE
    elif p_norm <= tol_collinear or w_norm <= tol_wrist:
        case = COLLINEAR_CASE
    else:
        case = DEFINED
    q0, q1, q2 = p0 / p_norm, p1 / p_norm, p2 / p_norm  # p̂
    a0, a1, a2 = cross(h0, h1, h2, q0, q1, q2)
    a0, a1, a2 = a0 / p_norm, a1 / p_norm, a2 / p_norm  # (ŵ × p̂)/‖p‖, eq. 20's row for ė
    g = we / w_norm  # eq. 20: ŵᵀe/‖w‖
    return (
        psi, case, (w0, w1, w2), (e0, e1, e2), (a0, a1, a2),
        (r0 - a0 * g, r1 - a1 * g, r2 - a2 * g),  # eq. 20's row for ẇ
        (d0, d1, d2), (p0, p1, p2), (x0, x1, x2), (h0, h1, h2), (q0, q1, q2),
        (u0, u1, u2), p_norm, margin, w_norm,
    )  # fmt: skip


@inline
def geometry(prm, S0, S1, S2, E0, E1, E2, W0, W1, W2, G, parts):  # type: ignore[no-untyped-def]
    """Fill G (G_SIZE,) from S, E, W and the parameter vector; returns (ψ, defined).

    ``parts`` (:data:`PSI`, :data:`ROWS`, both, or :data:`EVERYTHING`) says what is computed and
    written; ψ is NaN unless PSI is asked. ψ in (−π, π] (atan2's −π reported as +π); G's rows of
    J^ψ are NaN-free only where defined. Every part is the same expression whatever else is
    asked (:func:`geometry_values`), so ψ and the rows agree bit for bit between calls that ask
    for different parts.
    """
    psi, case, w, e, row_e, row_w, d, p, x, h, q, _, p_norm, margin, w_norm = geometry_values(
        prm, FROM_PRM, S0, S1, S2, E0, E1, E2, W0, W1, W2, parts
    )
    if parts & ROWS:
        _put(G, G_W, w[0], w[1], w[2])
        _put(G, G_E, e[0], e[1], e[2])
        G[G_DEFINED] = 1.0 if case == DEFINED else 0.0
        _put(G, G_ROW_E, row_e[0], row_e[1], row_e[2])
        _put(G, G_ROW_W, row_w[0], row_w[1], row_w[2])
        if parts == EVERYTHING:
            x_norm = np.sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2])
            _put(G, G_D, d[0], d[1], d[2])
            _put(G, G_P, p[0], p[1], p[2])
            _put(G, G_X, x[0], x[1], x[2])
            _put(G, G_W_HAT, h[0], h[1], h[2])
            _put(G, G_P_HAT, q[0], q[1], q[2])
            _put(G, G_X_HAT, x[0] / x_norm, x[1] / x_norm, x[2] / x_norm)
            G[G_PSI], G[G_P_NORM], G[G_MARGIN], G[G_W_NORM] = psi, p_norm, margin, w_norm
            G[G_CASE] = case
    return psi, case == DEFINED


@inline
def psi_jacobian_entry(row_e, row_w, dE0, dE1, dE2, dW0, dW1, dW2):  # type: ignore[no-untyped-def]
    """One entry of J^ψ (eq. 20): ψ̇ = aᵀė + bᵀẇ for one joint at unit rate, a = row_e, b = row_w (3-tuples)."""
    return (row_e[0] * dE0 + row_e[1] * dE1 + row_e[2] * dE2) + (row_w[0] * dW0 + row_w[1] * dW1 + row_w[2] * dW2)


@inline
def psi_jacobian_column(G, dE0, dE1, dE2, dW0, dW1, dW2):  # type: ignore[no-untyped-def]
    """One entry of J^ψ (eq. 20): ψ̇ = aᵀė + bᵀẇ for one joint at unit rate, given that joint's
    ė = (J_E − J_S)_i and ẇ = (J_W − J_S)_i; a, b are G's rows. Valid only where ψ is defined."""
    a, b = G_ROW_E, G_ROW_W
    return psi_jacobian_entry((G[a], G[a + 1], G[a + 2]), (G[b], G[b + 1], G[b + 2]), dE0, dE1, dE2, dW0, dW1, dW2)


@inline
def psi_jacobian(G, JS, JE, JW, out):  # type: ignore[no-untyped-def]
    """J^ψ (eq. 20) into out (n,) from linear point Jacobians (3, n) of S, E, W; NaN where undefined.

    Eqs. 17–18 take S fixed (S = O_1 is on joint 1's axis); for a general arm S may move, so
    ė = (J_E − J_S) θ̇ and ẇ = (J_W − J_S) θ̇.
    """
    defined = G[G_DEFINED] != 0.0
    for i in range(out.shape[0]):
        if not defined:
            out[i] = np.nan
            continue
        out[i] = psi_jacobian_column(
            G, JE[0, i] - JS[0, i], JE[1, i] - JS[1, i], JE[2, i] - JS[2, i],
            JW[0, i] - JS[0, i], JW[1, i] - JS[1, i], JW[2, i] - JS[2, i],
        )  # fmt: skip


@jit_nogil
def geometry_rows(P, prm, G):  # type: ignore[no-untyped-def]
    """G[n] from the points P[n] = (S, E, W) (N, 3, 3)."""
    for n in range(P.shape[0]):
        geometry(
            prm, P[n, 0, 0], P[n, 0, 1], P[n, 0, 2], P[n, 1, 0], P[n, 1, 1], P[n, 1, 2],
            P[n, 2, 0], P[n, 2, 1], P[n, 2, 2], G[n], EVERYTHING,
        )  # fmt: skip


@jit_nogil
def psi_jacobian_rows(G, J, out):  # type: ignore[no-untyped-def]
    """out[n] = J^ψ from G[n] and the point Jacobians J[n] = (J_S, J_E, J_W) (N, 3, 3, n)."""
    for n in range(G.shape[0]):
        psi_jacobian(G[n], J[n, 0], J[n, 1], J[n, 2], out[n])
