"""Redundancy resolution (k1207.ik): IK round trips, self-motion, singularity classification.

Independent checks: poses and ψ are recomputed from the reference D-H iteration (k1207.dh, not
Pinocchio) with ψ from eq. 6 written out here; ranks from the reference Jacobian (eq. 7).
Tolerances: IK and self-motion results must match to their tol, 1e-12 (measured ≤ 9e-13), plus the
~1e-14 rounding difference between the two FK implementations (ROUNDING).
"""

from __future__ import annotations

import json
import re

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from k1207 import K1207, ElbowAngleUndefined, SelfMotionDiscontinuity, SEWArm
from k1207.cli import SAMPLE_Q as SAMPLE_CLI_Q
from k1207.cli import main
from k1207.dh import INCH, link_transforms, reference_jacobian
from k1207.ik import (
    IKResult,
    _branch_flips,
    _Limits,
    _scan,
    reach_bound,
    reach_interval,
    rigid_transform,
    self_motion,
    singularities,
    solve_ik,
)
from k1207.robot import LINK_FRAMES
from k1207.urdf import urdf_text

ROUNDING = 1e-14  # Pinocchio vs reference iteration on 0T7 entries (metres / unitless)


def _reference(q: np.ndarray, zero_offset: bool) -> tuple[np.ndarray, float]:
    """0T7 and ψ (eq. 6) from the reference iteration, V̂ = +z."""
    T = link_transforms(q, zero_offset)
    S, E, W = T[1, :3, 3], T[4, :3, 3], T[7, :3, 3]
    w_hat = (W - S) / np.linalg.norm(W - S)
    p = (E - S) - w_hat * (w_hat @ (E - S))
    V = np.array([0.0, 0.0, 1.0])
    return T[7], float(np.arctan2(w_hat @ np.cross(V, p), V @ p))


def _angle_between(Ra: np.ndarray, Rb: np.ndarray) -> float:
    """Rotation angle of Ra Rbᵀ from the chord ‖Ra − Rb‖_F = 2√2 sin(θ/2) (no log map)."""
    return float(2 * np.arcsin(min(1.0, np.linalg.norm(Ra - Rb) / (2 * np.sqrt(2)))))


def _wrapped(a: float) -> float:
    return float(abs(np.angle(np.exp(1j * a))))


def _check_solution(arm: K1207, r: IKResult, T: np.ndarray, psi: float, tol: float = 1e-12) -> None:
    assert r.success, r.reason
    T_ref, psi_ref = _reference(r.q, arm.zero_offset)
    pos = np.linalg.norm(T_ref[:3, 3] - T[:3, 3])
    ori = _angle_between(T_ref[:3, :3], T[:3, :3])
    assert pos <= tol + ROUNDING and ori <= tol + ROUNDING and _wrapped(psi_ref - psi) <= tol + ROUNDING
    assert max(r.position_residual, r.orientation_residual, r.psi_residual) <= tol
    # the reported residuals are the true ones (within FK rounding)
    assert abs(r.position_residual - pos) <= ROUNDING and abs(r.orientation_residual - ori) <= ROUNDING
    # ψ of two FK routes differs by their point difference (≤ ROUNDING) over the distance to where ψ is
    # undefined: ‖p‖, or ‖w‖·‖ŵ × V̂‖ (measured 9.3e-14 rad at 0.015 m, where this allows 6.7e-13)
    m = arm.margins(r.q)
    scale = min(float(m["p_norm"]), float(m["w_norm"] * m["vertical_margin"]))
    assert abs(r.psi_residual - _wrapped(psi_ref - psi)) <= max(2 * ROUNDING, ROUNDING / scale)
    assert np.all(r.q >= -np.pi) and np.all(r.q <= np.pi)  # ±π limits: angles wrapped into range


