"""The compiled kernels (k1207.kernels) against the Pinocchio evaluator, numpy references and themselves."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from k1207 import K1207, ElbowAngleUndefined, ElbowTolerances, closed_form, dh, elbow

EXACT = 1e-12  # two double-precision evaluations of the same products (observed ≤ 2e-15)
FUNCTIONS = ("fk", "link_transforms", "jacobian", "elbow_angle", "elbow_jacobian", "augmented_jacobian")


@pytest.fixture(scope="module", params=[False, True], ids=["offset", "zero_offset"])
def pair(request: pytest.FixtureRequest) -> tuple[K1207, K1207]:
    return K1207(zero_offset=request.param), K1207(zero_offset=request.param, backend="pinocchio")


def _jpsi_scale(arm: K1207, q: np.ndarray) -> np.ndarray:
    """Size of the terms that eq. 20 adds up, per row: J^ψ's rounding is relative to these.

    J^ψ is a sum of terms of size 1/‖p‖, |V̂ᵀw|/‖ℓ‖ and |ŵᵀe|/(‖w‖‖p‖) (1/m) that can cancel to a
    small entry, and the direction ŵ carries rounding / ‖w‖. The random set reaches ‖p‖ = 1e-3 m
    and, for the folded zero-offset arm (θ4 ≈ ±π), ‖w‖ = 3.5e-4 m, where two correct evaluations
    of J^ψ differ by 1e-9.
    """
    g = arm.state(q).elbow
    w_norm = np.linalg.norm(g.w, axis=-1)
    terms = 1 / g.p_norm + np.abs(g.w @ g.vertical) / np.linalg.norm(g.ell, axis=-1)
    terms += np.abs(np.einsum("...i,...i->...", g.w_hat, g.e)) / (w_norm * g.p_norm)
    return (terms * np.maximum(1.0, 1.0 / w_norm))[..., None]


def _close(ours: np.ndarray, ref: np.ndarray, scale: np.ndarray | float = 1.0) -> None:
    assert ours.shape == ref.shape
    assert np.array_equal(np.isnan(ours), np.isnan(ref))
    err = np.abs(np.nan_to_num(ours) - np.nan_to_num(ref))
    assert np.all(err <= EXACT * np.maximum(1.0, scale)), err.max()


def test_backends(pair):
    fast_arm, ref_arm = pair
    assert fast_arm.backend == "fast" and ref_arm.backend == "pinocchio"
    assert "backend='fast'" in repr(fast_arm)
    with pytest.raises(ValueError, match="backend must be one of"):
        K1207(backend="numpy")


@pytest.mark.parametrize("name", ["fk", "link_transforms", "jacobian"])
def test_frames_and_jacobian_match_pinocchio(pair, random_q, name):
    fast_arm, ref_arm = pair
    _close(getattr(fast_arm, name)(random_q), getattr(ref_arm, name)(random_q))


@pytest.mark.parametrize(("point", "frame"), [(a, r) for a in range(8) for r in range(8)])
def test_every_point_and_frame_matches_pinocchio(pair, random_q, point, frame):
    fast_arm, ref_arm = pair
    q = random_q[:100]
    _close(fast_arm.jacobian(q, point, frame), ref_arm.jacobian(q, point, frame))
    _close(fast_arm.augmented_jacobian(q, point, frame)[:, :6], ref_arm.jacobian(q, point, frame))


def test_elbow_matches_pinocchio(pair, random_q):
    fast_arm, ref_arm = pair
    _close(fast_arm.elbow_angle(random_q), ref_arm.elbow_angle(random_q))
    scale = _jpsi_scale(ref_arm, random_q)
    _close(fast_arm.elbow_jacobian(random_q), ref_arm.elbow_jacobian(random_q), scale)
    A, A_ref = fast_arm.augmented_jacobian(random_q), ref_arm.augmented_jacobian(random_q)
    _close(A[:, :6], A_ref[:, :6])
    _close(A[:, 6], A_ref[:, 6], scale)
    m, m_ref = fast_arm.margins(random_q), ref_arm.margins(random_q)
    for key in ("p_norm", "vertical_margin"):
        _close(m[key], m_ref[key])
    assert np.array_equal(m["defined"], m_ref["defined"])


def test_elbow_kernel_mirrors_numpy_module_on_the_same_points(arm, random_q):
    """Same S, E, W in, so only the formulas of eqs. 6 and 20 differ: numpy k1207.elbow vs kernel."""
    T = arm.link_transforms(random_q)
    geometry = elbow.elbow_geometry(T[:, 1, :3, 3], T[:, 4, :3, 3], T[:, 7, :3, 3], arm.vertical, arm.tolerances)
    J0 = dh.reference_jacobian(random_q, 7, 0, arm.zero_offset)
    J_E = dh.reference_jacobian(random_q, 4, 0, arm.zero_offset)[:, 3:]
    J_E[:, :, 4:] = 0.0  # joints after 4 do not move E (eq. 17)
    J_psi = elbow.elbow_jacobian(geometry, np.zeros_like(J_E), J_E, J0[:, 3:])
    _close(arm.elbow_angle(random_q), geometry.psi)
    _close(arm.elbow_jacobian(random_q), J_psi, _jpsi_scale(arm, random_q))


def test_state_matches_pinocchio(pair, random_q):
    fast_arm, ref_arm = pair
    q = random_q[:50]
    s, r = fast_arm.state(q), ref_arm.state(q)
    for key in ("frames", "end_effector", "jacobian0"):
        _close(getattr(s, key), getattr(r, key))
    _close(s.elbow.psi, r.elbow.psi)
    _close(s.elbow_jacobian, r.elbow_jacobian, _jpsi_scale(ref_arm, q))
    one = fast_arm.state(q[0])
    assert not one.batched and one.frames.shape == (8, 4, 4) and one.jacobian0.shape == (6, 7)


@pytest.mark.parametrize("name", FUNCTIONS)
def test_batch_rows_equal_single_calls(arm, random_q, name):
    q = random_q[:200]
    batch = getattr(arm, name)(q)
    single = np.array([getattr(arm, name)(qi) for qi in q])
    assert batch.shape == single.shape
    assert np.abs(batch - single).max() <= EXACT


@settings(max_examples=30, deadline=None)
@given(arrays(np.float64, st.tuples(st.integers(1, 5), st.just(7)), elements=st.floats(-50, 50)))
def test_batch_equals_single_property(q):
    arm = K1207()
    A = arm.augmented_jacobian(q)
    for i, qi in enumerate(q):
        try:
            single = arm.augmented_jacobian(qi)
        except ElbowAngleUndefined:
            assert np.all(np.isnan(A[i, 6])) and np.all(np.isfinite(A[i, :6]))
            continue
        assert np.abs(A[i] - single).max() <= EXACT


def test_undefined_psi_batch_gives_nan_rows_and_mask(pair, random_q):
    """Batch: NaN in ψ and in the whole J^ψ row exactly where margins()["defined"] is False; single: raises."""
    fast_arm, ref_arm = pair
    straight = np.zeros(7)  # zero-offset arm: W straight above S on the vertical, S, E, W collinear
    q = np.vstack((random_q[:3], straight, random_q[3:5]))
    m = fast_arm.margins(q)
    assert m["defined"].tolist() == ref_arm.margins(q)["defined"].tolist()
    undefined = ~m["defined"]
    assert undefined.tolist() == [False, False, False, fast_arm.zero_offset, False, False]
    psi, J_psi, A = fast_arm.elbow_angle(q), fast_arm.elbow_jacobian(q), fast_arm.augmented_jacobian(q)
    assert np.array_equal(np.isnan(psi), undefined)
    assert np.array_equal(np.isnan(J_psi).all(axis=1), undefined) and not np.isnan(J_psi[~undefined]).any()
    assert np.array_equal(np.isnan(A[:, 6]).all(axis=1), undefined) and np.isfinite(A[:, :6]).all()
    for name in ("elbow_angle", "elbow_jacobian", "augmented_jacobian"):
        for qi in q[undefined]:
            with pytest.raises(ElbowAngleUndefined) as ours:
                getattr(fast_arm, name)(qi)
            with pytest.raises(ElbowAngleUndefined) as ref:
                getattr(ref_arm, name)(qi)
            assert ours.value.case == ref.value.case == "vertical"
            assert abs(ours.value.margin - ref.value.margin) <= EXACT and ours.value.tolerance == ref.value.tolerance


def test_forced_undefined_by_tolerance():
    """A tolerance above every margin makes every row undefined: NaN everywhere, single call raises."""
    q = np.random.default_rng(3).uniform(-3, 3, (20, 7))
    for tolerances, case in (
        (ElbowTolerances(vertical=1.5), "vertical"),
        (ElbowTolerances(collinear=0.9), "collinear"),
    ):
        arm, ref = K1207(tolerances=tolerances), K1207(tolerances=tolerances, backend="pinocchio")
        defined = arm.margins(q)["defined"]
        assert np.array_equal(defined, ref.margins(q)["defined"]) and not defined.all()
        assert np.array_equal(np.isnan(arm.elbow_angle(q)), ~defined)
        for qi in q[~defined]:
            with pytest.raises(ElbowAngleUndefined) as ours:
                arm.augmented_jacobian(qi)
            with pytest.raises(ElbowAngleUndefined) as theirs:
                ref.augmented_jacobian(qi)
            assert ours.value.case == theirs.value.case
        assert case in {_case(arm, qi) for qi in q[~defined]}
        assert np.isfinite(arm.jacobian(q[0])).all()


def _case(arm: K1207, q: np.ndarray) -> str:
    try:
        arm.elbow_angle(q)
    except ElbowAngleUndefined as exc:
        return exc.case
    return "defined"


@pytest.mark.parametrize(
    "bad",
    [np.full(7, np.nan), np.r_[np.zeros(6), np.inf], np.zeros(6), np.zeros((2, 3, 7)), np.zeros((3, 6)), ["a"] * 7],
    ids=["nan", "inf", "short", "3d", "batch-width", "strings"],
)
@pytest.mark.parametrize("name", FUNCTIONS)
def test_bad_input_raises_value_error(offset_arm, bad, name):
    with pytest.raises(ValueError, match="q must"):
        getattr(offset_arm, name)(bad)


@pytest.mark.parametrize("name", FUNCTIONS)
def test_any_array_like_is_accepted(offset_arm, random_q, name):
    q = random_q[:4]
    expected = getattr(offset_arm, name)(q)
    f = getattr(offset_arm, name)
    assert np.abs(f(np.asfortranarray(q)) - expected).max() <= EXACT
    assert np.abs(f(q.tolist()[0]) - expected[0]).max() <= EXACT
    assert np.abs(f(np.repeat(q, 2, axis=1)[:, ::2]) - expected).max() <= EXACT  # non-contiguous
    np.testing.assert_array_equal(f(np.arange(7)), f(np.arange(7.0)))  # integers


def test_cos_sin_matches_libm():
    """The kernels' own sin/cos: within 2 ulp of 1 (absolute 2.3e-16) of numpy's, scalar = block bits."""
    from k1207.kernels._trig import cos_sin_array

    rng = np.random.default_rng(4)
    x = np.concatenate(
        (
            rng.uniform(-np.pi, np.pi, 20000),
            rng.uniform(-1e6, 1e6, 20000),  # crosses the fallback bound 2^19·π/2
            np.arange(-64, 65) * (np.pi / 4),
            [0.0, -0.0, 1e-300, 5e-324, 1e15, -1e300],
        )
    )
    scalar = np.empty((len(x), 2))
    cos_sin_array(x, scalar)
    assert np.abs(scalar[:, 0] - np.cos(x)).max() <= 2.3e-16
    assert np.abs(scalar[:, 1] - np.sin(x)).max() <= 2.3e-16
    # the batch kernel computes cos/sin in blocks: its rows equal single calls bit for bit
    arm = K1207()
    Q = x[: 7 * 3000].reshape(-1, 7)
    batch = arm.fk(Q)
    assert all(np.array_equal(batch[n], arm.fk(Q[n])) for n in range(0, len(Q), 97))


def _random_chain_urdf(rng: np.random.Generator) -> str:
    """A 7R URDF with random joint placements (rpy and xyz) and random unit axes."""
    links = "".join(f'<link name="l{i}"/>' for i in range(8))
    joints = ""
    for i in range(1, 8):
        xyz = " ".join(f"{v:.17g}" for v in rng.uniform(-0.3, 0.3, 3))
        rpy = " ".join(f"{v:.17g}" for v in rng.uniform(-np.pi, np.pi, 3))
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        joints += (
            f'<joint name="j{i}" type="revolute"><parent link="l{i - 1}"/><child link="l{i}"/>'
            f'<origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="{" ".join(f"{v:.17g}" for v in axis)}"/>'
            '<limit lower="-3.14" upper="3.14" effort="1" velocity="1"/></joint>'
        )
    return f'<robot name="random">{links}{joints}</robot>'


def test_any_chain_compiled_matches_pinocchio(tmp_path):
    """Random 7R chains (unaligned axes, arbitrary placements): compiled = Pinocchio on every quantity."""
    from k1207 import SEWArm

    rng = np.random.default_rng(5)
    for k in range(3):
        path = tmp_path / f"random{k}.urdf"
        path.write_text(_random_chain_urdf(rng))
        frames = {"shoulder": "l1", "elbow": "l4", "wrist": "l7", "end_effector": "l7"}
        ours = SEWArm.from_urdf(path, **frames)
        ref = SEWArm.from_urdf(path, evaluator="pinocchio", **frames)
        assert ours.backend == "fast" and ref.backend == "pinocchio"
        q = rng.uniform(-np.pi, np.pi, (200, 7))
        _close(ours.link_transforms(q), ref.link_transforms(q))
        for a, r in ((None, None), (3, 5), ("l2", "l6")):
            _close(ours.jacobian(q, a, r), ref.jacobian(q, a, r))
        _close(ours.elbow_angle(q), ref.elbow_angle(q))
        _close(ours.elbow_jacobian(q), ref.elbow_jacobian(q), _jpsi_scale(ref, q))


def test_models_the_kernels_cannot_take_fall_back_to_pinocchio(tmp_path):
    """A prismatic joint: the chain builder refuses it, and the arm evaluates through Pinocchio."""
    from k1207 import ModelNotSupported, SEWArm
    from k1207.urdf import urdf_text

    text = urdf_text().replace('<joint name="joint_3" type="revolute">', '<joint name="joint_3" type="prismatic">')
    path = tmp_path / "prismatic.urdf"
    path.write_text(text)
    frames = {"shoulder": "link_1", "elbow": "link_4", "wrist": "link_7", "end_effector": "link_7"}
    arm = SEWArm.from_urdf(path, **frames)
    assert arm.backend == "pinocchio" and arm.compiled is None
    with pytest.raises(ModelNotSupported, match="joint_3"):
        SEWArm.from_urdf(path, evaluator="compiled", **frames)
    q = np.random.default_rng(6).uniform(-1, 1, (20, 7))
    T = arm.fk(q)  # Pinocchio's own forward kinematics: joint 3 now translates along z_3
    for n in range(len(q)):
        moved = q[n].copy()
        moved[2] += 1e-3
        dp = arm.fk(moved)[:3, 3] - T[n, :3, 3]
        assert abs(np.linalg.norm(dp) - 1e-3) <= 1e-12  # a prismatic joint moves the end effector by dq


def test_j33_closed_form_matches_pinocchio(pair, random_q):
    """Eq. 12 (with the S5 → S3 correction in column 1) against Pinocchio's ^3J_3, both arms."""
    from k1207.kernels import paper

    fast_arm, ref_arm = pair
    prm = paper.pack(dh.dh_table(fast_arm.zero_offset))
    assert tuple(prm[:7]) == paper.TABLE1_CODES
    out = np.empty((len(random_q), 6, 7))
    paper.j33_batch(random_q, prm, out)
    _close(out, ref_arm.jacobian(random_q, 3, 3))
    _close(out, closed_form.j33(random_q, fast_arm.zero_offset))  # the numpy closed forms of k1207.closed_form


