"""IK argument checks and the exact reduction of huge ψ targets.

Independent references: ψ residues from mpmath at 2000 bits (not our reduction); ψ of a returned q
from the reference D-H iteration (k1207.dh) with eq. 6 written out here (not Pinocchio).
"""

from __future__ import annotations

import math

import mpmath
import numpy as np
import pytest

from k1207 import K1207
from k1207.dh import link_transforms
from k1207.ik import self_motion, singularities, solve_ik
from k1207.ik.task import reduce_angle

SAMPLE_Q = np.array([0.3, -0.6, 0.4, 1.2, -0.5, 0.7, 0.2])


@pytest.fixture(scope="module")
def arm() -> K1207:
    return K1207()


def _residue(x: float) -> float:
    """x − 2πk in (−π, π], k = round(x / 2π), at 2000 bits, then rounded to a double."""
    with mpmath.workprec(2000):
        r = mpmath.mpf(x) - 2 * mpmath.pi * mpmath.nint(mpmath.mpf(x) / (2 * mpmath.pi))
        out = float(r)
    return math.pi if out == -math.pi else out


def _psi_reference(q: np.ndarray) -> float:
    """ψ (eq. 6, V̂ = +z) from the reference D-H iteration."""
    F = link_transforms(q, False)
    S, E, W = F[1, :3, 3], F[4, :3, 3], F[7, :3, 3]
    w_hat = (W - S) / np.linalg.norm(W - S)
    p = (E - S) - w_hat * (w_hat @ (E - S))
    return float(np.arctan2(w_hat @ np.cross((0.0, 0.0, 1.0), p), p[2]))


# -- huge ψ: reduced exactly -----------------------------------------------------------------------


@pytest.mark.parametrize(
    "x", [1e6, -1e6, 1e15, -3.5e15, 1e300, -1.7e308, 7.0, -7.0, 5 * math.pi, 2 * math.pi, math.pi, -math.pi]
)
def test_reduce_angle_equals_the_correctly_rounded_residue(x):
    # the float 2π alone errs by k · 2.4e-16 (3.9e-11 at 1e6, 0.039 at 1e15); exact reduction gives
    # the correctly rounded residue: equality (measured: every case equal)
    assert reduce_angle(x) == _residue(x)


def test_reduce_angle_on_random_magnitudes_is_correctly_rounded():
    rng = np.random.default_rng(16)
    xs = np.concatenate((rng.uniform(-20, 20, 300), rng.choice((-1, 1), 300) * 10 ** rng.uniform(0, 308, 300)))
    # within 1 ulp of the residue (measured: equal everywhere; the two-part constant used up to 5π is
    # accurate to ~1e-32, so a tie could round the other way)
    assert all(abs(reduce_angle(float(x)) - _residue(float(x))) <= math.ulp(abs(_residue(float(x)))) for x in xs)


@pytest.mark.parametrize("psi_big", [1e6, 1e15])
def test_ik_with_a_huge_psi_reaches_its_true_residue(arm, psi_big):
    T = arm.fk(SAMPLE_Q)
    r_true = _residue(psi_big)
    first = solve_ik(arm, T, r_true, q0=SAMPLE_Q)
    assert first.success, first.reason
    r = solve_ik(arm, T, psi_big, q0=first.q)
    assert r.success, r.reason
    assert r.psi == r_true
    # true ψ error of the returned q ≤ tol = 1e-12 plus the ~1e-15 rounding of the reference FK
    # (with the float 2π the error was 3.9e-11 at 1e6 and 0.039 at 1e15)
    err = abs(math.remainder(_psi_reference(r.q) - r_true, 2 * math.pi))
    assert err <= 1e-12 + 1e-14


# -- argument checks -------------------------------------------------------------------------------


@pytest.mark.parametrize("psi", ["0.5", b"0.5", True, np.bool_(False), None, [0.5], float("nan")])
def test_ik_refuses_a_psi_that_is_not_a_real_number(arm, psi):
    with pytest.raises(ValueError, match="psi"):
        solve_ik(arm, arm.fk(SAMPLE_Q), psi, q0=SAMPLE_Q)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"tol": True}, "tol"),
        ({"tol": "1e-6"}, "tol"),
        ({"tol": 0.0}, "tol"),
        ({"tol": float("inf")}, "tol"),
        ({"max_iter": True}, "max_iter"),
        ({"max_iter": 2.0}, "max_iter"),
        ({"seeds": True}, "seeds"),
        ({"seeds": 0}, "seeds"),
        ({"restarts": "no"}, "restarts"),
        ({"restarts": 0}, "restarts"),
    ],
)
def test_ik_refuses_loose_arguments(arm, kwargs, name):
    with pytest.raises(ValueError, match=name):
        solve_ik(arm, arm.fk(SAMPLE_Q), arm.elbow_angle(SAMPLE_Q), q0=SAMPLE_Q, **kwargs)


def test_ik_takes_numpy_scalars_for_tol_and_psi(arm):
    T, psi = arm.fk(SAMPLE_Q), arm.elbow_angle(SAMPLE_Q)
    r = solve_ik(arm, T, np.float32(psi), q0=SAMPLE_Q, tol=np.float32(1e-6), max_iter=np.int64(20))
    assert r.success and r.tol == float(np.float32(1e-6))
    assert r.psi == float(np.float32(psi))


@pytest.mark.parametrize("tol", [0, -1.0, float("nan"), "1e-12", True, None])
def test_self_motion_refuses_a_bad_tol(arm, tol):
    with pytest.raises(ValueError, match="tol"):
        self_motion(arm, SAMPLE_Q, [0.1], tol=tol)


@pytest.mark.parametrize("max_step", [3.0, 1.0 + 1e-9, 0.0, -0.1, float("nan"), "0.05", True])
def test_self_motion_refuses_a_bad_max_step(arm, max_step):
    with pytest.raises(ValueError, match="max_step"):
        self_motion(arm, SAMPLE_Q, [0.1], max_step=max_step)


def test_self_motion_at_the_largest_step_stays_on_the_branch(arm):
    # max_step = 1 rad (the bound) gives the same rows as the default 0.05 rad steps: one branch
    psis = np.linspace(-0.6, 0.6, 7)
    coarse = self_motion(arm, SAMPLE_Q, psis, max_step=1.0)
    fine = self_motion(arm, SAMPLE_Q, psis)
    # both are corrected to 1e-12 on the same component, whose points are isolated at fixed ψ: the
    # rows agree to rounding (measured 6.4e-15 rad); a jump to another branch would differ by ~1 rad
    assert np.max(np.abs(coarse - fine)) <= 1e-13


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"rank_tol": float("nan")}, "rank_tol"),
        ({"rank_tol": -1e-9}, "rank_tol"),
        ({"rank_tol": 1.0}, "rank_tol"),
        ({"rank_tol": "1e-9"}, "rank_tol"),
        ({"gain_tol": float("nan")}, "gain_tol"),
        ({"gain_tol": -1.0}, "gain_tol"),
    ],
)
def test_singularities_refuses_bad_tolerances(arm, kwargs, name):
    with pytest.raises(ValueError, match=name):
        singularities(arm, SAMPLE_Q, **kwargs)
