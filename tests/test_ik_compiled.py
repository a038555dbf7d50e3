"""The compiled IK loop behind ``arm.ik`` (k1207.ik.compiled, k1207.ik.native).

Independent checks: every returned q is re-evaluated with a forward kinematics that is not the
kernels' — the reference D-H iteration (k1207.dh) for the K-1207, a Pinocchio model loaded here
for the Panda — and ψ from eq. 6 written out here. The log map and its Jacobian are compared with
Pinocchio's ``log3`` / ``Jlog3``.

Tolerances: tol = 1e-12 per residual (the API's default) plus ROUNDING = 1e-14 for the difference
of two FK implementations (measured ≤ 2e-15 on these arms).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from k1207 import K1207, SEWArm, arms
from k1207.dh import link_transforms
from k1207.ik import native
from k1207.robot import LINK_FRAMES
from k1207.urdf import urdf_text

TOL = 1e-12
ROUNDING = 1e-14
PANDA_Q = np.array([0.3, -0.6, 0.4, -1.2, -0.5, 1.7, 0.2])


@pytest.fixture(scope="module")
def k1207() -> K1207:
    return K1207()


@pytest.fixture(scope="module")
def panda() -> SEWArm:
    return arms.panda()


@pytest.fixture(scope="module")
def panda_reference() -> tuple[pin.Model, pin.Data]:
    model = pin.buildModelFromUrdf(str(arms.panda_urdf_path()))
    ids = [model.getJointId(j) for j in arms.PANDA_FINGER_JOINTS]
    model = pin.buildReducedModel(model, ids, pin.neutral(model))
    return model, model.createData()


def _psi(S: np.ndarray, E: np.ndarray, W: np.ndarray) -> float:
    """Eq. 6, V̂ = +z."""
    w_hat = (W - S) / np.linalg.norm(W - S)
    p = (E - S) - w_hat * (w_hat @ (E - S))
    return float(np.arctan2(w_hat @ np.cross((0.0, 0.0, 1.0), p), p[2]))


def _k1207_reference(q: np.ndarray, zero_offset: bool = False) -> tuple[np.ndarray, float]:
    F = link_transforms(q, zero_offset)
    return F[7], _psi(F[1, :3, 3], F[4, :3, 3], F[7, :3, 3])


def _panda_reference(ref: tuple[pin.Model, pin.Data], q: np.ndarray) -> tuple[np.ndarray, float]:
    model, data = ref
    pin.framesForwardKinematics(model, data, q)
    S, E, W = (data.oMf[model.getFrameId(n)].translation.copy() for n in ("panda_link1", "panda_link4", "panda_link7"))
    return data.oMf[model.getFrameId("panda_hand_tcp")].homogeneous.copy(), _psi(S, E, W)


def _true_residuals(T_q: np.ndarray, psi_q: float, T: np.ndarray, psi: float) -> tuple[float, float, float]:
    pos = float(np.linalg.norm(T_q[:3, 3] - T[:3, 3]))
    ori = float(2 * np.arcsin(min(1.0, np.linalg.norm(T_q[:3, :3] - T[:3, :3]) / (2 * np.sqrt(2)))))
    return pos, ori, abs(math.remainder(psi_q - psi, 2 * math.pi))


def _targets(arm: SEWArm, n: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    lo, hi = np.array(arm.model.lowerPositionLimit), np.array(arm.model.upperPositionLimit)
    q = np.random.default_rng(seed).uniform(np.maximum(lo, -np.pi), np.minimum(hi, np.pi), (3 * n, 7))
    psi = arm.state(q).elbow.psi
    q = q[np.isfinite(psi)][:n]
    return q, arm.fk(q), arm.elbow_angle(q)


def test_the_arms_evaluate_through_the_kernels(k1207, panda):
    assert native.compiled_data(k1207) is not None and native.compiled_data(panda) is not None
    assert native.compiled_data(K1207(backend="pinocchio")) is None


@pytest.mark.parametrize("seeded", [True, False])
def test_k1207_success_is_honest(k1207, seeded):
    q_star, Ts, psis = _targets(k1207, 60, 12)
    noise = np.random.default_rng(5).normal(0.0, 0.4, q_star.shape)
    for i in range(len(Ts)):
        r = k1207.ik(Ts[i], psis[i], q0=q_star[i] + noise[i] if seeded else None)
        assert r.success, r.reason
        T_q, psi_q = _k1207_reference(r.q)
        pos, ori, dpsi = _true_residuals(T_q, psi_q, r.target, psis[i])
        assert max(pos, ori, dpsi) <= TOL + ROUNDING
        # reported residuals are the true ones (within the two FKs' rounding)
        assert abs(r.position_residual - pos) <= ROUNDING and abs(r.orientation_residual - ori) <= 1e-8
        assert np.all(r.q >= -np.pi) and np.all(r.q <= np.pi)  # ±π limits: angles wrapped into range


@pytest.mark.parametrize("seeded", [True, False])
def test_panda_success_is_honest_and_inside_the_limits(panda, panda_reference, seeded):
    q_star, Ts, psis = _targets(panda, 40, 13)
    lo, hi = np.array(panda.model.lowerPositionLimit), np.array(panda.model.upperPositionLimit)
    seeds = np.clip(q_star + np.random.default_rng(6).normal(0.0, 0.4, q_star.shape), lo, hi)
    for i in range(len(Ts)):
        r = panda.ik(Ts[i], psis[i], q0=seeds[i] if seeded else None)
        assert r.success, r.reason
        assert np.all(r.q >= lo) and np.all(r.q <= hi)
        T_q, psi_q = _panda_reference(panda_reference, r.q)
        assert max(_true_residuals(T_q, psi_q, r.target, psis[i])) <= TOL + ROUNDING


def test_the_iterations_run_in_compiled_code(k1207, monkeypatch):
    # with the Python solver made unusable, reachable targets are still solved: by the compiled loop
    def refuse(*args, **kwargs):
        raise AssertionError("the Python solver was called")

    monkeypatch.setattr(native, "solve_ik", refuse)
    q_star, Ts, psis = _targets(k1207, 20, 14)
    for i in range(len(Ts)):
        assert k1207.ik(Ts[i], psis[i]).success
        assert k1207.ik(Ts[i], psis[i], q0=q_star[i] + 0.2).success


def test_the_python_path_serves_arms_without_kernels():
    arm = K1207(backend="pinocchio")
    q = np.array([0.3, -0.6, 0.4, 1.2, -0.5, 0.7, 0.2])
    r = arm.ik(arm.fk(q), arm.elbow_angle(q), q0=q + 0.1)
    assert r.success
    T_q, psi_q = _k1207_reference(r.q)
    assert max(_true_residuals(T_q, psi_q, r.target, arm.elbow_angle(q))) <= TOL + ROUNDING


def test_a_failure_is_never_called_success(k1207):
    # a tol below what rounding allows: every run must fail honestly, with the best q and its residuals
    q = np.array([0.3, -0.6, 0.4, 1.2, -0.5, 0.7, 0.2])
    T, psi = k1207.fk(q), k1207.elbow_angle(q)
    r = native.solve(k1207, T, psi, q0=q + 0.1, tol=1e-30, restarts=False)
    assert not r.success and r.reason != "converged"


# -- fast failure with a reason ----------------------------------------------------------------------


def test_beyond_reach_fails_at_once_with_the_reason(k1207, panda):
    for arm in (k1207, panda):
        T = arm.fk(PANDA_Q)
        T[:3, 3] = [0.9, 0.0, 1.2]  # 1.5 m from the base: beyond either arm
        r = arm.ik(T, 0.3)
        assert not r.success and r.q is None and r.iterations == 0
        assert r.reason.startswith("unreachable") and "reach_interval" in r.reason


def test_an_orientation_the_wrist_cannot_take_there_fails_at_once(panda):
    # the farthest position along x with the hand pointing back at the base puts W beyond its reach
    from k1207.ik.reach import FAST_DIRECTIONS, FAST_GRID, wrist_interval

    origin, _, w_hi, offset = wrist_interval(panda, FAST_GRID, FAST_DIRECTIONS)
    delta = float(np.linalg.norm(offset))
    T = np.eye(4)
    T[:3, :3] = pin.exp3(np.array([0.0, -np.pi / 2, 0.0]))  # tool z along −x: W = p − R t lies beyond p
    # choose the position so the end effector is inside its interval but W = p − R t is outside W's
    u = np.array([1.0, 0.0, 0.0])
    T[:3, 3] = origin + (w_hi + 0.5 * delta) * u
    w = np.linalg.norm(T[:3, 3] - T[:3, :3] @ offset - origin)
    assert w > w_hi and np.linalg.norm(T[:3, 3] - origin) <= w_hi + delta  # the case this test is about
    r = panda.ik(T, 0.0)
    assert not r.success and r.iterations == 0
    assert r.reason.startswith("orientation not reachable"), r.reason


def test_a_psi_outside_the_limited_self_motion_says_so():
    q_star = np.array([0.3, -0.6, 0.4, 1.2, -0.5, 0.7, 0.2])
    model = pin.buildModelFromXML(urdf_text())
    model.lowerPositionLimit, model.upperPositionLimit = q_star - 0.3, q_star + 0.3
    arm = SEWArm(
        model, shoulder="link_1", elbow="link_4", wrist="link_7", end_effector="link_7", link_frames=LINK_FRAMES
    )
    assert native.compiled_data(arm) is not None
    r = arm.ik(arm.fk(q_star), arm.elbow_angle(q_star) + np.pi)
    assert not r.success
    assert "psi" in r.reason and ("not reached" in r.reason or "outside" in r.reason), r.reason
    assert np.all(r.q >= q_star - 0.3) and np.all(r.q <= q_star + 0.3)


def test_the_wide_starts_give_way_to_the_every_solution_search_where_it_is_cheap(k1207, tmp_path):
    # the search is complete, so where it follows a failed solve (restarts) and costs less than failing
    # wide starts (a small limits' box of q2, q6), the compiled call stops after the near starts;
    # elsewhere it tries the WIDE·seeds nearest entries
    from k1207.ik.compiled import OPT_K_NEAR, OPT_K_WIDE
    from k1207.solutions.every import search_is_cheap
    from tests.test_kernels import _random_chain_urdf

    assert not search_is_cheap(k1207) and native._arm_ik(k1207).wide(True)  # the whole torus: ≈ 12 ms
    q_star = np.array([0.3, -0.6, 0.4, 1.2, -0.5, 0.7, 0.2])
    model = pin.buildModelFromXML(urdf_text())
    model.lowerPositionLimit, model.upperPositionLimit = q_star - 0.3, q_star + 0.3
    tight = SEWArm(
        model, shoulder="link_1", elbow="link_4", wrist="link_7", end_effector="link_7", link_frames=LINK_FRAMES
    )
    data = native._arm_ik(tight)
    assert search_is_cheap(tight) and not data.wide(True) and data.wide(False)

    model = pin.buildModelFromXML(_random_chain_urdf(np.random.default_rng(2)))  # axes 1, 3 do not meet: no search
    model.lowerPositionLimit, model.upperPositionLimit = np.full(7, -1.0), np.full(7, 1.0)
    other = SEWArm(model, shoulder="l1", elbow="l4", wrist="l7", end_effector="l7")
    assert search_is_cheap(other) and not native._arm_ik(other).wide(True)  # refusal not known until a failure
    rng = np.random.default_rng(9)
    for _ in range(40):  # one table start only: some fail, and the search refuses this arm
        q = rng.uniform(-1.0, 1.0, 7)
        r = other.ik(other.fk(q), other.elbow_angle(q), seeds=1)
        if native._arm_ik(other).searchable_ is not None:
            break
    assert native._arm_ik(other).searchable_ is False
    assert native._arm_ik(other).wide(True)  # the refused arm gets the wide starts from then on
    assert r.success, r.reason  # the failed solve was run again with them (or by the Python solver)
    # a batch on a new copy of the arm (which learns the refusal in its first failing row) gives the
    # rows of single calls on another new copy: the same starts whatever the arm has learnt
    qs = rng.uniform(-1.0, 1.0, (12, 7))
    Ts, psis = np.array([other.fk(q) for q in qs]), np.array([other.elbow_angle(q) for q in qs])
    batch = SEWArm(model, shoulder="l1", elbow="l4", wrist="l7", end_effector="l7").ik(Ts, psis, seeds=1)
    single = SEWArm(model, shoulder="l1", elbow="l4", wrist="l7", end_effector="l7")
    for k in range(len(qs)):
        r = single.ik(Ts[k], psis[k], seeds=1)
        assert r.success == batch.success[k] and r.iterations == batch.iterations[k]
        np.testing.assert_array_equal(r.q, batch.q[k])
    narrow, wide = native._options(True, True, 24, TOL, 50, False), native._options(True, True, 24, TOL, 50, True)
    assert narrow[OPT_K_WIDE] == narrow[OPT_K_NEAR] == 24 and wide[OPT_K_WIDE] == native.WIDE * 24


# -- the log map of the task error -------------------------------------------------------------------


@pytest.mark.parametrize("angle", [0.0, 1e-12, 1e-7, 0.3, 2.0, 2.5, np.pi - 1e-4, np.pi - 1e-9, np.pi])
def test_log3_and_its_jacobian_match_pinocchio(angle):
    from k1207.ik.compiled import _jlog3_rows, _log3

    rng = np.random.default_rng(int(angle * 1e6) % 1000)
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    M = pin.exp3(angle * axis)
    r = np.zeros(3)
    theta = _log3(M, r)
    ref = pin.log3(M)
    if angle >= np.pi - 1e-9:  # ±axis are the same rotation at π: compare up to sign
        ref = ref if ref @ r >= 0 else -ref
    # near π Pinocchio and our symmetric-part formula each lose ~1e-8 (the axis of M is ill-conditioned
    # there as sin θ → 0); elsewhere both are accurate to rounding (measured ≤ 3e-16)
    assert np.max(np.abs(r - ref)) <= (1e-7 if angle > 3.0 else 1e-14)
    assert abs(theta - np.linalg.norm(ref)) <= 1e-7
    if angle < 3.0:  # Jlog3 is singular at π
        J = rng.normal(size=(7, 7))
        expected = pin.Jlog3(M) @ J[:3]
        _jlog3_rows(r, theta, J)
        assert np.max(np.abs(J[:3] - expected)) <= 1e-12 * max(1.0, float(np.max(np.abs(expected))))


@pytest.mark.parametrize("q0", [np.full(7, np.nan), np.array([0.1] * 6 + [np.inf]), np.zeros(6), "0,0,0,0,0,0,0"])
def test_a_bad_q0_is_refused_on_the_compiled_path(k1207, q0):
    q = np.array([0.3, -0.6, 0.4, 1.2, -0.5, 0.7, 0.2])
    with pytest.raises(ValueError, match="q0"):
        k1207.ik(k1207.fk(q), k1207.elbow_angle(q), q0=q0)


@pytest.mark.parametrize("psi", ["0.5", b"0.5", True])
def test_arm_ik_refuses_a_psi_that_is_not_a_number(k1207, psi):
    with pytest.raises(ValueError, match="psi"):
        k1207.ik(k1207.fk(np.zeros(7) + 0.3), psi)


@pytest.mark.parametrize("kwargs", [{"tol": True}, {"max_iter": True}, {"seeds": True}, {"restarts": "no"}])
def test_arm_ik_refuses_loose_arguments(k1207, kwargs):
    q = np.array([0.3, -0.6, 0.4, 1.2, -0.5, 0.7, 0.2])
    with pytest.raises(ValueError, match=next(iter(kwargs))):
        k1207.ik(k1207.fk(q), k1207.elbow_angle(q), q0=q, **kwargs)


def test_arm_ik_reduces_a_huge_psi_exactly(k1207):
    import mpmath

    with mpmath.workprec(2000):
        residue = float(mpmath.mpf(1e15) - 2 * mpmath.pi * mpmath.nint(mpmath.mpf(1e15) / (2 * mpmath.pi)))
    q = np.array([0.3, -0.6, 0.4, 1.2, -0.5, 0.7, 0.2])
    assert k1207.ik(k1207.fk(q), 1e15, q0=q).psi == residue


# -- what a solve builds and evaluates -----------------------------------------------------------------


def test_the_reach_bounds_wait_for_the_first_failed_solve():
    # a converged q proves its target reachable: no bound is needed until every compiled start fails;
    # the first such solve then builds the bounds and gives the same answer as any later one
    arm = K1207()
    q = np.array([0.3, -0.6, 0.4, 1.2, -0.5, 0.7, 0.2])
    assert arm.ik(arm.fk(q), arm.elbow_angle(q)).success
    assert arm.ik(arm.fk(q + 0.1), arm.elbow_angle(q + 0.1), q0=q).success
    data = native._arm_ik(arm)
    assert data is not None and not data.bounded_ and math.isinf(data.w_hi)
    T = arm.fk(q)
    T[:3, 3] = [0.9, 0.0, 1.2]  # 1.5 m from the base
    first, second = arm.ik(T, 0.3, q0=q), arm.ik(T, 0.3, q0=q)
    assert data.bounded_ and 1.0 < data.w_hi + data.delta < 1.5
    for r in (first, second):
        assert not r.success and r.q is None and r.iterations == 0
        assert r.reason.startswith("unreachable") and "reach_interval" in r.reason
    assert first.reason == second.reason


def test_a_batch_equals_single_calls_on_a_new_arm_that_has_no_bounds_yet():
    # the batch builds the bounds first, a single call only at its first failure: the same rows
    q = np.array([0.3, -0.6, 0.4, 1.2, -0.5, 0.7, 0.2])
    single, batch = K1207(), K1207()
    Ts = np.stack([single.fk(q), single.fk(q)])
    Ts[1, :3, 3] = [0.9, 0.0, 1.2]
    psis = np.array([single.elbow_angle(q), 0.3])
    rows = batch.ik(Ts, psis)
    for n in range(2):
        r = single.ik(Ts[n], psis[n])
        assert r.reason == rows.reasons[n] and r.success == rows.success[n] and r.iterations == rows.iterations[n]
        assert (r.q is None and np.all(np.isnan(rows.q[n]))) or np.array_equal(r.q, rows.q[n])


def test_the_polishing_step_is_tried_only_above_polish_times_tol(k1207):
    # at q0 = q* the residuals are at rounding level (≤ 1e-15 here, below POLISH·tol = 1e-14):
    # one evaluation of the task and no step; with POLISH = 0 the polishing step is tried (a second one)
    from k1207.ik import compiled

    q = np.array([0.3, -0.6, 0.4, 1.2, -0.5, 0.7, 0.2])
    T, psi = k1207.fk(q), float(k1207.elbow_angle(q))
    data = native._arm_ik(k1207)
    evaluations = []
    for polish in (compiled.POLISH, 0.0):
        opts = native._options(True, False, 0, TOL, 50, True).copy()
        opts[compiled.OPT_POLISH] = polish
        out = np.empty((1, compiled.OUT_SIZE))
        compiled.solve_rows(data.P, native._NO_TABLE, T[None].copy(), np.array([psi]), q[None].copy(), opts, out, 0, 1)
        assert out[0, compiled.O_CODE] == 0 and out[0, compiled.O_RES + 5] == compiled.CONVERGED
        assert max(out[0, compiled.O_RES : compiled.O_RES + 3]) <= 1e-15
        evaluations.append(out[0, compiled.O_INFO + 2])
    assert evaluations == [1.0, 2.0]


def test_arrays_the_fast_path_cannot_take_give_the_same_result(k1207):
    # read-only, Fortran-ordered or strided T and q0 go through the checked copies, not the compiled
    # entry point: the same solution as plain arrays (to 1e-9 rad: the copy of T is rebuilt by
    # rigid_transform, which moves the target by rounding, and Newton converges to the nearby point)
    q = np.array([0.3, -0.6, 0.4, 1.2, -0.5, 0.7, 0.2])
    T, psi = k1207.fk(q + 0.05), k1207.elbow_angle(q + 0.05)
    plain = k1207.ik(T, psi, q0=q)
    frozen_T, frozen_q = T.copy(), q.copy()
    frozen_T.setflags(write=False)
    frozen_q.setflags(write=False)
    strided_q = np.repeat(q, 2)[::2]
    for T_in, q_in in ((frozen_T, frozen_q), (np.asfortranarray(T), strided_q)):
        r = k1207.ik(T_in, psi, q0=q_in)
        assert r.success and np.max(np.abs(r.q - plain.q)) <= 1e-9


@pytest.mark.parametrize("k", [1, 24, 192])
def test_the_seed_table_nearest_entries_match_a_full_sort(k1207, k):
    # the compiled scan sums the distance feature by feature over all entries; a full numpy distance and a
    # stable sort must give the same rows in the same order (random targets: exact ties have probability 0)
    from k1207.ik import compiled

    data = native._arm_ik(k1207)
    table = data.table()
    w_pos, w_psi = data.P[-3], data.P[-2]  # pack_arm's weights: [1/reach², W_PSI, rigid tol]
    assert w_psi == native.W_PSI
    feat = table[7:].T
    rng = np.random.default_rng(5)
    for q in rng.uniform(-np.pi, np.pi, (20, 7)):
        T, psi = k1207.fk(q), float(k1207.elbow_angle(q))
        dpsi = np.remainder(feat[:, 12] - psi + np.pi, 2 * np.pi) - np.pi
        rot = feat[:, 3:12] - T[:3, :3].reshape(9)
        dist = w_pos * np.sum((feat[:, :3] - T[:3, 3]) ** 2, axis=1) + np.sum(rot**2, axis=1) / 8 + w_psi * dpsi**2
        dist[np.isnan(dist)] = np.inf
        out = np.zeros(k, dtype=np.int64)
        compiled.nearest(table[7:], T, psi, w_pos, w_psi, out)
        np.testing.assert_array_equal(out, np.argsort(dist, kind="stable")[:k])
