"""Any 7-DOF arm: SEWArm.from_urdf and its errors, and the Franka Panda from example-robot-data."""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest

from k1207 import K1207, ElbowAngleUndefined, SEWArm, UnknownFrame, arms, dh
from k1207.cli import main
from k1207.sew import StereographicSEW

from .conftest import REPO
from .helpers import PANDA_MISSING, fd_twist, missing_extra, panda_available, panda_marker
from .independent import psi_eq6
from .test_sew import FD_REL_TOL, FD_STEP, _arm_fd, _wrap

EXACT = 1e-12
K1207_URDF = REPO / "urdf" / "k1207.urdf"
K1207_FRAMES = {"shoulder": "link_1", "elbow": "link_4", "wrist": "link_7", "end_effector": "link_7"}

PANDA_URDF = arms.panda_urdf_path() if panda_available() else None
needs_panda = panda_marker()  # skips with a reason locally, never under CI


def test_panda_extra_is_installed():
    """Loud about the extra: skipped with the reason locally when missing, a failure under CI."""
    if not panda_available():
        missing_extra(PANDA_MISSING)
    assert PANDA_URDF is not None and PANDA_URDF.is_file()


# -- from_urdf ------------------------------------------------------------------------------------


def test_from_urdf_reproduces_the_dh_iteration(random_q):
    arm = SEWArm.from_urdf(K1207_URDF, **K1207_FRAMES)
    assert arm.link_frame_names == tuple(f"link_{i}" for i in range(8))  # base link, then each joint's child
    ref = dh.link_transforms(random_q, False)
    assert np.abs(arm.link_transforms(random_q) - ref).max() <= EXACT
    psi, psi_k1207 = arm.elbow_angle(random_q), K1207().elbow_angle(random_q)
    defined = K1207().margins(random_q)["defined"]
    assert np.array_equal(np.isnan(psi), ~defined) and defined.sum() >= 990  # NaN exactly where undefined
    assert np.abs(_wrap(psi - psi_k1207))[defined].max() <= EXACT
    clear = defined & (K1207().margins(random_q)["p_norm"] > 1e-3)  # ψ rounding ≈ 1e-16 m / ‖p‖
    assert np.abs(_wrap(psi - psi_eq6(ref)))[clear].max() <= EXACT  # eq. 6 on the reference iteration
    assert arm.urdf == K1207_URDF.read_text() and arm.urdf_path == K1207_URDF
    J = arm.jacobian(random_q[:50], point="link_3", frame="link_3")
    assert np.abs(J - dh.reference_jacobian(random_q[:50], 3, 3, False)).max() <= EXACT
    J = arm.jacobian(random_q[:50], point=4, frame=2)
    assert np.abs(J - dh.reference_jacobian(random_q[:50], 4, 2, False)).max() <= EXACT


def test_unknown_frame_lists_the_links():
    with pytest.raises(UnknownFrame, match=r"elbow frame 'link_9'.*its links: .*link_0, link_1") as exc:
        SEWArm.from_urdf(K1207_URDF, **{**K1207_FRAMES, "elbow": "link_9"})
    assert "joint_1" not in str(exc.value).split("its links:")[1]


def test_bad_urdf_inputs():
    with pytest.raises(ValueError, match="does not exist"):
        SEWArm.from_urdf(REPO / "no_such.urdf", **K1207_FRAMES)
    with pytest.raises(UnknownFrame, match="locked joints"):
        SEWArm.from_urdf(K1207_URDF, locked_joints=["gripper"], **K1207_FRAMES)
    with pytest.raises(ValueError, match="sew must be"):
        SEWArm.from_urdf(K1207_URDF, sew="polar", **K1207_FRAMES)


def test_coinciding_points_are_rejected():
    with pytest.raises(ValueError, match="'link_0' and 'link_1' coincide"):
        SEWArm.from_urdf(K1207_URDF, **{**K1207_FRAMES, "wrist": "link_0"})  # O_0 = O_1 on the base axis


