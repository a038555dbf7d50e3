"""The closed-form route, eqs. (11)–(16): k1207.closed_form against Pinocchio and against sympy."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from k1207 import closed_form as cf
from k1207 import dh

from .derive_eq12 import LENGTHS, C, Q, S, symbolic_j33, symbolic_p03_r03, to_cs

EXACT = 1e-12  # closed forms vs Pinocchio: two double-precision evaluations of the same products


def _printed_eq12() -> sp.Matrix:
    """Eq. (12) as transcribed, with the scrambled columns 6 and 7 put back (rows 7–12 of the print
    are column 6 on the left and column 7 on the right) and nothing else changed."""
    C2, C3, C4, C5, C6 = C[1:6]
    S2, S3, S4, S5, S6 = S[1:6]
    a1, a2, a3, a4, a5, a6, d3, d5 = (LENGTHS[k] for k in ("a1", "a2", "a3", "a4", "a5", "a6", "d3", "d5"))
    cols = [
        [-S2 * C3, S2 * S3, C2, d3 * S2 * S3 + (a2 * C2 + a1) * S5, (d3 * S2 + a2 * C2 + a1) * C3, 0],
        [S3, C3, 0, d3 * C3, -d3 * S3, -a2],
        [0, 0, 1, 0, 0, 0],
        [0, 1, 0, 0, 0, a3],
        [S4, 0, C4, 0, -a3 * C4 - a4, 0],
        [-C4 * S5, C5, S4 * S5, S4 * (a4 * C5 + a5) - d5 * C4 * C5, -S5 * (a3 * S4 + d5),
         C4 * (a4 * C5 + a5) + C5 * (d5 * S4 + a3)],
        [C4 * C5 * S6 + S4 * C6, S5 * S6, C4 * C6 - S4 * C5 * S6,
         S5 * (C4 * (a5 * C6 - d5 * S6 + a6) + a4 * S4 * S6),
         C5 * (S6 * (a3 * S4 + d5) - a6) - (a5 * C5 + a4 + a3 * C4) * C6,
         S5 * ((a4 * C4 * S6 + a3 * S6) + S4 * (d5 * S6 - a5 * C6 - a6))],
    ]  # fmt: skip
    return sp.Matrix(cols).T


def _printed_eq16(q: np.ndarray, d3: float, d5: float) -> np.ndarray:
    """Eq. (16) exactly as printed (zero-offset ^3J_3), numerically."""
    c, s = np.cos(q.T), np.sin(q.T)
    _, C2, C3, C4, C5, C6, _ = c
    _, S2, S3, S4, S5, S6, _ = s
    z, o = np.zeros_like(C2), np.ones_like(C2)
    rows = [
        [-S2 * C3, S3, z, z, S4, -C4 * S5, C4 * C5 * S6 + S4 * C6],
        [S2 * S3, C3, z, o, z, C5, S5 * S6],
        [C2, z, o, z, C4, S4 * S5, C4 * C6 - S4 * C5 * S6],
        [d3 * S2 * S3, d3 * C3, z, z, z, -d5 * C4 * C5, -d5 * C4 * S5 * S6],
        [d3 * S2 * C3, -d3 * S3, z, z, z, -d5 * S5, d5 * C5 * S6],
        [z, z, z, z, z, d5 * S4 * C5, d5 * S4 * S5 * S6],
    ]  # fmt: skip
    return np.moveaxis(np.array(rows), (0, 1), (-2, -1))


def _zero(expr: sp.Expr) -> bool:
    return (
        sp.expand(expr) == 0
        or sp.simplify(
            expr.subs({**dict(zip(C, map(sp.cos, Q), strict=True)), **dict(zip(S, map(sp.sin, Q), strict=True))})
        )
        == 0
    )


@pytest.fixture(scope="module")
def derived() -> dict[bool, sp.Matrix]:
    return {zo: symbolic_j33(zo) for zo in (False, True)}


def test_eq12_j33_matches_pinocchio(arm, random_q):
    assert np.abs(cf.j33(random_q, arm.zero_offset) - arm.jacobian(random_q, point=3, frame=3)).max() <= EXACT


def test_eq12_plain_formulas_match_sympy_rederivation(arm, random_q, derived):
    """The plain numpy ^3J_3 against ^3J_3 re-derived symbolically from Table 1 (eq. 7 in F_3)."""
    table = dh.dh_table(arm.zero_offset)
    values = dict(zip(("a1", "a2", "a3", "a4", "a5", "a6"), table[1:, 1], strict=True)) | {
        "d3": table[2, 2],
        "d5": table[4, 2],
    }
    J = derived[arm.zero_offset].subs({LENGTHS[k]: v for k, v in values.items()})
    f = sp.lambdify(Q, J, "numpy")
    ours = cf.j33(random_q, arm.zero_offset)
    for q, mine in zip(random_q[:200], ours[:200], strict=True):
        np.testing.assert_allclose(mine, np.array(f(*q), dtype=float), rtol=0, atol=EXACT)


def test_eq12_printed_entries_against_derivation(derived):
    """Every entry of the transcribed eq. (12) (columns 6, 7 restored) equals the derivation,
    except row 4 column 1: printed d3 S2 S3 + (a2 C2 + a1) S5, derived (d3 S2 + a2 C2 + a1) S3."""
    J = derived[False].applyfunc(to_cs)
    printed = _printed_eq12()
    wrong = [(i + 1, j + 1) for i in range(6) for j in range(7) if not _zero(J[i, j] - printed[i, j])]
    assert wrong == [(4, 1)]
    a1, a2, d3 = LENGTHS["a1"], LENGTHS["a2"], LENGTHS["d3"]
    assert _zero(J[3, 0] - (d3 * S[1] + a2 * C[1] + a1) * S[2])


def test_eq16_printed_is_the_zero_offset_derivation(derived):
    """The derivation with a1 … a6 = 0 is the zero-offset derivation (symbolically), and eq. (16) as
    printed equals it (numerically, at 50 random configurations, to rounding)."""
    table = dh.dh_table(zero_offset=True)
    reduced = derived[False].subs({LENGTHS[k]: 0 for k in ("a1", "a2", "a3", "a4", "a5", "a6")})
    assert all(_zero(x) for x in (reduced - derived[True]))
    rng = np.random.default_rng(16)
    f = sp.lambdify(Q, derived[True].subs({LENGTHS["d3"]: table[2, 2], LENGTHS["d5"]: table[4, 2]}), "numpy")
    for q in rng.uniform(-np.pi, np.pi, (50, 7)):
        np.testing.assert_allclose(_printed_eq16(q, table[2, 2], table[4, 2]), np.array(f(*q), float), atol=EXACT)


def test_eq16_zero_offset_j33_matches_pinocchio(random_q):
    from k1207 import K1207

    table = dh.dh_table(zero_offset=True)
    J_pin = K1207(zero_offset=True).jacobian(random_q, point=3, frame=3)
    assert np.abs(_printed_eq16(random_q, table[2, 2], table[4, 2]) - J_pin).max() <= EXACT
    assert np.abs(cf.j33(random_q, zero_offset=True) - J_pin).max() <= EXACT


def test_eq14_eq15_functions_match_pinocchio_and_sympy(arm, random_q):
    T = arm.link_transforms(random_q)
    assert np.abs(cf.p03(random_q, arm.zero_offset) - T[:, 3, :3, 3]).max() <= EXACT
    assert np.abs(cf.r03(random_q) - T[:, 3, :3, :3]).max() <= EXACT
    P, R = symbolic_p03_r03(arm.zero_offset)
    table = dh.dh_table(arm.zero_offset)
    lengths = {LENGTHS["a1"]: table[1, 1], LENGTHS["a2"]: table[2, 1], LENGTHS["d3"]: table[2, 2]}
    fP, fR = (sp.lambdify(Q, M.subs(lengths), "numpy") for M in (P, R))
    for q in random_q[:20]:
        np.testing.assert_allclose(cf.p03(q, arm.zero_offset), np.array(fP(*q), float).ravel(), atol=EXACT)
        np.testing.assert_allclose(cf.r03(q), np.array(fR(*q), float), atol=EXACT)


def test_eq13_j00_matches_pinocchio(arm, random_q):
    assert np.abs(cf.j00(random_q, arm.zero_offset) - arm.jacobian(random_q, point=0, frame=0)).max() <= EXACT


def test_eq11_j07_matches_pinocchio(arm, random_q):
    assert np.abs(cf.j07(random_q, arm.zero_offset) - arm.jacobian(random_q, point=7, frame=0)).max() <= EXACT


def test_eq11_eq13_printed_signs(offset_arm, random_q):
    """Eq. (13)'s +^0P̃_3 is right; eq. (11)'s +^0P̃_7 is wrong (−^0P̃_7 is right), with ^0P_i = O_i − O_0."""
    q = random_q[:100]
    J00 = offset_arm.jacobian(q, point=0, frame=0)
    P7 = offset_arm.link_transforms(q)[:, 7, :3, 3]
    printed = J00.copy()
    printed[:, 3:] += np.cross(P7[:, :, None], J00[:, :3], axisa=1, axisb=1, axisc=1)  # +P̃7 ω
    J07 = offset_arm.jacobian(q, point=7, frame=0)
    assert np.abs(printed - J07).max() > 0.1
    corrected = J00.copy()
    corrected[:, 3:] -= np.cross(P7[:, :, None], J00[:, :3], axisa=1, axisb=1, axisc=1)  # −P̃7 ω
    assert np.abs(corrected - J07).max() <= EXACT


def test_single_and_batch_shapes():
    q = np.linspace(-1, 1, 7)
    assert cf.j33(q).shape == (6, 7) and cf.j00(q).shape == (6, 7) and cf.j07(q).shape == (6, 7)
    assert cf.p03(q).shape == (3,) and cf.r03(q).shape == (3, 3)
    batch = np.tile(q, (3, 1))
    assert cf.j07(batch).shape == (3, 6, 7) and cf.p03(batch).shape == (3, 3)
    np.testing.assert_allclose(cf.j07(batch)[2], cf.j07(q), atol=0)


def test_bad_input():
    with pytest.raises(ValueError, match="7"):
        cf.j33(np.zeros(6))


@pytest.mark.parametrize("offset", [[1.0, 2.0], np.zeros((6, 3)), [[1.0, 2.0, 3.0, 4.0]]])
def test_shift_point_refuses_an_offset_that_is_not_a_3_vector(offset):
    """A 2-vector was silently read as (x, y, 0) by np.cross; a mismatched batch must not broadcast."""
    J = cf.j00(np.linspace(-1.0, 1.0, 7))
    with pytest.raises(ValueError, match="offset"):
        cf.shift_point(J, offset)
