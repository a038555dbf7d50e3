"""k1207: kinematics of the Robotics Research K-1207 and elbow-angle redundancy for 7-DOF arms."""

from __future__ import annotations

from .arm import ArmState, SEWArm
from .dh import INCH, dh_table, link_transforms
from .elbow import ElbowGeometry, ElbowTolerances
from .exceptions import ElbowAngleUndefined, K1207Error, SelfMotionDiscontinuity, UnknownFrame
from .robot import K1207
from .urdf import urdf_text, write_urdf

__all__ = [
    "INCH",
    "ArmState",
    "ElbowAngleUndefined",
    "ElbowGeometry",
    "ElbowTolerances",
    "K1207",
    "K1207Error",
    "SEWArm",
    "SelfMotionDiscontinuity",
    "UnknownFrame",
    "dh_table",
    "link_transforms",
    "urdf_text",
    "write_urdf",
]

__version__ = "0.1.0"