def test_jacobian_frame_0_is_the_first_link_frame_even_when_it_is_not_the_root(random_q):
    """link_frames=(link_2, …): frame=0 means F_2, as the docstring says, not the world."""
    names = tuple(f"link_{i}" for i in (2, 3, 4, 5, 6, 7, 1, 0))
    arm = SEWArm.from_urdf(K1207_URDF, link_frames=names, **K1207_FRAMES)
    ref = K1207(backend="pinocchio")
    for q in random_q[:20]:
        np.testing.assert_allclose(arm.jacobian(q, frame=0), ref.jacobian(q, point=7, frame=2), atol=EXACT)
        np.testing.assert_allclose(arm.jacobian(q, frame="link_0"), ref.jacobian(q), atol=EXACT)
        np.testing.assert_allclose(arm.augmented_jacobian(q)[:6], ref.jacobian(q, point=7, frame=2), atol=EXACT)


def test_not_seven_dof():
    with pytest.raises(ValueError, match=r"7-DOF model \(nq = nv = 7\), got nq = 6"):
        SEWArm.from_urdf(K1207_URDF, locked_joints=["joint_7"], **{**K1207_FRAMES, "wrist": "link_6"})


# -- the Panda ------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def panda() -> SEWArm:
    if PANDA_URDF is None:
        pytest.skip("example-robot-data not installed (extra 'panda')")
    return arms.panda()


@pytest.fixture(scope="module")
def panda_q() -> np.ndarray:
    """1000 configurations inside the Panda's joint limits."""
    model = arms.panda().model
    lo, hi = model.lowerPositionLimit, model.upperPositionLimit
    return np.random.default_rng(7).uniform(lo, hi, size=(1000, 7))


@needs_panda
def test_panda_needs_its_fingers_locked():
    with pytest.raises(ValueError, match=r"nq = 9.*panda_finger_joint1.*locked_joints"):
        SEWArm.from_urdf(
            PANDA_URDF, shoulder="panda_link1", elbow="panda_link4", wrist="panda_link7", end_effector="panda_hand_tcp"
        )
    with pytest.raises(ValueError, match="'panda_link1' and 'panda_link2' coincide"):
        arms.panda(elbow="panda_link2")


@needs_panda
def test_panda_frame_choices_sit_on_the_axes(panda, panda_q):
    """S on axes 1, 2, 3 (the shoulder's common point), E on axis 4, W on axis 7 (README)."""
    model, data = panda.model, panda.data
    for q in panda_q[:100]:
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)

        def distance(frame: str, axis: int) -> float:
            o = data.oMf[model.getFrameId(frame)].translation  # joint `axis` turns about z of its frame
            a, u = data.oMi[axis].translation, data.oMi[axis].rotation[:, 2]
            return float(np.linalg.norm(np.cross(o - a, u)))

        assert max(distance("panda_link1", k) for k in (1, 2, 3)) <= EXACT
        assert distance("panda_link4", 4) <= EXACT and distance("panda_link7", 7) <= EXACT
        assert distance("panda_link4", 3) == pytest.approx(0.0825, abs=1e-9)  # the Panda's elbow offset


@needs_panda
def test_panda_self_motion_moves_only_the_elbow(panda, panda_q):
    """A null-space motion of J_ee leaves S and W fixed and changes ψ: ψ parametrises the self-motion."""
    st_ = panda.state(panda_q)
    ok = st_.elbow.defined & (st_.elbow.p_norm > 0.05)
    for q, J, Jpsi in zip(panda_q[ok][:200], st_.jacobian0[ok][:200], st_.elbow_jacobian[ok][:200], strict=False):
        n = np.linalg.svd(J)[2][-1]  # unit null vector of the 6×7 J_ee
        frames = panda.link_transforms(q + 1e-6 * n) - panda.link_transforms(q - 1e-6 * n)
        assert np.abs(frames[[1, 7], :3, 3]).max() <= 1e-10  # O_1 = S and O_7 = W do not move (2e-6·O(h))
        assert abs(Jpsi @ n) > 1e-3
    assert ok.sum() > 700


