"""The Pinocchio paths and the measures no other test pins down, against references computed here.

* J^ψ (eq. 20) of K1207(backend="pinocchio") and of SEWArm.from_urdf(urdf/k1207.urdf) against
  central differences of ψ (step and margins as in tests/helpers.py): measured ≤ 2.5e-9
  relative to ‖J^ψ‖, asserted at JPSI_REL = 2e-8.
* ``margins`` at ordinary configurations against p and ŵ × V̂ from the reference D-H iteration.
* ``singularities``: manipulability, σ_min of J^ee and of J^A, psi_gain, and
  |det J^A| = psi_gain · manipulability, against the reference Jacobian (eq. 7) and a
  finite-difference J^ψ.
* ``SEWArm.from_urdf(vertical=…, tolerances=…)``: both options take effect.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from k1207 import K1207, ElbowAngleUndefined, ElbowTolerances, SEWArm, dh

from .helpers import FD_STEP, central_differences, clear_for_fd
from .independent import psi_eq6, wrap

URDF = Path(__file__).resolve().parents[1] / "urdf" / "k1207.urdf"
FRAMES = dict(shoulder="link_1", elbow="link_4", wrist="link_7", end_effector="link_7")
X, Z = (1.0, 0.0, 0.0), (0.0, 0.0, 1.0)
JPSI_REL = 2e-8  # J^ψ against central differences of the arm's ψ, relative to ‖J^ψ‖; measured ≤ 2.5e-9
# J^ψ by central differences of eq. 6 on the reference iteration, at the same margins: its error δ
# moves σ_min(J^A), |J^ψ n| and |det J^A| / manipulability by at most δ. Measured ≤ 2.9e-10 ‖J^ψ‖
# (|J^ψ n|; σ_min: 2.4e-11), asserted at 2e-9 ‖J^ψ‖.
FD_PSI_REL = 2e-9


def _pinocchio_arms(vertical=Z, zero_offset=False) -> dict[str, object]:
    arms = {"K1207(backend='pinocchio')": K1207(zero_offset=zero_offset, vertical=vertical, backend="pinocchio")}
    if not zero_offset:
        arms["from_urdf"] = SEWArm.from_urdf(URDF, vertical=vertical, evaluator="pinocchio", **FRAMES)
    return arms


def _wrapped_difference(a, b):
    return wrap(a - b)


# -- J^ψ of the Pinocchio path --------------------------------------------------------------------


@pytest.mark.parametrize("vertical", [Z, X], ids=["+z", "+x"])
@pytest.mark.parametrize("zero_offset", [False, True], ids=["offset", "zero_offset"])
def test_pinocchio_elbow_jacobian_matches_central_differences(random_q, vertical, zero_offset):
    for name, arm in _pinocchio_arms(vertical, zero_offset).items():
        assert getattr(arm, "backend", "pinocchio") == "pinocchio"
        Q = random_q[:300][clear_for_fd(arm, random_q[:300])]
        assert len(Q) >= 100
        J = arm.elbow_jacobian(Q)
        fd = central_differences(arm.elbow_angle, Q, FD_STEP, _wrapped_difference)
        err = np.linalg.norm(J - fd, axis=-1) / np.linalg.norm(J, axis=-1)
        assert err.max() <= JPSI_REL, (name, err.max())
        single = arm.elbow_jacobian(Q[0])
        assert np.abs(single - J[0]).max() <= 1e-14 * np.linalg.norm(J[0])  # same path, same numbers
        assert np.abs(arm.augmented_jacobian(Q[0])[6] - J[0]).max() <= 1e-14 * np.linalg.norm(J[0])


# -- margins --------------------------------------------------------------------------------------


def _margins_by_hand(Q: np.ndarray, zero_offset: bool, vertical) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    T = dh.link_transforms(Q, zero_offset)
    S, E, W = T[:, 1, :3, 3], T[:, 4, :3, 3], T[:, 7, :3, 3]
    w = W - S
    w_norm = np.linalg.norm(w, axis=-1)
    w_hat = w / w_norm[:, None]
    p = (E - S) - w_hat * np.sum(w_hat * (E - S), axis=-1, keepdims=True)
    return np.linalg.norm(p, axis=-1), np.linalg.norm(np.cross(w_hat, vertical), axis=-1), w_norm


@pytest.mark.parametrize("vertical", [Z, X], ids=["+z", "+x"])
@pytest.mark.parametrize("zero_offset", [False, True], ids=["offset", "zero_offset"])
def test_margins_are_p_and_w_cross_vertical(random_q, vertical, zero_offset):
    """‖p‖ [m], ‖ŵ × V̂‖, ‖w‖ [m] on every path.

    ‖p‖, ‖w‖: measured ≤ 1.2e-15 m, asserted at 2e-15. ‖ŵ × V̂‖ (the arm divides ‖ℓ‖ by ‖w‖², this
    file crosses ŵ with V̂): rounding ≈ 1e-16 / ‖w‖ [m], so asserted at 5e-15 + 1e-15 m / ‖w‖;
    measured ≤ 4.5e-15 where ‖w‖ > 0.1 m and ≤ 2.2e-13 at the zero-offset arm's smallest ‖w‖.
    """
    p_norm, vertical_margin, w_norm = _margins_by_hand(random_q, zero_offset, np.array(vertical))
    arms = {"kernels": K1207(zero_offset=zero_offset, vertical=vertical), **_pinocchio_arms(vertical, zero_offset)}
    for name, arm in arms.items():
        m = arm.margins(random_q)
        assert np.abs(m["p_norm"] - p_norm).max() <= 2e-15, name
        assert np.all(np.abs(m["vertical_margin"] - vertical_margin) <= 5e-15 + 1e-15 / w_norm), name
        assert np.abs(m["w_norm"] - w_norm).max() <= 2e-15, name
        tol = arm.tolerances
        expected = (p_norm > tol.collinear) & (w_norm > tol.shoulder_wrist) & (vertical_margin > tol.vertical)
        assert np.array_equal(m["defined"], expected) and expected.sum() >= 990, name
        one = arm.margins(random_q[5])
        assert abs(one["p_norm"] - p_norm[5]) <= 2e-15 and abs(one["w_norm"] - w_norm[5]) <= 2e-15


# -- singularities --------------------------------------------------------------------------------


def _fd_elbow_jacobian(q: np.ndarray, zero_offset: bool) -> np.ndarray:
    """J^ψ by central differences of eq. 6 on the reference iteration (not the arm's ψ)."""
    return central_differences(lambda x: psi_eq6(dh.link_transforms(x, zero_offset)), q, FD_STEP, _wrapped_difference)


@pytest.mark.parametrize("zero_offset", [False, True], ids=["offset", "zero_offset"])
def test_singularity_measures_at_regular_points(random_q, zero_offset):
    """Against the reference J (eq. 7) and a finite-difference J^ψ: an error δ in J^ψ moves σ_min(J^A),
    |J^ψ n| and |det J^A| / manipulability by at most δ (Weyl; n is fixed by J^ee alone)."""
    checked = 0
    for backend in ("fast", "pinocchio"):
        arm = K1207(zero_offset=zero_offset, backend=backend)
        Q = random_q[:60][clear_for_fd(arm, random_q[:60])]
        for q in Q:
            rep = arm.singularities(q)
            J = dh.reference_jacobian(q, 7, 0, zero_offset)
            _, s, Vt = np.linalg.svd(J)
            n = Vt[-1]
            j_psi = _fd_elbow_jacobian(q, zero_offset)
            delta = FD_PSI_REL * np.linalg.norm(j_psi)
            assert rep.classification == "regular" and rep.psi_defined
            # J^ee from two routes: rounding only (measured rel. ≤ 6.7e-15), asserted at 5e-14
            assert rep.manipulability == pytest.approx(np.prod(s), rel=5e-14)
            # eq. 9 through det(J Jᵀ), which squares the condition number: measured 4.3e-13, asserted 4e-12
            assert rep.manipulability == pytest.approx(np.sqrt(np.linalg.det(J @ J.T)), rel=4e-12)
            assert rep.sigma_min_ee == pytest.approx(s[-1], rel=5e-14)
            sigma_a = np.linalg.svd(np.vstack((J, j_psi)), compute_uv=False)[-1]
            assert abs(rep.sigma_min_augmented - sigma_a) <= delta
            assert abs(rep.psi_gain - abs(j_psi @ n)) <= delta
            assert rep.psi_gain > 1e3 * rep.gain_tol  # regular: far from the algorithmic threshold
            # |det J^A| = psi_gain · manipulability, exactly in the arm's own J^A (measured rel. ≤ 1.8e-13)
            det = abs(np.linalg.det(arm.augmented_jacobian(q)))
            assert det == pytest.approx(rep.psi_gain * rep.manipulability, rel=1e-12)
            assert abs(abs(np.linalg.det(np.vstack((J, j_psi)))) - det) <= delta * rep.manipulability
            checked += 1
    assert checked >= 60


# -- from_urdf options ----------------------------------------------------------------------------


def test_from_urdf_vertical_is_used(random_q):
    arm = SEWArm.from_urdf(URDF, vertical=(2.0, 0.0, 0.0), **FRAMES)  # normalised to +x
    assert np.array_equal(arm.vertical, np.array(X))
    psi = arm.elbow_angle(random_q)
    ref = psi_eq6(dh.link_transforms(random_q), np.array(X))
    clear = arm.margins(random_q)["p_norm"] > 1e-3  # ψ rounding ≈ 1e-16 m / ‖p‖
    assert np.abs(wrap(psi - ref))[clear].max() <= 1e-12  # measured ≤ 1.2e-13
    assert np.abs(wrap(psi - psi_eq6(dh.link_transforms(random_q))))[clear].max() > 1.0  # V̂ = +z differs


def test_from_urdf_tolerances_are_used(random_q):
    p_norm, vertical_margin, w_norm = _margins_by_hand(random_q, False, np.array(Z))
    tol = ElbowTolerances(collinear=float(np.quantile(p_norm, 0.2)), vertical=float(np.quantile(vertical_margin, 0.3)))
    arm = SEWArm.from_urdf(URDF, tolerances=tol, **FRAMES)
    assert arm.tolerances is tol
    expected = (p_norm > tol.collinear) & (w_norm > tol.shoulder_wrist) & (vertical_margin > tol.vertical)
    assert 0.4 < expected.mean() < 0.7  # the options do cut
    assert np.array_equal(arm.margins(random_q)["defined"], expected)
    assert np.array_equal(np.isnan(arm.elbow_angle(random_q)), ~expected)
    collinear = int(np.flatnonzero((p_norm < 0.9 * tol.collinear) & (vertical_margin > 1.1 * tol.vertical))[0])
    vertical = int(np.flatnonzero((p_norm > 1.1 * tol.collinear) & (vertical_margin < 0.9 * tol.vertical))[0])
    with pytest.raises(ElbowAngleUndefined, match="collinear"):
        arm.elbow_angle(random_q[collinear])
    with pytest.raises(ElbowAngleUndefined, match="vertical"):
        arm.elbow_jacobian(random_q[vertical])
    with pytest.raises(ValueError, match="tolerances must be an ElbowTolerances"):
        SEWArm.from_urdf(URDF, tolerances=1e-3, **FRAMES)