def _targets(arm: K1207, n: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    q = np.random.default_rng(seed).uniform(-np.pi, np.pi, (n, 7))
    return q, arm.fk(q), arm.state(q).elbow.psi


# -- IK ----------------------------------------------------------------------------------------------


def test_round_trip_from_no_seed(arm):
    _, Ts, psis = _targets(arm, 15, 1)
    for T, psi in zip(Ts, psis, strict=True):
        _check_solution(arm, solve_ik(arm, T, psi), T, psi)


def test_round_trip_from_perturbed_seed(arm):
    q, Ts, psis = _targets(arm, 25, 2)
    noise = np.random.default_rng(3).normal(0, 0.4, q.shape)
    for qi, T, psi, dq in zip(q, Ts, psis, noise, strict=True):
        r = arm.ik(T, psi, q0=qi + dq)
        _check_solution(arm, r, T, psi)


@settings(max_examples=20, deadline=None)
@given(st.lists(st.floats(-np.pi, np.pi), min_size=7, max_size=7))
def test_round_trip_property(q):
    arm = K1207()
    q = np.array(q)
    margins = arm.margins(q)
    assume(bool(margins["defined"]) and margins["p_norm"] >= 1e-3)  # ψ (nearly) undefined: not a valid target
    T, psi = arm.fk(q), arm.elbow_angle(q)
    _check_solution(arm, arm.ik(T, psi, q0=q + 0.1), T, psi)


def test_a_looser_tol_is_honoured_and_never_lies(offset_arm):
    q, Ts, psis = _targets(offset_arm, 1, 4)
    r = solve_ik(offset_arm, Ts[0], psis[0], q0=q[0] + 0.5, tol=1e-3, restarts=False)
    assert r.success and r.max_residual <= 1e-3
    # one iteration from far away cannot converge: success False, residuals those of the q returned
    r = solve_ik(offset_arm, Ts[0], psis[0], q0=q[0] + 1.0, max_iter=1, restarts=False)
    assert not r.success and r.reason != "converged"
    T_ref, psi_ref = _reference(r.q, False)
    assert r.position_residual == pytest.approx(np.linalg.norm(T_ref[:3, 3] - Ts[0][:3, 3]), abs=1e-13)
    assert r.psi_residual == pytest.approx(_wrapped(psi_ref - psis[0]), abs=1e-12)


def test_unreachable_position_is_flagged_without_iterating(arm):
    T = np.eye(4)
    T[:3, 3] = (2.0, 0.5, 0.3)  # 2.1 m away: the arm spans about 1.3 m
    r = solve_ik(arm, T, 0.3)
    assert not r.success and r.q is None and r.iterations == 0
    assert "unreachable" in r.reason and "reach_interval" in r.reason
    assert np.isinf(r.position_residual)


def test_reach_interval_never_rejects_a_reachable_position(arm):
    origin, r_min, r_max = reach_interval(arm)
    assert np.allclose(origin, link_transforms(np.zeros(7), arm.zero_offset)[1, :3, 3], atol=1e-15)
    q = np.random.default_rng(6).uniform(-np.pi, np.pi, (20_000, 7))
    d = np.linalg.norm(link_transforms(q, arm.zero_offset)[:, 7, :3, 3] - origin, axis=1)  # reference FK
    assert np.all(d >= r_min) and np.all(d <= r_max)
    if not arm.zero_offset:  # much tighter than the triangle inequality (1.41 m; exact for zero offsets)
        assert r_max < reach_bound(arm)[1] - 0.09


def test_reach_interval_is_tight():
    # zero-offset arm: ‖W − S‖² = d3² + d5² + 2 d3 d5 cos q4 exactly, so the range is [0, d3 + d5]
    d3_plus_d5 = 43.0 * INCH
    _, r_min, r_max = reach_interval(K1207(zero_offset=True))
    assert r_min == 0.0 and d3_plus_d5 <= r_max <= d3_plus_d5 + 1e-8  # no Lipschitz margin: all L_j = 0
    # offset arm: gradient ascent on ‖W − S‖ over q2…q6 (finite differences) from the best of 2000
    # samples finds a maximum the bound must exceed, by no more than its grid margin (~3 mm)
    arm = K1207()
    origin, _, r_max = reach_interval(arm)

    def dist(q: np.ndarray) -> np.ndarray:
        return np.linalg.norm(link_transforms(q, False)[..., 7, :3, 3] - origin, axis=-1)

    q = np.random.default_rng(7).uniform(-np.pi, np.pi, (2000, 7))
    x = q[np.argmax(dist(q))]
    for _ in range(200):
        grad = np.array([(dist(x + h) - dist(x - h)) / 2e-6 for h in np.eye(7) * 1e-6])
        x = x + 0.5 * grad
    assert dist(x) <= r_max <= dist(x) + 5e-3


def test_positions_just_outside_the_reach_interval_are_rejected_at_once(offset_arm):
    origin, _, r_max = reach_interval(offset_arm)
    rng = np.random.default_rng(8)
    for _ in range(5):
        u = rng.normal(size=3)
        T = pin.exp6(rng.normal(size=6)).homogeneous
        T[:3, 3] = origin + (r_max + 1e-6) * u / np.linalg.norm(u)
        r = solve_ik(offset_arm, T, rng.uniform(-np.pi, np.pi))
        assert not r.success and r.iterations == 0 and r.seeds_tried == 0 and "unreachable" in r.reason


def test_reach_interval_on_a_generic_arm_with_an_offset_end_effector():
    model = pin.buildModelFromXML(urdf_text())
    tool = pin.SE3(np.eye(3), np.array([0.0, 0.05, 0.1]))
    model.addFrame(pin.Frame("tool", 7, model.getFrameId("link_7"), tool, pin.FrameType.OP_FRAME))
    arm = SEWArm(model, shoulder="link_1", elbow="link_4", wrist="link_7", end_effector="tool", link_frames=LINK_FRAMES)
    origin, r_min, r_max = reach_interval(arm)
    _, _, w_max = reach_interval(K1207())
    assert r_max == pytest.approx(w_max + np.hypot(0.05, 0.1), abs=1e-12) and r_min == 0.0
    q = np.random.default_rng(9).uniform(-np.pi, np.pi, (2000, 7))
    d = np.linalg.norm(arm.fk(q)[:, :3, 3] - origin, axis=1)
    assert np.all(d <= r_max)


def test_target_where_psi_is_undefined_is_flagged(offset_arm):
    T = np.eye(4)
    T[:3, 3] = (0.0, 0.0, 0.9)  # W = O_7 straight above S = O_1: no vertical plane, no ψ
    r = offset_arm.ik(T, 0.3)
    assert not r.success and "psi is nearly undefined" in r.reason


def _limited_arm(centre: np.ndarray, half_width: float) -> SEWArm:
    """The K-1207 with clamped joint limits centre ± half_width (a generic SEWArm, not K1207)."""
    model = pin.buildModelFromXML(urdf_text())
    model.lowerPositionLimit = centre - half_width
    model.upperPositionLimit = centre + half_width
    return SEWArm(
        model, shoulder="link_1", elbow="link_4", wrist="link_7", end_effector="link_7", link_frames=LINK_FRAMES
    )


def test_psi_outside_the_limited_self_motion_is_flagged():
    q_star = np.array([0.3, -0.6, 0.4, 1.2, -0.5, 0.7, 0.2])
    arm = _limited_arm(q_star, 0.3)
    T, psi = arm.fk(q_star), arm.elbow_angle(q_star)
    near = arm.ik(T, psi + 0.1)  # a small elbow swing fits inside the limits
    assert near.success and np.all(np.abs(near.q - q_star) <= 0.3 + 1e-15)
    # swinging the elbow by π moves joint 1 by several radians (see the self-motion test): impossible here
    far = arm.ik(T, psi + np.pi)
    assert not far.success and far.q is not None
    assert np.all(far.q >= arm.model.lowerPositionLimit) and np.all(far.q <= arm.model.upperPositionLimit)
    # the reason lists the feasible ψ of the pose inside the limits: a range around ψ(q*), not ψ(q*) + π
    assert "outside the feasible psi range" in far.reason, far.reason
    ranges = [(float(a), float(b)) for a, b in re.findall(r"\[(-?[0-9.]+), (-?[0-9.]+)\]", far.reason)]
    low, high = next(((lo, hi) for lo, hi in ranges if lo <= psi <= hi), (np.nan, np.nan))
    assert high - low < 1.0, far.reason
    # its ends are where a joint limit is met: ψ-continuation (self_motion) gets just inside, not outside
    for end, inward in ((low, 1.0), (high, -1.0)):
        assert self_motion(arm, q_star, [end + inward * 1e-3]).shape == (1, 7)
        with pytest.raises(SelfMotionDiscontinuity, match="joint limit"):
            self_motion(arm, q_star, [end - inward * 1e-3])
    assert far.position_residual <= 1e-12 and far.orientation_residual <= 1e-12 and far.psi_residual > 0.1


def test_branch_flips_keep_pose_and_psi_of_the_zero_offset_arm(random_q):
    for q in random_q[:50]:
        T, psi = _reference(q, True)
        flips = _branch_flips(q)
        assert flips.shape == (7, 7) and np.min(np.abs(flips - q).max(axis=1)) > 0.1  # all different from q
        for f in flips:
            T_f, psi_f = _reference(f, True)
            assert np.max(np.abs(T_f - T)) <= 1e-12 and _wrapped(psi_f - psi) <= 1e-12


def test_the_walk_stays_on_the_pose_and_reports_the_psi_it_visited():
    q_star = np.array([0.3, -0.6, 0.4, 1.2, -0.5, 0.7, 0.2])
    arm = _limited_arm(q_star, 0.3)
    T, psi = arm.fk(q_star), arm.elbow_angle(q_star)
    scan = _scan(arm, q_star, T, psi + np.pi, _Limits.of(arm))
    assert scan.hit is None and scan.complete and scan.stops == ("joint limit", "joint limit")
    assert len(scan.samples) > 3
    psis = []
    for q in scan.samples:  # every sample on the pose (corrector tolerance 1e-8), inside the limits
        T_ref, psi_ref = _reference(q, False)
        assert np.max(np.abs(T_ref - T)) <= 1e-8
        assert np.all(q >= arm.model.lowerPositionLimit) and np.all(q <= arm.model.upperPositionLimit)
        psis.append(psi_ref)
    psis = np.unwrap(np.array(psis))  # the samples of both walks start at q*: no 2π jump in between here
    assert scan.psi_lo == pytest.approx(psis.min(), abs=1e-7) and scan.psi_hi == pytest.approx(psis.max(), abs=1e-7)


def test_round_trip_on_a_generic_arm_with_clamped_limits():
    centre = np.array([0.2, -0.4, 0.3, 1.0, -0.3, 0.6, 0.1])
    arm = _limited_arm(centre, 1.0)
    lo, hi = arm.model.lowerPositionLimit, arm.model.upperPositionLimit
    rng = np.random.default_rng(5)
    for q in rng.uniform(lo, hi, (10, 7)):
        T, psi = arm.fk(q), arm.elbow_angle(q)
        r = arm.ik(T, psi)
        assert r.success, r.reason
        assert np.all(r.q >= lo) and np.all(r.q <= hi)
        T_ref, psi_ref = _reference(r.q, False)
        assert np.max(np.abs(T_ref - T)) <= 1e-12 + ROUNDING and _wrapped(psi_ref - psi) <= 1e-12 + ROUNDING


@pytest.mark.parametrize(
    "T, message",
    [
        (np.eye(3), "4x4"),
        (np.full((4, 4), np.nan), "finite"),
        (np.diag([2.0, 1.0, 1.0, 1.0]), "rotation"),
        (np.diag([1.0, 1.0, -1.0, 1.0]), "rotation"),
        (np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 1]]), "bottom row"),
        ([["a"] * 4] * 4, "4x4"),
    ],
)
def test_bad_target_transform(offset_arm, T, message):
    with pytest.raises(ValueError, match=message):
        solve_ik(offset_arm, T, 0.0)


