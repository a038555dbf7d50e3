"""The compiled IK loop takes ψ_t − ψ across the ±π cut the short way, without the Python fallback.

Seeds sit on the target pose with ψ = π − 0.03 (a point of the self-motion, checked here against
eq. 6 on the reference D-H iteration); the target ψ is 0.07 rad further on, i.e. −π + 0.04 after
wrapping. Wrapped, the ψ error is 0.07 rad and Newton converges in a few iterations; unwrapped it
is −2π + 0.07 and the loop heads the long way round. The test asserts the compiled loop's own
success (``k1207.ik.native.FALLBACKS``, the count of solves the Python solver finished, does not
move), the true residuals, and the iteration count.
"""

from __future__ import annotations

import numpy as np
import pytest

from k1207 import K1207
from k1207.dh import link_transforms
from k1207.exceptions import SelfMotionDiscontinuity
from k1207.ik import native

from .independent import psi_eq6, residuals, wrap

PSI_START = np.pi - 0.03
STEP = 0.07


@pytest.fixture(scope="module")
def seeds():
    arm = K1207()
    rng = np.random.default_rng(5)
    out = []
    while len(out) < 6:
        q = rng.uniform(-2.5, 2.5, 7)
        m = arm.margins(q)
        if m["p_norm"] < 5e-2 or m["vertical_margin"] < 5e-2:
            continue
        try:
            (q_pi,) = arm.self_motion(q, [PSI_START])
        except SelfMotionDiscontinuity:  # ψ = π − 0.03 not reached along this self-motion
            continue
        if abs(wrap(psi_eq6(link_transforms(q_pi)) - PSI_START)) > 1e-9:
            continue
        out.append(q_pi)
    return arm, out


def test_compiled_ik_crosses_the_psi_cut_the_short_way(seeds):
    arm, qs = seeds
    psi_t = float(wrap(PSI_START + STEP))  # −π + 0.04
    assert psi_t < -3.0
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
