"""Configuration control (k1207.control): the law's pieces against numpy/Pinocchio, the trajectories'
feedforward against finite differences, and whole tracked trajectories measured with the
reference D-H iteration (k1207.dh.link_transforms) and a ψ written here (eq. 6), not with the
controller's own kinematics."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from k1207 import K1207
from k1207.control import (
    DAMPED,
    Circle,
    ConfigurationController,
    Line,
    hold,
    ramp,
    sinusoid,
    track,
)
from k1207.control import law as _law
from k1207.control.trajectories import so3_exp
from k1207.dh import link_transforms
from k1207.ik import task_error

from .helpers import wrap

DT = 1e-3  # 1 kHz
# A configuration of the offset K-1207 from which the 10 cm circle with ψ ± 60° stays clear of
# singularities (σ_min(J^A) ≥ 0.13 on the path, above ε) and of the velocity limits (max |q̇| ≈ 0.98 rad/s).
Q_CIRCLE = np.array([0.52, -0.81, 0.97, 0.89, -1.13, 1.32, 0.63])
# A configuration next to a fold of ψ: along the self-motion of its pose ψ has a maximum about
# 0.18° above ψ(Q_FOLD) = −131.85° (found with k1207.ik.sweep_self_motion, which stops there with
# "psi turned back along the manifold"); J^ee has σ_min ≈ 0.065 there (full rank).
Q_FOLD = np.array([1.918, -0.115, -0.337, -0.211, -1.685, 1.503, 0.559])


def reference_pose_psi(Q: np.ndarray, zero_offset: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """0T_7 by the D-H iteration (eq. 1) and ψ (eq. 6, V̂ = +z) from its O_1, O_4, O_7, for Q (N, 7)."""
    F = link_transforms(Q, zero_offset)
    S, E, W = F[:, 1, :3, 3], F[:, 4, :3, 3], F[:, 7, :3, 3]
    w = W - S
    w_hat = w / np.linalg.norm(w, axis=1, keepdims=True)
    e = E - S
    p = e - np.sum(e * w_hat, axis=1, keepdims=True) * w_hat
    V = np.array([0.0, 0.0, 1.0])
    psi = np.arctan2(np.sum(w_hat * np.cross(V, p), axis=1), p @ V)
    return F[:, 7], psi


def independent_errors(Q: np.ndarray, T_d: np.ndarray, psi_d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """max(‖p_d − p‖ [m], ‖log(R_d Rᵀ)‖ [rad]) by Pinocchio's log3, and |wrap(ψ_d − ψ)|, per row."""
    T, psi = reference_pose_psi(Q)
    pos = np.linalg.norm(T_d[:, :3, 3] - T[:, :3, 3], axis=1)
    rot = np.array([np.linalg.norm(pin.log3(Rd @ R.T)) for Rd, R in zip(T_d[:, :3, :3], T[:, :3, :3], strict=True)])
    return np.maximum(pos, rot), np.abs(wrap(psi_d - psi))


@pytest.fixture(scope="module")
def circle_run(offset_arm: K1207):
    """10 s at 1 kHz: a 10 cm (diameter) circle at 0.2 m/s, orientation held, ψ = ψ0 + 60° sin(2π t/10 s)."""
    t = np.arange(0.0, 10.0 + DT / 2, DT)
    T_d, _ = Circle(offset_arm.fk(Q_CIRCLE), radius=0.05, speed=0.2, duration=10.0)(t)
    psi_d, _ = sinusoid(offset_arm.elbow_angle(Q_CIRCLE), np.deg2rad(60.0), 10.0)(t)
    return t, T_d, psi_d, track(offset_arm, Q_CIRCLE, t, T_d, psi_d)


# -- the pieces of the law ------------------------------------------------------------------------


