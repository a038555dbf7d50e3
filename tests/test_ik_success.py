"""IK's success flag is exactly `every true residual ≤ tol`, on both sides of tol.

Short runs (max_iter 2–3 from a perturbed seed, no restarts, tol = 1e-6) stop at all sorts of
residuals, some in (tol, 10·tol]: there the flag must be False, just below tol True. The
residuals are recomputed here from the returned q (reference D-H iteration and eq. 6,
tests/independent.py), not read from the result. A success test loosened to ≤ 10·tol fails the
in-band cases.
"""

from __future__ import annotations

import numpy as np
import pytest

from k1207 import K1207
from k1207.ik import solve_ik

from .independent import residuals

TOL = 1e-6
N_RUNS = 150
# The reported residuals against this file's (position m, orientation rad, ψ rad): rounding of two FK
# routes (≈ 1e-16 m at 1 m), log3 vs the chord angle, and ψ's rounding ≈ 1e-16 m / ‖p‖ with ‖p‖ ≥ 1e-2 m.
# Measured ≤ (2.4e-16, 9.8e-16, 7.8e-15) on the 150 runs; asserted at (2e-15, 5e-15, 2e-14).
AGREE = np.array([2e-15, 5e-15, 2e-14])


@pytest.fixture(scope="module")
def short_runs():
    arm = K1207()
    rng = np.random.default_rng(17)
    out = []
    while len(out) < N_RUNS:
        q = rng.uniform(-np.pi, np.pi, 7)
        if arm.margins(q)["p_norm"] < 1e-2 or arm.margins(q)["vertical_margin"] < 1e-2:
            continue  # ψ nearly undefined: not a meaningful target
        T, psi = arm.fk(q), arm.elbow_angle(q)
        sigma, max_iter = (0.05, 0.1, 0.2)[len(out) % 3], (2, 3)[len(out) % 2]
        r = solve_ik(arm, T, psi, q0=q + rng.normal(0, sigma, 7), tol=TOL, max_iter=max_iter, restarts=False)
        out.append((T, psi, r))
    return out


def test_success_is_exactly_max_residual_at_most_tol(short_runs):
    below = in_band = 0
    for T, psi, r in short_runs:
        assert r.q is not None
        true = residuals(r.q, T, psi)
        worst = float(true.max())
        assert abs(worst - TOL) > AGREE.max()  # unambiguous side of tol (measured gap ≥ 1.3e-7)
        assert r.success == (worst <= TOL), (r.reason, true)
        assert (r.reason == "converged") == r.success, r.reason  # "converged" is never said of a failure
        below += worst <= TOL
        in_band += TOL < worst <= 10 * TOL
    # both sides of the boundary are exercised: runs just above tol (measured 9 of 150) and below it (55)
    assert in_band >= 3 and below >= 20, (in_band, below)


def test_reported_residuals_are_the_true_ones(short_runs):
    for T, psi, r in short_runs:
        true = residuals(r.q, T, psi)
        reported = np.array([r.position_residual, r.orientation_residual, r.psi_residual])
        assert np.all(np.abs(reported - true) <= AGREE), (reported, true)
        assert r.max_residual == max(reported)
        assert r.tol == TOL


def test_converged_runs_reach_tol_exactly_in_the_true_residuals():
    """Default tol 1e-12 from a close seed: success, and each true residual ≤ 1e-12 (+ the rounding AGREE)."""
    arm = K1207()
    rng = np.random.default_rng(3)
    for _ in range(10):
        q = rng.uniform(-np.pi, np.pi, 7)
        if arm.margins(q)["p_norm"] < 1e-2 or arm.margins(q)["vertical_margin"] < 1e-2:
            continue
        T, psi = arm.fk(q), arm.elbow_angle(q)
        r = solve_ik(arm, T, psi, q0=q + 0.05, restarts=False)
        assert r.success and r.reason == "converged"
        assert np.all(residuals(r.q, T, psi) <= 1e-12 + AGREE)