def test_3j3_route_gives_j07(pair, random_q):
    from k1207.kernels import paper

    fast_arm, ref_arm = pair
    prm = paper.pack(dh.dh_table(fast_arm.zero_offset))
    out = np.empty((len(random_q), 6, 7))
    paper.j07_route_batch(random_q, prm, out)
    _close(out, ref_arm.jacobian(random_q))
    one = np.empty((6, 7))
    paper.j07_route1(random_q[0], prm, one)
    assert np.abs(one - out[0]).max() <= EXACT


@pytest.mark.parametrize("alpha", [45.0, 180.0, 270.0])
def test_route_pack_rejects_other_twists(alpha):
    from k1207.kernels import paper

    table = dh.dh_table()
    table[2, 0] = np.deg2rad(alpha)
    with pytest.raises(ValueError, match="twist"):
        paper.pack(table)


def test_batch_kernel_in_threads_gives_the_same_rows(offset_arm, random_q):
    """The batch kernel releases the GIL; chunks evaluated in threads equal one call."""
    from concurrent.futures import ThreadPoolExecutor

    chunks = np.array_split(random_q, 4)
    with ThreadPoolExecutor(4) as pool:
        parts = list(pool.map(offset_arm.augmented_jacobian, chunks))
    assert np.array_equal(np.concatenate(parts), offset_arm.augmented_jacobian(random_q), equal_nan=True)


