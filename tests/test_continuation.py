"""Continuation through folds of ψ (k1207.ik.continuation): folds bracketed and bisected, never stepped over.

The fold case is found deterministically: the first of 40 seeded random configurations of the
offset K-1207 whose self-motion loop has folds (dψ/ds changes sign). Independent checks: poses and
ψ from the reference D-H iteration (k1207.dh.link_transforms, not Pinocchio, ψ from eq. 6 written
out in tests.test_ik), null vectors from the reference Jacobian (eq. 7), dψ/ds by central
differences, the fold value against a dense grid of ψ along the path.
"""

from __future__ import annotations

import numpy as np
import pytest

from k1207 import K1207, SelfMotionDiscontinuity
from k1207.dh import reference_jacobian
from k1207.ik.continuation import Path, _passes, scan
from k1207.ik.limits import JointLimits
from k1207.ik.solve import solve_ik
from tests.test_ik import ROUNDING, _angle_between, _limited_arm, _reference, _wrapped


def _loop_folds(arm, q: np.ndarray) -> list:
    """Walk the whole self-motion loop through q (no clamped limits); the folds met, in order."""
    path = Path(arm, q, arm.fk(q), JointLimits.of(arm), 0.4, None)
    n0, folds = path.point.n, []
    for _ in range(1000):
        a, _, h, fold = path.step()
        if fold is not None:
            folds.append(fold[0])
        if path.travelled > 0.8 and _passes(path, a, h, q, n0):
            return folds
    raise AssertionError("the loop did not close")


@pytest.fixture(scope="module")
def fold_case(offset_arm):
    """(q, folds) for the first seeded configuration whose loop has folds (row 5 of seed 16)."""
    for q in np.random.default_rng(16).uniform(-np.pi, np.pi, (40, 7)):
        folds = _loop_folds(offset_arm, q)
        if folds:
            return q, folds
    raise AssertionError("no fold among 40 seeded configurations")


def _null(q: np.ndarray) -> np.ndarray:
    return np.linalg.svd(reference_jacobian(q, 7, 0, False))[2][-1]


def _psi_rate(q: np.ndarray, h: float = 1e-5) -> float:
    """dψ/ds along the reference null vector by central differences (truncation ~1e-10, rounding ~1e-11)."""
    n = _null(q)
    return (_reference(q + h * n, False)[1] - _reference(q - h * n, False)[1]) / (2 * h)


def _grid_extremum(arm, fold, width: float = 4e-3, k: int = 801) -> tuple[float, float]:
    """(min, max) of reference ψ over path points σ ∈ [−width, width] around the fold (each checked on the pose)."""
    path = Path(arm, fold.q, arm.fk(fold.q), JointLimits.of(arm), 0.4, None)
    T = _reference(fold.q, False)[0]
    values = []
    for s in np.linspace(-width, width, k):
        p = path.at(path.point, float(s))
        T_p, psi_p = _reference(p.q, False)
        assert np.max(np.abs(T_p - T)) <= 1e-12 + ROUNDING
        values.append(fold.psi + np.angle(np.exp(1j * (psi_p - fold.psi))))
    return min(values), max(values)


def test_the_folds_are_extrema_of_psi_found_by_bisection(offset_arm, fold_case):
    _, folds = fold_case
    assert len(folds) >= 2 and len(folds) % 2 == 0  # folds of ψ on a closed loop come in pairs
    for fold in folds:
        psi_ref = _reference(fold.q, False)[1]
        assert _wrapped(psi_ref - fold.psi) <= 1e-13  # measured ~1e-15
        # dψ/ds = 0 there (measured ≤ 6.7e-7: bisection stops at bracket·|dψ/ds| ≤ 1e-10), J^ee regular
        assert abs(_psi_rate(fold.q)) <= 5e-6
        J = reference_jacobian(fold.q, 7, 0, False)
        manip = np.sqrt(np.linalg.det(J @ J.T))
        assert np.linalg.svd(J, compute_uv=False)[-1] > 1e-3
        # det J^A = ±(J^ψ n)·√det(J Jᵀ): small relative to the manipulability (J^ψ by central differences;
        # measured ratio ≤ 6.7e-7)
        grad = np.array(
            [
                (_reference(fold.q + 1e-6 * e, False)[1] - _reference(fold.q - 1e-6 * e, False)[1]) / 2e-6
                for e in np.eye(7)
            ]
        )
        assert abs(np.linalg.det(np.vstack((J, grad)))) <= 5e-6 * manip
        # the bisected value is the extremum of ψ along the path to 1e-9 (the required accuracy; measured
        # ≤ 4e-12 against a dense grid of reference ψ, 1e-5 apart, around it)
        lo, hi = _grid_extremum(offset_arm, fold)
        extreme = lo if abs(lo - fold.psi) < abs(hi - fold.psi) else hi
        assert abs(extreme - fold.psi) <= 1e-9
        assert lo >= fold.psi - 1e-9 or hi <= fold.psi + 1e-9  # one-sided: an extremum, not a crossing


