"""Batch maps over poses (k1207.solutions.maps): equal to the single-pose calls, input checks."""

from __future__ import annotations

import numpy as np
import pytest

from k1207 import K1207
from k1207.solutions import count_map, feasible_fraction_map, psi_intervals_batch
from tests.test_solutions import _k1207_limited


def _poses(arm, rng, n):
    Ts = np.array([arm.fk(rng.uniform(-np.pi, np.pi, 7)) for _ in range(n)])
    far = np.eye(4)
    far[:3, 3] = (5.0, 0.0, 0.0)  # metres: far beyond the K-1207's reach (under 2 m)
    return np.concatenate([Ts, far[None]])


def test_batch_equals_single_calls(tmp_path):
    arm = _k1207_limited(tmp_path)
    rng = np.random.default_rng(13)
    Ts = _poses(arm, rng, 5)
    psis = rng.uniform(-np.pi, np.pi, len(Ts))
    # exact equality: each pose runs the same single-pose code, only on another thread
    counts = count_map(arm, Ts, psis)
    assert counts.dtype == np.int64
    assert counts.tolist() == [len(arm.ik_all(T, p)) for T, p in zip(Ts, psis, strict=True)]
    assert count_map(arm, Ts, 0.25).tolist() == [len(arm.ik_all(T, 0.25)) for T in Ts]
    intervals = psi_intervals_batch(arm, Ts)
    assert intervals == [arm.psi_intervals(T) for T in Ts]
    frac = feasible_fraction_map(arm, Ts)
    expected = [sum(hi - lo for lo, hi in arm.psi_intervals(T)) / (2 * np.pi) for T in Ts]
    assert frac.tolist() == expected
    assert np.all((frac >= 0.0) & (frac <= 1.0))
    assert counts[-1] == 0 and frac[-1] == 0.0 and intervals[-1] == []  # the unreachable pose
    assert np.any(frac[:-1] < 1.0)  # the limits cut ψ somewhere, so the map is not trivially all ones
    assert feasible_fraction_map(arm, Ts, threads=False).tolist() == frac.tolist()


def test_fraction_is_one_without_limits_when_every_loop_winds():
    arm = K1207()  # full-turn joints: no limit cuts a loop
    rng = np.random.default_rng(5)
    for _ in range(20):
        T = arm.fk(rng.uniform(-np.pi, np.pi, 7))
        loops = arm.self_motion_loops(T)
        if loops and all(loop.winding != 0 for loop in loops):
            break
    else:
        pytest.fail("no pose with every loop winding in 20 random poses")
    # a loop on which ψ winds meets every ψ, and nothing cuts it: the whole circle is feasible
    assert feasible_fraction_map(arm, T[None]).tolist() == [1.0]


def test_bad_input():
    arm = K1207()
    T = arm.fk(np.full(7, 0.3))
    with pytest.raises(ValueError, match=r"\(N, 4, 4\)"):
        count_map(arm, T, 0.0)
    with pytest.raises(ValueError, match=r"\(N, 4, 4\)"):
        feasible_fraction_map(arm, np.zeros((2, 3, 4)))
    bad = np.array([T, T])
    bad[1, 0, 3] = np.nan
    with pytest.raises(ValueError, match="Ts must be finite"):
        feasible_fraction_map(arm, bad)
    skew = np.array([T, T])
    skew[1, :3, :3] *= 2.0
    with pytest.raises(ValueError, match=r"Ts\[1\]"):
        psi_intervals_batch(arm, skew)
    with pytest.raises(ValueError, match="psi must be finite"):
        count_map(arm, np.array([T, T]), [0.0, np.inf])
    with pytest.raises(ValueError, match="one per pose"):
        count_map(arm, np.array([T, T]), [0.0, 0.1, 0.2])
    assert count_map(arm, np.empty((0, 4, 4)), 0.0).shape == (0,)
