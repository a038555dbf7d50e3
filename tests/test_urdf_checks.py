"""User URDFs that Pinocchio's parser accepts but no kinematics can use are refused first, by name."""

from __future__ import annotations

import numpy as np
import pytest

from k1207 import SEWArm
from k1207.urdf import urdf_text
from k1207.urdf_checks import MAX_JOINTS, check_urdf

FRAMES = {"shoulder": "link_1", "elbow": "link_4", "wrist": "link_7", "end_effector": "link_7"}


def _write(tmp_path, text: str):
    path = tmp_path / "arm.urdf"
    path.write_text(text)
    return path


def test_zero_axis_is_refused(tmp_path):
    """<axis xyz="0 0 0"> once gave fk a non-rigid T (det R = 0.87)."""
    text = urdf_text().replace('<axis xyz="0 0 1" />', '<axis xyz="0 0 0" />', 1)
    assert text != urdf_text()
    with pytest.raises(ValueError, match=r"joint 'joint_1' has a zero axis"):
        SEWArm.from_urdf(_write(tmp_path, text), **FRAMES)


def test_inverted_limits_are_refused(tmp_path):
    text = urdf_text().replace('lower="-3.141592653589793" upper="3.141592653589793"', 'lower="1.0" upper="-1.0"', 1)
    assert text != urdf_text()
    with pytest.raises(ValueError, match=r"joint 'joint_1' has lower limit 1.0 above its upper limit -1.0"):
        SEWArm.from_urdf(_write(tmp_path, text), **FRAMES)


def test_a_chain_of_thousands_of_joints_is_refused_before_parsing(tmp_path):
    """Pinocchio's parser recursed until the interpreter crashed on ≥ 4000 joints."""
    n = MAX_JOINTS + 1
    links = "".join(f'<link name="l{i}"/>' for i in range(n + 1))
    joints = "".join(
        f'<joint name="j{i}" type="revolute"><parent link="l{i}"/><child link="l{i + 1}"/><axis xyz="0 0 1"/>'
        '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
        for i in range(n)
    )
    with pytest.raises(ValueError, match=f"has {n} joints; at most {MAX_JOINTS}"):
        SEWArm.from_urdf(_write(tmp_path, f'<robot name="long">{links}{joints}</robot>'), **FRAMES)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("<robot", "not valid XML"),
        ("<mujoco/>", "not a URDF"),
        ('<robot name="r"><joint name="j" type="revolute"><axis xyz="1 nan 0"/></joint></robot>', "finite numbers"),
    ],
)
def test_garbage_is_refused_with_our_message(text, message):
    with pytest.raises(ValueError, match=message):
        check_urdf(text)


def test_the_committed_urdfs_pass(tmp_path):
    for zero_offset in (False, True):
        check_urdf(urdf_text(zero_offset))
    arm = SEWArm.from_urdf(_write(tmp_path, urdf_text()), **FRAMES)
    assert np.isfinite(arm.elbow_angle(np.full(7, 0.3)))
