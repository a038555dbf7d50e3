"""Numerical checks of the paper's numbered equations not covered elsewhere (see docs/paper-equations.md).

The vectors of section 2.2 are recomputed here from the reference D-H iteration (k1207.dh, eq. 1),
independently of k1207.elbow and of Pinocchio; the package's results are compared with them.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from k1207 import K1207, dh

from .helpers import FD_REL, FD_STEP, VERTICALS, central_differences, clear_for_fd, wrap

EXACT = 1e-12  # two double-precision evaluations of the same quantity
ANGLE = 1e-11  # ψ: rounding of ~1e-16 m in points, divided by margins ‖p‖, ‖ℓ‖/‖w‖² ≥ MARGIN below
MARGIN = 1e-3  # keep configurations this far (m, and sine) from the sets where ψ is undefined
FD_POINT = 1e-8  # point Jacobians by central differences, step FD_STEP: truncation ~ h² ≈ 1e-11, rounding ~ 1e-16 / h


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("...i,...i->...", a, b)


def _sew(q: np.ndarray, zero_offset: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """S = O_1, E = O_4, W = O_7 from the reference iteration (eq. 1)."""
    T = dh.link_transforms(q, zero_offset)
    return T[..., 1, :3, 3], T[..., 4, :3, 3], T[..., 7, :3, 3]


def _vectors(q: np.ndarray, zero_offset: bool, V: np.ndarray) -> dict[str, np.ndarray]:
    """w, e, ŵ, d, p, ℓ of section 2.2, written out again from the text."""
    S, E, W = _sew(q, zero_offset)
    w, e = W - S, E - S
    w_hat = _unit(w)
    d = w_hat * _dot(w_hat, e)[..., None]
    p = e - d
    ell = np.cross(np.cross(w, V), w)
    return {"w": w, "e": e, "w_hat": w_hat, "p": p, "ell": ell}


@pytest.fixture(scope="module")
def clear_q() -> np.ndarray:
    """1000 random configurations at least MARGIN away from both undefined sets for V̂ = +z and +x."""
    rng = np.random.default_rng(2026)
    q = rng.uniform(-np.pi, np.pi, size=(1500, 7))
    keep = np.ones(len(q), dtype=bool)
    for zero_offset in (False, True):
        for V in VERTICALS.values():
            v = _vectors(q, zero_offset, np.array(V))
            keep &= np.linalg.norm(v["p"], axis=-1) > MARGIN
            keep &= np.linalg.norm(np.cross(v["w_hat"], V), axis=-1) > MARGIN
    assert keep.sum() >= 1000
    return q[keep][:1000]


@pytest.mark.parametrize("vertical", VERTICALS.values(), ids=VERTICALS.keys())
def test_eq2_eq3_eq5_eq6_four_routes_to_psi_agree(arm, clear_q, vertical):
    """ψ from eq. 2 (ℓ̂, p̂), eq. 3 (unnormalised ℓ, p), eq. 5 (V̂, p̂ with α) and the package's eq. 6."""
    V = np.array(vertical)
    v = _vectors(clear_q, arm.zero_offset, V)
    p_hat, ell_hat, w_hat = _unit(v["p"]), _unit(v["ell"]), v["w_hat"]
    c2, s2 = _dot(ell_hat, p_hat), _dot(w_hat, np.cross(ell_hat, p_hat))  # eq. 2
    np.testing.assert_allclose(s2[:, None] * w_hat, np.cross(ell_hat, p_hat), atol=EXACT)  # s_ψ ŵ = ℓ̂ × p̂
    np.testing.assert_allclose(c2**2 + s2**2, 1.0, atol=EXACT)
    psi2 = np.arctan2(s2, c2)
    psi3 = np.arctan2(_dot(w_hat, np.cross(v["ell"], v["p"])), _dot(v["ell"], v["p"]))  # eq. 3
    alpha = 1.0 / _dot(ell_hat, V)
    c5, s5 = alpha * _dot(V, p_hat), alpha * _dot(w_hat, np.cross(V, p_hat))  # eq. 5 (unnumbered step)
    # α ≤ 1/MARGIN amplifies rounding: measured ≤ 8.8e-13, asserted at 5e-12
    np.testing.assert_allclose(c5, c2, atol=5e-12)
    np.testing.assert_allclose(s5, s2, atol=5e-12)
    psi6 = K1207(arm.zero_offset, vertical=vertical).elbow_angle(clear_q)  # eq. 6, Pinocchio points
    assert np.abs(wrap(psi3 - psi2)).max() <= ANGLE
    assert np.abs(wrap(psi6 - psi2)).max() <= ANGLE


