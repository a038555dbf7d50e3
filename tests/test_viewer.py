"""The meshcat scene without a browser: what SEWScene sends, checked against the D-H iteration (eq. 1).

S, E, W are taken from ``k1207.dh.link_transforms`` (the paper's iteration, not Pinocchio, which
the scene uses), so agreement to 1e-12 m checks the drawing, not a copy of it. Transforms travel
as float64; 1e-12 m leaves room for a few roundings of ~1 m quantities (~1e-16 each).
"""

from __future__ import annotations

import html
import os
import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from k1207 import K1207, ElbowAngleUndefined, SEWArm
from k1207.cli import SAMPLE_Q, main
from k1207.dh import link_transforms
from k1207.viewer import (
    _HEAD_LENGTH,
    ARC_HEAD_PATH,
    ARC_PATHS,
    LABEL_PATH,
    PLANE_OPACITY,
    PLANE_PATHS,
    POINT_PATHS,
    SEW_PLANE_COLOUR,
    UNIT_SQUARE,
    VECTOR_PATHS,
    VERTICAL_PLANE_COLOUR,
    RecordingWindow,
    SEWScene,
)

TOL = 1e-12  # m
Q2 = np.array([-0.7, 0.9, -0.3, -1.4, 0.8, -0.2, 1.1])
UNDEFINED_Q = np.zeros(7)  # zero-offset arm: S, E, W on the vertical line


def full(path: str) -> str:
    return "/meshcat/" + path


def last(window: RecordingWindow, kind: str, path: str) -> dict:
    found = [c for c in window.commands if c["type"] == kind and c["path"] == full(path)]
    assert found, f"no {kind} sent for {path}"
    return found[-1]


def transform(window: RecordingWindow, path: str) -> np.ndarray:
    return np.array(last(window, "set_transform", path)["matrix"]).reshape(4, 4).T  # meshcat sends column-major


def visible(window: RecordingWindow, path: str) -> bool:
    sent = [c for c in window.commands if c["type"] == "set_property" and c["path"] == full(path)]
    sent = [c["value"] for c in sent if c["property"] == "visible"]
    return sent[-1] if sent else True


def sew_points(q: np.ndarray, zero_offset: bool = False) -> dict[str, np.ndarray]:
    T = link_transforms(q, zero_offset=zero_offset)
    return {"S": T[1, :3, 3], "E": T[4, :3, 3], "W": T[7, :3, 3]}


def local(T: np.ndarray, X: np.ndarray) -> np.ndarray:
    """Coordinates of world point X in the node's local frame (unit-square units for patches)."""
    return np.linalg.solve(T, np.append(X, 1.0))[:3]


@pytest.fixture()
def recorded() -> tuple[SEWScene, RecordingWindow]:
    window = RecordingWindow()
    return SEWScene(K1207(), viewer=window), window


def test_object_paths(recorded):
    scene, window = recorded
    paths = {c["path"] for c in window.commands if c["type"] == "set_object"}
    expected = {full(p) for p in (*POINT_PATHS.values(), *PLANE_PATHS.values(), *ARC_PATHS)}
    expected |= {full(p) for pair in VECTOR_PATHS.values() for p in pair}
    assert expected <= paths
    visuals = pin.buildGeomFromUrdfString(scene.arm.model, scene.arm.urdf, pin.VISUAL)
    arm_paths = {p for p in paths if p.startswith("/meshcat/k1207/arm/visuals/")}
    assert arm_paths == {f"/meshcat/k1207/arm/visuals/{g.name}" for g in visuals.geometryObjects}
    assert len(arm_paths) == visuals.ngeoms > 0


