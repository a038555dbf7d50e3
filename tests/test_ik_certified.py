"""IK never claims a ψ residual below what ψ itself can be computed to (S, E, W nearly collinear)."""

from __future__ import annotations

import numpy as np
import pytest

from k1207 import K1207
from k1207.ik.solve import solve_ik


def _nearly_straight() -> tuple[K1207, np.ndarray]:
    """The zero-offset arm with q4 = 1e-4: ‖p‖ ≈ d3 d5 / (d3 + d5) · 1e-4 ≈ 2.7e-5 m, where ψ's own
    rounding (≈ 1e-16 m / ‖p‖ ≈ 4e-12 rad) exceeds tol = 1e-12."""
    arm = K1207(zero_offset=True)
    q = np.array([0.3, -0.7, 0.4, 1e-4, -0.5, 0.9, 0.2])
    p_norm = float(arm.margins(q)["p_norm"])
    assert 1e-5 < p_norm < 5e-5
    return arm, q


@pytest.mark.parametrize("solver", ["compiled", "python"])
def test_success_is_refused_where_psi_is_not_computable_to_tol(solver):
    """Found by the stress run: 1 in 10^5 targets 'succeeded' with a true ψ error of 3.8e-12 > 1e-12."""
    arm, q = _nearly_straight()
    T, psi = arm.fk(q), arm.elbow_angle(q)
    solve = arm.ik if solver == "compiled" else (lambda *a, **k: solve_ik(arm, *a, **k))
    strict = solve(T, psi, q0=q, tol=1e-12, restarts=False)
    assert not strict.success and "cannot be certified" in strict.reason and "|p| = " in strict.reason
    assert strict.q is not None and strict.max_residual <= 1e-12  # the numbers are there, the claim is not
    loose = solve(T, psi, q0=q, tol=1e-9, restarts=False)
    assert loose.success and loose.max_residual <= 1e-9