@pytest.mark.parametrize("vertical", VERTICALS.values(), ids=VERTICALS.keys())
def test_eq4_ell_hat_decomposition(arm, clear_q, vertical):
    """ℓ̂ = α V̂ + β ŵ with α = 1/(ℓ̂ᵀV̂) > 0 and β = −α ŵᵀV̂; ℓ = g × w with g = w × V̂ (not w × ŵ)."""
    V = np.array(vertical)
    v = _vectors(clear_q, arm.zero_offset, V)
    ell_hat, w, w_hat = _unit(v["ell"]), v["w"], v["w_hat"]
    alpha = 1.0 / _dot(ell_hat, V)
    beta = -alpha * _dot(w_hat, V)
    assert np.all(alpha > 0)  # so the atan2 of eq. 6 has the quadrant of eq. 2
    np.testing.assert_allclose(alpha[:, None] * V + beta[:, None] * w_hat, ell_hat, atol=1e-13)  # measured 1.4e-14
    g = np.cross(w, V)  # corrected: the text prints g = w × ŵ, which is identically 0
    np.testing.assert_allclose(np.cross(g, w), v["ell"], atol=EXACT)
    np.testing.assert_allclose(_dot(v["ell"], g), 0.0, atol=EXACT)
    np.testing.assert_allclose(_dot(V, g), 0.0, atol=EXACT)
    assert np.abs(np.cross(w, w_hat)).max() <= EXACT  # the printed g vanishes: an erratum


def test_eq6_e_and_w_are_0P4_and_0P7(arm, random_q):
    """Text after eq. 6: ^0e = ^0P_4 and ^0w = ^0P_7, true because S = O_1 = O_0 (row 1 of Table 1 is 0)."""
    T = arm.link_transforms(random_q)
    g = arm.state(random_q).elbow
    assert np.abs(T[:, 1, :3, 3]).max() <= EXACT
    assert np.abs(g.e - T[:, 4, :3, 3]).max() <= EXACT
    assert np.abs(g.w - T[:, 7, :3, 3]).max() <= EXACT


def _skew(r: np.ndarray) -> np.ndarray:
    x, y, z = r
    return np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]])


def _eq8(J_sb: np.ndarray, R_rs: np.ndarray, P_ab_in_s: np.ndarray, sign: float) -> np.ndarray:
    """diag(R, R) · [I 0; sign·P̃_{a,b} I] · ^sJ_b, with P_{a,b} = a − b represented in F_s."""
    Z, I = np.zeros((3, 3)), np.eye(3)
    return np.block([[R_rs, Z], [Z, R_rs]]) @ np.block([[I, Z], [sign * _skew(P_ab_in_s), I]]) @ J_sb


def test_eq8_change_of_point_and_frame(arm, random_q):
    """Eq. 8 holds with −P̃_{a,b} (P_{a,b} = a − b); the printed +P̃_{a,b} fails whenever a ≠ b."""
    rng = np.random.default_rng(8)
    worst = 0.0
    for q in random_q[:200]:
        a, b, r, s = rng.integers(0, 8, size=4)
        T = arm.link_transforms(q)
        R_rs = T[r, :3, :3].T @ T[s, :3, :3]
        P_ab_in_s = T[s, :3, :3].T @ (T[a, :3, 3] - T[b, :3, 3])
        J_sb, J_ra = arm.jacobian(q, point=b, frame=s), arm.jacobian(q, point=a, frame=r)
        worst = max(worst, np.abs(_eq8(J_sb, R_rs, P_ab_in_s, -1.0) - J_ra).max())
        if np.linalg.norm(P_ab_in_s) > 1e-3:
            assert np.abs(_eq8(J_sb, R_rs, P_ab_in_s, +1.0) - J_ra).max() > 1e-6
    assert worst <= EXACT


def test_eq10_j00_columns(arm, random_q):
    """Eq. 10 with last column ẑ_7 × ^0P_{0,7} (printed: ^0P_{0,2}) and ^0P_{0,i} = −^0P_i, against Pinocchio."""
    T = arm.link_transforms(random_q)
    z, P = T[:, 1:, :3, 2], T[:, 1:, :3, 3]  # ^0ẑ_i = ^0R_i e_3 and ^0P_i, i = 1 … 7
    J00 = np.concatenate((z, np.cross(z, -P)), axis=-1).swapaxes(-1, -2)  # ^0P_{0,i} = −^0P_i
    J_pin = arm.jacobian(random_q, point=0, frame=0)
    assert np.abs(J00 - J_pin).max() <= EXACT
    printed = J00.copy()
    printed[:, 3:, 6] = np.cross(z[:, 6], -P[:, 1])  # the printed ^0P_{0,2} in column 7
    assert np.abs(printed - J_pin).max() > 1e-3
    text_convention = np.concatenate((z, np.cross(z, P)), axis=-1).swapaxes(-1, -2)  # "P_{i,j} = O_j − O_i"
    assert np.abs(text_convention[:, 3:, 1:] - J_pin[:, 3:, 1:]).max() > 1e-3


def _point_jacobian_fd(q: np.ndarray, zero_offset: bool, link: int) -> np.ndarray:
    """Central differences of O_link from the reference iteration, (N, 3, 7)."""
    return central_differences(lambda x: dh.link_transforms(x, zero_offset)[..., link, :3, 3], q, FD_STEP)


