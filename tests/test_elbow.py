"""ψ (eq. 6) and J^ψ (eq. 20): finite differences, invariances, and the sets where ψ is undefined."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from k1207 import K1207, ElbowAngleUndefined, ElbowTolerances, dh
from k1207.cli import main
from k1207.elbow import elbow_geometry

from .helpers import FD_REL, FD_STEP, VERTICALS, central_differences, clear_for_fd, wrap

EXACT = 1e-12


# -- eq. 20 ----------------------------------------------------------------------------------------


@pytest.mark.parametrize("vertical", VERTICALS.values(), ids=VERTICALS.keys())
def test_eq20_elbow_jacobian_matches_central_differences(arm, vertical):
    """J^ψ (eq. 20) of the compiled kernels (the default backend) vs central differences of ψ (see
    tests/helpers.py); the Pinocchio path's J^ψ: tests/test_pinocchio_paths.py."""
    k = K1207(arm.zero_offset, vertical=vertical)
    q = np.random.default_rng(20).uniform(-np.pi, np.pi, size=(1500, 7))
    q = q[clear_for_fd(k, q)]
    assert len(q) >= 1000
    q = q[:1000]
    J = k.elbow_jacobian(q)
    fd = central_differences(k.elbow_angle, q, FD_STEP, lambda a, b: wrap(a - b))
    rel = np.linalg.norm(fd - J, axis=1) / np.linalg.norm(J, axis=1)
    assert rel.max() <= FD_REL


# -- hypothesis properties ---------------------------------------------------------------------------

angles = st.floats(-np.pi, np.pi, allow_nan=False)
joint_q = st.lists(angles, min_size=7, max_size=7).map(np.array)
coords = st.floats(-1.0, 1.0, allow_nan=False)
points = st.lists(coords, min_size=3, max_size=3).map(np.array)
PROPERTY_MARGIN = 1e-4  # rounding in ψ ≈ 1e-16 m / margin ≤ 1e-12 rad
PROPERTY_TOL = 1e-10
ARMS = {False: K1207(), True: K1207(zero_offset=True)}
X_ARMS = {zo: K1207(zo, vertical=(1.0, 0.0, 0.0)) for zo in (False, True)}


def _well_defined(arm: K1207, q: np.ndarray) -> bool:
    g = arm.state(q).elbow
    return bool(min(g.p_norm, g.vertical_margin, np.linalg.norm(g.w)) > PROPERTY_MARGIN)


def _rotation(quaternion: list[float]) -> np.ndarray:
    w, x, y, z = np.array(quaternion) / np.linalg.norm(quaternion)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


@settings(max_examples=60, deadline=None)
@given(q=joint_q, delta=angles, zero_offset=st.booleans())
def test_joint_1_about_a_vertical_vhat_leaves_psi_unchanged(q, delta, zero_offset):
    """Joint 1's axis is z_0 = V̂ through S: turning it rotates S, E, W, and the vertical plane together."""
    arm = ARMS[zero_offset]
    assume(_well_defined(arm, q))
    q2 = q.copy()
    q2[0] += delta
    assert abs(wrap(arm.elbow_angle(q2) - arm.elbow_angle(q))) <= PROPERTY_TOL


@settings(max_examples=60, deadline=None)
@given(q=joint_q, delta=angles, zero_offset=st.booleans(), x_vertical=st.booleans())
def test_last_joint_never_changes_psi(q, delta, zero_offset, x_vertical):
    """W = O_7 lies on joint 7's axis and S, E precede it: ψ and J^ψ[6] do not depend on q7."""
    arm = (X_ARMS if x_vertical else ARMS)[zero_offset]
    assume(_well_defined(arm, q))
    q2 = q.copy()
    q2[6] += delta
    assert abs(wrap(arm.elbow_angle(q2) - arm.elbow_angle(q))) <= PROPERTY_TOL
    J = arm.elbow_jacobian(q)
    assert abs(J[6]) <= EXACT * max(1.0, np.abs(J).max())


