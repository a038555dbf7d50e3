"""Symbolic ^3J_3 (eq. 12) and 0P3, 0R3 (eqs. 14, 15) re-derived with sympy from Table 1.

Used by tests/test_closed_form.py; run ``python tests/derive_eq12.py`` to print every entry.
Columns i = 1 … 7 are [^3ẑ_i; ^3ẑ_i × ^3P_{3,i}] with P_{3,i} = O_3 − O_i (eq. 7), rows [ω; v].
"""

from __future__ import annotations

from functools import cache

import sympy as sp

from k1207.dh import TABLE1_INCHES

Q = sp.symbols("q1:8", real=True)
LENGTHS = {name: sp.Symbol(name, real=True) for name in ("a1", "a2", "a3", "a4", "a5", "a6", "d3", "d5")}
#: C1 … C7, S1 … S7 as in the paper, for printing and for comparing with the printed forms
C = sp.symbols("C1:8", real=True)
S = sp.symbols("S1:8", real=True)


def _interlink(i: int, zero_offset: bool) -> sp.Matrix:
    """^{i-1}T_i for row i of Table 1 (modified D-H, a_{i-1} in the (1, 4) entry)."""
    row = TABLE1_INCHES[i - 1]
    alpha = sp.pi * sp.Rational(str(row.alpha_deg)) / 180
    a = 0 if row.a_name is None or zero_offset else LENGTHS[row.a_name]
    d = 0 if row.d_name is None else LENGTHS[row.d_name]
    ca, sa = sp.cos(alpha), sp.sin(alpha)
    ct, st = sp.cos(Q[i - 1]), sp.sin(Q[i - 1])
    return sp.Matrix([[ct, -st, 0, a], [st * ca, ct * ca, -sa, -sa * d], [st * sa, ct * sa, ca, ca * d], [0, 0, 0, 1]])


def _inverse(T: sp.Matrix) -> sp.Matrix:
    R, P = T[:3, :3], T[:3, 3]
    return sp.Matrix(sp.BlockMatrix([[R.T, -R.T * P], [sp.zeros(1, 3), sp.ones(1, 1)]]))


def frames_in_3(zero_offset: bool = False) -> list[sp.Matrix]:
    """^3T_i for i = 1 … 7."""
    T = {i: _interlink(i, zero_offset) for i in range(1, 8)}
    out = {3: sp.eye(4), 2: _inverse(T[3])}
    out[1] = _inverse(T[2] * T[3])
    for i in range(4, 8):
        out[i] = out[i - 1] * T[i]
    return [out[i] for i in range(1, 8)]


def to_cs(expr: sp.Expr) -> sp.Expr:
    """cos q_i → C_i, sin q_i → S_i."""
    return expr.subs(
        {sp.cos(q): c for q, c in zip(Q, C, strict=True)} | {sp.sin(q): s for q, s in zip(Q, S, strict=True)}
    )


@cache
def symbolic_j33(zero_offset: bool = False) -> sp.Matrix:
    """^3J_3 (6 × 7), rows [ω; v], in q1 … q7 and the symbols a1 … a6, d3, d5."""
    cols = []
    for T in frames_in_3(zero_offset):
        z, origin = T[:3, 2], T[:3, 3]
        v = z.cross(-origin)  # ẑ_i × P_{3,i}, P_{3,i} = O_3 − O_i and O_3 = 0 in F_3
        cols.append(sp.Matrix.vstack(z, v))
    J = sp.Matrix.hstack(*cols)
    return J.applyfunc(lambda e: sp.factor_terms(sp.trigsimp(sp.expand(e))))


def symbolic_p03_r03(zero_offset: bool = False) -> tuple[sp.Matrix, sp.Matrix]:
    """^0P_3 and ^0R_3 (eqs. 14, 15)."""
    T03 = _interlink(1, zero_offset) * _interlink(2, zero_offset) * _interlink(3, zero_offset)
    return T03[:3, 3].applyfunc(sp.simplify), T03[:3, :3].applyfunc(sp.simplify)


if __name__ == "__main__":
    for zo in (False, True):
        print(f"^3J_3, zero_offset={zo} (rows [ω; v])")
        J = symbolic_j33(zo)
        for j in range(7):
            for i in range(6):
                print(f"  row {i + 1} col {j + 1}: {to_cs(J[i, j])}")
