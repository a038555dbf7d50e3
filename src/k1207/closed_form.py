"""The paper's closed-form route to the end-effector Jacobian, eqs. (11)–(16), in plain numpy.

^3J_3 (eq. 12, re-derived: the transcription is damaged, see docs/paper-equations.md), its
zero-offset form (eq. 16, obtained with a1 … a6 = 0), ^0P_3 (eq. 14), ^0R_3 (eq. 15), and from
them ^0J_0 (eq. 13) and ^0J_7 (eq. 11). Every Jacobian has rows [ω; v] (eq. 7) and every
function takes q of shape (7,) or (N, 7). Link lengths come from :func:`k1207.dh.dh_table`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._checks import joint_vector
from .dh import dh_table, link_transforms

__all__ = ["j00", "j07", "j33", "p03", "r03", "shift_point"]

Array = NDArray[np.float64]


def _lengths(zero_offset: bool) -> tuple[float, ...]:
    """(a1, …, a6, d3, d5) in metres from Table 1 (row i holds a_{i-1}; d3 is row 3, d5 row 5)."""
    table = dh_table(zero_offset)
    return (*table[1:, 1], table[2, 2], table[4, 2])


def _cs(q: ArrayLike) -> tuple[Array, Array]:
    q = joint_vector(q, batch=True)
    return np.cos(q), np.sin(q)


def j33(q: ArrayLike, zero_offset: bool = False) -> Array:
    """^3J_3, eq. (12) (eq. (16) when ``zero_offset``): rows [ω; v], shape (6, 7) or (N, 6, 7).

    The velocity of an end-effector-fixed frame instantaneously at O_3, represented in F_3.
    """
    a1, a2, a3, a4, a5, a6, d3, d5 = _lengths(zero_offset)
    c, s = _cs(q)
    C2, C3, C4, C5, C6 = (c[..., k] for k in range(1, 6))
    S2, S3, S4, S5, S6 = (s[..., k] for k in range(1, 6))
    zero, one = np.zeros_like(C2), np.ones_like(C2)
    r = d3 * S2 + a2 * C2 + a1  # also the radial distance of O_3 from z_0 (eq. 14)
    columns = (
        (-S2 * C3, S2 * S3, C2, S3 * r, C3 * r, zero),  # eq. 12 row 4 col 1 corrected: S5 -> S3
        (S3, C3, zero, d3 * C3, -d3 * S3, -a2 * one),
        (zero, zero, one, zero, zero, zero),
        (zero, one, zero, zero, zero, a3 * one),
        (S4, zero, C4, zero, -a3 * C4 - a4, zero),
        (
            -C4 * S5,
            C5,
            S4 * S5,
            S4 * (a4 * C5 + a5) - d5 * C4 * C5,
            -S5 * (a3 * S4 + d5),
            C4 * (a4 * C5 + a5) + C5 * (d5 * S4 + a3),
        ),
        (
            C4 * C5 * S6 + S4 * C6,
            S5 * S6,
            C4 * C6 - S4 * C5 * S6,
            S5 * (C4 * (a5 * C6 - d5 * S6 + a6) + a4 * S4 * S6),
            C5 * (S6 * (a3 * S4 + d5) - a6) - (a5 * C5 + a4 + a3 * C4) * C6,
            S5 * (a4 * C4 * S6 + a3 * S6 + S4 * (d5 * S6 - a5 * C6 - a6)),
        ),
    )
    return np.stack([np.stack(col, axis=-1) for col in columns], axis=-1)


def p03(q: ArrayLike, zero_offset: bool = False) -> Array:
    """^0P_3 = O_3 − O_0 in F_0, eq. (14): shape (3,) or (N, 3)."""
    a1, a2, *_, d3, _ = _lengths(zero_offset)
    c, s = _cs(q)
    C1, C2, S1, S2 = c[..., 0], c[..., 1], s[..., 0], s[..., 1]
    r = d3 * S2 + a2 * C2 + a1
    return np.stack((C1 * r, S1 * r, d3 * C2 - a2 * S2), axis=-1)  # eq. 14


def r03(q: ArrayLike) -> Array:
    """^0R_3, eq. (15) (the same for both arms): shape (3, 3) or (N, 3, 3)."""
    c, s = _cs(q)
    C1, C2, C3 = c[..., 0], c[..., 1], c[..., 2]
    S1, S2, S3 = s[..., 0], s[..., 1], s[..., 2]
    rows = (
        (C1 * C2 * C3 - S1 * S3, -C1 * C2 * S3 - S1 * C3, C1 * S2),
        (C1 * S3 + S1 * C2 * C3, C1 * C3 - S1 * C2 * S3, S1 * S2),
        (-S2 * C3, S2 * S3, C2),
    )  # eq. 15
    return np.stack([np.stack(row, axis=-1) for row in rows], axis=-2)


def shift_point(J: Array, offset: ArrayLike) -> Array:
    """Move the velocity reference point of a Jacobian [ω; v] (…, 6, n) from b to a, eq. (8).

    ``offset`` is P_{a,b} = a − b (…, 3) in the Jacobian's frame: v_a = v_b + ω × (a − b), i.e.
    the block below the diagonal is −P̃_{a,b} (= +P̃_{b,a}), not +P̃_{a,b} as printed in eq. (8).
    """
    J = np.asarray(J, dtype=np.float64)
    offset = np.asarray(offset, dtype=np.float64)
    if J.ndim < 2 or J.shape[-2] != 6:
        raise ValueError(f"J must have shape (..., 6, n) with rows [omega; v], got shape {J.shape}")
    if offset.shape not in ((3,), J.shape[:-2] + (3,)):
        raise ValueError(f"offset must have shape (3,) or {J.shape[:-2] + (3,)} (a - b in metres), got {offset.shape}")
    omega = J[..., :3, :]
    dv = np.cross(omega, offset[..., :, None], axisa=-2, axisb=-2, axisc=-2)  # ω × (a − b), per column
    return np.concatenate((omega, J[..., 3:, :] + dv), axis=-2)


def j00(q: ArrayLike, zero_offset: bool = False) -> Array:
    """^0J_0 from ^3J_3, eq. (13): rows [ω; v], (6, 7) or (N, 6, 7).

    ^0J_0 = [I 0; ^0P̃_3 I] · diag(^0R_3, ^0R_3) · ^3J_3, with ^0P_3 = O_3 − O_0 (eq. 14): the
    point moves from O_3 to O_0, offset O_0 − O_3 = −^0P_3, so the block is +^0P̃_3 as printed.
    """
    R = r03(q)
    J3 = j33(q, zero_offset)
    J0_3 = np.concatenate((R @ J3[..., :3, :], R @ J3[..., 3:, :]), axis=-2)  # ^0J_3
    return shift_point(J0_3, -p03(q, zero_offset))  # eq. 13


def j07(q: ArrayLike, zero_offset: bool = False) -> Array:
    """^0J_7 from ^0J_0, eq. (11): rows [ω; v], (6, 7) or (N, 6, 7).

    ^0J_7 = [I 0; −^0P̃_7 I] · ^0J_0 with ^0P_7 = O_7 − O_0 from the link iteration (eq. 1); the
    paper prints +^0P̃_7, which is wrong with its own convention ^0P_i = O_i − O_0.
    """
    P7 = link_transforms(q, zero_offset)[..., 7, :3, 3]  # ^0P_7, eq. 1
    return shift_point(j00(q, zero_offset), P7)  # eq. 11 (sign corrected)