@pytest.mark.parametrize("psi", [np.nan, np.inf, "left", None])
def test_bad_psi(offset_arm, psi):
    with pytest.raises(ValueError, match="psi"):
        offset_arm.ik(np.eye(4), psi)


def test_bad_seed_and_options(offset_arm):
    T = offset_arm.fk(np.full(7, 0.3))
    with pytest.raises(ValueError, match="q0"):
        offset_arm.ik(T, 0.0, q0=[0.0] * 6)
    with pytest.raises(ValueError, match="tol"):
        offset_arm.ik(T, 0.0, tol=-1.0)
    with pytest.raises(ValueError, match="max_iter"):
        offset_arm.ik(T, 0.0, max_iter=0)


def test_rigid_transform_projects_rotation_exactly():
    R = pin.exp3(np.array([0.3, -0.2, 0.9]))
    T = np.eye(4)
    T[:3, :3] = R * (1 + 1e-10)  # within RIGID_TOL
    out = rigid_transform(T)
    assert np.max(np.abs(out[:3, :3].T @ out[:3, :3] - np.eye(3))) < 1e-15
    assert np.max(np.abs(out[:3, :3] - R)) < 1e-15


# -- self-motion -----------------------------------------------------------------------------------


SAMPLE_Q = np.array([0.3, -0.6, 0.4, 1.2, -0.5, 0.7, 0.2])


