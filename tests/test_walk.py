"""The compiled walks over stacked loops (k1207.solutions._walk): crossings of ψ, arcs inside the limits,
residuals; each loop walked in the stack as it is alone, and residuals against Pinocchio."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from k1207 import K1207, SEWArm
from k1207.ik.limits import JointLimits
from k1207.ik.task import rigid_transform
from k1207.solutions import _walk
from k1207.solutions.every import crossings, crossings_on
from k1207.solutions.intervals import feasible_pieces, feasible_psi
from k1207.solutions.loops import kernel_data, stack
from k1207.urdf import write_urdf


def _k1207_limited(tmp_path) -> SEWArm:
    limits = {"joint_1": (-2.0, 2.0), "joint_2": (-1.5, 1.5), "joint_4": (-2.2, 0.0), "joint_6": (-1.2, 1.2)}
    path = write_urdf(tmp_path / "k1207_limited.urdf", limits=limits)
    return SEWArm.from_urdf(path, shoulder="link_1", elbow="link_4", wrist="link_7", end_effector="link_7")


def _pose_with_folds(arm, rng):
    """A random pose (its T and loops) with at least one fold on its loops."""
    for _ in range(40):
        T = rigid_transform(arm.fk(rng.uniform(-np.pi, np.pi, 7)))
        loops = arm.self_motion_loops(T)
        if any(len(lp.folds) for lp in loops):
            return T, loops
    raise AssertionError("no pose with folds in 40 random ones")


def test_stack_puts_the_loops_one_after_another():
    arm = K1207()
    _, loops = _pose_with_folds(arm, np.random.default_rng(4))
    st = stack(loops)
    for i, lp in enumerate(loops):
        a, b = st.first[i], st.first[i + 1]
        assert np.array_equal(st.P[a:b], lp.q) and np.array_equal(st.PSI[a:b], lp.psi)
        assert np.array_equal(st.TAN[a:b], lp.tangent) and np.array_equal(st.S[a:b], lp.s)
        assert st.lengths[i] == lp.length and st.winding[i] == lp.winding
        f0, f1 = st.fold_first[i], st.fold_first[i + 1]
        assert np.array_equal(st.fold_s[f0:f1], lp.fold_s) and np.array_equal(st.fold_psi[f0:f1], lp.folds)
    assert st.first[-1] == len(st.P) == sum(len(lp) for lp in loops)


def test_the_walk_over_all_loops_finds_each_loops_crossings_as_alone():
    """Loop boundaries in the stack (closing segments, folds of each loop) are walked as for the loop alone;
    every crossing is on the pose by Pinocchio and at ψ by the arm, to rounding."""
    arm = K1207()
    rng = np.random.default_rng(5)
    T, loops = _pose_with_folds(arm, rng)
    chain, sew = kernel_data(arm)
    data = arm.model.createData()
    target = pin.SE3(T[:3, :3], T[:3, 3])
    folds = [p for lp in loops for p in lp.folds]
    for psi in [*rng.uniform(-np.pi, np.pi, 4), *(p + 1e-3 for p in folds), *(p - 1e-3 for p in folds)]:
        psi = float(np.remainder(psi + np.pi, 2 * np.pi) - np.pi)
        together = crossings_on(chain, sew, T, loops, psi)
        alone = [q for lp in loops for q in crossings(chain, sew, T, lp, psi)]
        assert len(together) == len(alone) >= 1
        np.testing.assert_array_equal(np.array(together), np.array(alone))
        for q in together:
            pin.framesForwardKinematics(arm.model, data, q)
            err = pin.log6(data.oMf[arm._ee_id].actInv(target)).vector
            assert np.max(np.abs(err)) < 1e-12
            assert abs(np.remainder(arm.elbow_angle(q) - psi + np.pi, 2 * np.pi) - np.pi) < 1e-12


def test_a_segment_with_more_folds_than_the_walk_splits_at_is_refused():
    arm = K1207()
    T, loops = _pose_with_folds(arm, np.random.default_rng(6))
    lp = loops[0]
    crowded = dataclasses.replace(
        lp, folds=np.full(17, lp.psi[0]), fold_s=np.linspace(0.0, 0.5 * lp.segment_length(0), 17)
    )
    chain, sew = kernel_data(arm)
    with pytest.raises(ValueError, match="more than 16 folds"):
        crossings_on(chain, sew, T, [crowded], 0.0)


def test_the_walk_over_all_loops_finds_each_loops_arcs_as_alone(tmp_path):
    arm = _k1207_limited(tmp_path)
    chain, sew = kernel_data(arm)
    limits = JointLimits.of(arm)
    rng = np.random.default_rng(7)
    arcs = 0
    for _ in range(4):
        q = rng.uniform(limits.lower, limits.upper)
        T = rigid_transform(arm.fk(q))
        loops = arm.self_motion_loops(T)
        together = feasible_pieces(chain, sew, T, loops, limits)
        alone = [p for lp in loops for p in feasible_psi(chain, sew, T, lp, limits)]
        assert together == alone
        arcs += len(together)
        # q is inside the limits: some arc covers its ψ
        psi = float(arm.elbow_angle(q))
        assert any(lo - 1e-12 <= psi + 2 * np.pi * k <= hi + 1e-12 for lo, hi in together for k in (-1, 0, 1))
    assert arcs >= 4


def test_residuals_are_pinocchios_pose_error_and_the_arms_psi_error():
    """max(rotation angle, position distance, |Δψ|) of perturbed configurations, against Pinocchio's log3
    and FK and the arm's ψ (exact quantities: to 1e-12)."""
    arm = K1207()
    rng = np.random.default_rng(8)
    chain, sew = kernel_data(arm)
    q0 = rng.uniform(-np.pi, np.pi, 7)
    T = rigid_transform(arm.fk(q0))
    psi = float(arm.elbow_angle(q0)) + 1e-4
    Q = q0 + rng.normal(scale=1e-3, size=(20, 7))
    got = np.empty(len(Q))
    _walk.residuals(chain, sew, T, psi, Q, got)
    data = arm.model.createData()
    for q, g in zip(Q, got, strict=True):
        pin.framesForwardKinematics(arm.model, data, q)
        M = data.oMf[arm._ee_id]
        ori = np.linalg.norm(pin.log3(T[:3, :3].T @ M.rotation))
        pos = np.linalg.norm(M.translation - T[:3, 3])
        dpsi = abs(np.remainder(arm.elbow_angle(q) - psi + np.pi, 2 * np.pi) - np.pi)
        assert g == pytest.approx(max(ori, pos, dpsi), abs=1e-12)