def test_planes_are_translucent_and_coloured(recorded):
    _, window = recorded
    for name, colour in (("sew", SEW_PLANE_COLOUR), ("vertical", VERTICAL_PLANE_COLOUR)):
        (material,) = last(window, "set_object", PLANE_PATHS[name])["object"]["materials"]
        assert material["transparent"] is True
        assert material["opacity"] == PLANE_OPACITY < 1
        assert material["color"] == colour
        assert material["side"] == 2  # THREE.DoubleSide: seen from both sides
    (point,) = last(window, "set_object", POINT_PATHS["S"])["object"]["materials"]
    assert point["opacity"] == 1.0


@pytest.mark.parametrize("q", [np.array(SAMPLE_Q), Q2], ids=["sample", "q2"])
def test_points_and_patches_pass_through_S_E_W(recorded, q):
    scene, window = recorded
    scene.show(q)
    X = sew_points(q)
    for name in "SEW":
        np.testing.assert_allclose(transform(window, POINT_PATHS[name])[:3, 3], X[name], rtol=0, atol=TOL)
        assert visible(window, POINT_PATHS[name])
    T = transform(window, PLANE_PATHS["sew"])
    corners = (T @ np.c_[UNIT_SQUARE, np.ones(4)].T).T[:, :3]
    # the patch is hinged on line SW (y = 0) and reaches E on its far edge (y = 1), all in its plane (z = 0)
    for name, y in (("S", 0.0), ("W", 0.0), ("E", 1.0)):
        u = local(T, X[name])
        assert abs(u[1] - y) < TOL and abs(u[2]) < TOL and -TOL <= u[0] <= 1 + TOL, (name, u)
    s_e = np.dot(X["E"] - X["S"], X["W"] - X["S"]) / np.linalg.norm(X["W"] - X["S"])
    if 0 <= s_e <= np.linalg.norm(X["W"] - X["S"]):  # E projects inside SW: S and W are vertices
        assert min(np.linalg.norm(corners - X["S"], axis=1)) < TOL
        assert min(np.linalg.norm(corners - X["W"], axis=1)) < TOL
    # vertical patch: hinged on SW too, and its plane contains V̂ (normal ⟂ z of F_0)
    Tv = transform(window, PLANE_PATHS["vertical"])
    for name in "SW":
        assert np.allclose(local(Tv, X[name])[1:], 0, atol=TOL)
    normal = Tv[:3, 2]
    assert abs(normal @ [0, 0, 1]) < TOL and abs(np.linalg.norm(normal) - 1) < TOL
    assert visible(window, PLANE_PATHS["sew"]) and visible(window, PLANE_PATHS["vertical"])


def test_vectors_follow_the_points(recorded):
    scene, window = recorded
    scene.show(Q2)
    X = sew_points(Q2)
    shaft = transform(window, VECTOR_PATHS["w"][0])  # unit cylinder along local y, centred
    start, end = (shaft @ [0, -0.5, 0, 1])[:3], (shaft @ [0, 0.5, 0, 1])[:3]
    head = transform(window, VECTOR_PATHS["w"][1])
    np.testing.assert_allclose(start, X["S"], atol=TOL)
    u = (X["W"] - X["S"]) / np.linalg.norm(X["W"] - X["S"])
    np.testing.assert_allclose(np.cross(end - start, u), 0, atol=TOL)  # along w, stopping at the head
    assert np.linalg.norm(head[:3, 3] - X["W"]) < 0.05  # the head sits at W