@needs_panda
@pytest.mark.parametrize("sew", ["conventional", "stereographic"])
def test_panda_elbow_jacobian_matches_finite_differences(panda, panda_q, sew):
    arm = arms.panda(sew=sew)
    st_ = arm.state(panda_q)
    margin = st_.elbow.singular_margin if sew == "stereographic" else st_.elbow.vertical_margin
    ok = st_.elbow.defined & (st_.elbow.p_norm > 0.1) & (margin > 0.1)
    assert ok.sum() >= 700
    rel = np.linalg.norm(st_.elbow_jacobian - _arm_fd(arm, panda_q), axis=1)
    rel /= np.maximum(1.0, np.linalg.norm(st_.elbow_jacobian, axis=1))
    assert rel[ok].max() <= FD_REL_TOL


@needs_panda
def test_panda_jacobian_matches_finite_differences_of_fk(panda, panda_q):
    """^0J_ee [ω; v] against central differences of 0T_ee; named point/frame against index."""
    for q in panda_q[:30]:
        np.testing.assert_allclose(panda.jacobian(q), fd_twist(panda.fk, q, FD_STEP), atol=1e-8)
        np.testing.assert_array_equal(panda.jacobian(q, "panda_link4", "panda_link2"), panda.jacobian(q, 4, 2))


@needs_panda
def test_panda_stereographic_angle_with_the_wrist_straight_above_the_shoulder(panda):
    """Tilt the straight-up Panda with q2 until W is above S: conventional ψ undefined, stereographic fine."""
    stereo = arms.panda(sew="stereographic")
    q = np.array([0.0, 0.0, 0.0, -0.6, 0.0, 0.6, 0.0])
    for _ in range(20):  # Newton on q2 for w_x = 0 (w_y = 0 by symmetry with q1 = q3 = q5 = 0)
        st_ = stereo.state(q)
        w_x = st_.elbow.w[0]
        dq = np.zeros(7)
        dq[1] = 1e-7
        slope = (stereo.state(q + dq).elbow.w[0] - w_x) / 1e-7
        q[1] -= w_x / slope
    g = stereo.state(q).elbow
    assert np.linalg.norm(g.w[:2]) <= 1e-12 and g.w[2] > 0
    assert np.isnan(panda.elbow_angle(q[None])[0])
    with pytest.raises(ElbowAngleUndefined, match="vertical"):
        panda.elbow_angle(q)
    psi = stereo.elbow_angle(q)
    # ŵ = +z = −ê_t: ψ is the angle about +z from ê_r = −x to p
    assert psi == pytest.approx(float(_wrap(np.arctan2(g.p[1], g.p[0]) - np.pi)), abs=EXACT)
    J = stereo.elbow_jacobian(q)
    assert np.all(np.isfinite(J))
    fd = _arm_fd(stereo, q[None])[0]
    assert np.linalg.norm(J - fd) <= FD_REL_TOL * max(1.0, np.linalg.norm(J))


@needs_panda
def test_panda_custom_stereographic_direction(panda_q):
    arm = arms.panda(sew=StereographicSEW(singular_direction=(0, 1, 0), reference_direction=(0, 0, 1)))
    assert "singular_margin" in arm.margins(panda_q[0])
    assert arm.package_dirs and arm.locked_joints == arms.PANDA_FINGER_JOINTS
    assert arm.urdf is not None and "panda_link0" in arm.urdf


# -- command line ---------------------------------------------------------------------------------

Q_CLI = [0.1, -0.4, 0.3, -1.9, 0.2, 1.4, 0.5]


def _fk_json(capsys, *options: str) -> dict:
    assert main(["fk", "--q", ",".join(map(str, Q_CLI)), "--json", *options]) == 0
    return json.loads(capsys.readouterr().out)


