"""0T7 of the offset K-1207 by hand from Table 1's printed inch values, not through k1207.dh.

Two independent references, written here: (1) closed forms at q = 0 and at q4 = +90°, derived
on paper from Table 1 (below); (2) this file's own product of Rot_x(α_{i-1}) Trans_x(a_{i-1})
Rot_z(θ_i) Trans_z(d_i) (eq. 1) over the literal inch values times 0.0254 m/in. Every route of
the package (compiled kernels, Pinocchio from the generated URDF, the committed urdf/k1207.urdf,
the numpy reference iteration) reads :func:`k1207.dh.dh_table`, so a wrong or swapped Table 1
entry there is caught only by a comparison like this one.

Hand derivation at q = 0 (inches; R_i = ^0R_i, O_i = ^0O_i, α = 0, −90, +90, −90, +90, −90, +90°):
  O_1 = 0, R_1 = I;  R_2 = Rx(−90°), O_2 = (a1, 0, 0) = (4.850, 0, 0)
  R_3 = I, O_3 = O_2 + R_2 (a2, 0, 0) + (0, 0, d3) = (0.600, 0, 21.5)
  R_4 = Rx(−90°), O_4 = O_3 + (a3, 0, 0) = (−2.525, 0, 21.5)
  R_5 = I, O_5 = O_4 + R_4 (a4, 0, 0) + (0, 0, d5) = (0.600, 0, 43.0)
  R_6 = Rx(−90°), O_6 = (−1.337, 0, 43.0);  R_7 = I, O_7 = (0.600, 0, 43.0).
At q4 = +90° (others 0): joint 4's axis is ẑ_4 = Rx(−90°) ẑ = +ŷ through O_4, so F_5 … F_7 turn
by Ry(90°) about it: O_7 = O_4 + Ry(90°)(3.125, 0, 21.5) = (18.975, 0, 18.375), R_7 = Ry(90°).
Tolerance: the inch values times 0.0254 are exact to 1 ulp (≈ 2e-16 m at 1 m); the measured
difference of every route is ≤ 2.5e-16 m, asserted at 2e-15 (8×).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from k1207 import K1207, SEWArm, dh

URDF = Path(__file__).resolve().parents[1] / "urdf" / "k1207.urdf"
M_PER_INCH = 0.0254  # by definition, written here rather than imported
TOL = 2e-15  # m and unitless; measured ≤ 2.5e-16 (see module docstring)

# Table 1 as printed (α_{i-1} in degrees, a_{i-1} and d_i in inches), rows i = 1 … 7
TABLE1 = (
    (0.0, 0.0, 0.0),
    (-90.0, 4.850, 0.0),
    (+90.0, -4.250, 21.5),
    (-90.0, -3.125, 0.0),
    (+90.0, 3.125, 21.5),
    (-90.0, -1.937, 0.0),
    (+90.0, 1.937, 0.0),
)


def _rot_x(deg: float) -> np.ndarray:
    c, s = {0.0: (1.0, 0.0), 90.0: (0.0, 1.0), -90.0: (0.0, -1.0)}[deg]  # exact for Table 1's twists
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1]], dtype=float)


def _rot_z(theta: float) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]], dtype=float)


def _trans(x: float = 0.0, z: float = 0.0) -> np.ndarray:
    T = np.eye(4)
    T[0, 3], T[2, 3] = x, z
    return T


def fk_by_hand(q: np.ndarray) -> np.ndarray:
    """0T7 = Π Rot_x(α_{i-1}) Trans_x(a_{i-1}) Rot_z(θ_i) Trans_z(d_i), eq. 1, from TABLE1 above."""
    T = np.eye(4)
    for (alpha, a, d), theta in zip(TABLE1, q, strict=True):
        T = T @ _rot_x(alpha) @ _trans(x=a * M_PER_INCH) @ _rot_z(theta) @ _trans(z=d * M_PER_INCH)
    return T


def _pose(R: np.ndarray, p_inches: tuple[float, float, float]) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = np.array(p_inches) * M_PER_INCH
    return T


RY90 = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # Ry(90°): x ← z, z ← −x
CLOSED_FORMS = {
    "q=0": (np.zeros(7), _pose(np.eye(3), (0.600, 0.0, 43.0))),
    "q4=+90deg": (np.array([0.0, 0.0, 0.0, np.pi / 2, 0.0, 0.0, 0.0]), _pose(RY90, (18.975, 0.0, 18.375))),
}


def _routes() -> dict[str, object]:
    return {
        "kernels": K1207(),
        "pinocchio": K1207(backend="pinocchio"),
        "urdf/k1207.urdf": SEWArm.from_urdf(
            URDF, shoulder="link_1", elbow="link_4", wrist="link_7", end_effector="link_7"
        ),
    }


@pytest.mark.parametrize("name", list(CLOSED_FORMS))
def test_own_product_matches_the_closed_form(name):
    q, T = CLOSED_FORMS[name]
    assert np.abs(fk_by_hand(q) - T).max() <= TOL


@pytest.mark.parametrize("name", list(CLOSED_FORMS))
def test_every_route_gives_the_hand_derived_0T7(name):
    q, T = CLOSED_FORMS[name]
    for route, arm in _routes().items():
        assert np.abs(arm.fk(q) - T).max() <= TOL, route
        assert np.abs(arm.fk(q[None])[0] - T).max() <= TOL, route  # batch path
        assert np.abs(arm.link_transforms(q)[7] - T).max() <= TOL, route
    assert np.abs(dh.link_transforms(q)[7] - T).max() <= TOL


def test_hand_derived_points_and_psi_at_zero():
    """S = O_1 = 0, E = O_4 = (−2.525, 0, 21.5) in, W = O_7 = (0.6, 0, 43) in; all in the x-z plane.

    p = e − (eᵀw / wᵀw) w has p_z = 21.5 − 43 · 922.985 / 1849.36 ≈ +0.0394 in > 0 and p_y = 0, so with
    V̂ = +z eq. 6 gives ψ = atan2(0, p_z) = 0.
    """
    E, W = np.array([-2.525, 0.0, 21.5]) * M_PER_INCH, np.array([0.6, 0.0, 43.0]) * M_PER_INCH
    arm = K1207()
    frames = arm.link_transforms(np.zeros(7))
    assert np.abs(frames[1, :3, 3]).max() <= TOL
    assert np.abs(frames[4, :3, 3] - E).max() <= TOL and np.abs(frames[7, :3, 3] - W).max() <= TOL
    ratio = 922.985 / 1849.36  # eᵀw / wᵀw
    p_norm = np.hypot(-2.525 - 0.6 * ratio, 21.5 - 43.0 * ratio) * M_PER_INCH
    for a in (arm, K1207(backend="pinocchio")):
        # ψ: Pinocchio's Rx(±90°) carries cos 90° ≈ 6e-17, so p_y ≈ 1e-18 m against p_z ≈ 1e-3 m: measured
        # |ψ| ≤ 1.6e-14 (the kernels: exactly 0), asserted at 1e-13
        assert abs(a.elbow_angle(np.zeros(7))) <= 1e-13
        assert abs(a.margins(np.zeros(7))["p_norm"] - p_norm) <= TOL


def test_random_configurations_match_the_own_product(random_q):
    """At 200 random q every route equals this file's product; measured ≤ 9.5e-16, asserted at 5e-15."""
    Q = random_q[:200]
    ref = np.array([fk_by_hand(q) for q in Q])
    for route, arm in _routes().items():
        assert np.abs(arm.fk(Q) - ref).max() <= 5e-15, route
    assert np.abs(dh.link_transforms(Q)[:, 7] - ref).max() <= 5e-15
