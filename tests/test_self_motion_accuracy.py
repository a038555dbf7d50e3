"""Self-motion rows are within the tolerance self_motion promises (1e-12), in residuals recomputed here.

Every row must have 0T7 of the start (position m, orientation rad) and the requested ψ within
``tol`` = 1e-12 (the default). The residuals come from the reference D-H iteration and eq. 6
(tests/independent.py), not from the arm; they differ from the arm's own by FK rounding, at most
about 1e-14 (ψ: 1e-16 m / ‖p‖), added as ROUNDING. Measured worst on the correct code: 9.0e-13
(ψ row); a corrector loosened to 5·tol reaches 4.9e-12 here and fails.
"""

from __future__ import annotations

import numpy as np
import pytest

from k1207 import K1207
from k1207.dh import link_transforms

from .independent import residuals

TOL = 1e-12
ROUNDING = 2e-14
STARTS = [np.array([0.3, -0.6, 0.4, 1.2, -0.5, 0.7, 0.2]), np.array([1.0, 0.5, -0.3, 1.5, 0.2, -0.8, 0.4])]


@pytest.mark.parametrize("zero_offset", [False, True], ids=["offset", "zero_offset"])
@pytest.mark.parametrize("start", [0, 1])
def test_rows_within_tol_of_pose_and_psi(zero_offset, start):
    arm = K1207(zero_offset=zero_offset)
    q = STARTS[start]
    psis = np.linspace(-np.pi, np.pi, 73)
    rows = arm.self_motion(q, psis)
    res = residuals(rows, link_transforms(q, zero_offset)[7], psis, zero_offset)
    assert res.max() <= TOL + ROUNDING, res.max(axis=0)


def test_rows_within_a_tighter_requested_tol():
    """tol = 1e-13 is honoured too (measured ≤ 2.7e-15 on this path)."""
    arm = K1207()
    q = STARTS[0]
    psis = arm.elbow_angle(q) + np.linspace(-1.0, 1.0, 21)
    rows = arm.self_motion(q, psis, tol=1e-13)
    assert residuals(rows, link_transforms(q)[7], psis).max() <= 1e-13 + ROUNDING
