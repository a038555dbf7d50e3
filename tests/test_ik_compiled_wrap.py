"""The compiled IK loop takes ψ_t − ψ across the ±π cut the short way, without the Python fallback.

Seeds sit on the target pose with ψ = ±(π − 0.03) (a point of the self-motion, checked here
against eq. 6 on the reference D-H iteration); the target ψ is 0.07 rad further on across the cut,
i.e. ∓(π − 0.04) after wrapping, in both directions. Wrapped, the ψ error is ±0.07 rad and Newton
converges in a few iterations; unwrapped it is ∓(2π − 0.07) and the loop heads the long way
round. Seeds are taken into (−π, π] and kept only inside the joint limits (so the loop's
projection onto the limits leaves them as they are), away from singularities of J^A. The test
asserts the compiled loop's own success (``k1207.ik.native.FALLBACKS``, the count of solves the
Python solver finished, does not move), the true residuals, and the iteration count.
"""

from __future__ import annotations

import numpy as np
import pytest

from k1207 import K1207
from k1207.dh import link_transforms
from k1207.exceptions import SelfMotionDiscontinuity
from k1207.ik import native

from .independent import psi_eq6, residuals, wrap

STEP = 0.07


@pytest.fixture(scope="module", params=[1.0, -1.0], ids=["up-across-pi", "down-across-minus-pi"])
def seeds(request):
    sign = request.param
    start = sign * (np.pi - 0.03)
    arm = K1207()
    rng = np.random.default_rng(5)
    out = []
    while len(out) < 6:
        q = rng.uniform(-2.5, 2.5, 7)
        m = arm.margins(q)
        if m["p_norm"] < 5e-2 or m["vertical_margin"] < 5e-2:
            continue
        try:
            (q_pi,) = arm.self_motion(q, [start])
        except SelfMotionDiscontinuity:  # this ψ not reached along this self-motion
            continue
        q_pi = wrap(q_pi)
        if abs(wrap(psi_eq6(link_transforms(q_pi)) - start)) > 1e-9:
            continue
        if np.any(q_pi < arm.model.lowerPositionLimit) or np.any(q_pi > arm.model.upperPositionLimit):
            continue
        if arm.singularities(q_pi).sigma_min_augmented < 0.02:
            continue  # near an algorithmic singularity Newton is slow (measured: 26 iterations at 0.011)
        out.append(q_pi)
    return arm, out, start, sign


def test_compiled_ik_crosses_the_psi_cut_the_short_way(seeds):
    arm, qs, start, sign = seeds
    psi_t = float(wrap(start + sign * STEP))  # ∓(π − 0.04): across the cut
    assert sign * psi_t < -3.0
    before = native.FALLBACKS[0]
    for q in qs:
        T = arm.fk(q)
        r = arm.ik(T, psi_t, q0=q, restarts=False)
        assert r.success, r.reason
        # true residuals from the reference D-H iteration and eq. 6; IK's tol 1e-12 plus rounding
        # (measured ≤ 6.2e-16 here), asserted at 1e-12 + 2e-14
        assert np.all(residuals(r.q, T, psi_t) <= 1e-12 + 2e-14)
        # a 0.07 rad ψ step from the exact pose: Newton needs a handful (measured ≤ 5); asserted ≤ 10
        assert r.iterations <= 10, r.iterations
    assert native.FALLBACKS[0] == before  # every solve finished in the compiled loop