def test_self_motion_keeps_the_pose_and_hits_every_psi(arm):
    psis = np.linspace(-np.pi, np.pi, 37)
    rows = arm.self_motion(SAMPLE_Q, psis)
    assert rows.shape == (37, 7)
    T0 = link_transforms(SAMPLE_Q, arm.zero_offset)[7]
    for row, psi in zip(rows, psis, strict=True):
        T, psi_ref = _reference(row, arm.zero_offset)
        assert np.max(np.abs(T - T0)) <= 1e-12 + ROUNDING and _wrapped(psi_ref - psi) <= 1e-12 + 2 * ROUNDING
    # one branch: consecutive rows 10° of ψ apart are close in joint space (no jump)
    assert np.max(np.abs(np.diff(rows, axis=0))) < 0.6


def test_self_motion_full_turn_returns_to_start(offset_arm):
    psi0 = offset_arm.elbow_angle(SAMPLE_Q)
    rows = offset_arm.self_motion(SAMPLE_Q, psi0 + np.linspace(0, 2 * np.pi, 61)[1:])
    # the manifold of this pose is a closed loop met once per turn of ψ: back at q (mod 2π)
    assert np.max(np.abs(np.angle(np.exp(1j * (rows[-1] - SAMPLE_Q))))) <= 1e-9


