"""SEWArm's own arguments: the vertical V̂ and how it meets the SEW angle."""

from __future__ import annotations

import numpy as np
import pytest

from k1207 import K1207, ConventionalSEW


def _psi_eq6(arm: K1207, q: np.ndarray, V: np.ndarray) -> float:
    """ψ by eq. 6 written here from the arm's link frames (S = O_1, E = O_4, W = O_7)."""
    T = arm.link_transforms(q)
    S, E, W = T[1, :3, 3], T[4, :3, 3], T[7, :3, 3]
    w_hat = (W - S) / np.linalg.norm(W - S)
    p = (E - S) - w_hat * (w_hat @ (E - S))
    return float(np.arctan2(w_hat @ np.cross(V, p), V @ p))


@pytest.mark.parametrize("vertical", [(0, 1, 1), (0.1, 0.2, 0.3), (1e-3, 0, 1), (3, -4, 12), (0, 0, 2)])
@pytest.mark.parametrize("backend", ["fast", "pinocchio"])
def test_any_vertical_direction_is_accepted(vertical, backend):
    """K1207(vertical=V) once refused about 35 % of directions (V normalised twice, compared exactly)."""
    arm = K1207(vertical=vertical, backend=backend)
    V = np.asarray(vertical, float) / np.linalg.norm(vertical)
    assert np.abs(arm.vertical - V).max() <= 1e-16
    q = np.array([0.3, -0.6, 0.4, 1.2, -0.5, 0.7, 0.2])
    assert abs(arm.elbow_angle(q) - _psi_eq6(arm, q, V)) <= 1e-12  # two roundings of the same atan2
    assert K1207(vertical=vertical, sew=ConventionalSEW(vertical), backend=backend).elbow_angle(q) == arm.elbow_angle(q)


def test_a_contradicting_vertical_is_refused():
    with pytest.raises(ValueError, match="contradicts the vertical"):
        K1207(vertical=(1, 0, 0), sew=ConventionalSEW((0, 1, 0)))
