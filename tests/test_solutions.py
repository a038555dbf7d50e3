"""Every solution of a pose (k1207.solutions): loops, ik_all, psi_intervals, against independent checks.

Independent references: a brute force (random pose-only starts projected onto the pose by damped
least squares on Pinocchio's frame Jacobian and log6, written here), Pinocchio's forward
kinematics for every residual, SVDs of J^ee / J^A for folds, and the compiled IK (another code
path) from random seeds for (T, ψ) solutions.
"""

from __future__ import annotations

import itertools

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from k1207 import K1207, SEWArm
from k1207.exceptions import ModelNotSupported
from k1207.ik.limits import JointLimits
from k1207.solutions.loops import MAX_STEP
from k1207.urdf import write_urdf
from tests.helpers import panda_marker

NEAR = 0.6 * MAX_STEP  # a point on a traced loop is within half a step of one of its rows (+ chord sag)


def _wrap(a):
    return np.remainder(a + np.pi, 2 * np.pi) - np.pi


def _panda():
    from k1207.arms import panda

    return panda()


def _k1207_limited(tmp_path) -> SEWArm:
    """The K-1207 with joint limits set in its URDF (tighter than the placeholder ±π on joints 1, 2, 4, 6)."""
    limits = {"joint_1": (-2.0, 2.0), "joint_2": (-1.5, 1.5), "joint_4": (-2.2, 0.0), "joint_6": (-1.2, 1.2)}
    path = write_urdf(tmp_path / "k1207_limited.urdf", limits=limits)
    limited = SEWArm.from_urdf(path, shoulder="link_1", elbow="link_4", wrist="link_7", end_effector="link_7")
    assert np.allclose(JointLimits.of(limited).upper[[0, 1, 3, 5]], [2.0, 1.5, 0.0, 1.2])
    return limited


# Two ik_all answers found from other rows are the same solutions to this (rad). Each root is polished by
# Newton on J^A until its residuals stop falling (1e-15 to 2e-14), but next to a fold J^A is nearly
# singular: on a Panda pose of test_the_search_over_the_limits_box_finds_every_loop_through_it, σ_min(J^A)
# = 7.4e-4 at a solution with residuals 1.4e-14 and 1.9e-14 from the two searches, which differ by 5e-12
# in q (residual / σ_min ≈ 2e-11 at most). Ten times that bound; ik_all tells solutions apart at 1e-9.
SAME_SOLUTION_TOL = 1e-10


def _assert_same_solutions(A, B) -> None:
    assert A.shape == B.shape
    np.testing.assert_allclose(A, B, rtol=0, atol=SAME_SOLUTION_TOL)


def _pose_residual(arm, q, T) -> float:
    """max |Δ| of Pinocchio's 0T_ee(q) against T (the independent FK)."""
    data = arm.model.createData()
    pin.framesForwardKinematics(arm.model, data, q)
    return float(np.max(np.abs(data.oMf[arm._ee_id].homogeneous - T)))


def _project(arm, T, q, iters=80):
    """A pose-only start projected onto T: damped least squares on Pinocchio's log6 (the brute force)."""
    model, data = arm.model, arm.model.createData()
    target = pin.SE3(T[:3, :3], T[:3, 3])
    for _ in range(iters):
        pin.framesForwardKinematics(model, data, q)
        M = data.oMf[arm._ee_id]
        err = pin.log6(M.actInv(target)).vector
        if np.max(np.abs(err)) < 1e-12:
            return q
        J = pin.Jlog6(M.actInv(target)) @ pin.computeFrameJacobian(model, data, q, arm._ee_id, pin.LOCAL)
        dq = np.linalg.solve(J.T @ J + 1e-10 * np.eye(7), J.T @ err)
        n = np.linalg.norm(dq)
        q = q + (dq if n < 0.5 else dq * 0.5 / n)
    return None


def _brute_force_hits(arm, T, loops, rng, starts) -> int:
    """Project ``starts`` random configurations onto T (the brute force); each must lie on one of ``loops``.
    Returns how many converged."""
    hits = 0
    for _ in range(starts):
        q = _project(arm, T, rng.uniform(-np.pi, np.pi, 7))
        if q is None:
            continue
        dist = min(np.linalg.norm(_wrap(lp.q - q), axis=1).min() for lp in loops)
        assert dist < NEAR, f"a brute-force solution {np.round(q, 4)} is on no found loop"
        hits += 1
    return hits


def _random_pose(arm, rng, inside_limits=False):
    lim = JointLimits.of(arm)
    lo, hi = (lim.lower, lim.upper) if inside_limits else (-np.pi * np.ones(7), np.pi * np.ones(7))
    q = rng.uniform(lo, hi)
    return q, arm.fk(q)


BRUTE_FORCE_POSES = 10  # random poses per arm (≈ 0.5 s each here)
ARMS = {
    "k1207": lambda: K1207(),
    "zero-offset": lambda: K1207(zero_offset=True),
    "panda": pytest.param(_panda, marks=panda_marker()),
}


