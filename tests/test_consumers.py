"""The URDF consumers: MuJoCo keeps the root and fixed links, joints are matched by name, errors are clear."""

from __future__ import annotations

import importlib
import os

import numpy as np
import pytest

from k1207 import K1207, urdf_text
from k1207.consumers import INSTALL_HINT, BackendUnavailable, UrdfChain, open_consumer
from k1207.validate import validate_urdf

from .test_validate import toy_urdf


def require(module: str) -> None:
    """Skip when an optional backend is missing, except in CI, which installs the validate extra."""
    if os.environ.get("CI"):
        importlib.import_module(module)
    else:
        pytest.importorskip(module)


@pytest.fixture()
def k1207_chain(tmp_path) -> UrdfChain:
    path = tmp_path / "k1207.urdf"
    path.write_text(urdf_text())
    return UrdfChain.read(path)


def test_mujoco_keeps_link_0_as_the_root_body(k1207_chain):
    require("mujoco")
    mj = open_consumer("mujoco", k1207_chain)
    names = [mj.model.body(i).name for i in range(mj.model.nbody)]
    assert names == ["world"] + [f"link_{i}" for i in range(8)]
    assert mj.model.body("link_0").parentid[0] == 0  # child of the world body
    assert mj.note == ""  # our URDF already carries <mujoco><compiler fusestatic="false" …/>
    q = np.random.default_rng(0).uniform(-np.pi, np.pi, (5, 7))
    T = mj.poses(q, ["link_0", "link_7"])
    np.testing.assert_array_equal(T[:, 0], np.broadcast_to(np.eye(4), (5, 4, 4)))
    np.testing.assert_allclose(T[:, 1], K1207().fk(q), atol=1e-12)


def test_mujoco_fixed_links_survive_without_our_extension(tmp_path):
    require("mujoco")
    path = tmp_path / "toy.urdf"
    path.write_text(toy_urdf())
    mj = open_consumer("mujoco", UrdfChain.read(path))
    assert "fusestatic" in mj.note
    for link in ("base", "bracket", "tool"):  # root and both fixed-joint children are bodies
        assert mj.model.body(link).name == link


def test_mujoco_falls_back_to_no_geometry_when_a_mesh_is_missing(tmp_path):
    require("mujoco")
    text = toy_urdf().replace(
        '<link name="tool"/>',
        '<link name="tool"><collision><geometry><mesh filename="nowhere/tool.stl"/></geometry></collision></link>',
    )
    path = tmp_path / "mesh.urdf"
    path.write_text(text)
    mj = open_consumer("mujoco", UrdfChain.read(path))
    assert "geometry removed" in mj.note


def test_joints_are_matched_by_name_whatever_the_document_order(tmp_path):
    """Joints listed child-first: our q order (document order) differs from a depth-first order."""
    text = toy_urdf()
    head, rest = text.split("<joint", 1)
    joints = ["<joint" + j for j in rest.replace("</robot>", "").split("<joint")]
    path = tmp_path / "reversed.urdf"
    path.write_text(head + "".join(reversed(joints)) + "</robot>\n")
    chain = UrdfChain.read(path)
    assert chain.joints == ("extend", "elbow", "shoulder")
    report = validate_urdf(path, n=50)
    assert report.passed, report.table()


def test_missing_library_says_how_to_install(monkeypatch, k1207_chain):
    real = importlib.import_module

    def fake(name, *args, **kwargs):
        if name == "yourdfpy":
            raise ImportError("No module named 'yourdfpy'")
        return real(name, *args, **kwargs)

    monkeypatch.setattr(importlib, "import_module", fake)
    with pytest.raises(BackendUnavailable, match=INSTALL_HINT.replace("[", r"\[").replace("]", r"\]")):
        open_consumer("yourdfpy", k1207_chain)


def test_chain_reads_limits_and_default_end_effector(tmp_path):
    path = tmp_path / "toy.urdf"
    path.write_text(toy_urdf())
    chain = UrdfChain.read(path)
    assert chain.root == "base" and chain.deepest_leaf() == "tool"
    np.testing.assert_array_equal(chain.lower, [-2.0, -np.pi, -0.1])  # continuous joint: ±π
    np.testing.assert_array_equal(chain.upper, [2.0, np.pi, 0.3])
    q = chain.sample(1000, np.random.default_rng(0))
    assert np.all((q >= chain.lower) & (q <= chain.upper))
    assert chain.crooked_axes() == []
