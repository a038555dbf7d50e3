"""The compiled IK (``arm.ik``, single and batch): success is exactly `every true residual ≤ tol`.

The same short runs as tests/test_ik_success.py (max_iter 2–3 from a perturbed seed, no restarts,
tol = 1e-6) through :func:`k1207.ik.solve` and :func:`k1207.ik.solve_batch`, the compiled loop the
K-1207 runs by default. Residuals are recomputed from the returned q (reference D-H iteration and
eq. 6, tests/independent.py). A compiled success test loosened to ≤ 10·tol fails the in-band runs.
"""

from __future__ import annotations

import numpy as np
import pytest

from k1207 import K1207

from .independent import residuals

TOL = 1e-6
N_RUNS = 120
# Rounding of two FK routes, log3 vs the chord angle and ψ's rounding (≈ 1e-16 m / ‖p‖, ‖p‖ ≥ 1e-2 m):
# reported vs recomputed residuals measured ≤ 3.1e-15 on these runs; |worst − tol| is asserted > 2e-14
# (measured gap ≥ 1.3e-7), so each run is on an unambiguous side of tol.
AGREE = 2e-14


@pytest.fixture(scope="module")
def cases():
    arm = K1207()
    rng = np.random.default_rng(1207)
    out = []
    while len(out) < N_RUNS:
        q = rng.uniform(-np.pi, np.pi, 7)
        m = arm.margins(q)
        if m["p_norm"] < 1e-2 or m["vertical_margin"] < 1e-2:
            continue  # ψ nearly undefined: not a meaningful target
        sigma, max_iter = (0.05, 0.1, 0.2)[len(out) % 3], (2, 3)[len(out) % 2]
        out.append((arm.fk(q), arm.elbow_angle(q), q + rng.normal(0, sigma, 7), max_iter))
    return arm, out


def _check(results, targets):
    below = in_band = 0
    for r, (T, psi, _, _) in zip(results, targets, strict=True):
        assert r.q is not None
        worst = float(residuals(r.q, T, psi).max())
        assert abs(worst - TOL) > AGREE  # an unambiguous side of tol
        assert r.success == (worst <= TOL), (r.reason, worst)
        assert (r.reason == "converged") == r.success, r.reason
        below += worst <= TOL
        in_band += TOL < worst <= 10 * TOL
    return below, in_band


def test_compiled_single_success_is_exactly_max_residual_at_most_tol(cases):
    arm, targets = cases
    assert arm.compiled is not None  # the compiled loop, not the Python fallback alone
    results = [arm.ik(T, psi, q0=q0, tol=TOL, max_iter=it, restarts=False) for T, psi, q0, it in targets]
    below, in_band = _check(results, targets)
    assert in_band >= 3 and below >= 20, (in_band, below)  # both sides exercised: measured 7 in band, 45 below


def test_compiled_batch_success_is_exactly_max_residual_at_most_tol(cases):
    arm, targets = cases
    below = in_band = 0
    for it in (2, 3):
        rows = [t for t in targets if t[3] == it]
        Ts = np.array([t[0] for t in rows])
        psis = np.array([t[1] for t in rows])
        q0s = np.array([t[2] for t in rows])
        batch = arm.ik(Ts, psis, q0s=q0s, tol=TOL, max_iter=it, restarts=False)
        b, i = _check([batch.result(n) for n in range(len(rows))], rows)
        below, in_band = below + b, in_band + i
    assert in_band >= 3 and below >= 20, (in_band, below)  # measured 7 in band, 45 below (as single calls)
