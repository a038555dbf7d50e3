"""The batch form ``arm.ik(Ts (N, 4, 4), psis (N,), q0s=None)``: every row equals the single call."""

from __future__ import annotations

import numpy as np
import pytest

from k1207 import K1207, arms
from k1207.ik import IKBatchResult


def _targets(arm, n, seed):
    lo, hi = np.array(arm.model.lowerPositionLimit), np.array(arm.model.upperPositionLimit)
    q = np.random.default_rng(seed).uniform(np.maximum(lo, -np.pi), np.minimum(hi, np.pi), (3 * n, 7))
    psi = arm.state(q).elbow.psi
    q = q[np.isfinite(psi)][:n]
    return q, arm.fk(q), arm.elbow_angle(q)


def _same(batch: IKBatchResult, k: int, single) -> None:
    row = batch.result(k)
    assert row.success == single.success and row.reason == single.reason
    assert row.iterations == single.iterations and row.seeds_tried == single.seeds_tried
    if single.q is None:
        assert row.q is None
    else:
        np.testing.assert_array_equal(row.q, single.q)  # bit for bit: the same compiled computation
    assert (row.position_residual, row.orientation_residual, row.psi_residual) == (
        single.position_residual,
        single.orientation_residual,
        single.psi_residual,
    )


@pytest.mark.parametrize("make_arm", [K1207, arms.panda], ids=["k1207", "panda"])
@pytest.mark.parametrize("seeded", [True, False])
def test_batch_rows_equal_single_calls(make_arm, seeded):
    arm = make_arm()
    q, Ts, psis = _targets(arm, 40, 21)  # 40 rows: more than one chunk of the thread pool
    Ts = Ts.copy()
    Ts[3, :3, 3] = [0.9, 0.0, 1.2]  # one unreachable row among them
    lo, hi = np.array(arm.model.lowerPositionLimit), np.array(arm.model.upperPositionLimit)
    q0s = np.clip(q + np.random.default_rng(2).normal(0.0, 0.4, q.shape), lo, hi) if seeded else None
    batch = arm.ik(Ts, psis, q0s=q0s)
    assert isinstance(batch, IKBatchResult) and len(batch) == len(Ts)
    assert batch.q.shape == (len(Ts), 7) and np.all(np.isnan(batch.q[3]))
    assert not batch.success[3] and batch.reasons[3].startswith("unreachable")
    assert batch.success.sum() == len(Ts) - 1
    for k in range(len(Ts)):
        _same(batch, k, arm.ik(Ts[k], psis[k], q0=None if q0s is None else q0s[k]))


def test_batch_refuses_mismatched_shapes():
    arm = K1207()
    _, Ts, psis = _targets(arm, 3, 1)
    with pytest.raises(ValueError, match="psis"):
        arm.ik(Ts, psis[:2])
    with pytest.raises(ValueError, match="q0s"):
        arm.ik(Ts, psis, q0s=np.zeros((2, 7)))
    with pytest.raises(ValueError, match=r"Ts\[1\]"):
        bad = Ts.copy()
        bad[1, 0, 0] = 3.0
        arm.ik(bad, psis)


def test_empty_batch():
    batch = K1207().ik(np.zeros((0, 4, 4)), np.zeros(0))
    assert len(batch) == 0 and batch.q.shape == (0, 7)


@pytest.mark.parametrize("make_arm", [K1207, arms.panda], ids=["k1207", "panda"])
def test_one_arm_shared_by_threads_gives_the_single_threaded_results(make_arm):
    from concurrent.futures import ThreadPoolExecutor

    arm = make_arm()
    q, Ts, psis = _targets(arm, 24, 31)
    q0s = q + np.random.default_rng(3).normal(0.0, 0.4, q.shape)
    jobs = [(k, None if k % 2 else q0s[k]) for k in range(len(Ts))] * 4
    with ThreadPoolExecutor(max_workers=4) as pool:
        threaded = list(pool.map(lambda job: arm.ik(Ts[job[0]], psis[job[0]], q0=job[1]), jobs))
    for (k, q0), r in zip(jobs, threaded, strict=True):
        single = arm.ik(Ts[k], psis[k], q0=q0)
        assert r.success and single.success
        np.testing.assert_array_equal(r.q, single.q)