def test_arc_spans_psi_from_ell_to_p(recorded):
    scene, window = recorded
    for q in (np.array(SAMPLE_Q), Q2):
        pose = scene.show(q)
        X = sew_points(q)
        w, e = X["W"] - X["S"], X["E"] - X["S"]
        w_hat = w / np.linalg.norm(w)
        D = X["S"] + w_hat * (w_hat @ e)
        p = e - (D - X["S"])
        V = np.array([0.0, 0, 1])
        psi = np.arctan2(w_hat @ np.cross(V, p), V @ p)  # eq. 6, independently
        assert pose.psi == pytest.approx(psi, abs=1e-12)
        first, head = transform(window, ARC_PATHS[0]), transform(window, ARC_HEAD_PATH)
        # the arc starts on ℓ̂; the tip of its arrowhead (the cone's +y end) is its end, on p̂
        a, b = (first @ [0, -0.5, 0, 1])[:3] - D, (head @ [0, _HEAD_LENGTH / 2, 0, 1])[:3] - D
        assert visible(window, ARC_HEAD_PATH)
        # the head points the way ψ turns: right-handed about ŵ for ψ > 0
        assert np.sign(head[:3, 1] @ np.cross(w_hat, b)) == np.sign(psi)
        final = transform(window, ARC_PATHS[-1])  # the body of the arc ends at the head's base
        np.testing.assert_allclose((final @ [0, 0.5, 0, 1])[:3], (head @ [0, -_HEAD_LENGTH / 2, 0, 1])[:3], atol=TOL)
        ell = np.cross(np.cross(w, V), w)
        np.testing.assert_allclose(np.cross(a, ell), 0, atol=TOL)
        assert a @ ell > 0  # starts on ℓ̂
        np.testing.assert_allclose(np.cross(b, p), 0, atol=TOL)
        assert b @ p > 0  # ends on p̂
        assert np.arctan2(w_hat @ np.cross(a, b), a @ b) == pytest.approx(psi, abs=1e-12)


def test_show_q2_moves_everything(recorded):
    scene, window = recorded
    scene.show(np.array(SAMPLE_Q))
    moving = (POINT_PATHS["E"], POINT_PATHS["W"], *PLANE_PATHS.values(), *VECTOR_PATHS["p"])  # S = O_1 stays put
    before = {p: transform(window, p) for p in moving}
    n = len(window.commands)
    scene.show(Q2)
    assert len(window.commands) > n
    for path, T in before.items():
        assert not np.allclose(transform(window, path), T), path
    X = sew_points(Q2)
    for name in "SEW":
        np.testing.assert_allclose(transform(window, POINT_PATHS[name])[:3, 3], X[name], atol=TOL)


def test_joint_1_turns_the_planes_but_not_psi(recorded):
    """Joint 1 turns the arm about V̂ through S: both planes turn with it and ψ stays (independent check)."""
    scene, window = recorded
    q = np.array(SAMPLE_Q)
    psi0 = scene.show(q).psi
    T0 = transform(window, PLANE_PATHS["sew"])
    q1 = q + np.array([0.8, 0, 0, 0, 0, 0, 0])
    assert scene.show(q1).psi == pytest.approx(psi0, abs=1e-12)
    c, s = np.cos(0.8), np.sin(0.8)
    Rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    np.testing.assert_allclose(transform(window, PLANE_PATHS["sew"])[:3, :3], Rz @ T0[:3, :3], atol=TOL)


def test_undefined_psi_shows_arm_and_points_and_says_why():
    window = RecordingWindow()
    arm = K1207(zero_offset=True)
    scene = SEWScene(arm, viewer=window)
    pose = scene.show(UNDEFINED_Q)
    with pytest.raises(ElbowAngleUndefined) as info:
        arm.elbow_angle(UNDEFINED_Q)
    assert pose.reason == str(info.value) and np.isnan(pose.psi)
    assert "undefined" in pose.caption
    X = sew_points(UNDEFINED_Q, zero_offset=True)
    for name in "SEW":
        assert visible(window, POINT_PATHS[name])
        np.testing.assert_allclose(transform(window, POINT_PATHS[name])[:3, 3], X[name], atol=TOL)
    for path in (*PLANE_PATHS.values(), *ARC_PATHS, *VECTOR_PATHS["p"], *VECTOR_PATHS["ell_hat"]):
        assert not visible(window, path), path
    for path in window.commands:
        if path["type"] == "set_transform":
            assert np.all(np.isfinite(path["matrix"]))
    assert pose.label == "ψ undefined: W on the vertical through S" and visible(window, LABEL_PATH)
    page = scene.static_html()
    assert html.escape(str(info.value)) in page
    # defined again: the hidden parts come back
    scene.show(np.array(SAMPLE_Q))
    assert visible(window, PLANE_PATHS["sew"]) and visible(window, ARC_PATHS[0])


