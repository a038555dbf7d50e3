"""dh.reference_jacobian (eq. 7, rows [ω; v]) against central differences of dh.link_transforms.

The reference Jacobian is what other tests compare the kernels and Pinocchio with, so it is
checked here on its own: column k is the rate of the end effector's frame when joint k turns —
ω from the rotation of ^0R_7 (skew part of Ṙ Rᵀ), v the velocity of the point of the end
effector's body that is at O_a — represented in frame r.
"""

from __future__ import annotations

import numpy as np
import pytest

from k1207 import dh

H = 1e-6  # central-difference step [rad]: truncation ~h² ≈ 1e-12, rounding ~1e-16/h ≈ 1e-10
# measured max |J − J_fd| ≤ 2.1e-10 over the cases below; asserted at 1e-9
FD_TOL = 1e-9


def _fd_jacobian(q: np.ndarray, point: int, frame: int, zero_offset: bool) -> np.ndarray:
    T0 = dh.link_transforms(q, zero_offset)
    body_point = np.linalg.solve(T0[7], np.append(T0[point, :3, 3], 1.0))  # O_a in F_7, fixed to the body
    R_r = T0[frame, :3, :3]
    J = np.empty((6, 7))
    for k in range(7):
        dq = np.zeros(7)
        dq[k] = H
        Tp, Tm = dh.link_transforms(q + dq, zero_offset)[7], dh.link_transforms(q - dq, zero_offset)[7]
        dR = (Tp[:3, :3] - Tm[:3, :3]) / (2 * H)
        W = dR @ T0[7, :3, :3].T  # ω̃ = Ṙ Rᵀ
        omega = np.array([W[2, 1] - W[1, 2], W[0, 2] - W[2, 0], W[1, 0] - W[0, 1]]) / 2
        v = ((Tp - Tm) @ body_point)[:3] / (2 * H)
        J[:3, k], J[3:, k] = R_r.T @ omega, R_r.T @ v
    return J


@pytest.mark.parametrize("zero_offset", [False, True])
@pytest.mark.parametrize(("point", "frame"), [(7, 0), (4, 2), (3, 3), (0, 7)])
def test_reference_jacobian_matches_central_differences(zero_offset, point, frame):
    rng = np.random.default_rng(100 * point + frame)
    for q in rng.uniform(-np.pi, np.pi, (5, 7)):
        J = dh.reference_jacobian(q, point, frame, zero_offset)
        assert np.abs(J - _fd_jacobian(q, point, frame, zero_offset)).max() <= FD_TOL
