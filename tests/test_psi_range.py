"""ψ is in (−π, π] on every path: +π where it must be, never −π.

atan2 returns −π when the numerator of eq. 6 is −0.0 (or rounds to it) and the denominator is
negative: the elbow points exactly against V̂. The configurations below are built from quarter
turns so that eq. 6's numerator is an exact signed zero; at each, an independent computation
(eq. 6 on :func:`k1207.dh.link_transforms`, in tests/independent.py) confirms that ψ is π
geometrically: ŵᵀ(V̂ × p̂) = 0 to 1e-15 (measured ≤ 1.3e-16) with V̂ᵀp̂ < 0. Each path must then
return exactly +π.
Found by evaluating the paths with their wrap removed: each of these gives −π there.
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from k1207 import K1207, SEWArm, dh
from k1207.ik import solve_ik, task_error

from .independent import psi_eq6

URDF = Path(__file__).resolve().parents[1] / "urdf" / "k1207.urdf"
Q = np.pi / 2
# (zero_offset, V̂, q) with ψ = π geometrically; eq. 6 without the wrap gives −π at each on every path
AT_PI = [
    (False, (1.0, 0.0, 0.0), (0.0, -Q, 0.0, Q, 2 * Q, Q, 0.0)),
    (False, (0.0, 0.0, 1.0), (0.0, Q, 0.0, -Q, 2 * Q, -Q, 0.0)),
    (False, (0.0, 0.0, -1.0), (0.0, 0.0, 0.0, Q, 2 * Q, Q, 0.0)),
    (True, (1.0, 0.0, 0.0), (0.0, -Q, Q, Q, 0.0, 0.0, 0.0)),
    (True, (0.0, 0.0, 1.0), (0.0, 2 * Q, Q, -Q, 0.0, 0.0, 0.0)),
    (True, (0.0, 0.0, -1.0), (Q, 0.0, 2 * Q, -Q, 0.0, 0.0, 0.0)),
]
IDS = [f"{'zero' if z else 'offset'}-V{'+x' if v[0] else ('+z' if v[2] > 0 else '-z')}" for z, v, _ in AT_PI]


def _arms(zero_offset: bool, vertical: tuple[float, float, float]) -> dict[str, object]:
    arms = {
        "kernels": K1207(zero_offset=zero_offset, vertical=vertical),
        "pinocchio": K1207(zero_offset=zero_offset, vertical=vertical, backend="pinocchio"),
    }
    if not zero_offset:
        frames = dict(shoulder="link_1", elbow="link_4", wrist="link_7", end_effector="link_7")
        arms["from_urdf"] = SEWArm.from_urdf(URDF, vertical=vertical, **frames)
    return arms


def _sin_cos(q: np.ndarray, zero_offset: bool, vertical: np.ndarray) -> tuple[float, float]:
    """(ŵᵀ(V̂ × p̂), V̂ᵀp̂) from the reference iteration: ψ = π exactly when the first is 0, the second < 0."""
    T = dh.link_transforms(q, zero_offset)
    S, E, W = T[1, :3, 3], T[4, :3, 3], T[7, :3, 3]
    w_hat = (W - S) / np.linalg.norm(W - S)
    p = (E - S) - w_hat * (w_hat @ (E - S))
    p_hat = p / np.linalg.norm(p)
    return float(w_hat @ np.cross(vertical, p_hat)), float(vertical @ p_hat)


@pytest.mark.parametrize(("zero_offset", "vertical", "q"), AT_PI, ids=IDS)
def test_psi_is_plus_pi_on_every_path(zero_offset, vertical, q):
    q = np.array(q)
    V = np.array(vertical)
    sin, cos = _sin_cos(q, zero_offset, V)
    assert abs(sin) <= 1e-15 and cos < -0.1  # p̂ points against V̂'s part normal to ŵ: ψ = π geometrically
    assert abs(abs(psi_eq6(dh.link_transforms(q, zero_offset), V)) - np.pi) <= 1e-15
    for name, arm in _arms(zero_offset, vertical).items():
        assert arm.elbow_angle(q) == np.pi, name  # single call
        assert arm.elbow_angle(np.array([q, q]))[1] == np.pi, name  # batch (N, 7)
        assert arm.state(q).elbow.psi == np.pi, name  # the geometry of state() (numpy eq. 6 on any backend)
        assert arm.state(q[None]).elbow.psi[0] == np.pi, name


def test_no_path_returns_minus_pi_on_the_quarter_turn_grid():
    """All 4⁶ configurations with q1 … q6 ∈ {0, ±π/2, π} (q7 moves neither E nor W), V̂ = ±x, ±z."""
    grid = np.array([(*g, 0.0) for g in itertools.product((0.0, Q, -Q, 2 * Q), repeat=6)])
    at_pi = 0
    for zero_offset in (False, True):
        for vertical in ((1.0, 0.0, 0.0), (-1.0, 0.0, 0.0), (0.0, 0.0, 1.0), (0.0, 0.0, -1.0)):
            fast = K1207(zero_offset=zero_offset, vertical=vertical)
            slow = K1207(zero_offset=zero_offset, vertical=vertical, backend="pinocchio")
            for psi in (fast.elbow_angle(grid), fast.state(grid).elbow.psi, slow.elbow_angle(grid)):
                defined = psi[~np.isnan(psi)]
                assert np.all(defined > -np.pi) and np.all(defined <= np.pi)
                at_pi += int(np.sum(defined == np.pi))
    assert at_pi > 1000  # the grid does reach ψ = π (measured: 12 493 values)


def test_ik_task_error_wraps_minus_pi_to_plus_pi():
    """task_error's ψ row is wrap(ψ_t − ψ(q)) in (−π, π]: ψ_t − ψ = −π exactly must give +π."""
    zero_offset, vertical, q = AT_PI[1]
    arm = K1207(zero_offset=zero_offset, vertical=vertical)
    st = arm.state(np.array(q))
    assert st.elbow.psi == np.pi
    for psi_t in (0.0, -2 * np.pi, 2 * np.pi):  # differences −π, −3π, π: all the same angle, π
        e = task_error(st, st.end_effector, psi_t)
        assert e[6] == np.pi, psi_t
        assert np.abs(e[:6]).max() <= 1e-15  # the target is the pose itself
    q2 = np.array([0.3, -0.6, 0.4, 1.2, -0.5, 0.7, 0.2])
    st2 = arm.state(q2)
    psi2 = float(st2.elbow.psi)
    psi_t = psi2 - np.pi
    assert psi_t - psi2 == -np.pi  # exactly (checked, so the case is the one meant)
    assert task_error(st2, st2.end_effector, psi_t)[6] == np.pi


def test_ik_reports_the_target_psi_in_range():
    """solve_ik(psi=−π) aims at ψ = +π and reports psi = π; ψ of the solution is in (−π, π]."""
    zero_offset, vertical, q = AT_PI[1]
    arm = K1207(zero_offset=zero_offset, vertical=vertical)
    T = arm.fk(np.array(q))
    r = solve_ik(arm, T, -np.pi, q0=np.array(q) + 0.01, restarts=False)
    assert r.psi == np.pi and math.copysign(1.0, r.psi) > 0
    assert r.success and r.psi_residual <= 1e-12