# -- the structured kernels (Table 1's ±90° twists) ---------------------------------------------------


def _generic_augmented(arm, Q: np.ndarray) -> np.ndarray:
    """J^A rows from the generic batch kernel (k1207.kernels._api.batch), which reads the chain as data."""
    from k1207 import kernels
    from k1207.kernels import _api
    from k1207.sew.base import G_SIZE

    ev = arm.evaluator
    out = np.empty((len(Q), 7, 7))
    none = np.empty((0, 8, 4, 4)), np.empty((0, 4, 4)), np.empty((0, G_SIZE)), np.empty((0, 7))
    _api.batch(Q, ev._prm, ev._ee, -1, kernels.AUGMENTED, none[0], none[1], out, none[2], none[3])
    return out


def test_structured_kernels_take_the_k1207_only():
    from k1207 import arms

    assert K1207().evaluator._structured
    assert not arms.panda().evaluator._structured  # twists 0, ±90° in another order, S, E, W elsewhere


@pytest.mark.parametrize("sew", ["conventional", "stereographic"])
@pytest.mark.parametrize("stream", [False, True], ids=["stored", "streamed"])
@pytest.mark.parametrize("zero_offset", [False, True], ids=["offset", "zero_offset"])
def test_structured_batch_equals_the_generic_kernel_bit_for_bit(random_q, sew, stream, zero_offset):
    """Every row, both conventions, ordinary and streaming stores, N not a multiple of the lanes,
    an undefined ψ included: the same bits as the generic kernel (and so as single calls)."""
    from k1207.kernels import _structured

    arm = K1207(zero_offset=zero_offset, sew=sew)
    assert arm.evaluator._structured
    Q = np.vstack((random_q[: 3 * _structured.LANES + 5], np.zeros(7)))  # zero-offset q = 0: S, E, W collinear
    assert arm.margins(Q)["defined"][-1] == (not zero_offset)
    out = np.full((len(Q), 7, 7), 7.0)
    _structured.augmented_batch(Q, arm.evaluator._prm, out, stream)
    assert np.array_equal(out, _generic_augmented(arm, Q), equal_nan=True)
    assert np.array_equal(np.isnan(out[:, 6]).all(axis=1), ~arm.margins(Q)["defined"])