@settings(max_examples=40, deadline=None)
@given(q=st.lists(st.lists(angles, min_size=7, max_size=7), min_size=1, max_size=20).map(np.array))
def test_psi_range_on_batches(q):
    for arm in (*ARMS.values(), *X_ARMS.values()):
        psi = arm.elbow_angle(q)
        finite = psi[np.isfinite(psi)]
        assert np.all((finite > -np.pi) & (finite <= np.pi))
        assert np.array_equal(np.isfinite(psi), arm.margins(q)["defined"])


@settings(max_examples=40, deadline=None)
@given(q=joint_q)
def test_zero_offset_psi_ignores_the_wrist_joints(q):
    """Zero-offset arm: W = O_5 = O_6 = O_7 (a4 … a6 = 0), so q5, q6, q7 move none of S, E, W."""
    arm = ARMS[True]
    assume(_well_defined(arm, q))
    J = arm.elbow_jacobian(q)
    assert np.abs(J[4:]).max() <= EXACT * max(1.0, np.abs(J).max())


@settings(max_examples=100, deadline=None)
@given(
    S=points,
    E=points,
    W=points,
    V=points,
    quaternion=st.lists(st.floats(-1, 1), min_size=4, max_size=4),
    shift=points,
)
def test_rigid_motion_of_the_whole_geometry_leaves_psi_unchanged(S, E, W, V, quaternion, shift):
    """ψ(R S + t, R E + t, R W + t, R V̂) = ψ(S, E, W, V̂); a reflection (det −1) flips its sign."""
    assume(np.linalg.norm(V) > 0.1 and np.linalg.norm(quaternion) > 0.1)
    V = V / np.linalg.norm(V)
    g = elbow_geometry(S, E, W, V)
    assume(g.p_norm > 1e-3 and g.vertical_margin > 1e-3 and np.linalg.norm(g.w) > 1e-2)
    R = _rotation(quaternion)
    moved = elbow_geometry(R @ S + shift, R @ E + shift, R @ W + shift, R @ V)
    assert abs(wrap(moved.psi - g.psi)) <= 1e-9
    M = R @ np.diag([1.0, 1.0, -1.0])
    mirrored = elbow_geometry(M @ S, M @ E, M @ W, M @ V)
    assert abs(wrap(mirrored.psi + g.psi)) <= 1e-9


@settings(max_examples=100, deadline=None)
@given(S=points, E=points, W=points, delta=angles)
def test_turning_the_elbow_about_sw_adds_to_psi(S, E, W, delta):
    """A self-motion (E rotated by δ about line SW, right-handed about w) changes ψ by exactly δ."""
    V = np.array([0.0, 0.0, 1.0])
    g = elbow_geometry(S, E, W, V)
    assume(g.p_norm > 1e-3 and g.vertical_margin > 1e-3 and np.linalg.norm(g.w) > 1e-2)
    k = g.w_hat
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    R = np.eye(3) + np.sin(delta) * K + (1 - np.cos(delta)) * K @ K  # Rodrigues
    turned = elbow_geometry(S, S + R @ (E - S), W, V)
    assert abs(wrap(turned.psi - g.psi - delta)) <= 1e-9


def test_psi_sign_and_range_by_hand():
    """SW along +x, V̂ = +z: elbow up ψ = 0; elbow at −y ψ = +π/2 (right-handed about +x); elbow down ψ = π."""
    S, W, V = np.zeros(3), np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0])
    cases = {(0.5, 0.0, 0.3): 0.0, (0.5, -0.3, 0.0): np.pi / 2, (0.5, 0.3, 0.0): -np.pi / 2, (0.5, 0.0, -0.3): np.pi}
    for E, psi in cases.items():
        assert elbow_geometry(S, np.array(E), W, V).psi == pytest.approx(psi, abs=1e-15)


# -- the sets where ψ is undefined -----------------------------------------------------------------


def _solve(residual, q0: np.ndarray) -> np.ndarray:
    """Gauss–Newton with least-norm steps on a residual of the reference iteration (eq. 1)."""
    q = q0.copy()
    for _ in range(60):
        r = residual(q)
        if np.linalg.norm(r) < 1e-15:
            return q
        J = np.array([(residual(q + h) - residual(q - h)) / 2e-7 for h in np.eye(7) * 1e-7]).T
        q = q - np.linalg.lstsq(J, r, rcond=None)[0]
    raise AssertionError(f"no convergence, residual {np.linalg.norm(residual(q))}")