def test_static_html_is_standalone(recorded, tmp_path):
    scene, window = recorded
    pose = scene.show(np.array(SAMPLE_Q))
    out = scene.write_html(tmp_path / "deep" / "k.html")
    page = out.read_text(encoding="utf-8")
    assert "new MeshCat.Viewer" in page and "<script src=" not in page  # viewer inlined, nothing fetched
    commands = re.findall(r'fetch\("data:application/octet-binary;base64,', page)
    nodes = {c["path"] for c in window.commands if c["type"] != "delete"}
    assert len(commands) >= len(nodes)
    assert html.escape(pose.caption) in page and "plane SEW" in page


def test_animation_keyframes_follow_the_points(recorded):
    scene, window = recorded
    qs = np.array([SAMPLE_Q, Q2, UNDEFINED_Q])
    poses = scene.animate(qs, fps=5)
    assert len(poses) == 3 and not np.isnan(poses[2].psi)  # offset arm: q = 0 still has ψ
    (cmd,) = [c for c in window.commands if c["type"] == "set_animation"]
    clips = {a["path"]: a["clip"] for a in cmd["animations"]}
    assert clips[full(POINT_PATHS["W"])]["fps"] == 5
    tracks = {t["name"]: t for t in clips[full(POINT_PATHS["W"])]["tracks"]}
    assert set(tracks) == {".position", ".quaternion", ".scale", ".visible"}
    for key, q in zip(tracks[".position"]["keys"], qs, strict=True):
        np.testing.assert_allclose(key["value"], sew_points(q)["W"], atol=TOL)
    assert "animation of 3 frames" in scene.static_html()


def test_animation_hides_undefined_frames():
    window = RecordingWindow()
    scene = SEWScene(K1207(zero_offset=True), viewer=window)
    scene.animate(np.array([SAMPLE_Q, UNDEFINED_Q]))
    (cmd,) = [c for c in window.commands if c["type"] == "set_animation"]
    clips = {a["path"]: a["clip"] for a in cmd["animations"]}
    tracks = {t["name"]: t for t in clips[full(PLANE_PATHS["sew"])]["tracks"]}
    assert [k["value"] for k in tracks[".visible"]["keys"]] == [True, False]
    assert "undefined in 1 frames" in scene.note


def test_any_sew_arm_with_a_visual_model():
    k = K1207()
    generic = SEWArm(k.model, shoulder="link_1", elbow="link_4", wrist="link_7", end_effector="link_7")
    with pytest.raises(ValueError, match="visual_model"):
        SEWScene(generic, viewer=RecordingWindow())
    visuals = pin.buildGeomFromUrdfString(k.model, k.urdf, pin.VISUAL)
    window = RecordingWindow()
    SEWScene(generic, viewer=window, visual_model=visuals).show(Q2)
    np.testing.assert_allclose(transform(window, POINT_PATHS["E"])[:3, 3], sew_points(Q2)["E"], atol=TOL)


def test_bad_input():
    scene = SEWScene(K1207(), viewer=RecordingWindow())
    with pytest.raises(ValueError):
        scene.show([0.1, 0.2])
    with pytest.raises(ValueError, match="fps"):
        scene.animate(np.zeros((2, 7)), fps=0)
    with pytest.raises(ValueError, match="show"):
        scene.fit_camera()
    with pytest.raises(TypeError):
        SEWScene("not an arm", viewer=RecordingWindow())