def test_structured_batch_matches_pinocchio_through_the_arm(random_q):
    """augmented_jacobian(Q) takes the structured kernel for the K-1207 (large Q: streamed, split over
    the cores); ≤ EXACT against the Pinocchio evaluator, J^ψ relative to the size of its terms."""
    from k1207.kernels import _structured

    fast, ref = K1207(), K1207(backend="pinocchio")
    reps = -(-(_structured.STREAM_MIN_ROWS + 3) // len(random_q))
    Q = np.tile(random_q, (reps, 1))
    A = fast.augmented_jacobian(Q)
    assert np.array_equal(A, _generic_augmented(fast, Q), equal_nan=True)
    sample = np.arange(0, len(Q), 37)
    A_ref = ref.augmented_jacobian(Q[sample])
    _close(A[sample, :6], A_ref[:, :6])
    _close(A[sample, 6], A_ref[:, 6], _jpsi_scale(ref, Q[sample]))


@pytest.mark.parametrize("sew", ["conventional", "stereographic"])
def test_structured_single_psi_equals_the_batch_and_pinocchio(random_q, sew):
    fast, ref = K1207(sew=sew), K1207(sew=sew, backend="pinocchio")
    q = random_q[:300]
    batch = fast.elbow_angle(q)  # the generic batch kernel, every entry of the geometry
    single = np.array([fast.elbow_angle(qi) for qi in q])
    assert np.array_equal(single, batch)
    _close(single, ref.elbow_angle(q))


def test_structure_check_refuses_other_chains():
    """fits() is what keeps other arms on the generic kernels: a twist that is not ±90°, an offset
    shoulder frame, E on another joint."""
    from k1207.chain import FRAME_ROW, HEADER, JOINT_ROW
    from k1207.kernels import _structured

    packed = K1207().evaluator._c
    assert _structured.fits(packed)
    frames0 = HEADER + 7 * JOINT_ROW
    twist = packed.copy()
    twist[HEADER + 2 * JOINT_ROW + 18] = twist[HEADER + 2 * JOINT_ROW + 17]  # joint 3: s_1 = s_2
    offset = packed.copy()
    offset[frames0 + int(packed[1]) * FRAME_ROW + 10] = 1e-3  # S moved off O_1
    elbow_joint = packed.copy()
    elbow_joint[frames0 + int(packed[2]) * FRAME_ROW] = 3.0  # E on joint 3
    for bad in (twist, offset, elbow_joint):
        assert not _structured.fits(bad)


def test_populate_keeps_the_contents():
    from k1207.kernels._stream import populate

    a = np.arange(3 * 2**20, dtype=np.float64)
    b = np.empty(2**20)
    populate(a)
    populate(b)
    populate(np.empty(0))
    assert np.array_equal(a, np.arange(3 * 2**20, dtype=np.float64))