def _sew(q: np.ndarray, zero_offset: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    T = dh.link_transforms(q, zero_offset)
    return T[1, :3, 3], T[4, :3, 3], T[7, :3, 3]


def _w_on_vertical(q: np.ndarray) -> np.ndarray:
    S, _, W = _sew(q)
    return (W - S)[:2]


def _p_vector(q: np.ndarray) -> np.ndarray:
    S, E, W = _sew(q)
    w_hat = (W - S) / np.linalg.norm(W - S)
    return (E - S) - w_hat * (w_hat @ (E - S))


Q_START = np.array([0.3, 0.5, 0.2, 0.4, 0.1, 0.3, 0.2])
ZERO_VERTICAL = np.zeros(7)  # zero-offset arm at q = 0: S, E, W all on z_0 (also collinear)
ZERO_COLLINEAR = np.array([0.2, 0.5, -0.3, 0.0, 0.4, 0.1, 0.0])  # zero-offset, q4 = 0: straight arm


@pytest.fixture(scope="module")
def offset_vertical_q() -> np.ndarray:
    return _solve(_w_on_vertical, Q_START)


@pytest.fixture(scope="module")
def offset_collinear_q() -> np.ndarray:
    return _solve(_p_vector, Q_START)


def _assert_raises(arm: K1207, q: np.ndarray, case: str) -> ElbowAngleUndefined:
    for method in (arm.elbow_angle, arm.elbow_jacobian, arm.augmented_jacobian):
        with pytest.raises(ElbowAngleUndefined) as info:
            method(q)
        assert info.value.case == case
        assert isinstance(info.value, ValueError)
        assert info.value.margin <= info.value.tolerance
    return info.value


def test_offset_arm_w_above_s_is_vertical_case(offset_arm, offset_vertical_q):
    exc = _assert_raises(offset_arm, offset_vertical_q, "vertical")
    m = offset_arm.margins(offset_vertical_q)
    assert m["vertical_margin"] <= 1e-12 and m["p_norm"] > 0.01 and not m["defined"]
    assert exc.margin == pytest.approx(float(m["vertical_margin"]), abs=1e-18)
    assert "vertical line through the shoulder" in str(exc)


def test_offset_arm_collinear_case(offset_arm, offset_collinear_q):
    exc = _assert_raises(offset_arm, offset_collinear_q, "collinear")
    m = offset_arm.margins(offset_collinear_q)
    assert m["p_norm"] <= 1e-12 and m["vertical_margin"] > 0.01
    assert "collinear" in str(exc)


def test_zero_offset_arm_undefined_sets():
    arm = K1207(zero_offset=True)
    exc = _assert_raises(arm, ZERO_VERTICAL, "vertical")  # W straight above S, and S, E, W collinear too
    assert "also collinear" in str(exc)
    _assert_raises(arm, ZERO_COLLINEAR, "collinear")
    _assert_raises(K1207(zero_offset=True, vertical=(0.0, 0.0, -1.0)), ZERO_VERTICAL, "vertical")  # W below S
    folded = np.array([0.4, 1.0, 0.3, np.pi, 0.2, 0.0, 0.0])  # q4 = π with d3 = d5: W = S, no line SW
    exc = _assert_raises(arm, folded, "vertical")
    assert "W coincides with S" in str(exc)
    assert arm.margins(folded)["vertical_margin"] == 0.0


def test_tolerances_are_settable():
    near = ZERO_COLLINEAR.copy()
    near[3] = 1e-6  # ‖p‖ ≈ d3 d5 / (d3 + d5) · 1e-6 ≈ 2.7e-7 m
    p_norm = float(K1207(zero_offset=True).margins(near)["p_norm"])
    assert 1e-7 < p_norm < 1e-6
    assert np.isfinite(K1207(zero_offset=True).elbow_angle(near))  # default 1e-9 m
    strict = K1207(zero_offset=True, tolerances=ElbowTolerances(collinear=1e-6))
    with pytest.raises(ElbowAngleUndefined) as info:
        strict.elbow_angle(near)
    assert info.value.case == "collinear" and info.value.tolerance == 1e-6
    assert info.value.margin == pytest.approx(p_norm, rel=1e-12)


def test_vertical_tolerance_is_settable(offset_vertical_q):
    near = offset_vertical_q.copy()
    near[1] += 1e-6
    margin = float(K1207().margins(near)["vertical_margin"])
    assert 1e-8 < margin < 1e-5
    assert np.isfinite(K1207().elbow_angle(near))
    with pytest.raises(ElbowAngleUndefined) as info:
        K1207(tolerances=ElbowTolerances(vertical=1e-4)).elbow_angle(near)
    assert info.value.case == "vertical" and info.value.tolerance == 1e-4


@pytest.mark.parametrize("bad", [-1e-9, float("nan"), float("inf"), "1e-9", None, True])
def test_bad_tolerances(bad):
    with pytest.raises(ValueError, match="tolerance"):
        ElbowTolerances(collinear=bad)
    with pytest.raises(ValueError, match="tolerance"):
        ElbowTolerances(vertical=bad)


def test_batches_give_nan_where_undefined(offset_arm, offset_vertical_q, offset_collinear_q):
    q = np.stack((Q_START, offset_vertical_q, offset_collinear_q))
    psi = offset_arm.elbow_angle(q)
    assert np.isfinite(psi[0]) and np.isnan(psi[1:]).all()
    J = offset_arm.elbow_jacobian(q)
    assert np.isfinite(J[0]).all() and np.isnan(J[1:]).all()
    JA = offset_arm.augmented_jacobian(q)
    assert np.isfinite(JA[:, :6]).all() and np.isnan(JA[1:, 6]).all()
    m = offset_arm.margins(q)
    assert m["defined"].tolist() == [True, False, False]
    assert m["vertical_margin"][1] <= 1e-12 and m["p_norm"][2] <= 1e-12


@pytest.mark.parametrize(
    ("args", "case"),
    [
        (["--zero-offset", "--q", ",".join(map(str, ZERO_VERTICAL))], "vertical line"),
        (["--zero-offset", "--q", ",".join(map(str, ZERO_COLLINEAR))], "collinear"),
    ],
    ids=["vertical", "collinear"],
)
def test_cli_fk_says_why_and_prints_the_rest(capsys, args, case):
    assert main(["fk", *args]) == 0
    out = capsys.readouterr().out
    assert "ψ: undefined" in out and case in out
    assert "0T7" in out and "0J7" in out and "margins" in out
    assert main(["fk", *args, "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["psi"] is None and data["J_psi"] is None and case in data["psi_undefined"]
    assert len(data["T07"]) == 4 and len(data["J07"]) == 6
    assert set(data["margins"]) == {"p_norm", "vertical_margin", "w_norm"}


@pytest.mark.parametrize("backend", ["fast", "pinocchio"])
def test_margins_include_the_shoulder_wrist_distance(backend, random_q):
    """‖w‖ = |O_7 − O_1| from the reference iteration (eq. 1), to 1e-12 m, single and batched."""
    arm = K1207(backend=backend)
    T = dh.link_transforms(random_q[:100])
    expected = np.linalg.norm(T[:, 7, :3, 3] - T[:, 1, :3, 3], axis=-1)
    np.testing.assert_allclose(arm.margins(random_q[:100])["w_norm"], expected, atol=1e-12)
    single = arm.margins(random_q[0])["w_norm"]
    assert isinstance(single, float) and abs(single - expected[0]) <= 1e-12


@pytest.mark.parametrize("bad", [1e-6, None, {"collinear": 1e-6}])
def test_tolerances_must_be_elbow_tolerances(bad):
    with pytest.raises(ValueError, match="ElbowTolerances"):
        K1207(tolerances=bad)


@pytest.mark.parametrize("backend", ["fast", "pinocchio"])
@pytest.mark.parametrize("sew", ["conventional", "stereographic"])
def test_single_state_psi_is_a_number(backend, sew):
    """state(q).elbow.psi of one configuration is a scalar like p_norm, not a 0-d array."""
    st_ = K1207(backend=backend, sew=sew).state(np.linspace(-1.0, 1.0, 7))
    assert np.ndim(st_.elbow.psi) == 0 and not isinstance(st_.elbow.psi, np.ndarray)