def test_self_motion_reverses_on_the_same_branch(offset_arm):
    psi0 = offset_arm.elbow_angle(SAMPLE_Q)
    rows = offset_arm.self_motion(SAMPLE_Q, [psi0 + 0.8, psi0 - 0.8, psi0])
    assert np.max(np.abs(rows[2] - SAMPLE_Q)) <= 1e-9  # back at the start: no branch was changed
    assert offset_arm.self_motion(SAMPLE_Q, []).shape == (0, 7)


def test_self_motion_bad_input(offset_arm):
    with pytest.raises(ValueError, match="psis"):
        self_motion(offset_arm, SAMPLE_Q, [0.0, np.nan])
    stretched_vertical = np.zeros(7)  # zero-offset arm at q = 0: S, E, W on the vertical line
    with pytest.raises(ElbowAngleUndefined):
        K1207(zero_offset=True).self_motion(stretched_vertical, [0.0])


# -- singularities -----------------------------------------------------------------------------------


def _sigma_min_reference(q: np.ndarray, zero_offset: bool) -> float:
    return float(np.linalg.svd(reference_jacobian(q, 3, 3, zero_offset), compute_uv=False)[-1])


@pytest.fixture(scope="module")
def algorithmic_q(offset_arm) -> np.ndarray:
    """An algorithmic singularity of the offset arm: det J^A changes sign on a segment; bisect it.

    det J^A = ±(J^ψ n)·√det(J Jᵀ) (n the null vector of J^ee), so where J^ee keeps full rank a sign
    change of det J^A is a zero of J^ψ n: ψ stops changing along the self-motion.
    """
    qa = np.array([0.1, 0.1, 1.3, -0.4, -2.4, -0.6, 0.8])
    qb = np.array([0.0, 0.05, 1.25, -0.5, -2.3, -0.6, 0.8])
    det = lambda t: np.linalg.det(offset_arm.augmented_jacobian(qa + t * (qb - qa)))  # noqa: E731
    a, b = 0.0, 1.0
    assert np.sign(det(a)) != np.sign(det(b))
    for _ in range(60):
        m = 0.5 * (a + b)
        a, b = (m, b) if np.sign(det(m)) == np.sign(det(a)) else (a, m)
    return qa + a * (qb - qa)


