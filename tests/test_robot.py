"""K1207 on Pinocchio against the package's own D-H iteration (eqs. 1, 7) and finite differences."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from k1207 import K1207, dh

from .helpers import fd_twist

EXACT = 1e-12  # two double-precision evaluations of the same products
FD_STEP = 1e-6  # central differences: truncation ~ h² ≈ 1e-12, rounding ~ 1e-16 / h ≈ 1e-10
FD_TOL = 1e-8


def test_fk_and_every_link_transform_match_reference(arm, random_q):
    ours = arm.link_transforms(random_q)
    ref = dh.link_transforms(random_q, arm.zero_offset)
    assert ours.shape == (len(random_q), 8, 4, 4)
    assert np.abs(ours - ref).max() <= EXACT
    assert np.abs(arm.fk(random_q) - ref[:, 7]).max() <= EXACT


def test_single_call_shapes(offset_arm):
    q = np.full(7, 0.3)
    assert offset_arm.fk(q).shape == (4, 4)
    assert offset_arm.link_transforms(q).shape == (8, 4, 4)
    assert offset_arm.jacobian(q).shape == (6, 7)


@pytest.mark.parametrize("point", range(8))
@pytest.mark.parametrize("frame", range(8))
def test_every_jacobian_matches_reference(arm, random_q, point, frame):
    ours = arm.jacobian(random_q, point=point, frame=frame)
    ref = dh.reference_jacobian(random_q, point, frame, arm.zero_offset)
    assert np.abs(ours - ref).max() <= EXACT


def test_j07_rows_are_omega_then_v(offset_arm):
    """Compare with Pinocchio's own [v; ω] frame Jacobian: the halves are swapped."""
    q = np.linspace(-1, 1, 7)
    model, data = offset_arm.model, offset_arm.data
    J_pin = pin.computeFrameJacobian(model, data, q, model.getFrameId("link_7"), pin.LOCAL_WORLD_ALIGNED)
    J = offset_arm.jacobian(q)
    np.testing.assert_allclose(J[:3], J_pin[3:], atol=EXACT)
    np.testing.assert_allclose(J[3:], J_pin[:3], atol=EXACT)


def _fd_twist(arm: K1207, q: np.ndarray, point: int, frame: int) -> np.ndarray:
    """Central differences of the pose of the end-effector-fixed point O_point, in frame F_frame."""
    T = arm.link_transforms(q)
    offset_in_7 = np.linalg.solve(T[7], T[point])[:3, 3]  # O_point as a point fixed to link 7
    J = fd_twist(arm.fk, q, FD_STEP, offset_in_7)  # in F_0
    R = T[frame][:3, :3].T
    return np.concatenate((R @ J[:3], R @ J[3:]))


@pytest.mark.parametrize(("point", "frame"), [(7, 0), (7, 7), (0, 0), (3, 3), (4, 2)])
def test_jacobians_match_finite_differences(arm, random_q, point, frame):
    for q in random_q[:40]:
        np.testing.assert_allclose(arm.jacobian(q, point, frame), _fd_twist(arm, q, point, frame), atol=FD_TOL)


def test_eq9_gram_determinant_is_independent_of_point_and_frame(arm, random_q):
    """eq. 9: det(J Jᵀ) is the same for every reference point a and frame r."""
    for q in random_q[:100]:
        dets = [np.linalg.det(J @ J.T) for J in (arm.jacobian(q, a, r) for a in range(8) for r in range(8))]
        assert np.ptp(dets) <= 1e-12 * max(1.0, abs(dets[0]))


def test_eq14_eq15_position_and_rotation_of_frame_3(arm, random_q):
    """0P3 (eq. 14) and 0R3 (eq. 15) as printed, against Pinocchio."""
    table = dh.dh_table(arm.zero_offset)
    a1, a2, d3 = table[1, 1], table[2, 1], table[2, 2]
    for q in random_q[:200]:
        C1, S1, C2, S2, C3, S3 = np.cos(q[0]), np.sin(q[0]), np.cos(q[1]), np.sin(q[1]), np.cos(q[2]), np.sin(q[2])
        r = d3 * S2 + a2 * C2 + a1
        P3 = np.array([C1 * r, S1 * r, d3 * C2 - a2 * S2])  # eq. 14
        R3 = np.array(
            [
                [C1 * C2 * C3 - S1 * S3, -C1 * C2 * S3 - S1 * C3, C1 * S2],
                [C1 * S3 + S1 * C2 * C3, C1 * C3 - S1 * C2 * S3, S1 * S2],
                [-S2 * C3, S2 * S3, C2],
            ]
        )  # eq. 15
        T3 = arm.link_transforms(q)[3]
        np.testing.assert_allclose(T3[:3, 3], P3, atol=EXACT)
        np.testing.assert_allclose(T3[:3, :3], R3, atol=EXACT)


def test_model_exposes_pinocchio_objects(offset_arm):
    assert isinstance(offset_arm.model, pin.Model) and isinstance(offset_arm.data, pin.Data)
    assert offset_arm.model.nq == 7
    assert [offset_arm.model.frames[i].name for i in offset_arm._link_ids] == [f"link_{i}" for i in range(8)]


@pytest.mark.parametrize("sew", ["conventional", "stereographic"])
def test_forward_kinematics_only_paths_equal_the_full_state(random_q, sew):
    """fk, link_transforms, elbow_angle and margins skip the Jacobians on the Pinocchio path: same values."""
    arm = K1207(backend="pinocchio", sew=sew)
    Q = random_q[:100]
    st = arm.state(Q)
    np.testing.assert_allclose(arm.fk(Q), st.end_effector, atol=EXACT)
    np.testing.assert_allclose(arm.link_transforms(Q), st.frames, atol=EXACT)
    np.testing.assert_allclose(arm.elbow_angle(Q), st.elbow.psi, atol=EXACT)  # NaN in the same rows
    for key, value in arm.margins(Q).items():
        np.testing.assert_allclose(value, arm.sew.margins(st.elbow)[key], atol=EXACT, err_msg=key)
    np.testing.assert_allclose(arm.fk(Q[0]), st.end_effector[0], atol=EXACT)
    assert isinstance(arm.elbow_angle(Q[0]), float)
