"""The stereographic SEW angle (k1207.sew) against finite differences, its singular set and invariants."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from k1207 import K1207, ElbowAngleUndefined, ElbowTolerances, SEWArm
from k1207.elbow import elbow_geometry
from k1207.sew import ConventionalSEW, StereographicSEW, make_sew

from .helpers import central_differences

FD_STEP = 1e-6
# Central differences on well-conditioned points (‖p‖ ≥ 0.1, ‖ŵ − ê_t‖ ≥ 0.1, coordinates ~1):
# truncation h²/6·|ψ'''| ≲ 1e-10 and rounding 1e-16/h ≈ 1e-10; measured max 1e-9 (points), 2.2e-9 (K-1207 arm).
FD_REL_TOL = 1e-7  # 50× the measured maximum; on ‖J_fd − J‖ / max(1, ‖J‖)
EXACT = 1e-12
TOL = ElbowTolerances()
STEREO = StereographicSEW()  # ê_t = −z, ê_r = −x

finite = st.floats(-2.0, 2.0, allow_nan=False, allow_infinity=False)
point = st.tuples(finite, finite, finite).map(np.array)


def _wrap(angle: np.ndarray) -> np.ndarray:
    return np.angle(np.exp(1j * angle))


def _psi(S, E, W, sew=STEREO):
    return sew.geometry(np.asarray(S, float), np.asarray(E, float), np.asarray(W, float), TOL).psi


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    k = axis / np.linalg.norm(axis)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def _well_conditioned(g) -> np.ndarray:
    return (g.p_norm > 0.1) & (g.singular_margin > 0.1)


# -- J^ψ against central differences ------------------------------------------------------------


def test_jacobian_wrt_points_matches_finite_differences():
    """ψ as a function of the 9 coordinates of S, E, W (S moving too), 1000 random triples."""
    rng = np.random.default_rng(2307)
    X = rng.normal(size=(1000, 9))
    g = STEREO.geometry(X[:, :3], X[:, 3:6], X[:, 6:], TOL)
    eye = np.eye(9)
    J = STEREO.jacobian(g, *(np.broadcast_to(eye[3 * k : 3 * k + 3], (1000, 3, 9)) for k in range(3)))
    fd = np.empty_like(J)
    for k in range(9):
        plus, minus = X + FD_STEP * eye[k], X - FD_STEP * eye[k]
        fd[:, k] = _wrap(_psi(plus[:, :3], plus[:, 3:6], plus[:, 6:]) - _psi(minus[:, :3], minus[:, 3:6], minus[:, 6:]))
    fd /= 2 * FD_STEP
    ok = _well_conditioned(g)
    assert ok.sum() >= 950
    rel = np.linalg.norm(J - fd, axis=1) / np.maximum(1.0, np.linalg.norm(J, axis=1))
    assert rel[ok].max() <= FD_REL_TOL


def _arm_fd(arm: SEWArm, Q: np.ndarray) -> np.ndarray:
    return central_differences(arm.elbow_angle, Q, FD_STEP, lambda a, b: _wrap(a - b))


@pytest.fixture(scope="module")
def stereo_k1207() -> SEWArm:
    return K1207(sew="stereographic")


def test_arm_jacobian_matches_finite_differences(stereo_k1207, random_q):
    arm = stereo_k1207
    st_ = arm.state(random_q)
    ok = _well_conditioned(st_.elbow)
    assert ok.sum() >= 850
    rel = np.linalg.norm(st_.elbow_jacobian - _arm_fd(arm, random_q), axis=1)
    rel /= np.maximum(1.0, np.linalg.norm(st_.elbow_jacobian, axis=1))
    assert rel[ok].max() <= FD_REL_TOL


def test_k1207_stereographic_agrees_with_conventional_where_sw_is_in_the_forward_half_plane(stereo_k1207, random_q):
    """Both angles from one arm: equal whenever SW lies in the half-plane {y = 0, x > 0} (q1 = 0 keeps it there)."""
    q = random_q.copy()
    q[:, 0] = 0.0
    conv = K1207().state(q).elbow
    stereo = stereo_k1207.state(q).elbow
    forward = (conv.w[:, 0] > 1e-3) & conv.defined & stereo.defined
    # the K-1207 offsets move W off the plane y = 0 in general; keep configurations where it is in it
    in_plane = np.abs(conv.w_hat[:, 1]) < 1e-12
    assert np.all(np.abs(_wrap(conv.psi - stereo.psi))[forward & in_plane] <= EXACT)


# -- where it is defined ------------------------------------------------------------------------


def test_defined_with_the_wrist_straight_above_the_shoulder():
    S, E, W = np.zeros(3), np.array([0.3, 0.2, 0.5]), np.array([0.0, 0.0, 1.0])
    with pytest.raises(ElbowAngleUndefined) as exc:
        ConventionalSEW().raise_if_undefined(ConventionalSEW().geometry(S, E, W, TOL))
    assert exc.value.case == "vertical"
    g = STEREO.geometry(S, E, W, TOL)
    STEREO.raise_if_undefined(g)  # does not raise
    # ŵ = −ê_t: the reference is ê_r = −x, so ψ = angle about +z from −x to p = (0.3, 0.2, 0)
    assert float(g.psi) == pytest.approx(_wrap(np.arctan2(0.2, 0.3) - np.pi), abs=EXACT)
    J = STEREO.jacobian(g, np.zeros((3, 3)), np.eye(3), np.zeros((3, 3)))
    assert np.all(np.isfinite(J))


def test_undefined_on_the_singular_half_line_only():
    S, E = np.array([0.1, -0.2, 0.3]), np.array([0.5, 0.0, 0.0])
    W = S + np.array([0.0, 0.0, -0.8])  # straight below S: ŵ = ê_t
    g = STEREO.geometry(S, E, W, TOL)
    assert not bool(g.defined) and np.isnan(g.psi)
    with pytest.raises(ElbowAngleUndefined, match="singular") as exc:
        STEREO.raise_if_undefined(g)
    assert exc.value.case == "stereographic" and exc.value.margin <= TOL.stereographic
    # a hair off the half-line (margin 1e-6 > 1e-9) it is defined, J^ψ large but finite
    W_off = W + np.array([0.8e-6, 0.0, 0.0])
    g_off = STEREO.geometry(S, E, W_off, TOL)
    assert bool(g_off.defined) and 0.5e-6 < float(g_off.singular_margin) < 2e-6
    # everywhere else on the vertical line through S (above S) it is defined
    assert bool(STEREO.geometry(S, E, S + np.array([0.0, 0.0, 0.8]), TOL).defined)
    # batched: NaN in place, no exception
    psi = STEREO.geometry(np.stack([S, S]), np.stack([E, E]), np.stack([W, W_off]), TOL).psi
    assert np.isnan(psi[0]) and np.isfinite(psi[1])


def test_arm_raises_on_the_singular_half_line_and_not_above(stereo_k1207):
    """Elbow angle on the K-1207 arm with W moved straight below / above S by a frame choice."""
    arm = stereo_k1207
    q = np.full(7, 0.3)
    st_ = arm.state(q)
    assert bool(st_.elbow.defined)
    assert arm.margins(q)["singular_margin"] == pytest.approx(float(st_.elbow.singular_margin))
    sew_through_w = StereographicSEW(singular_direction=st_.elbow.w_hat, reference_direction=_perp(st_.elbow.w_hat))
    arm_bad = SEWArm(arm.model, shoulder="link_1", elbow="link_4", wrist="link_7", end_effector="link_7",
                     sew=sew_through_w)
    with pytest.raises(ElbowAngleUndefined, match="singular direction"):
        arm_bad.elbow_angle(q)
    assert np.isnan(arm_bad.elbow_angle(q[None])[0])
    arm_opposite = SEWArm(arm.model, shoulder="link_1", elbow="link_4", wrist="link_7", end_effector="link_7",
                          sew=StereographicSEW(-st_.elbow.w_hat, _perp(st_.elbow.w_hat)))
    assert np.isfinite(arm_opposite.elbow_angle(q))


def _perp(v: np.ndarray) -> np.ndarray:
    r = np.cross(v, [1.0, 0.0, 0.0] if abs(v[0]) < 0.9 else [0.0, 1.0, 0.0])
    return r / np.linalg.norm(r)


# -- invariants (hypothesis) --------------------------------------------------------------------


@settings(max_examples=200, deadline=None)
@given(point, point, point, point, st.floats(-np.pi, np.pi), st.floats(-np.pi, np.pi))
def test_rigid_motions_of_everything_leave_psi_unchanged(S, E, W, axis, angle, spin):
    assume(np.linalg.norm(axis) > 1e-3)
    g = STEREO.geometry(S, E, W, TOL)
    assume(float(g.p_norm) > 1e-3 and float(g.singular_margin) > 1e-3 and np.linalg.norm(W - S) > 1e-3)
    R = _rotation(axis, angle)
    moved = StereographicSEW(R @ STEREO.singular_direction, R @ STEREO.reference_direction)
    shift = np.array([spin, -spin, 0.5])
    psi = _psi(R @ S + shift, R @ E + shift, R @ W + shift, moved)
    assert abs(_wrap(psi - g.psi)) <= 1e-9


@settings(max_examples=200, deadline=None)
@given(point, point, point, st.floats(-np.pi, np.pi), st.floats(0.1, 10.0), st.floats(-2.0, 2.0))
def test_rotating_the_elbow_about_sw_adds_the_rotation(S, E, W, delta, scale, slide):
    g = STEREO.geometry(S, E, W, TOL)
    assume(float(g.p_norm) > 1e-3 and float(g.singular_margin) > 1e-3 and np.linalg.norm(W - S) > 1e-3)
    R = _rotation(W - S, delta)
    assert abs(_wrap(_psi(S, S + R @ (E - S), W) - g.psi - delta)) <= 1e-9
    # ψ depends on the direction of SW and on E only through p: scale w, slide E along SW
    assert abs(_wrap(_psi(S, E + slide * (W - S), S + scale * (W - S)) - g.psi)) <= 1e-9


@settings(max_examples=200, deadline=None)
@given(point, point, st.floats(0.05, 2.0), st.floats(-1.5, 1.5))
def test_equals_the_conventional_angle_on_the_forward_half_plane(S, E, reach, elevation):
    """Default ê_t = −z, ê_r = −x: on SW directions (cos b, 0, sin b), cos b > 0, both references agree."""
    W = S + reach * np.array([np.cos(elevation), 0.0, np.sin(elevation)])
    conv = elbow_geometry(S, E, W, np.array([0.0, 0.0, 1.0]), TOL)
    assume(bool(conv.defined) and float(conv.p_norm) > 1e-3)
    assert abs(_wrap(_psi(S, E, W) - conv.psi)) <= 1e-9


@settings(max_examples=200, deadline=None)
@given(point, point, point)
def test_reference_norm_identity(S, E, W):
    """‖x‖ = 1 − ê_tᵀŵ = ‖ŵ − ê_t‖²/2: zero only at ŵ = ê_t (the derivation in the README)."""
    assume(np.linalg.norm(W - S) > 1e-3)
    g = STEREO.geometry(S, E, W, TOL)
    assert abs(np.linalg.norm(g.x) - (1 - STEREO.singular_direction @ g.w_hat)) <= 1e-12
    assert abs(np.linalg.norm(g.x) - float(g.singular_margin) ** 2 / 2) <= 1e-12
    assert abs(g.x @ g.w_hat) <= 1e-12


# -- construction -------------------------------------------------------------------------------


def test_constructor_checks():
    with pytest.raises(ValueError, match="perpendicular"):
        StereographicSEW((0, 0, -1), (1, 0, 1))
    with pytest.raises(ValueError, match="singular_direction"):
        StereographicSEW((0, 0, 0), (1, 0, 0))
    with pytest.raises(ValueError, match="'conventional', 'stereographic'"):
        make_sew("stereo")
    s = make_sew("stereographic", vertical=(1, 0, 0))
    np.testing.assert_allclose(s.singular_direction, [-1, 0, 0])
    np.testing.assert_allclose(s.reference_direction, [0, -1, 0])
    s = make_sew("stereographic", vertical=(0, 1, 1))
    assert abs(s.singular_direction @ s.reference_direction) <= EXACT
    assert make_sew(STEREO) is STEREO
    assert "singular_direction=(0.0, 0.0, -1.0)" in repr(make_sew("stereographic"))


@settings(max_examples=200, deadline=None)
@given(point)
def test_reference_is_e_r_carried_from_minus_e_t_and_the_stereographic_pullback(u):
    """Two independent constructions of x̂: (a) rotate ê_r along the great circle from −ê_t to ŵ;
    (b) push the constant direction ê_r through the inverse stereographic projection from ê_t."""
    assume(np.linalg.norm(u) > 1e-3)
    u = u / np.linalg.norm(u)
    t, r = STEREO.singular_direction, STEREO.reference_direction
    assume(np.linalg.norm(u - t) > 1e-2 and np.linalg.norm(u + t) > 1e-6)
    x_hat = STEREO.geometry(np.zeros(3), np.array([0.3, 0.1, 0.2]), u, TOL).x_hat
    axis = np.cross(-t, u)
    carried = _rotation(axis, np.arccos(np.clip(-t @ u, -1.0, 1.0))) @ r
    assert np.linalg.norm(carried - x_hat) <= 1e-9

    def inverse_projection(y: np.ndarray) -> np.ndarray:  # plane ⊥ ê_t through S → unit sphere
        return (2 * y + (y @ y - 1) * t) / (y @ y + 1)

    y = (u - (u @ t) * t) / (1 - u @ t)  # stereographic projection of ŵ from ê_t
    h = 1e-6 * max(1.0, float(np.linalg.norm(y)))
    tangent = (inverse_projection(y + h * r) - inverse_projection(y - h * r)) / (2 * h)
    assert np.linalg.norm(tangent / np.linalg.norm(tangent) - x_hat) <= 1e-6  # central difference, h = 1e-6


def test_conventional_names_alias_the_stereographic_reference():
    g = STEREO.geometry(np.zeros(3), np.array([0.3, 0.2, 0.5]), np.array([0.2, 0.1, 1.0]), TOL)
    assert g.ell is g.x and g.ell_hat is g.x_hat and bool(g.on_vertical) == bool(g.on_singular_half_line)
    np.testing.assert_array_equal(g.vertical, [0.0, 0.0, 1.0])
    assert abs(g.ell_hat @ g.w_hat) <= EXACT


def test_k1207_stereographic_is_the_stereographic_angle_of_the_dh_points(stereo_k1207, random_q):
    """ψ of K1207(sew="stereographic") from S, E, W of the D-H iteration (eq. 1) with x written out,
    not through k1207.sew's formula (which both evaluators compile)."""
    from k1207.dh import link_transforms

    assert stereo_k1207.backend == "fast" and K1207(sew="stereographic", backend="pinocchio").backend == "pinocchio"
    T = link_transforms(random_q, False)
    S, E, W = T[:, 1, :3, 3], T[:, 4, :3, 3], T[:, 7, :3, 3]
    w_hat = (W - S) / np.linalg.norm(W - S, axis=1)[:, None]
    e = E - S
    p = e - w_hat * np.einsum("ij,ij->i", w_hat, e)[:, None]
    x = np.cross(np.cross(w_hat - [0.0, 0.0, -1.0], [-1.0, 0.0, 0.0]), w_hat)
    psi = np.arctan2(np.einsum("ij,ij->i", w_hat, np.cross(x, p)), np.einsum("ij,ij->i", x, p))
    ours = stereo_k1207.elbow_angle(random_q)
    assert np.abs(_wrap(ours - psi)).max() <= 1e-12
    assert np.abs(_wrap(ours - K1207().elbow_angle(random_q))).max() > 0.1  # a different angle from eq. 6