def _psi_rate_along_null(q: np.ndarray, h: float = 1e-6) -> float:
    """dψ/ds along the unit null vector of the reference J^ee, by central differences (error ~h²)."""
    n = np.linalg.svd(reference_jacobian(q, 7, 0, False))[2][-1]
    return (_reference(q + h * n, False)[1] - _reference(q - h * n, False)[1]) / (2 * h)


def test_algorithmic_singularity(offset_arm, algorithmic_q):
    q = algorithmic_q
    assert _sigma_min_reference(q, False) > 1e-3  # J^ee has full rank …
    assert abs(_psi_rate_along_null(q)) < 1e-6  # … but the self-motion does not move ψ
    assert abs(_psi_rate_along_null(SAMPLE_Q)) > 0.1
    rep = offset_arm.singularities(q)
    assert rep.classification == "algorithmic" and rep.algorithmic and not rep.kinematic
    assert rep.sigma_min_augmented < 1e-12 * np.linalg.norm(offset_arm.augmented_jacobian(q), 2)
    assert rep.psi_gain < 1e-9 and rep.sigma_min_ee > 1e-3
    assert offset_arm.singularities(SAMPLE_Q).classification == "regular"


def test_self_motion_reports_the_fold_instead_of_jumping(offset_arm, algorithmic_q):
    q_fold = algorithmic_q
    T, psi_fold = offset_arm.fk(q_fold), offset_arm.elbow_angle(q_fold)
    n = np.linalg.svd(offset_arm.jacobian(q_fold))[2][-1]
    # ψ is extremal at the fold: both directions along the manifold move ψ the same way
    side = np.sign(offset_arm.elbow_angle(q_fold + 0.02 * n) - psi_fold)
    assert side == np.sign(offset_arm.elbow_angle(q_fold - 0.02 * n) - psi_fold) != 0
    # the fold is flat (ψ − ψ_fold ≈ −0.05 s²): 5e-4 rad of ψ is about 0.06 rad along the manifold
    start = offset_arm.ik(T, psi_fold + side * 5e-4, q0=q_fold + 0.02 * n, restarts=False)
    offset = start.q - q_fold
    assert start.success and np.linalg.norm(offset) < 0.1 and abs(offset @ n) > 0.99 * np.linalg.norm(offset)
    with pytest.raises(SelfMotionDiscontinuity, match="psi") as info:
        offset_arm.self_motion(start.q, [psi_fold + side * 2.5e-4, psi_fold - side * 0.01])
    assert info.value.rows.shape == (1, 7)  # the first ψ is on this branch, the second is past the fold
    assert abs(info.value.psi_reached - psi_fold) < 1e-6


def test_kinematic_singularities_zero_offset():
    arm = K1207(zero_offset=True)
    shoulder_wrist = np.array([0.3, 0.0, 0.4, 0.9, -0.5, 0.0, 0.2])  # z1 ∥ z3 and z5 ∥ z7: rank 5
    stretched = np.array([0.3, 0.7, 0.4, 0.0, -0.5, 0.6, 0.2])  # q4 = 0: S, E, W collinear
    for q in (shoulder_wrist, stretched):
        assert _sigma_min_reference(q, True) < 1e-12
        rep = arm.singularities(q)
        assert rep.classification == "kinematic" and rep.kinematic
        assert rep.manipulability < 1e-12
    assert arm.singularities(shoulder_wrist).psi_defined
    assert not arm.singularities(stretched).psi_defined and np.isnan(arm.singularities(stretched).psi_gain)


def test_psi_undefined_but_regular(offset_arm):
    """Newton on (q2, q4) puts W on the vertical through S: ψ undefined, J^ee full rank."""
    q = SAMPLE_Q.copy()

    def horizontal(x: np.ndarray) -> np.ndarray:
        qq = q.copy()
        qq[[1, 3]] = x
        T = link_transforms(qq, False)
        return (T[7, :3, 3] - T[1, :3, 3])[:2]

    x = q[[1, 3]].copy()
    for _ in range(30):
        J = np.column_stack([(horizontal(x + h) - horizontal(x - h)) / 2e-7 for h in np.eye(2) * 1e-7])
        x = x - np.linalg.solve(J, horizontal(x))
    q[[1, 3]] = x
    assert np.linalg.norm(horizontal(x)) < 1e-12
    rep = offset_arm.singularities(q)
    assert rep.classification == "psi_undefined" and not rep.psi_defined
    assert rep.margins["vertical_margin"] < 1e-9 and rep.sigma_min_ee > 1e-3