def test_loops_whose_folds_are_out_of_order_are_refused():
    """The walks take each loop's folds in order along it (as the tracer gives them): a loop with its folds
    reversed would put them in the wrong segments, so it is refused by name."""
    arm = K1207()
    rng = np.random.default_rng(9)
    for _ in range(40):
        T = rigid_transform(arm.fk(rng.uniform(-np.pi, np.pi, 7)))
        loops = arm.self_motion_loops(T)
        if any(len(lp.folds) >= 2 for lp in loops):
            break
    else:
        raise AssertionError("no pose with two folds on a loop in 40 random ones")
    k = next(i for i, lp in enumerate(loops) if len(lp.folds) >= 2)
    lp = loops[k]
    flipped = dataclasses.replace(lp, folds=lp.folds[::-1].copy(), fold_s=lp.fold_s[::-1].copy())
    chain, sew = kernel_data(arm)
    with pytest.raises(ValueError, match=rf"loops\[{k}\]'s folds are not in order"):
        crossings_on(chain, sew, T, [*loops[:k], flipped, *loops[k + 1 :]], 0.0)


@pytest.mark.parametrize("shape", [(2, 14), (6,), ()])
def test_limit_helpers_refuse_rows_without_seven_joints(shape):
    from k1207.solutions.every import inside_limits, into_limits, limit_margins

    limits = JointLimits.of(K1207())
    for helper in (inside_limits, into_limits, limit_margins):
        with pytest.raises(ValueError, match="7 joint values"):
            helper(np.zeros(shape), limits)