def _rotations(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    axes = rng.normal(size=(n, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = np.concatenate(
        (rng.uniform(0, np.pi, n - 40), np.full(10, np.pi), np.pi - np.logspace(-12, -2, 10), np.logspace(-12, -4, 20))
    )
    return so3_exp(axes * angles[:, None])


def test_log3_matches_pinocchio() -> None:
    """Compiled log vs pin.log3 on 1000 rotations incl. θ = π, π − 1e-12 … and 1e-12 …: ≤ 1e-9 rad.

    Measured worst ≈ 1e-14 away from π; at θ → π both are limited by the rounding of R's symmetric
    part (≈ √ε ≈ 1e-8 in the axis at π − 1e-12, where log3's own accuracy ends), so the tolerance
    there is 1e-7.
    """
    R = _rotations(1000, 3)
    ours = np.empty((len(R), 3))
    _law.log3_array(np.ascontiguousarray(R), ours)
    ref = np.array([pin.log3(r) for r in R])
    theta = np.linalg.norm(ref, axis=1)
    near_pi = theta > np.pi - 1e-6
    err = np.linalg.norm(ours - ref, axis=1)
    err[near_pi] = np.minimum(err[near_pi], np.linalg.norm(ours + ref, axis=1)[near_pi])  # ±π axis, same R
    assert np.max(err[~near_pi]) <= 1e-9
    assert np.max(err[near_pi]) <= 1e-7
    back = so3_exp(ours)  # and exp(log R) = R
    assert np.max(np.abs(back - R)) <= 1e-9


def test_law_task_error_is_the_ik_definition(offset_arm: K1207, random_q: np.ndarray) -> None:
    """The compiled e equals k1207.ik.task_error (Pinocchio's log3) to 1e-12 (measured ≈ 1e-15)."""
    rng = np.random.default_rng(5)
    for q in random_q[:200]:
        st_ = offset_arm.state(q)
        target = offset_arm.fk(q + rng.normal(scale=0.3, size=7))
        psi_t = float(rng.uniform(-np.pi, np.pi))
        out = np.empty(_law.OUT_SIZE)
        ctl = ConfigurationController(offset_arm, gain=0.0, limits=False)
        T, psi, JA = ctl.kinematics(q)
        _law.law1(q, T, psi, JA, target, psi_t, np.zeros(6), 0.0, DT, ctl.parameters, ctl._state, out)
        ref = task_error(st_, target, psi_t)
        assert abs(out[7 + _law.I_POS] - np.linalg.norm(ref[3:6])) <= 1e-12
        assert abs(out[7 + _law.I_ROT] - np.linalg.norm(ref[:3])) <= 1e-12
        assert abs(out[7 + _law.I_PSI] - abs(ref[6])) <= 1e-12


@pytest.mark.parametrize("shape", [(7, 7), (7, 6)])
def test_jacobi_svd_matches_numpy(shape: tuple[int, int]) -> None:
    """Singular values vs numpy's LAPACK SVD, also of rank-deficient and badly scaled matrices: ≤ 1e-13 · σ_max
    (one-sided Jacobi is accurate to a few ε relative to σ_max; measured ≈ 2e-15)."""
    rng = np.random.default_rng(7)
    A = rng.normal(size=(300, *shape))
    A[100:150, :, -1] = A[100:150, :, 0] * 2.0  # rank-deficient
    A[150:200] *= np.logspace(-6, 0, shape[1])  # graded columns
    sigma = np.empty((len(A), shape[1]))
    _law._svd_array(np.ascontiguousarray(A), sigma)
    ref = np.linalg.svd(A, compute_uv=False)
    assert np.max(np.abs(np.sort(sigma, axis=1)[:, ::-1] - ref) / ref[:, :1]) <= 1e-13


def test_regular_step_is_the_inverse_of_JA(offset_arm: K1207, random_q: np.ndarray) -> None:
    """Away from singularities, without limits: q̇ = J^A⁻¹ (ẋ_d + K e) solved by numpy, to 1e-9 relative
    (condition ≤ 1/ε · σ_max ≈ 500 times ε ≈ 1e-13; measured ≈ 1e-14)."""
    ctl = ConfigurationController(offset_arm, gain=300.0, limits=False)
    rng = np.random.default_rng(11)
    checked = 0
    for q in random_q[:300]:
        st_ = offset_arm.state(q)
        JA = np.vstack((st_.jacobian0, st_.elbow_jacobian))
        if not np.all(np.isfinite(JA)) or np.linalg.svd(JA, compute_uv=False)[-1] < 0.02:
            continue
        target = offset_arm.fk(q + rng.normal(scale=1e-3, size=7))
        psi_t = float(st_.elbow.psi) + 1e-3
        tw, psidot = rng.normal(size=6), float(rng.normal())
        ctl.reset()  # unrelated configurations: no trust-region history
        step = ctl.step(q, target, psi_t, tw, psidot, DT)
        x_r = np.append(tw, psidot) + 300.0 * task_error(st_, target, psi_t)
        ref = np.linalg.solve(JA, x_r)
        assert step.flags == 0
        assert np.linalg.norm(step.qdot - ref) <= 1e-9 * np.linalg.norm(ref)
        checked += 1
    assert checked > 100


def test_near_a_fold_the_end_effector_rows_are_kept(offset_arm: K1207) -> None:
    """At Q_FOLD (σ_min(J^A) < ε, J^ee regular): J^ee q̇ = ẋ_r,ee exactly (to 1e-10 relative; measured
    ≈ 1e-15), while the ψ row is not met (it gives way)."""
    ctl = ConfigurationController(offset_arm, limits=False)
    T = offset_arm.fk(Q_FOLD)
    tw = np.array([0.01, -0.02, 0.03, 0.05, 0.0, -0.04])
    step = ctl.step(Q_FOLD, T, offset_arm.elbow_angle(Q_FOLD), tw, 0.5, DT)
    assert step.damped and step.damping_psi > 0 and step.damping_ee == 0.0
    J = offset_arm.jacobian(Q_FOLD)
    assert np.linalg.norm(J @ step.qdot - tw) <= 1e-10 * np.linalg.norm(tw)
    assert abs(offset_arm.elbow_jacobian(Q_FOLD) @ step.qdot - 0.5) > 0.1


@settings(max_examples=60, deadline=None)
@given(
    q=st.lists(st.floats(-3.1, 3.1), min_size=7, max_size=7),
    scale=st.floats(0.1, 50.0),
    seed=st.integers(0, 2**31),
)
def test_rates_stay_within_the_limits(q: list[float], scale: float, seed: int) -> None:
    """For any q inside the limits and any demand: |q̇| ≤ v_max and q + dt q̇ stays inside [q_min, q_max]."""
    arm = _arm()
    q = np.array(q)
    assume(bool(arm.margins(q)["defined"]))
    rng = np.random.default_rng(seed)
    ctl = ConfigurationController(arm)
    T_d = arm.fk(q + rng.normal(scale=0.05, size=7))
    step = ctl.step(q, T_d, float(rng.uniform(-3, 3)), scale * rng.normal(size=6), scale * rng.normal(), DT)
    assert np.all(np.abs(step.qdot) <= ctl.v_max * (1 + 1e-12))
    q_next = q + DT * step.qdot
    assert np.all(q_next <= ctl.q_max + 1e-12) and np.all(q_next >= ctl.q_min - 1e-12)
    if scale > 5:
        assert step.limited


_ARM: list[K1207] = []


def _arm() -> K1207:
    if not _ARM:
        _ARM.append(K1207())
    return _ARM[0]


# -- trajectories: exact feedforward ---------------------------------------------------------------


def _fd_twist(path, t: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """Central differences of a pose path as [ω; v] (ω from Ṙ Rᵀ), (N, 6)."""
    Tp, Tm, T0 = path(t + h)[0], path(t - h)[0], path(t)[0]
    dR = (Tp[:, :3, :3] - Tm[:, :3, :3]) / (2 * h)
    W = dR @ np.swapaxes(T0[:, :3, :3], 1, 2)
    omega = np.stack((W[:, 2, 1], W[:, 0, 2], W[:, 1, 0]), axis=1)
    return np.hstack((omega, (Tp[:, :3, 3] - Tm[:, :3, 3]) / (2 * h)))


def _pose(rotation_vector, p) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = so3_exp(np.asarray(rotation_vector, dtype=float)), p
    return T


@pytest.mark.parametrize("profile", ["linear", "quintic", "cosine"])
def test_line_feedforward_matches_finite_differences(profile: str) -> None:
    """Twist of a line with a 2.2 rad rotation vs central differences (h = 1e-6 s): ≤ 1e-7
    (truncation h² |x'''| ≈ 1e-11, rounding 1e-16/h ≈ 1e-10; measured ≈ 1e-9)."""
    path = Line(_pose([0.3, -0.2, 0.1], [0.4, 0.1, 0.5]), _pose([1.5, 1.0, -1.0], [0.2, -0.3, 0.7]), 2.0, profile)
    t = np.linspace(0.01, 1.99, 97)
    _, twist = path(t)
    assert np.max(np.abs(twist - _fd_twist(path, t))) <= 1e-7
    T_end, tw_end = path(np.array([0.0, 2.0, 3.0]))
    assert np.allclose(T_end[0], path.start, atol=1e-12) and np.allclose(T_end[1:], path.end, atol=1e-12)
    assert np.all(tw_end[2] == 0.0)


def test_line_is_straight_and_orientation_geodesic() -> None:
    """Positions on the segment; R(s) R_0ᵀ rotates about one fixed axis (the SO(3) geodesic)."""
    a, b = _pose([0.3, -0.2, 0.1], [0.4, 0.1, 0.5]), _pose([1.5, 1.0, -1.0], [0.2, -0.3, 0.7])
    T, _ = Line(a, b, 1.0)(np.linspace(0, 1, 21))
    d = b[:3, 3] - a[:3, 3]
    rel = T[:, :3, 3] - a[:3, 3]
    assert np.max(np.linalg.norm(np.cross(rel, d), axis=1)) <= 1e-12
    axis = np.array([pin.log3(R @ a[:3, :3].T) for R in T[1:, :3, :3]])
    unit = axis / np.linalg.norm(axis, axis=1, keepdims=True)
    assert np.max(np.abs(unit - unit[-1])) <= 1e-9


def test_circle_feedforward_and_geometry() -> None:
    """Circle with an orientation change: twist vs central differences ≤ 1e-7 (as for the line);
    every point at the radius from the centre, in the plane, speed = 0.2 m/s exactly."""
    start = _pose([0.2, 0.4, -0.3], [0.5, 0.2, 0.6])
    path = Circle(start, 0.05, 0.2, 3.0, normal=(1.0, 1.0, 0.5), end_rotation=so3_exp(np.array([0.0, 1.0, 0.5])))
    t = np.linspace(0.0, 2.99, 101)
    T, twist = path(t)
    assert np.max(np.abs(twist[1:] - _fd_twist(path, t[1:]))) <= 1e-7
    r = T[:, :3, 3] - path.centre
    assert np.max(np.abs(np.linalg.norm(r, axis=1) - 0.05)) <= 1e-12
    assert np.max(np.abs(r @ path.normal)) <= 1e-12
    assert np.max(np.abs(np.linalg.norm(twist[:, 3:], axis=1) - 0.2)) <= 1e-12
    assert np.allclose(T[0], start, atol=1e-12)


@pytest.mark.parametrize("profile", [hold(0.4), ramp(-0.5, 1.0, 0.5, 2.0), sinusoid(0.3, 1.0, 1.7, 0.4)])
def test_psi_profiles_feedforward(profile) -> None:
    """ψ̇ vs central differences (h = 1e-6 s): ≤ 1e-7."""
    t = np.linspace(0.0, 3.0, 301)
    _, psidot = profile(t)
    fd = (profile(t + 1e-6)[0] - profile(t - 1e-6)[0]) / 2e-6
    assert np.max(np.abs(psidot - fd)) <= 1e-7


def test_ramp_ends() -> None:
    psi, psidot = ramp(-0.5, 1.0, 0.5, 2.0)(np.array([0.0, 0.5, 2.0, 3.0]))
    assert psi.tolist() == [-0.5, -0.5, 1.0, 1.0] and np.all(psidot == 0.0)


# -- whole trajectories -----------------------------------------------------------------------------


def test_circle_with_psi_sweep_is_tracked(circle_run) -> None:
    """K-1207, 10 cm circle at 0.2 m/s, ψ ± 60°, 1 kHz: pose error ≤ 1e-6 (m, rad) and ψ error ≤ 1e-6 rad,
    measured with the D-H iteration and eq. 6 written here. Measured ≈ 4.5e-7 and 4.1e-7 (the Euler
    step's second-order term divided by K dt = 0.8); the targets of the task are the tolerances."""
    _, T_d, psi_d, r = circle_run
    pose_err, psi_err = independent_errors(r.q, T_d, psi_d)
    assert np.max(pose_err) <= 1e-6
    assert np.max(psi_err) <= 1e-6
    # the path is away from singularities and limits: neither damping nor a limit acted
    assert not r.damping_active.any() and not r.limit_active.any()
    assert np.min(r.sigma_min) > 0.1
    # the result's own errors agree with the independent ones (to 1e-12)
    assert np.max(np.abs(r.pose_error - pose_err)) <= 1e-12
    assert np.max(np.abs(r.psi_error - psi_err)) <= 1e-12
    # ψ really swept ±60°
    _, psi = reference_pose_psi(r.q)
    assert np.ptp(np.unwrap(psi)) > np.deg2rad(119.9)


def test_sigma_min_is_that_of_JA(offset_arm: K1207, circle_run) -> None:
    """σ_min in the result vs numpy's SVD of J^A at the same q: ≤ 1e-12 (measured ≈ 1e-16)."""
    _, _, _, r = circle_run
    k = np.arange(0, len(r.q), 250)
    ref = np.linalg.svd(offset_arm.augmented_jacobian(r.q[k]), compute_uv=False)[:, -1]
    assert np.max(np.abs(r.sigma_min[k] - ref)) <= 1e-12


def test_sampled_and_exact_feedforward_agree(offset_arm: K1207) -> None:
    """track with the circle's exact twist gives the same accuracy class (≤ 1e-6; measured ≈ 6.8e-7)."""
    t = np.arange(0.0, 2.0 + DT / 2, DT)
    T_d, tw = Circle(offset_arm.fk(Q_CIRCLE), 0.05, 0.2, 2.0)(t)
    psi_d, psidot = sinusoid(offset_arm.elbow_angle(Q_CIRCLE), np.deg2rad(60.0), 10.0)(t)
    r = track(offset_arm, Q_CIRCLE, t, T_d, psi_d, twist_d=tw, psidot_d=psidot)
    pose_err, psi_err = independent_errors(r.q, T_d, psi_d)
    assert np.max(pose_err) <= 1e-6 and np.max(psi_err) <= 1e-6


def test_through_a_fold_of_psi(offset_arm: K1207) -> None:
    """ψ_d driven 18° beyond the maximum of ψ on the self-motion of a fixed pose, then back.

    Checks: the fold is there (ψ error > 0.2 rad while ψ_d is beyond it, and the configuration
    reached is classified "algorithmic" by k1207.ik.singularities: |J^ψ n| ≤ 1e-9 with J^ee regular);
    no joint rate above its limit; pose error ≤ 1e-4 throughout (measured ≈ 6e-8: the end
    effector keeps priority); ψ error back below 1e-6 rad after ψ_d returns (measured ≈ 1e-14).
    """
    T0 = offset_arm.fk(Q_FOLD)
    psi0 = offset_arm.elbow_angle(Q_FOLD)
    t = np.arange(0.0, 8.0 + DT / 2, DT)
    beyond = np.deg2rad(-150.0)
    psi_d = ramp(psi0, beyond, 0.0, 3.0)(t)[0] + ramp(0.0, psi0 - beyond, 4.0, 7.0)(t)[0]
    T_d = np.repeat(T0[None], len(t), axis=0)
    ctl = ConfigurationController(offset_arm)
    r = track(offset_arm, Q_FOLD, t, T_d, psi_d, controller=ctl)
    pose_err, psi_err = independent_errors(r.q, T_d, psi_d)
    assert np.max(np.abs(r.qdot) / ctl.v_max) <= 1 + 1e-12
    assert np.max(pose_err) <= 1e-4
    stuck = (t > 2.5) & (t < 4.5)
    assert np.min(psi_err[stuck]) > 0.2
    at_fold = r.q[np.flatnonzero(t >= 3.5)[0]]
    rep = offset_arm.singularities(at_fold)
    assert rep.classification == "algorithmic", rep
    assert r.damping_active[stuck].all()
    # no chattering across the fold: the adaptive ψ damping keeps the rates small there
    # (rms ≤ 0.015 rad/s; measured ≈ 1.6e-3 rad/s, without the adaptation ≈ 0.33 rad/s at the limits)
    assert np.sqrt(np.mean(r.qdot[stuck] ** 2)) <= 0.015
    assert np.max(psi_err[t > 7.5]) <= 1e-6


def test_track_result_shapes(circle_run) -> None:
    t, _, _, r = circle_run
    n = len(t)
    assert r.q.shape == (n, 7) and r.qdot.shape == (n, 7)
    for name in ("pose_error", "psi_error", "sigma_min", "flags", "damping_psi", "scale_ee"):
        assert getattr(r, name).shape == (n,)
    assert r.damping_active.dtype == bool and r.limit_active.dtype == bool
    assert set(r.summary()) >= {"max_pose_error", "max_psi_error_rad", "damped_samples", "limited_samples"}


def test_flags_report_damping(offset_arm: K1207) -> None:
    step = ConfigurationController(offset_arm).step(Q_FOLD, offset_arm.fk(Q_FOLD), 0.0)
    assert step.flags & DAMPED and step.damped


# -- bad input ---------------------------------------------------------------------------------------


def test_bad_input_is_refused(offset_arm: K1207) -> None:
    ctl = ConfigurationController(offset_arm)
    T = offset_arm.fk(Q_CIRCLE)
    bad = T.copy()
    bad[0, 0] += 1e-3
    with pytest.raises(ValueError, match="rotation"):
        ctl.step(Q_CIRCLE, bad, 0.0)
    with pytest.raises(ValueError, match="4x4"):
        ctl.step(Q_CIRCLE, np.eye(3), 0.0)
    with pytest.raises(ValueError, match="twist_d"):
        ctl.step(Q_CIRCLE, T, 0.0, twist_d=[1.0, 2.0])
    with pytest.raises(ValueError, match="unstable"):
        ctl.step(Q_CIRCLE, T, 0.0, dt=0.01)
    with pytest.raises(ValueError, match="psi_d"):
        ctl.step(Q_CIRCLE, T, float("nan"))
    with pytest.raises(ValueError, match="gain"):
        ConfigurationController(offset_arm, gain=[1.0, 2.0])
    with pytest.raises(ValueError, match="epsilon"):
        ConfigurationController(offset_arm, epsilon=0.0)
    t = np.array([0.0, 1e-3, 2e-3])
    Ts = np.repeat(T[None], 3, axis=0)
    with pytest.raises(ValueError, match="increasing"):
        track(offset_arm, Q_CIRCLE, t[::-1], Ts, np.zeros(3))
    with pytest.raises(ValueError, match="T_d"):
        track(offset_arm, Q_CIRCLE, t, Ts[:2], np.zeros(3))
    Ts_bad = Ts.copy()
    Ts_bad[1, 3, 3] = 2.0
    with pytest.raises(ValueError, match=r"T_d\[1\]"):
        track(offset_arm, Q_CIRCLE, t, Ts_bad, np.zeros(3))
    with pytest.raises(ValueError, match="psi_d"):
        track(offset_arm, Q_CIRCLE, t, Ts, np.zeros(2))
    with pytest.raises(ValueError, match="ramp"):
        ramp(0.0, 1.0, 2.0, 1.0)


def test_compiled_and_pinocchio_arms_agree(offset_arm: K1207) -> None:
    """The fused compiled loop (kernels.task_jacobian + law) and the public-API loop on the Pinocchio-evaluated
    K-1207 give the same q to 1e-9 rad over 0.5 s (two evaluations of the same kinematics; measured ≈ 1e-13)."""
    slow = K1207(backend="pinocchio")
    assert offset_arm.compiled is not None and slow.compiled is None
    t = np.arange(0.0, 0.5 + DT / 2, DT)
    T_d, _ = Circle(offset_arm.fk(Q_CIRCLE), 0.05, 0.2, 0.5)(t)
    psi_d, _ = sinusoid(offset_arm.elbow_angle(Q_CIRCLE), np.deg2rad(60.0), 10.0)(t)
    fast = track(offset_arm, Q_CIRCLE, t, T_d, psi_d)
    ref = track(slow, Q_CIRCLE, t, T_d, psi_d)
    assert np.max(np.abs(fast.q - ref.q)) <= 1e-9
    assert np.array_equal(fast.flags, ref.flags)
    a, b = ConfigurationController(offset_arm), ConfigurationController(slow)
    sa, sb = a.step(Q_CIRCLE, T_d[5], float(psi_d[5])), b.step(Q_CIRCLE, T_d[5], float(psi_d[5]))
    assert np.max(np.abs(sa.qdot - sb.qdot)) <= 1e-9 and sa.flags == sb.flags