def test_self_motion_stops_at_the_bisected_fold(offset_arm, fold_case):
    q, folds = fold_case
    psi0 = offset_arm.elbow_angle(q)
    first = folds[0]  # ψ falls from ψ0 to this minimum
    assert first.psi < psi0
    with pytest.raises(SelfMotionDiscontinuity, match="psi") as info:
        offset_arm.self_motion(q, [0.5 * (psi0 + first.psi), first.psi - 1e-3])
    assert info.value.rows.shape == (1, 7)
    lo, _ = _grid_extremum(offset_arm, first)
    assert abs(info.value.psi_reached - lo) <= 1e-9


def _check_rows(arm, q, rows, psis, tol=1e-12):
    T = _reference(q, False)[0]
    for row, psi in zip(rows, psis, strict=True):
        T_r, psi_r = _reference(row, False)
        # pose kept to 1e-12 (the requirement; measured ≤ 6e-16) and ψ to tol (measured ≤ 9e-16),
        # recomputed by the reference iteration
        assert np.linalg.norm(T_r[:3, 3] - T[:3, 3]) <= 1e-12
        assert _angle_between(T_r[:3, :3], T[:3, :3]) <= 1e-12
        assert _wrapped(psi_r - psi) <= tol + ROUNDING


def test_through_folds_follows_the_loop_past_both_folds(offset_arm, fold_case):
    q, folds = fold_case
    psi0 = offset_arm.elbow_angle(q)
    low, high = folds[0].psi, folds[1].psi  # ψ falls to `low`, rises to `high`, then falls round the loop
    assert low < psi0 < high and high - low < 0.1
    inner, upper = low + 0.3 * (high - low), low + 0.7 * (high - low)
    psis = [inner, upper, inner, psi0 - 1.0, psi0 - 3.5, psi0 - 6.0, psi0]
    with pytest.raises(SelfMotionDiscontinuity):
        offset_arm.self_motion(q, psis)  # the default stops at the first fold
    rows = offset_arm.self_motion(q, psis, through_folds=True)
    assert rows.shape == (7, 7)
    _check_rows(offset_arm, q, rows, psis)
    # the three rows in the fold window are the three different crossings (falling, rising, falling)
    d = lambda a, b: np.linalg.norm(np.angle(np.exp(1j * (a - b))))  # noqa: E731
    assert min(d(rows[0], rows[1]), d(rows[1], rows[2]), d(rows[0], rows[2])) > 0.05
    # ψ winds once round this loop: the last target ψ0 is met again only back at q (mod 2π)
    assert d(rows[-1], q) <= 1e-13  # measured 4e-15 (both polished to rounding)
    # along the direction of travel, ψ rises between the first two crossings (through the minimum)
    n = _null(rows[0])
    step = rows[0] + 1e-4 * n if (rows[1] - rows[0]) @ n > 0 else rows[0] - 1e-4 * n
    assert _reference(step, False)[1] < inner  # at row 0 ψ still falls towards `low`


@pytest.fixture(scope="module")
def limited_fold():
    """The K-1207 with clamped limits ±0.3 rad around the first fold (a minimum) of row 10's loop."""
    arm = K1207()
    q = np.random.default_rng(16).uniform(-np.pi, np.pi, (40, 7))[10]
    fold = _loop_folds(arm, q)[0]
    assert abs(_psi_rate(fold.q)) < 5e-6  # measured 6.0e-7, equal to |J^psi n| there
    lo = _grid_extremum(arm, fold)[0]
    assert abs(lo - fold.psi) <= 1e-9  # a minimum of ψ
    return _limited_arm(fold.q, 0.3), fold


def test_the_walk_reports_the_fold_value_as_the_end_of_its_range(limited_fold):
    arm, fold = limited_fold
    T = arm.fk(fold.q)
    path = Path(arm, fold.q, T, JointLimits.of(arm), 0.4, None)
    start = path.at(path.point, 0.15).q  # on the pose, 0.15 rad along the path from the fold
    s = scan(arm, start, T, fold.psi - 0.5, JointLimits.of(arm))  # ψ_t below the minimum: not reached
    assert s.hit is None and s.complete and s.stops == ("joint limit", "joint limit")
    assert abs(s.psi_lo - fold.psi) <= 1e-9  # the range includes the fold value exactly
    # ψ_t just above the minimum lies between the walk's steps: the bracketed fold finds it
    for dpsi in (1e-6, 1e-4):
        s = scan(arm, start, T, fold.psi + dpsi, JointLimits.of(arm))
        assert s.hit is not None
        assert abs(_reference(s.hit, False)[1] - fold.psi - dpsi) <= 1e-9  # located to 1e-10 on the path


def test_ik_solves_a_target_next_to_a_fold(limited_fold):
    arm, fold = limited_fold
    T = arm.fk(fold.q)
    for dpsi in (1e-6, 1e-4):  # just above the minimum: reached only within ~0.01 rad of the fold
        r = solve_ik(arm, T, fold.psi + dpsi)
        assert r.success, r.reason
        T_r, psi_r = _reference(r.q, False)
        assert np.linalg.norm(T_r[:3, 3] - T[:3, 3]) <= 1e-12 + ROUNDING
        assert _angle_between(T_r[:3, :3], T[:3, :3]) <= 1e-12 + ROUNDING
        assert _wrapped(psi_r - fold.psi - dpsi) <= 1e-12 + ROUNDING
    below = solve_ik(arm, T, fold.psi - 1e-6)  # below the minimum: honestly unreachable in these limits
    assert not below.success and "whole component" in below.reason