@pytest.mark.parametrize(("sew", "pole", "turns"), [(STEREO, (0, 0, -1.0), 2), (ConventionalSEW(), (0, 0, 1.0), 1)])
def test_reference_winds_around_the_singular_direction(sew, pole, turns):
    """On a loop of ŵ 1e-3 rad around the singularity the reference x̂ turns `turns` times (index)."""
    pole = np.array(pole)
    e1, e2 = np.array([1.0, 0.0, 0.0]), np.cross(pole, [1.0, 0.0, 0.0])
    t = np.linspace(0.0, 2 * np.pi, 2001)
    W = pole * np.cos(1e-3) + np.sin(1e-3) * (np.cos(t)[:, None] * e1 + np.sin(t)[:, None] * e2)
    x = sew.geometry(np.zeros((len(t), 3)), np.tile([0.3, 0.2, 0.1], (len(t), 1)), W, TOL).ell_hat
    angle = np.unwrap(np.arctan2(x @ e2, x @ e1))
    assert (angle[-1] - angle[0]) / (2 * np.pi) == pytest.approx(turns, abs=1e-9)


def test_jacobian_grows_like_two_over_the_margin():
    """‖∂ψ/∂W‖ ≈ 2 / (‖w‖ ‖ŵ − ê_t‖) near the singular half-line (README table)."""
    rng = np.random.default_rng(5)
    for m in (1e-3, 1e-4):
        d = rng.normal(size=(200, 3))
        d[:, 2] = 0.0
        d /= np.linalg.norm(d, axis=1)[:, None]
        W = np.array([0.0, 0.0, -1.0]) * np.cos(m) + np.sin(m) * d
        g = STEREO.geometry(np.zeros((200, 3)), rng.normal(size=(200, 3)), W, TOL)
        J = STEREO.jacobian(g, np.zeros((200, 3, 3)), np.zeros((200, 3, 3)), np.broadcast_to(np.eye(3), (200, 3, 3)))
        ratio = np.linalg.norm(J, axis=1) * g.singular_margin / 2
        assert np.all(np.abs(ratio - 1) <= 10 * m)