def test_cli_html_starts_no_server(tmp_path, capsys, monkeypatch):
    import k1207.viewer_server as server

    def refuse(*args, **kwargs):
        raise AssertionError("--html must not start a server")

    monkeypatch.setattr(server, "start_local_server", refuse)
    out = tmp_path / "v.html"
    assert main(["view", "--html", str(out), "--zero-offset", "--q", "0,0,0,0,0,0,0"]) == 0
    text = capsys.readouterr().out
    assert "ψ undefined" in text and str(out) in text and out.stat().st_size > 100_000
    assert main(["view", "--html", str(out), "--animate-joint", "2", "--frames", "4"]) == 0
    assert "animation of 4 frames" in out.read_text(encoding="utf-8")
    capsys.readouterr()
    with pytest.raises(SystemExit) as exc:  # an argument error: the subcommand's usage, exit status 2
        main(["view", "--html", str(out), "--animate-joint", "9"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "usage: k1207 view" in err and "--animate-joint" in err and "1 … 7" in err


def _listeners(port: int) -> list[str]:
    """Local addresses (hex, as in /proc/net/tcp*) listening on ``port``."""
    found = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        if not os.path.exists(table):
            continue
        for line in Path(table).read_text().splitlines()[1:]:
            fields = line.split()
            address, state = fields[1], fields[3]
            if state == "0A" and int(address.rsplit(":", 1)[1], 16) == port:  # 0A = LISTEN
                found.append(address.rsplit(":", 1)[0])
    return found


@pytest.mark.skipif(not os.path.exists("/proc/net/tcp"), reason="needs Linux /proc/net/tcp to read listening sockets")
def test_live_server_listens_on_loopback_only(capsys):
    scene = SEWScene(K1207())
    try:
        url = scene.url()
        assert url.startswith("http://127.0.0.1:")
        web_port = int(url.split(":")[2].split("/")[0])
        zmq_port = int(scene.server.zmq_url.rsplit(":", 1)[1])
        for port in (web_port, zmq_port):
            assert _listeners(port) == ["0100007F"], port  # 127.0.0.1 only, no 0.0.0.0 or ::
        scene.show(Q2)  # the live window takes the same commands
    finally:
        scene.close()
    assert scene.server is None


def test_psi_label_follows(recorded):
    scene, window = recorded
    pose = scene.show(Q2)
    assert pose.label == f"ψ = {np.degrees(pose.psi):+.1f}°"
    labels = [c for c in window.commands if c["type"] == "set_object" and c["path"] == full(LABEL_PATH)]
    assert labels and labels[-1]["object"]["textures"], "the label carries its text as a texture"
    assert visible(window, LABEL_PATH)
    X = sew_points(Q2)
    assert np.linalg.norm(transform(window, LABEL_PATH)[:3, 3] - X["S"]) < 2 * np.linalg.norm(X["W"] - X["S"])
    n = len(labels)
    scene.show(Q2)  # same text: no new texture
    assert len([c for c in window.commands if c["type"] == "set_object" and c["path"] == full(LABEL_PATH)]) == n


def test_animation_shows_one_label_per_frame(recorded):
    scene, window = recorded
    qs = np.array([SAMPLE_Q, Q2, SAMPLE_Q])
    scene.animate(qs)
    (cmd,) = [c for c in window.commands if c["type"] == "set_animation"]
    clips = {a["path"]: a["clip"] for a in cmd["animations"]}
    shown = np.zeros((len(qs), len(qs) + 1), dtype=bool)  # frame × label (last column: the still label)
    for j, path in enumerate([*(f"k1207/sew/labels/{i:04d}" for i in range(len(qs))), LABEL_PATH]):
        keys = {t["name"]: t for t in clips[full(path)]["tracks"]}[".visible"]["keys"]
        for frame in range(len(qs)):
            before = [k["value"] for k in keys if k["time"] <= frame]  # discrete track: last key so far
            shown[frame, j] = before[-1]
    np.testing.assert_array_equal(shown, np.c_[np.eye(len(qs), dtype=bool), np.zeros(len(qs), dtype=bool)])


def test_cli_live_no_wait(capsys):
    assert main(["view", "--no-wait", "--q", "10,20,30,40,50,60,70", "--deg"]) == 0
    out = capsys.readouterr().out
    assert "meshcat viewer (127.0.0.1 only): http://127.0.0.1:" in out and "ψ = " in out


def test_cli_screenshot_errors(tmp_path, capsys, monkeypatch):
    with pytest.raises(SystemExit):
        main(["screenshot", "--out", str(tmp_path / "x.png"), "--size", "big"])
    assert "WIDTHxHEIGHT" in capsys.readouterr().err
    monkeypatch.setenv("K1207_CHROMIUM", str(tmp_path / "no-such-browser"))
    assert main(["screenshot", "--out", str(tmp_path / "x.png")]) == 2
    assert "apt-get install chromium" in capsys.readouterr().err


def test_view_self_motion_animates_the_elbow_at_a_fixed_pose(tmp_path):
    """`k1207 view --self-motion`: every frame has the pose of --q and ψ swings.

    Both within 1e-12, self_motion's tol (measured ≤ 2.3e-14).
    """
    from k1207.cli import _elbow_swing

    arm = K1207()
    q = np.array(SAMPLE_Q)
    qs, stopped = _elbow_swing(arm, q, 1.0, 16)
    assert stopped == "" and qs.shape == (16, 7)
    assert np.abs(arm.fk(qs) - arm.fk(q)).max() <= 1e-12
    psi0 = arm.elbow_angle(q)
    expected = np.angle(np.exp(1j * (psi0 + np.sin(np.linspace(0, 2 * np.pi, 16)))))
    np.testing.assert_allclose(np.angle(np.exp(1j * (arm.elbow_angle(qs) - expected))), 0.0, atol=1e-12)
    out = tmp_path / "swing.html"
    assert main(["view", "--html", str(out), "--self-motion", "--sweep", "1.0", "--frames", "16"]) == 0
    assert "animation of 16 frames" in out.read_text(encoding="utf-8")
    with pytest.raises(SystemExit) as exc:
        main(["view", "--html", str(out), "--self-motion", "--animate-joint", "2"])
    assert exc.value.code == 2


def test_the_grid_is_the_base_plane_after_the_camera_moves():
    """meshcat's grid stays at the page origin, which fit_camera moves into the arm: ours is at z = 0 of F_0."""
    from k1207.viewer import GRID_PATH

    for grid in (True, False):
        window = RecordingWindow()
        scene = SEWScene(K1207(), viewer=window, grid=grid)
        scene.show(np.array(SAMPLE_Q))
        scene.fit_camera()
        hidden = [c for c in window.commands if c["type"] == "set_property" and c["path"] == "/Grid"]
        assert hidden and hidden[-1]["value"] is False  # meshcat's own grid: off
        assert not [c for c in window.commands if c["type"] == "set_transform" and c["path"] == f"/meshcat/{GRID_PATH}"]
        assert visible(window, GRID_PATH) is grid
        (geometry,) = last(window, "set_object", GRID_PATH)["object"]["geometries"]
        xyz = np.frombuffer(geometry["data"]["attributes"]["position"]["array"].data, np.float32).reshape(-1, 3)
        assert np.all(xyz[:, 2] == 0.0)  # in the x-y plane of F_0 (the node is under the shifted scene)
        assert np.abs(xyz[:, :2]).max() == pytest.approx(1.0)


def test_s_e_w_are_labelled_with_letters_next_to_their_points(recorded):
    from k1207.viewer import LETTER_PATHS

    scene, window = recorded
    pose = scene.show(np.array(SAMPLE_Q))
    for name, path in LETTER_PATHS.items():
        assert visible(window, path)
        offset = transform(window, path)[:3, 3] - pose.points[name]
        assert 0.02 < np.linalg.norm(offset) < 0.1  # beside its sphere, not on another point
        texture = last(window, "set_object", path)["object"]["textures"][0]
        assert texture["image"]  # the letter is drawn into the texture