def test_cli_fk_urdf_matches_the_api(capsys):
    frames = ["--shoulder", "link_1", "--elbow", "link_4", "--wrist", "link_7", "--end-effector", "link_7"]
    data = _fk_json(capsys, "--urdf", str(K1207_URDF), *frames, "--sew", "stereographic")
    arm = K1207(sew="stereographic")
    np.testing.assert_allclose(data["T07"], arm.fk(Q_CLI), atol=1e-15)
    assert data["psi"] == pytest.approx(arm.elbow_angle(Q_CLI), abs=1e-15)
    assert set(data["margins"]) == {"p_norm", "singular_margin", "w_norm"}


def test_cli_urdf_needs_all_frames(capsys):
    assert main(["fk", "--urdf", str(K1207_URDF), "--shoulder", "link_1"]) == 2
    assert "--elbow, --wrist, --end-effector" in capsys.readouterr().err


@needs_panda
def test_cli_fk_panda(capsys, panda):
    data = _fk_json(capsys, "--panda")
    np.testing.assert_allclose(data["T07"], panda.fk(Q_CLI), atol=1e-15)
    np.testing.assert_allclose(data["J_psi"], panda.elbow_jacobian(Q_CLI), atol=1e-15)
    urdf = ["--urdf", str(PANDA_URDF), "--lock", "panda_finger_joint1", "--lock", "panda_finger_joint2"]
    frames = ["--shoulder", "panda_link1", "--elbow", "panda_link4", "--wrist", "panda_link7"]
    again = _fk_json(capsys, *urdf, *frames, "--end-effector", "panda_hand_tcp")
    assert again == data


# -- inverse kinematics on the Panda (k1207.ik) ---------------------------------------------------


def _rotation_angle(R: np.ndarray) -> float:
    """Angle of R from atan2(sin, cos): accurate near 0, unlike arccos of the trace."""
    A = R - R.T
    return float(np.arctan2(np.linalg.norm([A[2, 1], A[0, 2], A[1, 0]]) / 2, (np.trace(R) - 1) / 2))


@needs_panda
@pytest.mark.parametrize("sew", ["conventional", "stereographic"])
def test_panda_ik_round_trips(panda_q, sew):
    """Targets (0T_ee(q), ψ(q)) from random q inside the limits, seeds q + N(0, 0.4 rad) clipped;
    each success is re-checked with fk/elbow_angle (1e-12 m, 1e-12 rad) and lies within the limits."""
    arm = arms.panda(sew=sew)
    lo, hi = arm.model.lowerPositionLimit, arm.model.upperPositionLimit
    rng = np.random.default_rng(11)
    solved = 0
    for q in panda_q[:10]:
        T, psi = arm.fk(q), arm.elbow_angle(q)
        r = arm.ik(T, psi, q0=np.clip(q + rng.normal(0.0, 0.4, 7), lo, hi))
        if not r.success:
            assert r.reason
            continue
        solved += 1
        T_q = arm.fk(r.q)
        assert np.linalg.norm(T_q[:3, 3] - T[:3, 3]) <= 1e-12
        assert _rotation_angle(T_q[:3, :3].T @ T[:3, :3]) <= 1e-12
        assert abs(_wrap(arm.elbow_angle(r.q) - psi)) <= 1e-12
        assert np.all(r.q >= lo - 1e-12) and np.all(r.q <= hi + 1e-12)
    assert solved >= 8


