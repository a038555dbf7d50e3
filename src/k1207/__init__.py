"""k1207: kinematics of the Robotics Research K-1207 and elbow-angle redundancy for 7-DOF arms."""

from __future__ import annotations

from . import arms, closed_form, dh, elbow, ik, sew, solutions  # submodules the README names as k1207.<module>.<name>
from .arm import ArmState, SEWArm
from .dh import INCH, dh_table, link_transforms
from .elbow import ElbowGeometry
from .exceptions import (
    ElbowAngleUndefined,
    IncompleteSearch,
    K1207Error,
    ModelNotSupported,
    SelfMotionDiscontinuity,
    UnknownFrame,
)
from .ik import IKResult, SelfMotionSweep, SingularityReport
from .robot import K1207
from .sew import ConventionalSEW, ElbowTolerances, SEWGeometry, StereographicSEW
from .solutions import SelfMotionLoop
from .urdf import urdf_text, write_urdf

__all__ = [
    "INCH",
    "ArmState",
    "ConventionalSEW",
    "ElbowAngleUndefined",
    "ElbowGeometry",
    "ElbowTolerances",
    "IKResult",
    "IncompleteSearch",
    "K1207",
    "K1207Error",
    "ModelNotSupported",
    "SEWArm",
    "SEWGeometry",
    "SelfMotionLoop",
    "SelfMotionDiscontinuity",
    "SelfMotionSweep",
    "SingularityReport",
    "StereographicSEW",
    "UnknownFrame",
    "arms",
    "closed_form",
    "dh",
    "dh_table",
    "elbow",
    "ik",
    "link_transforms",
    "sew",
    "solutions",
    "urdf_text",
    "write_urdf",
]

__version__ = "0.1.0"