@pytest.mark.parametrize("make", list(ARMS.values()), ids=list(ARMS))
def test_loops_complete_against_brute_force(make):
    """Every brute-force point of the self-motion lies on a loop found by the grid search; loops are closed,
    on the pose to 1e-12 (Pinocchio FK), ψ along them is the arm's ψ, rows at most one step apart."""
    arm = make()
    rng = np.random.default_rng(11)
    for _ in range(BRUTE_FORCE_POSES):
        q_star, T = _random_pose(arm, rng)
        loops = arm.self_motion_loops(T)
        assert len(loops) >= 1
        on_loop = [min(np.linalg.norm(_wrap(lp.q - q_star), axis=1)) for lp in loops]
        assert min(on_loop) < NEAR  # the configuration that made the pose is on a loop
        for lp in loops:
            rows = lp.q[:: max(1, len(lp) // 25)]
            assert max(_pose_residual(arm, q, T) for q in rows) < 1e-12
            assert (
                np.max(np.abs(_wrap(np.array([arm.elbow_angle(q) for q in rows]) - lp.psi[:: max(1, len(lp) // 25)])))
                < 1e-12
            )
            steps = np.linalg.norm(_wrap(np.diff(np.vstack((lp.q, lp.q[:1])), axis=0)), axis=1)
            assert steps.max() <= MAX_STEP * 1.1 + 1e-12  # the closing segment included
        # distinct loops: no row of one is near a row of another
        for a in range(len(loops)):
            for b in range(a + 1, len(loops)):
                d = np.linalg.norm(_wrap(loops[a].q[::5, None, :] - loops[b].q[None, ::5, :]), axis=2)
                assert d.min() > NEAR / 2
        assert _brute_force_hits(arm, T, loops, rng, 150) > 25  # not vacuous: 47–150 of 150 converge on these poses


def _on_plane(arm, T, q_k, t_k, sigma, iters=20):
    """The point of the pose T on the plane t_k · (q − q_k) = sigma, by Newton from q_k + sigma t_k on
    Pinocchio's log6 with the plane as a seventh row (not the tracer's corrector); None if it fails."""
    model, data = arm.model, arm.model.createData()
    target = pin.SE3(T[:3, :3], T[:3, 3])
    q = q_k + sigma * t_k
    for _ in range(iters):
        pin.framesForwardKinematics(model, data, q)
        M = data.oMf[arm._ee_id]
        err = np.append(pin.log6(M.actInv(target)).vector, sigma - t_k @ (q - q_k))
        if np.max(np.abs(err)) < 1e-14:
            return q
        J = pin.Jlog6(M.actInv(target)) @ pin.computeFrameJacobian(model, data, q, arm._ee_id, pin.LOCAL)
        q = q + np.linalg.solve(np.vstack((J, t_k)), err)
    return None


@pytest.mark.parametrize("make", list(ARMS.values()), ids=list(ARMS))
def test_a_segments_end_on_its_plane_is_the_next_row(make):
    """The point of the pose on the plane t_k · (q − q_k) = segment_length(k) — where segment_root finds its
    point at the segment's end — is row k + 1 (row 0 after the last row), so the ψ, dψ/ds and joint values a
    root is bracketed with there are that row's (crossings, folds and limit ends are all found between
    rows). Every row on its plane to 1e-12 (each corrector step keeps t_k · Δq = 0 to the rounding of a 7×7
    solve, ≈ 1e-15 here); on the closing segment and 5 others per loop, the point found by an independent
    Newton within 1e-9 rad of the row (the rows' own pose residuals are ≤ 1e-13)."""
    arm = make()
    rng = np.random.default_rng(12)
    for _ in range(4):
        _, T = _random_pose(arm, rng)
        for lp in arm.self_motion_loops(T):
            along = np.einsum("ij,ij->i", lp.tangent[:-1], np.diff(lp.q, axis=0))
            np.testing.assert_allclose(along, np.diff(lp.s), rtol=0, atol=1e-12)
            for k in [len(lp) - 1, *rng.choice(len(lp) - 1, 5, replace=False)]:
                q_end = _on_plane(arm, T, lp.q[k], lp.tangent[k], lp.segment_length(k))
                assert q_end is not None
                following = lp.q[(k + 1) % len(lp)]
                assert np.max(np.abs(_wrap(q_end - following))) < 1e-9, f"segment {k} of {len(lp)}"


# Configurations whose poses carry loops that hardly move q2 and q6 (q1, q3 turn while the S–W line nearly
# lines up with axis 1): they lie on an island of a branch domain (two branches glued along its shore)
# that contains no grid node, so no grid edge sees them; found among random configurations.
ISLAND_POSES = {
    "panda": [
        [-0.8572, -1.3021, -1.0708, -1.8852, 2.3911, 0.4185, -2.398],
        [1.1331, 0.2693, 1.0539, -1.9156, -0.9081, 2.1519, -0.1],
    ],
}


@pytest.mark.parametrize("name", [pytest.param(n, marks=panda_marker()) if n == "panda" else n for n in ISLAND_POSES])
def test_grid_seeds_alone_find_loops_on_domain_islands(name):
    """Without the safety net's starts, the grid's own seeds find every loop of these poses: each point of a
    dense brute force (400 starts) lies on one of them."""
    from k1207.solutions.loops import GRID, kernel_data, trace_loops

    arm = _panda() if name == "panda" else K1207()
    chain, sew = kernel_data(arm)
    rng = np.random.default_rng(5)
    for q_star in ISLAND_POSES[name]:
        T = arm.fk(np.array(q_star))
        loops = trace_loops(chain, sew, T, GRID, MAX_STEP, safety_starts=np.empty((0, 7)))
        spans = [np.ptp(np.unwrap(lp.q[:, 1])) + np.ptp(np.unwrap(lp.q[:, 5])) for lp in loops]
        assert min(spans) < 2 * np.pi / GRID  # a loop whose (q2, q6) projection fits in one cell is among them
        assert _brute_force_hits(arm, T, loops, rng, 400) > 100


def test_folds_are_psi_extrema():
    """At every fold J^ψ is orthogonal to the null vector of J^ee (SVD) and J^A is singular, J^ee is not."""
    arm = K1207()
    rng = np.random.default_rng(3)
    seen = 0
    for _ in range(12):
        _, T = _random_pose(arm, rng)
        for lp in arm.self_motion_loops(T):
            assert len(lp.folds) % 2 == 0  # ψ turns back an even number of times on a closed loop
            for psi_f, q_f in zip(lp.folds, lp.fold_q, strict=True):
                seen += 1
                J = arm.jacobian(q_f)
                s = np.linalg.svd(J, compute_uv=False)
                n = np.linalg.svd(J)[2][-1]
                jpsi = arm.elbow_jacobian(q_f)
                assert s[-1] > 1e-3  # J^ee full rank: an algorithmic, not a kinematic, singularity
                # ψ(σ) − ψ_fold ≈ ½ ψ'' σ²: |dψ/ds| ≤ 1e-6 puts the fold's ψ within ~1e-12 of the extremum
                assert abs(jpsi @ n) < 1e-6 * np.linalg.norm(jpsi)
                sa = np.linalg.svd(arm.augmented_jacobian(q_f), compute_uv=False)
                assert sa[-1] < 1e-6 * sa[0]
                assert abs(_wrap(arm.elbow_angle(q_f) - psi_f)) < 1e-12
    assert seen >= 2  # about one pose in four has folds


def test_winding_counts_solutions():
    """On an arm without limits, the number of (T, ψ) solutions is Σ |winding| + the fold pairs around ψ."""
    arm = K1207()
    rng = np.random.default_rng(8)
    for _ in range(3):
        _, T = _random_pose(arm, rng)
        loops = arm.self_motion_loops(T)
        for psi in rng.uniform(-np.pi, np.pi, 3):
            expected = 0
            for lp in loops:
                d = _wrap(lp.psi - psi)
                crossings = np.count_nonzero(
                    (np.sign(d) != np.sign(np.roll(d, -1))) & (np.abs(d - np.roll(d, -1)) < np.pi)
                )
                expected += crossings
            assert len(arm.ik_all(T, psi)) == expected


@pytest.mark.parametrize("make", list(ARMS.values()), ids=list(ARMS))
def test_ik_all_contains_every_seeded_solution(make):
    """ik_all ⊇ every distinct solution the compiled IK finds from 150 random seeds; each row is exact."""
    arm = make()
    rng = np.random.default_rng(21)
    lim = JointLimits.of(arm)
    q_star, T = _random_pose(arm, rng, inside_limits=True)
    psi = float(arm.elbow_angle(q_star))
    Q = arm.ik_all(T, psi)
    assert len(Q) >= 1
    assert np.min(np.max(np.abs(_wrap(Q - q_star)), axis=1)) < 1e-9
    for q in Q:
        assert _pose_residual(arm, q, T) < 1e-12
        assert abs(_wrap(arm.elbow_angle(q) - psi)) < 1e-12
        assert np.all((q >= lim.lower - 1e-12) & (q <= lim.upper + 1e-12))
    assert np.all(np.diff(Q[:, 0]) >= 0)  # sorted
    for _ in range(150):
        r = arm.ik(T, psi, q0=rng.uniform(lim.lower, lim.upper))
        if r.success:
            assert np.min(np.max(np.abs(_wrap(Q - r.q)), axis=1)) < 1e-7, "a seeded solution is missing"


def test_ik_all_empty_out_of_reach_and_bad_input():
    arm = K1207()
    T = np.eye(4)
    T[0, 3] = 10.0
    assert arm.ik_all(T, 0.3).shape == (0, 7)
    assert arm.self_motion_loops(T) == []
    assert arm.psi_intervals(T) == []
    with pytest.raises(ValueError, match="4x4"):
        arm.ik_all(np.eye(3), 0.0)
    with pytest.raises(ValueError, match="finite"):
        arm.ik_all(np.eye(4), np.nan)
    with pytest.raises(ValueError, match="grid"):
        arm.self_motion_loops(np.eye(4), grid=3)


def test_pose_with_psi_undefined_everywhere_is_refused():
    """W straight above S: ψ is undefined on the whole self-motion, so no loop list can claim completeness."""
    from k1207.exceptions import IncompleteSearch

    arm = K1207()
    T = np.eye(4)
    T[:3, 3] = (0.0, 0.0, 0.9)
    with pytest.raises(IncompleteSearch, match="undefined"):
        arm.self_motion_loops(T)


def test_unsupported_arm_says_why(tmp_path):
    """A 7R chain whose axes 1 and 3 do not meet is refused with the reason."""
    from tests.test_kernels import _random_chain_urdf

    path = tmp_path / "random.urdf"
    path.write_text(_random_chain_urdf(np.random.default_rng(2)))
    arm = SEWArm.from_urdf(path, shoulder="l1", elbow="l4", wrist="l7", end_effector="l7")
    with pytest.raises(ModelNotSupported, match="axes 1 and 3"):
        arm.self_motion_loops(arm.fk(np.zeros(7)))


def _check_intervals(arm, T, intervals, rng):
    lim = JointLimits.of(arm)
    assert all(-np.pi <= lo < hi <= np.pi for lo, hi in intervals)
    assert all(a[1] < b[0] for a, b in itertools.pairwise(intervals))  # sorted, merged

    def inside(psi):
        return any(lo <= psi <= hi for lo, hi in intervals)

    # sound: every ψ of a configuration inside the limits found by the compiled IK is inside
    for _ in range(60):
        psi = rng.uniform(-np.pi, np.pi)
        r = arm.ik(T, psi, q0=rng.uniform(lim.lower, lim.upper))
        if r.success:
            assert inside(psi), f"ψ = {psi} is reachable (seeded IK) but outside {intervals}"
    # exact ends: 1e-8 inside an end there is a solution (checked by Pinocchio FK), 1e-8 outside none
    for lo, hi in intervals:
        for end, into in ((lo, 1.0), (hi, -1.0)):
            if abs(abs(end) - np.pi) < 1e-12:
                continue
            Q = arm.ik_all(T, end + into * 1e-8)
            assert len(Q) >= 1
            assert max(_pose_residual(arm, q, T) for q in Q) < 1e-12
            assert np.all((Q >= lim.lower - 1e-12) & (Q <= lim.upper + 1e-12))
            assert len(arm.ik_all(T, end - into * 1e-8)) == 0


@panda_marker()
def test_psi_intervals_panda_real_limits():
    arm = _panda()
    rng = np.random.default_rng(4)
    for _ in range(3):
        q, T = _random_pose(arm, rng, inside_limits=True)
        intervals = arm.psi_intervals(T)
        assert any(lo <= arm.elbow_angle(q) <= hi for lo, hi in intervals)
        _check_intervals(arm, T, intervals, rng)


# a Panda pose one of whose loops has a fold (a minimum of ψ) just past where it enters the limits
PANDA_FOLD_AT_LIMIT = [
    -0.04363841441032834, 0.4904219239732748, 1.5612018949927315, -0.27400043168097454,
    0.1147826395267777, 2.5726289661316817, -1.0888650319442914,
]  # fmt: skip


@panda_marker()
@pytest.mark.parametrize("seed", [None, 8])
def test_each_loops_feasible_psi_ends_where_its_configurations_inside_the_limits_end(seed):
    """Per loop, before the loops' union: 1e-8 inside each end of its merged feasible_psi arcs the loop has
    a configuration inside the limits at that ψ (ik_all over that loop alone), 1e-8 outside none. On
    PANDA_FOLD_AT_LIMIT an arc's end is the ψ of a fold inside the segment where the loop enters the
    limits, past the limit; then on random poses."""
    from k1207.solutions.intervals import feasible_psi, merge_intervals
    from k1207.solutions.loops import kernel_data

    arm = _panda()
    chain, sew = kernel_data(arm)
    lim = JointLimits.of(arm)
    if seed is None:
        poses = [arm.fk(np.array(PANDA_FOLD_AT_LIMIT))]
    else:
        rng = np.random.default_rng(seed)
        poses = [_random_pose(arm, rng, inside_limits=True)[1] for _ in range(3)]
    checked = 0
    for T in poses:
        for lp in arm.self_motion_loops(T):
            for lo, hi in merge_intervals(feasible_psi(chain, sew, T, lp, lim)):
                for end, into in ((lo, 1.0), (hi, -1.0)):
                    if abs(abs(end) - np.pi) < 1e-6:
                        continue
                    assert len(arm.ik_all(T, end + into * 1e-8, loops=[lp])) >= 1
                    assert len(arm.ik_all(T, end - into * 1e-8, loops=[lp])) == 0, f"ψ beyond {end} is feasible"
                    checked += 1
    assert checked >= 4


def test_psi_intervals_k1207_limits_from_urdf(tmp_path):
    arm = _k1207_limited(tmp_path)
    rng = np.random.default_rng(6)
    proper = 0
    for _ in range(4):
        q, T = _random_pose(arm, rng, inside_limits=True)
        intervals = arm.psi_intervals(T)
        assert any(lo <= arm.elbow_angle(q) <= hi for lo, hi in intervals)
        proper += intervals != [(-np.pi, np.pi)]
        _check_intervals(arm, T, intervals, rng)
    assert proper >= 1  # the limits do cut ψ somewhere


# configurations of the URDF-limited K-1207 whose poses have a loop along which ψ turns fast next to a fold,
# with solutions of ik_all there close to a row: where a root's bracket depends on the row's ψ being the
# value at the segment's end (test_a_segments_end_on_its_plane_is_the_next_row)
FAST_PSI_NEAR_A_ROW = [
    [0.21516864377309997, 1.4176665279329064, -1.423712285288816, -0.31014589528482306, 1.7942092652591723,
     -0.3187576953306013, 0.4760787032448368],
    [-0.5323328770450559, 1.4423730744534722, 0.3826840380600123, -0.8154894897946492, 2.8582974500862894,
     0.7816415589702315, -1.6577597746016752],
]  # fmt: skip


def test_ik_all_has_solutions_at_every_psi_inside_psi_intervals_and_none_outside(tmp_path):
    """Over 240 ψ (those within 1e-6 of an interval end left out), ik_all(T, ψ) has a solution exactly where
    ψ lies in psi_intervals(T): the two are found apart (crossings of ψ, arcs inside the limits)."""
    arm = _k1207_limited(tmp_path)
    rng = np.random.default_rng(24)
    configurations = [np.array(q) for q in FAST_PSI_NEAR_A_ROW] + [_random_pose(arm, rng, True)[0] for _ in range(2)]
    for q in configurations:
        T = arm.fk(q)
        loops = arm.self_motion_loops(T)
        intervals = arm.psi_intervals(T, loops=loops)
        ends = np.array([end for pair in intervals for end in pair])
        for psi in np.linspace(-np.pi, np.pi, 240, endpoint=False) + 0.0123:
            if len(ends) and np.min(np.abs(ends - psi)) < 1e-6:
                continue
            inside = any(lo <= psi <= hi for lo, hi in intervals)
            assert (len(arm.ik_all(T, psi, loops=loops)) > 0) == inside, f"ψ = {psi} at q = {q.tolist()}"


def test_loops_given_once_serve_every_psi_of_the_pose(tmp_path):
    # the loops of arm.self_motion_loops(T) passed back give exactly what the call finds by itself
    arm = _k1207_limited(tmp_path)
    q, T = _random_pose(arm, np.random.default_rng(3), inside_limits=True)
    loops = arm.self_motion_loops(T)
    assert arm.psi_intervals(T, loops=loops) == arm.psi_intervals(T)
    for psi in (arm.elbow_angle(q), -2.0, 0.5, 3.0):
        # the call by itself traces only the loops through the limits' box, from other seeds: the same
        # solutions (SAME_SOLUTION_TOL)
        _assert_same_solutions(arm.ik_all(T, psi, loops=loops), arm.ik_all(T, psi))


# a K-1207 configuration whose pose's first loop through a sign change of the grid has winding 0 (7 of its
# 8 loops wind), and a zero-offset one whose pose's grid has no sign change (its 8 loops lie by a domain
# edge, found by the side seeds): the search goes on past the first, and to the side seeds for the second
FIRST_LOOP_DOES_NOT_WIND = [2.269879434669421, -2.113071908835192, 1.1914339354171286, -1.5746800240034216,
                            -2.7295229095827165, -1.932163912795935, 1.1179441845404252]  # fmt: skip
NO_SIGN_CHANGE = [2.498682104261955, 2.1628673977784247, -0.6760414321727777, -0.0438376661931823,
                  1.1101719393600389, -2.7595579408950774, 0.34932070497252754]  # fmt: skip


@pytest.mark.parametrize("zero_offset", [False, True], ids=["k1207", "zero-offset"])
def test_psi_intervals_of_an_arm_whose_joints_turn_fully_end_the_search_at_a_winding_loop(zero_offset):
    """Where every joint turns fully, psi_intervals stops the search at the first loop through a sign change
    along which ψ winds: the same intervals as the union over every loop of the whole search, from fewer
    loops traced on random poses; a first loop that does not wind does not stop it, and without a sign
    change the side seeds' loops are all traced."""
    from k1207.ik.task import rigid_transform
    from k1207.solutions.intervals import feasible_psi, merge_intervals
    from k1207.solutions.loops import kernel_data, pose_loops

    arm = K1207(zero_offset=zero_offset)
    chain, sew = kernel_data(arm)
    limits = JointLimits.of(arm)
    rng = np.random.default_rng(21)
    special = np.array(NO_SIGN_CHANGE if zero_offset else FIRST_LOOP_DOES_NOT_WIND)
    for q in [*rng.uniform(-np.pi, np.pi, (6, 7)), special]:
        T = rigid_transform(arm.fk(q))
        every = arm.self_motion_loops(T)
        union = merge_intervals([p for lp in every for p in feasible_psi(chain, sew, T, lp, limits)])
        assert arm.psi_intervals(T) == union
        traced = pose_loops(arm, T, within_limits=True, until_winding=True)
        if q is special:
            break
        assert [lp.winding for lp in traced[:-1]] == [0] * (len(traced) - 1) and traced[-1].winding != 0
        assert len(traced) < len(every)  # the search did stop early
    if zero_offset:
        assert len(traced) == len(every) == 8
    else:
        assert [lp.winding for lp in traced] == [0, 1]


def _in_box(q, box):
    """Rows of q (K, 7) whose q2 and q6 lie in the arcs of box (modulo 2π)."""
    ok = np.ones(len(q), dtype=bool)
    for j, arc in zip((1, 5), box, strict=True):
        if arc is not None:
            ok &= np.remainder(q[:, j] - arc[0], 2 * np.pi) <= arc[1] - arc[0]
    return ok


def _k1207_tight(tmp_path) -> SEWArm:
    """The K-1207 with every joint limited to ±0.3 rad about a configuration (a box of 0.6 rad in q2, q6)."""
    q = np.array([0.3, -0.6, 0.4, -1.2, -0.5, 1.7, 0.2])
    limits = {f"joint_{j + 1}": (q[j] - 0.3, q[j] + 0.3) for j in range(7)}
    path = write_urdf(tmp_path / "k1207_tight.urdf", limits=limits)
    return SEWArm.from_urdf(path, shoulder="link_1", elbow="link_4", wrist="link_7", end_effector="link_7")


LIMITED = {
    "k1207-urdf-limits": _k1207_limited,
    "k1207-tight": _k1207_tight,
    "panda": pytest.param(lambda tmp_path: _panda(), marks=panda_marker()),
}


@pytest.mark.parametrize("make", list(LIMITED.values()), ids=list(LIMITED))
def test_the_search_over_the_limits_box_finds_every_loop_through_it(make, tmp_path):
    """ik_all and psi_intervals search the (q2, q6) grid over the box of q2's and q6's limits only. Its own
    seeds (no safety net) find every loop of the whole-torus search with a row in the box, its loops are
    loops of the whole search, and ik_all / psi_intervals give what the whole search's loops give."""
    from k1207.solutions.loops import GRID, kernel_data, limits_box, trace_loops

    arm = make(tmp_path)
    chain, sew = kernel_data(arm)
    box = limits_box(arm)
    assert box[0] is not None and box[1] is not None
    rng = np.random.default_rng(17)
    through_total = 0
    for _ in range(6):
        q, T = _random_pose(arm, rng, inside_limits=True)
        full = arm.self_motion_loops(T)
        found = trace_loops(chain, sew, T, GRID, MAX_STEP, safety_starts=np.empty((0, 7)), box=box)
        for lp in full:
            inside = lp.q[_in_box(lp.q, box)]
            if len(inside):
                through_total += 1
                d = min(np.linalg.norm(_wrap(b.q - inside[0]), axis=1).min() for b in found)
                assert d < NEAR, "a loop through the limits' box was not found by the box's grid"
        for b in found:
            assert min(np.linalg.norm(_wrap(lp.q - b.q[0]), axis=1).min() for lp in full) < NEAR
        assert len(found) <= len(full)
        intervals = arm.psi_intervals(T)
        expected = arm.psi_intervals(T, loops=full)
        assert len(intervals) == len(expected)
        np.testing.assert_allclose(np.array(intervals), np.array(expected), rtol=0, atol=1e-12)
        for psi in (arm.elbow_angle(q), rng.uniform(-np.pi, np.pi)):
            _assert_same_solutions(arm.ik_all(T, psi), arm.ik_all(T, psi, loops=full))
    assert through_total >= 6  # every pose made inside the limits has a loop through the box


# a configuration of the URDF-limited K-1207 whose box search has a seed exactly on q6's limit (a root on
# the grid line q6 = −1.2), from which the loop's arc ends at that very row
LIMIT_SEED_POSE = [0.9857010732370504, 0.6639717523057853, 0.040752658397931185, -0.1863992835395969,
                   -1.2158336157297096, -0.9631672584811857, -2.2477307490901284]  # fmt: skip


def _traced_from(monkeypatch, chain, sew, T, q0):
    """The loop through q0 as trace_loops returns it, its search replaced by the one trace from q0."""
    from k1207.solutions import _trace, loops
    from k1207.solutions.loops import GRID, trace_loops

    def one(chain, sew, Tt, gx, n2, n6, grid, max_step, nets, P, PSI, G, TAN, S, starts, status, until_winding):
        n, st = _trace.trace(chain, sew, Tt, q0, max_step, P, PSI, G, TAN, S)
        starts[0], starts[1], status[0], status[-1] = 0, n, st, 0
        return 1

    with monkeypatch.context() as m:
        m.setattr(loops, "_search_loops", one)
        (loop,) = trace_loops(chain, sew, T, GRID, MAX_STEP)
    return loop


@pytest.mark.parametrize("seed", [None, 3, 4])
def test_a_loops_feasible_psi_does_not_depend_on_where_its_trace_starts(seed, tmp_path, monkeypatch):
    """Traced from each seed of the limits box's grid that needs no traced loop (dips, domain edges, islands:
    seeds on a grid line at a limit among them, so a first row exactly on the limit), a loop covers the
    same ψ inside the limits as the same loop of the whole-torus search, to 1e-9 rad (the ends' bisection)."""
    from k1207.solutions._search import grid_residuals
    from k1207.solutions._trace import side_seeds
    from k1207.solutions.every import limit_margins
    from k1207.solutions.intervals import feasible_psi, merge_intervals
    from k1207.solutions.loops import GRID, grid_axes, kernel_data, limits_box

    arm = _k1207_limited(tmp_path)
    chain, sew = kernel_data(arm)
    limits = JointLimits.of(arm)
    if seed is None:
        T = arm.fk(np.array(LIMIT_SEED_POSE))
    else:
        _, T = _random_pose(arm, np.random.default_rng(seed), inside_limits=True)
    whole = arm.self_motion_loops(T)
    gx, n2, n6 = grid_axes(GRID, limits_box(arm))
    E, D = np.empty((n2, n6, 4)), np.empty((n2, n6, 3))
    grid_residuals(chain, T, gx, E, D, 0, n2)
    Q, k = side_seeds(chain, sew, T, gx, E, D, np.empty((0, 7)))
    assert k >= 1
    on_limit = 0
    for q0 in Q[:k]:
        loop = _traced_from(monkeypatch, chain, sew, T, q0)
        on_limit += bool(np.any(limit_margins(loop.q, limits)[0] == 0.0))
        same = min(whole, key=lambda lp: np.linalg.norm(_wrap(lp.q - q0), axis=1).min())
        got = merge_intervals(feasible_psi(chain, sew, T, loop, limits))
        want = merge_intervals(feasible_psi(chain, sew, T, same, limits))
        assert len(got) == len(want), (got, want)
        if got:
            np.testing.assert_allclose(np.array(got), np.array(want), rtol=0, atol=1e-9)
    if seed is None:
        assert on_limit  # the case this pose is here for


def test_an_arc_ending_at_a_row_within_rounding_past_a_limit_ends_there(monkeypatch):
    """A row up to LIMIT_TOL past an upper limit counts as inside (inside_limits): where such a row is an
    arc's end, entering or leaving, the arc ends at it. With q6's upper limit set an ulp below q6 at a row
    where q6 falls along the loop (the arc enters there) and at one where it rises (the arc leaves), the
    loop traced from that row covers the ψ of the loop traced from elsewhere, to 1e-9 rad."""
    from k1207.solutions.intervals import feasible_psi, merge_intervals
    from k1207.solutions.loops import kernel_data

    arm = K1207()
    chain, sew = kernel_data(arm)
    _, T = _random_pose(arm, np.random.default_rng(31))
    loop = max(arm.self_motion_loops(T), key=len)
    dq6 = np.diff(loop.q[:, 5], append=loop.q[0, 5])
    dpsi = np.diff(np.unwrap(loop.psi), append=np.unwrap(loop.psi)[0] + 2 * np.pi * loop.winding)
    K = len(loop.q)
    for falls in (True, False):
        # a row where q6 and ψ move steadily (its neighbours on the sides their order along the loop says)
        r = next(
            r
            for r in range(K)
            if all(
                (dq6[(r + d) % K] < 0) == falls and abs(dq6[(r + d) % K]) > 1e-3 and dpsi[(r + d) % K] * dpsi[r] > 0
                for d in (-1, 0)
            )
        )
        hi = np.nextafter(loop.q[r, 5], -np.inf)  # row r: one ulp past the upper limit
        lower, upper = np.full(7, -np.pi), np.full(7, np.pi)
        lower[5], upper[5] = hi - 0.05, hi  # a narrow band: the arc through row r is short, its ψ range ends at r
        clamp = np.arange(7) == 5  # q6 clamped into the band, the other joints wrapped
        limits = JointLimits(lower, upper, ~clamp, clamp)
        far = (r + K // 2) % K
        got = merge_intervals(feasible_psi(chain, sew, T, _traced_from(monkeypatch, chain, sew, T, loop.q[r]), limits))
        want = merge_intervals(
            feasible_psi(chain, sew, T, _traced_from(monkeypatch, chain, sew, T, loop.q[far]), limits)
        )
        assert len(got) == len(want) >= 1, (falls, got, want)
        np.testing.assert_allclose(np.array(got), np.array(want), rtol=0, atol=1e-9)


def _loop_count_in_child(T):  # run in a forked process (module level: multiprocessing pickles it by name)
    return len(K1207().self_motion_loops(T))


def test_a_process_forked_after_a_search_searches_too():
    """The search's second thread does not survive a fork: a forked child starts its own (it waited
    forever on the parent's worker before)."""
    import multiprocessing

    arm = K1207()
    _, T = _random_pose(arm, np.random.default_rng(5))
    expected = len(arm.self_motion_loops(T))  # the parent's worker thread now exists
    with multiprocessing.get_context("fork").Pool(1) as pool:
        assert pool.apply_async(_loop_count_in_child, (T,)).get(timeout=120) == expected


def test_the_search_on_two_threads_traces_the_loops_it_traces_on_one(tmp_path):
    """Called from the main thread, the search finds the seeds that need no traced loop on a second thread
    while it traces; called from any other thread (a pool's), it runs on that thread alone. The loops
    are the same bit for bit, over the whole torus and over a limits box."""
    from concurrent.futures import ThreadPoolExecutor

    from k1207.solutions import loops
    from k1207.solutions.loops import GRID, kernel_data, limits_box, trace_loops

    assert loops._side() is not None  # pytest runs the test on the main thread: the two-thread path
    rng = np.random.default_rng(23)
    with ThreadPoolExecutor(1) as pool:
        assert pool.submit(loops._side).result() is None
        for arm in (K1207(), _k1207_limited(tmp_path)):
            chain, sew = kernel_data(arm)
            for box in (None, limits_box(arm)):
                for _ in range(3):
                    _, T = _random_pose(arm, rng, inside_limits=True)
                    two = trace_loops(chain, sew, T, GRID, MAX_STEP, box=box)
                    one = pool.submit(trace_loops, chain, sew, T, GRID, MAX_STEP, box=box).result()
                    assert len(two) == len(one) >= 1
                    for a, b in zip(two, one, strict=True):
                        assert np.array_equal(a.q, b.q) and np.array_equal(a.psi, b.psi)
                        assert np.array_equal(a.folds, b.folds) and a.winding == b.winding


def test_the_safety_net_over_a_box_traces_no_start_that_lands_outside_it(tmp_path):
    """A safety-net start that Newton takes outside the box grid's nodes is not traced. On the K-1207
    with limits q ± 0.3 rad about a configuration q, at the pose of q itself, the net's starts also
    land on two loops that stay away from the box (a search tracing every start returned 4 loops):
    here every loop returned has a row among the grid's nodes (island seeds that land outside would
    still be traced; this pose has none), and they are the two of the whole torus through the box."""
    from k1207.solutions.loops import GRID, grid_axes, kernel_data, limits_box, trace_loops

    arm = _k1207_tight(tmp_path)
    chain, sew = kernel_data(arm)
    box = limits_box(arm)
    gx, n2, n6 = grid_axes(GRID, box)
    q = np.array([0.3, -0.6, 0.4, -1.2, -0.5, 1.7, 0.2])
    T = arm.fk(q)

    def on_grid(rows):  # q2 and q6 among the nodes (node_at of the first and the last before the pad)
        ok = np.ones(len(rows), dtype=bool)
        for j, first, h, n in ((1, gx[0], gx[1], n2), (5, gx[3], gx[4], n6)):
            ok &= np.remainder(rows[:, j] - first, 2 * np.pi) <= (n - 2) * h + 1e-12
        return ok

    found = trace_loops(chain, sew, T, GRID, MAX_STEP, box=box)
    assert found and all(on_grid(lp.q).any() for lp in found)
    through = [lp for lp in arm.self_motion_loops(T) if _in_box(lp.q, box).any()]
    assert len(found) == len(through) == 2
    for lp in through:
        assert min(np.linalg.norm(_wrap(b.q - lp.q[0]), axis=1).min() for b in found) < NEAR


def test_a_pose_with_no_loop_through_the_limits_box_is_told_apart_from_out_of_reach(tmp_path):
    # the box search finds nothing there; ik still says that the pose has configurations, none inside the limits
    arm = _k1207_tight(tmp_path)
    rng = np.random.default_rng(23)
    for _ in range(20):
        T = arm.fk(rng.uniform(-np.pi, np.pi, 7))  # (the model's FK takes any q)
        full = arm.self_motion_loops(T)
        if full and arm.psi_intervals(T, loops=full) == []:
            break
    else:
        pytest.fail("no pose without configurations inside the limits among 20 random ones")
    assert arm.psi_intervals(T) == [] and arm.ik_all(T, 0.3).shape == (0, 7)
    r = arm.ik(T, 0.3)
    assert not r.success and r.reason == "no configuration of this pose lies inside the joint limits", r.reason


@pytest.mark.parametrize(
    "arc",
    [
        (-1.7628, 1.7628),
        (-0.0175, 3.7525),
        (0.5, 0.6),
        (-1.0, 1.0),
        (-0.3, 0.3),
        (-3.0, 3.0),
        (-np.pi, np.pi),
        (0.0, 0.0),  # a joint fixed at 0 (axes 1, 3 parallel there): nodes off it
        (np.pi - 1e-3, np.pi),
    ],
)
def test_grid_axes_cover_an_arc_with_cells_no_coarser_than_the_torus(arc):
    from k1207.solutions.loops import grid_axes

    gx, n2, n6 = grid_axes(64, (arc, None))
    h_torus = 2 * np.pi / 64
    np.testing.assert_allclose(gx[3:], (-np.pi + 0.5 * h_torus, h_torus, 1.0), rtol=0, atol=1e-15)
    assert n6 == 64
    lo, hi = arc
    if hi - lo + 2 * h_torus >= 2 * np.pi:
        assert gx[2] == 1.0 and n2 == 64  # as wide as the circle: the torus axis
        return
    first, h, periodic = gx[:3]
    assert periodic == 0.0 and h <= h_torus * (1 + 1e-12)
    nodes = first + h * np.arange(n2 - 1)  # the last node is the undefined pad
    assert nodes[0] <= lo - h + 1e-12 and nodes[-1] >= hi + h - 1e-12  # a cell beyond each end
    assert np.min(np.abs(np.remainder(nodes + np.pi / 2, np.pi) - np.pi / 2)) >= 0.1 * h  # off 0 and π


def test_loops_of_another_pose_are_refused():
    arm = K1207()
    q = np.array([0.3, -0.6, 0.4, 1.2, -0.5, 0.7, 0.2])
    other = arm.self_motion_loops(arm.fk(q + 0.01))
    with pytest.raises(ValueError, match=r"loops\[0\] is not a loop of this pose"):
        arm.ik_all(arm.fk(q), 0.1, loops=other)
    with pytest.raises(ValueError, match=r"loops\[0\] is a ndarray, expected a SelfMotionLoop"):
        arm.psi_intervals(arm.fk(q), loops=[other[0].q])
    with pytest.raises(ValueError, match=r"loops must be the list of arm\.self_motion_loops"):
        arm.ik_all(arm.fk(q), 0.1, loops=other[0])


@pytest.mark.parametrize("make", list(LIMITED.values()), ids=list(LIMITED))
def test_loops_passed_over_by_the_limits_hold_no_solution(make, tmp_path, monkeypatch):
    """solutions_at skips a loop none of whose rows comes within two segments of every limit
    (may_enter_limits). Over the whole-torus loops of random poses, with many ψ: the same solutions as
    with every loop searched, and such a loop, traced again 20 times finer, has no row inside the limits."""
    from k1207.solutions import every

    arm = make(tmp_path)
    limits = JointLimits.of(arm)
    rng = np.random.default_rng(31)
    skipped = 0
    for _ in range(4):
        q, T = _random_pose(arm, rng, inside_limits=True)
        loops = arm.self_motion_loops(T)
        fine = arm.self_motion_loops(T, max_step=MAX_STEP / 20)
        for lp in loops:
            if not every.may_enter_limits(lp, limits):
                skipped += 1
                twin = min(fine, key=lambda f: np.linalg.norm(_wrap(f.q - lp.q[0]), axis=1).min())
                assert not every.inside_limits(twin.q, limits).any()
        psis = [arm.elbow_angle(q), *rng.uniform(-np.pi, np.pi, 6)]
        filtered = [arm.ik_all(T, p, loops=loops) for p in psis]
        with monkeypatch.context() as m:
            m.setattr(every, "may_enter_limits", lambda loop, limits: True)
            for p, got in zip(psis, filtered, strict=True):
                np.testing.assert_array_equal(got, arm.ik_all(T, p, loops=loops))
    assert skipped >= 1  # the filter was exercised


@settings(max_examples=300)
@given(
    q=st.floats(-20.0, 20.0),
    lower=st.floats(-4.0, 3.0),
    width=st.floats(0.0, 2 * np.pi),
)
def test_limit_margins_are_the_distances_to_the_limits_modulo_two_pi(q, lower, width):
    # against the brute force over q + 2πk: inside, the larger distance to the nearer limit of a
    # representative inside; outside, minus the distance to the nearest limit of any representative
    from k1207.solutions.every import limit_margins

    upper = lower + width
    limits = JointLimits(np.full(7, lower), np.full(7, upper), np.zeros(7, dtype=bool), np.ones(7, dtype=bool))
    reps = q + 2 * np.pi * np.arange(-6, 7)
    inside = reps[(reps >= lower) & (reps <= upper)]
    if len(inside):
        expected = float(np.max(np.minimum(inside - lower, upper - inside)))
    else:
        expected = -float(np.min(np.minimum(np.abs(reps - lower), np.abs(reps - upper))))
    got = limit_margins(np.full((1, 7), q), limits)
    assert np.all(np.abs(got - expected) <= 1e-12 * (1 + abs(q))), (got[0, 0], expected)


@pytest.mark.parametrize("side", [-1.0, 1.0], ids=["below the lower limit", "above the upper limit"])
def test_a_joint_within_rounding_past_either_limit_is_inside_and_put_on_it(side):
    # a bisected arc end or an ik_all root on a limit lands on either side of it by rounding: up to
    # LIMIT_TOL past the lower limit counts as on it just as past the upper one does; farther is outside
    from k1207.solutions.every import LIMIT_TOL, inside_limits, into_limits, limit_margins

    lower, upper = -1.0, 1.0
    limits = JointLimits(
        np.array([lower, *[-np.pi] * 6]), np.array([upper, *[np.pi] * 6]), np.arange(7) > 0, np.arange(7) == 0
    )
    limit = upper if side > 0 else lower
    for past, inside in ((0.1 * LIMIT_TOL, True), (0.9 * LIMIT_TOL, True), (10 * LIMIT_TOL, False)):
        Q = np.zeros((1, 7))
        Q[0, 0] = limit + side * past
        assert bool(inside_limits(Q, limits)[0]) is inside
        margin = float(limit_margins(Q, limits)[0, 0])
        if inside:
            assert margin == 0.0 and into_limits(Q, limits)[0, 0] == limit
        else:
            assert margin == pytest.approx(-10 * LIMIT_TOL, rel=1e-3)