def _link_point_jacobian(arm: K1207, q: np.ndarray, link: int) -> np.ndarray:
    """Pinocchio's linear Jacobian of the origin of link frame ``link`` (a point of that link), (N, 3, 7)."""
    frame_id = arm.model.getFrameId(f"link_{link}")
    return np.array(
        [pin.computeFrameJacobian(arm.model, arm.data, qi, frame_id, pin.LOCAL_WORLD_ALIGNED)[:3] for qi in q]
    )


@pytest.mark.parametrize(("eq", "link"), [(17, 4), (18, 7)], ids=["eq17_E", "eq18_W"])
def test_eq17_eq18_elbow_and_wrist_jacobians(arm, random_q, eq, link):
    """E (eq. 17), W (eq. 18): columns ẑ_i × P_{k,i}, P_{k,i} = O_k − O_i (eq. 7's convention), for
    i ≤ 3 (E) or i ≤ 6 (W) and zero after; against Pinocchio's point Jacobian and finite differences."""
    T = arm.link_transforms(random_q)
    z, O = T[:, 1:, :3, 2], T[:, 1:, :3, 3]
    last = 3 if link == 4 else 6
    cols = np.cross(z[:, :last], T[:, link, None, :3, 3] - O[:, :last]).swapaxes(-1, -2)
    formula = np.concatenate((cols, np.zeros((len(random_q), 3, 7 - last))), axis=-1)
    J_pin = _link_point_jacobian(arm, random_q, link)
    assert np.abs(formula - J_pin).max() <= EXACT
    assert np.abs(formula[:100] - _point_jacobian_fd(random_q[:100], arm.zero_offset, link)).max() <= FD_POINT
    if link == 7:  # text after eq. 18: the v block of ^0J_7 is W
        assert np.abs(formula - arm.jacobian(random_q)[:, 3:]).max() <= EXACT
    flipped = np.cross(z[:, :last], O[:, :last] - T[:, link, None, :3, 3]).swapaxes(-1, -2)  # "P_{i,j} = O_j − O_i"
    assert np.abs(flipped + J_pin[..., :last]).max() <= EXACT  # gives −E, −W: the wrong sign


@pytest.mark.parametrize("vertical", VERTICALS.values(), ids=VERTICALS.keys())
def test_eq19a_eq19b_agree_with_finite_differences(arm, clear_q, vertical):
    """ψ̇ along a random θ̇: eq. 19a (ṗ, ℓ̇ by central differences), eq. 19b (E, W from Pinocchio) and
    central differences of ψ agree to FD_REL relative error (step and tolerance: tests/helpers.py);
    eq. 19b and the package's eq. 20 agree to rounding."""
    V = np.array(vertical)
    k = K1207(arm.zero_offset, vertical=vertical)
    rng = np.random.default_rng(19)
    q = clear_q[clear_for_fd(k, clear_q)][:300]
    qdot = rng.normal(size=q.shape)
    v = _vectors(q, arm.zero_offset, V)
    plus, minus = (_vectors(q + sgn * FD_STEP * qdot, arm.zero_offset, V) for sgn in (1, -1))
    p_dot = (plus["p"] - minus["p"]) / (2 * FD_STEP)
    ell_dot = (plus["ell"] - minus["ell"]) / (2 * FD_STEP)
    p, ell, w, w_hat, e = v["p"], v["ell"], v["w"], v["w_hat"], v["e"]
    p_n, ell_n, w_n = (np.linalg.norm(x, axis=-1) for x in (p, ell, w))
    wxp, wxl = np.cross(w_hat, _unit(p)), np.cross(w_hat, _unit(ell))
    psi_dot_a = _dot(wxp, p_dot) / p_n - _dot(wxl, ell_dot) / ell_n  # eq. 19a
    st = k.state(q)
    Jl = _link_point_jacobian(k, q, 4), _link_point_jacobian(k, q, 7)  # E, W (eqs. 17, 18; S = O_1 is fixed)
    e_dot, w_dot = (np.einsum("nij,nj->ni", J, qdot) for J in Jl)
    psi_dot_b = _dot(wxp, e_dot - (_dot(w_hat, e) / w_n)[:, None] * w_dot) / p_n + (_dot(V, w) / ell_n) * _dot(
        wxl, w_dot
    )  # eq. 19b
    psi_fd = wrap(k.elbow_angle(q + FD_STEP * qdot) - k.elbow_angle(q - FD_STEP * qdot)) / (2 * FD_STEP)
    scale = np.maximum(1.0, np.abs(psi_fd))
    assert np.all(np.abs(psi_dot_a - psi_fd) <= FD_REL * scale)
    assert np.all(np.abs(psi_dot_b - psi_fd) <= FD_REL * scale)
    # same formula, different order of operations: rounding ≈ 1e-16 · (terms up to 1/FD_MARGIN)
    assert np.all(np.abs(psi_dot_b - np.einsum("nj,nj->n", st.elbow_jacobian, qdot)) <= EXACT * scale)