@pytest.mark.parametrize("backend", ["fast", "pinocchio"])
def test_a_conventional_sew_instance_sets_the_vertical(backend, random_q):
    """K1207(sew=ConventionalSEW(V)) is K1207(vertical=V) on either backend, not the default +z."""
    ref = K1207(vertical=(1.0, 0.0, 0.0), backend="pinocchio")
    arm = K1207(sew=ConventionalSEW((1.0, 0.0, 0.0)), backend=backend)
    np.testing.assert_allclose(arm.vertical, (1.0, 0.0, 0.0), atol=0)
    Q = random_q[:50]
    ok = ref.margins(Q)["defined"]
    np.testing.assert_allclose(arm.elbow_angle(Q)[ok], ref.elbow_angle(Q)[ok], atol=EXACT)
    np.testing.assert_allclose(arm.state(Q).elbow.psi[ok], ref.elbow_angle(Q)[ok], atol=EXACT)


def test_conflicting_vertical_and_conventional_sew_are_refused():
    with pytest.raises(ValueError, match="vertical"):
        K1207(vertical=(0.0, 1.0, 0.0), sew=ConventionalSEW((1.0, 0.0, 0.0)))


@pytest.mark.parametrize("sew", ["conventional", "stereographic"])
def test_single_margins_are_scalars(sew):
    """margins(q) of one configuration holds numbers, not 0-d arrays, for either angle."""
    m = K1207(sew=sew, backend="pinocchio").margins(np.linspace(-1.0, 1.0, 7))
    for key, value in m.items():
        assert np.ndim(value) == 0 and not isinstance(value, np.ndarray), key