def test_manipulability_is_eq9(arm, random_q):
    for q in random_q[:20]:
        J = reference_jacobian(q, 3, 3, arm.zero_offset)  # another point and frame: same Gram determinant
        rep = singularities(arm, q)
        assert rep.manipulability == pytest.approx(np.sqrt(np.linalg.det(J @ J.T)), rel=1e-9)
        assert rep.sigma_min_ee == pytest.approx(np.linalg.svd(arm.jacobian(q), compute_uv=False)[-1], rel=1e-12)


# -- command line ------------------------------------------------------------------------------------


def test_cli_ik_json_round_trip(capsys):
    arm = K1207()
    T, psi = arm.fk(SAMPLE_Q), arm.elbow_angle(SAMPLE_Q)
    argv = ["ik", "--T=" + ",".join(map(repr, T.reshape(-1).tolist())), "--psi", repr(float(psi)), "--json"]
    assert main(argv) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["success"] and data["position_residual"] <= 1e-12
    T_ref, psi_ref = _reference(np.array(data["q"]), False)
    assert np.max(np.abs(T_ref - T)) <= 1e-12 + ROUNDING and _wrapped(psi_ref - psi) <= 1e-12 + ROUNDING


def test_cli_ik_text_degrees_and_failure(capsys):
    arm = K1207(zero_offset=True)
    T, psi = arm.fk(SAMPLE_Q), arm.elbow_angle(SAMPLE_Q)
    text_T = ",".join(map(repr, T.reshape(-1).tolist()))
    q0 = ",".join(map(repr, np.rad2deg(SAMPLE_Q + 0.1).tolist()))
    psi_deg = float(np.rad2deg(psi))
    assert main(["ik", f"--T={text_T}", f"--psi={psi_deg!r}", "--deg", f"--q0={q0}", "--zero-offset"]) == 0
    out = capsys.readouterr().out
    assert "success: True" in out and "q [deg]" in out and "residuals: position" in out
    far = np.eye(4)
    far[:3, 3] = (3.0, 0.0, 0.0)
    assert main(["ik", "--T", ",".join(map(str, far.reshape(-1))), "--psi", "0"]) == 1
    assert "unreachable" in capsys.readouterr().out


def test_cli_ik_bad_T(capsys):
    with pytest.raises(SystemExit):
        main(["ik", "--T", "1,2,3", "--psi", "0"])
    assert "16 comma-separated numbers" in capsys.readouterr().err
    assert main(["ik", "--T", ",".join(["2"] * 16), "--psi", "0"]) == 2
    assert "bottom row (0, 0, 0, 1)" in capsys.readouterr().err


def test_cli_self_motion_json_and_plot(capsys, tmp_path):
    png = tmp_path / "sm.png"
    assert main(["self-motion", "--n", "25", "--json", "--plot", str(png)]) == 0
    data = json.loads(capsys.readouterr().out)
    rows = np.array(data["q"], dtype=float)
    assert rows.shape == (25, 7) and np.all(np.isfinite(rows)) and data["stopped"] == []
    T0 = link_transforms(np.array(SAMPLE_CLI_Q), False)[7]
    for row, psi in zip(rows, data["psis"], strict=True):
        T, psi_ref = _reference(row, False)
        assert np.max(np.abs(T - T0)) <= 1e-12 + ROUNDING and _wrapped(psi_ref - psi) <= 1e-12 + 2 * ROUNDING
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    assert main(["self-motion", "--n", "13", "--zero-offset"]) == 0
    assert "manipul." in capsys.readouterr().out


def test_boolean_and_misshapen_inputs_are_refused():
    arm = K1207()
    q = np.linspace(-1, 1, 7)
    T = arm.fk(q)
    with pytest.raises(ValueError, match="psi must be a real number"):
        arm.ik(T, True)
    with pytest.raises(ValueError, match="4x4 homogeneous transform"):
        arm.ik(np.eye(4, dtype=bool), 0.0)
    with pytest.raises(ValueError, match="1-D sequence"):
        arm.self_motion(q, np.zeros((2, 2)))
