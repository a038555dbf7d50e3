"""The generated URDF: committed copies, frames, validity for urdfdom and yourdfpy, inertials."""

from __future__ import annotations

import shutil
import subprocess
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import yourdfpy

from k1207 import dh, urdf_text
from k1207.urdf import DENSITY

from .conftest import REPO

FILES = {False: REPO / "urdf" / "k1207.urdf", True: REPO / "urdf" / "k1207_zero_offset.urdf"}


@pytest.mark.parametrize("zero_offset", [False, True])
def test_committed_urdf_equals_generator(zero_offset):
    committed = FILES[zero_offset].read_text(encoding="utf-8")
    assert committed == urdf_text(zero_offset), f"{FILES[zero_offset]} is stale: run `k1207 urdf -o ...`"


@pytest.mark.parametrize("zero_offset", [False, True])
def test_check_urdf_accepts(zero_offset):
    exe = shutil.which("check_urdf")
    if exe is None:
        pytest.skip("check_urdf not installed (Debian package liburdfdom-tools; .ci/run installs it)")
    result = subprocess.run([exe, str(FILES[zero_offset])], capture_output=True, text=True, check=False)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "Successfully Parsed XML" in result.stdout


@pytest.mark.parametrize("zero_offset", [False, True])
def test_yourdfpy_fk_matches_reference_iteration(zero_offset, random_q):
    robot = yourdfpy.URDF.load(str(FILES[zero_offset]), load_meshes=False, build_scene_graph=True)
    names = [f"joint_{i}" for i in range(1, 8)]
    assert robot.actuated_joint_names == names
    worst = 0.0
    for q in random_q[:200]:  # yourdfpy's scene graph update is slow; 200 suffices for agreement
        robot.update_cfg(q)
        ref = dh.link_transforms(q, zero_offset)
        for i in range(8):
            worst = max(worst, np.abs(robot.get_transform(f"link_{i}", "link_0") - ref[i]).max())
    assert worst <= 1e-12


def test_joints_are_revolute_about_z_with_limits():
    root = ET.fromstring(urdf_text())
    joints = root.findall("joint")
    assert [j.get("name") for j in joints] == [f"joint_{i}" for i in range(1, 8)]
    for j in joints:
        assert j.get("type") == "revolute"
        assert j.find("axis").get("xyz") == "0 0 1"
        limit = j.find("limit")
        assert float(limit.get("lower")) == -np.pi and float(limit.get("upper")) == np.pi


def test_every_link_has_positive_definite_inertia_and_a_visual():
    root = ET.fromstring(urdf_text())
    for link in root.findall("link"):
        inertial = link.find("inertial")
        assert float(inertial.find("mass").get("value")) > 0
        i = inertial.find("inertia").attrib
        M = np.array(
            [[i["ixx"], i["ixy"], i["ixz"]], [i["ixy"], i["iyy"], i["iyz"]], [i["ixz"], i["iyz"], i["izz"]]], float
        )
        eig = np.linalg.eigvalsh(M)
        assert eig.min() > 0 and eig[0] + eig[1] >= eig[2] - 1e-12  # triangle inequality of inertia
        assert link.findall("visual")


def test_inertia_estimate_of_the_base_is_a_solid_cylinder():
    """Independent check of the estimate: link_0 is one cylinder r = 0.09 m, h = 0.25 m."""
    link0 = ET.fromstring(urdf_text()).find("link[@name='link_0']/inertial")
    m = DENSITY * np.pi * 0.09**2 * 0.25
    assert float(link0.find("mass").get("value")) == pytest.approx(m, rel=1e-9)
    assert float(link0.find("inertia").get("izz")) == pytest.approx(m * 0.09**2 / 2, rel=1e-9)


def test_urdf_says_inertials_are_estimates():
    assert "ESTIMATES" in urdf_text() and "not manufacturer data" in urdf_text()


def test_limits_given_by_name_reach_the_model(tmp_path):
    # read back by Pinocchio (not by our parser): the named joints get the ranges, the others ±π
    import pinocchio as pin

    from k1207.urdf import JOINT_LIMIT, write_urdf

    limits = {"joint_2": (-1.5, 1.5), "joint_4": (-2.2, 0.0)}
    model = pin.buildModelFromUrdf(str(write_urdf(tmp_path / "limited.urdf", limits=limits)))
    lower, upper = np.full(7, -JOINT_LIMIT), np.full(7, JOINT_LIMIT)
    lower[[1, 3]], upper[[1, 3]] = (-1.5, -2.2), (1.5, 0.0)
    assert np.array_equal(model.lowerPositionLimit, lower) and np.array_equal(model.upperPositionLimit, upper)
    text = urdf_text(limits=limits)
    assert "Joint limits set for joint_2, joint_4; +-pi placeholders elsewhere" in text
    assert "regenerate with 'k1207 urdf' and the limit options joint_2=-1.5,1.5 joint_4=-2.2,0.0." in text
    ET.fromstring(text)  # well-formed for strict parsers too (an XML comment may not hold "--")
    assert urdf_text(limits={}) == urdf_text()  # an empty mapping sets no range


@pytest.mark.parametrize(
    "limits, message",
    [
        ({"joint_8": (0.0, 1.0)}, "unknown joint 'joint_8'"),
        ({"joint_1": (1.0, -1.0)}, "limits: joint_1: expected finite lower <= upper"),
        ({"joint_1": (float("nan"), 1.0)}, "finite"),
        ({"joint_1": 1.0}, "(lower, upper)"),
        ([("joint_1", (0.0, 1.0))], "must map joint names"),
    ],
)
def test_bad_limits_are_refused_by_name(limits, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        urdf_text(limits=limits)