@needs_panda
def test_panda_ik_with_the_wrist_straight_above_the_shoulder(panda):
    """The stereographic ψ makes this target solvable; the conventional ψ has no value there."""
    stereo = arms.panda(sew="stereographic")
    q = np.array([0.0, 0.0, 0.0, -0.6, 0.0, 0.6, 0.0])
    for _ in range(20):  # as above: Newton on q2 for w_x = 0
        dq = np.zeros(7)
        dq[1] = 1e-7
        w_x = stereo.state(q).elbow.w[0]
        q[1] -= w_x / ((stereo.state(q + dq).elbow.w[0] - w_x) / 1e-7)
    T, psi = stereo.fk(q), stereo.elbow_angle(q)
    r = stereo.ik(T, psi, q0=q + np.array([0.1, -0.1, 0.1, 0.1, -0.1, 0.1, 0.1]))
    assert r.success and r.max_residual <= 1e-12
    assert np.linalg.norm(stereo.fk(r.q)[:3, 3] - T[:3, 3]) <= 1e-12
    assert abs(_wrap(stereo.elbow_angle(r.q) - psi)) <= 1e-12
    assert np.isnan(panda.elbow_angle(r.q[None])[0])  # the conventional angle is undefined at the solution


@needs_panda
def test_panda_singularity_report_uses_the_arms_margins(panda_q):
    stereo = arms.panda(sew="stereographic")
    rep = stereo.singularities(panda_q[0])
    assert set(rep.margins) == {"p_norm", "singular_margin", "w_norm"}
    assert rep.margins["singular_margin"] == pytest.approx(float(stereo.state(panda_q[0]).elbow.singular_margin))
    # the label from measures computed here: J^ee of full rank, ψ defined, |J^ψ n| clear of gain_tol
    s = np.linalg.svd(stereo.jacobian(panda_q[0]), compute_uv=False)
    n = np.linalg.svd(stereo.jacobian(panda_q[0]))[2][-1]
    gain = abs(float(stereo.elbow_jacobian(panda_q[0]) @ n))
    assert s[-1] > 1e3 * rep.rank_tol * s[0] and gain > 1e3 * rep.gain_tol  # far from both thresholds
    assert rep.classification == "regular" and rep.psi_defined and not rep.kinematic and not rep.algorithmic
    assert rep.psi_gain == pytest.approx(gain, rel=1e-9)  # measured rel. 1e-15; the null vector is recomputed


# -- the viewer on the Panda (k1207.viewer) -------------------------------------------------------


def _yourdfpy_points(q: np.ndarray) -> dict[str, np.ndarray]:
    """S, E, W of the Panda from yourdfpy's own URDF forward kinematics (not Pinocchio)."""
    import yourdfpy

    robot = yourdfpy.URDF.load(str(PANDA_URDF), load_meshes=False, build_collision_scene_graph=False)
    robot.update_cfg(np.r_[q, np.zeros(len(robot.actuated_joint_names) - 7)])
    return {k: robot.get_transform(f"panda_link{i}", "panda_link0")[:3, 3] for k, i in (("S", 1), ("E", 4), ("W", 7))}


@needs_panda
@pytest.mark.parametrize("sew", ["conventional", "stereographic"])
def test_panda_scene_points_and_psi_arc(sew):
    """Points at S, E, W of yourdfpy's FK (1e-12 m); the ψ arc runs from the angle's reference x̂ to p̂."""
    from k1207.viewer import ARC_PATHS, POINT_PATHS, RecordingWindow, SEWScene

    from .test_viewer import transform

    window = RecordingWindow()
    scene = SEWScene(arms.panda(sew=sew), viewer=window)
    meshes = [c for c in window.commands if c["type"] == "set_object" and "panda_link" in c["path"]]
    assert len(meshes) >= 8  # links 0 … 7 drawn from the URDF's meshes (package:// resolved)
    pose = scene.show(Q_CLI)
    X = _yourdfpy_points(np.array(Q_CLI))
    for name in "SEW":
        np.testing.assert_allclose(transform(window, POINT_PATHS[name])[:3, 3], X[name], rtol=0, atol=EXACT)
    w, e = X["W"] - X["S"], X["E"] - X["S"]
    w_hat = w / np.linalg.norm(w)
    p = e - w_hat * (w_hat @ e)
    if sew == "stereographic":  # x = ((ŵ − ê_t) × ê_r) × ŵ with ê_t = −z, ê_r = −x, written out here
        x = np.cross(np.cross(w_hat - [0, 0, -1.0], [-1.0, 0, 0]), w_hat)
    else:
        x = np.cross(np.cross(w, [0, 0, 1.0]), w)
    assert pose.psi == pytest.approx(np.arctan2(w_hat @ np.cross(x, p), x @ p), abs=EXACT)
    D = X["S"] + w_hat * (w_hat @ e)
    a = (transform(window, ARC_PATHS[0]) @ [0, -0.5, 0, 1])[:3] - D
    b = (transform(window, ARC_PATHS[-1]) @ [0, 0.5, 0, 1])[:3] - D
    np.testing.assert_allclose(np.cross(a, x / np.linalg.norm(x)), 0, atol=1e-9)
    assert a @ x > 0 and b @ p > 0


@needs_panda
def test_panda_scene_says_why_on_the_singular_half_line(panda):
    from k1207.viewer import POINT_PATHS, RecordingWindow, SEWScene

    from .test_viewer import visible

    w_hat = panda.state(Q_CLI).elbow.w_hat
    r = np.cross(w_hat, [0.0, 0.0, 1.0])
    window = RecordingWindow()
    scene = SEWScene(arms.panda(sew=StereographicSEW(w_hat, r / np.linalg.norm(r))), viewer=window)
    pose = scene.show(Q_CLI)
    assert pose.case == "stereographic" and "singular half-line" in pose.label
    assert all(visible(window, POINT_PATHS[k]) for k in "SEW")


@needs_panda
def test_cli_view_html_for_the_panda_and_a_urdf(tmp_path, capsys):
    out = tmp_path / "panda.html"
    q = ",".join(map(str, Q_CLI))
    assert main(["view", "--panda", "--sew", "stereographic", "--html", str(out), "--q", q]) == 0
    assert "ψ =" in capsys.readouterr().out and out.stat().st_size > 100_000
    page = out.read_text(encoding="utf-8")
    assert "reference plane through SW containing x̂" in page and "containing V̂" not in page  # its legend
    share = str(arms._share_dir())
    urdf = ["--urdf", str(PANDA_URDF), "--lock", "panda_finger_joint1", "--lock", "panda_finger_joint2"]
    frames = ["--shoulder", "panda_link1", "--elbow", "panda_link4", "--wrist", "panda_link7"]
    frames += ["--end-effector", "panda_link8"]
    assert main(["view", *urdf, *frames, "--package-dir", share, "--html", str(out)]) == 0
    assert "panda_link7" in out.read_text(encoding="utf-8")
    assert main(["view", *urdf, *frames, "--html", str(out)]) == 2  # meshes are package:// URIs
    assert "--package-dir" in capsys.readouterr().err


@needs_panda
def test_panda_self_motion_with_the_wrist_above_the_shoulder():
    """The stereographic ψ sweeps the elbow around SW even with W (nearly) straight above S."""
    stereo = arms.panda(sew="stereographic")
    q = np.array([1.014269, -1.101643, 0.042318, -1.750183, -0.49757, 0.994935, 0.690996])  # viz/screenshot.py
    st_ = stereo.state(q)
    assert np.linalg.norm(st_.elbow.w[:2]) < 1e-6  # |ŵ × V̂| ~ 1e-6: the conventional J^ψ would be ~1e6
    psis = stereo.elbow_angle(q) + np.linspace(-0.5, 0.5, 5)
    Q = stereo.self_motion(q, psis)
    states = stereo.state(Q)
    # self_motion's promised tol, 1e-12 (measured ≤ 4.5e-16 here)
    assert np.abs(states.end_effector - st_.end_effector).max() <= 1e-12
    assert np.abs(_wrap(states.elbow.psi - psis)).max() <= 1e-12
    assert np.abs(states.elbow.w - st_.elbow.w).max() <= 1e-12  # W is fixed by the hand pose
