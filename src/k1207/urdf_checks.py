"""Checks of a URDF before Pinocchio parses it: what its parser accepts but our kinematics cannot.

A zero joint axis (Pinocchio builds a joint that does not rotate rigidly), a lower limit above the
upper one, or a chain deep enough to exhaust the parser's recursion (it crashes the interpreter)
are refused here with a ``ValueError`` that names the joint.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

__all__ = ["MAX_JOINTS", "check_urdf"]

MAX_JOINTS = 1000  # Pinocchio's parser recurses once per link; thousands of links overflow its stack
_MOVING = ("revolute", "continuous", "prismatic")


def _floats(text: str | None, joint: str, what: str, count: int) -> list[float]:
    try:
        values = [float(v) for v in (text or "").split()]
    except ValueError:
        values = []
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise ValueError(f"joint {joint!r}: {what} must be {count} finite numbers, got {text!r}")
    return values


def check_urdf(text: str, source: str = "URDF") -> None:
    """Raise ``ValueError`` unless ``text`` is a URDF whose joints have nonzero axes and ordered limits."""
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ValueError(f"{source} is not valid XML: {exc}") from exc
    if root.tag != "robot":
        raise ValueError(f"{source} is not a URDF: its root element is <{root.tag}>, expected <robot>")
    joints = root.findall("joint")
    if len(joints) > MAX_JOINTS:
        raise ValueError(f"{source} has {len(joints)} joints; at most {MAX_JOINTS} are accepted (a 7-DOF arm needs 7)")
    for joint in joints:
        name = joint.get("name", "?")
        kind = joint.get("type", "")
        if kind not in _MOVING:
            continue
        axis = joint.find("axis")
        if axis is not None:
            xyz = _floats(axis.get("xyz"), name, "<axis xyz>", 3)
            if math.sqrt(sum(v * v for v in xyz)) < 1e-9:
                raise ValueError(f'joint {name!r} has a zero axis <axis xyz="{axis.get("xyz")}">: give a unit vector')
        limit = joint.find("limit")
        if limit is not None and kind != "continuous":
            lower = float(limit.get("lower", "0"))
            upper = float(limit.get("upper", "0"))
            if lower > upper:
                raise ValueError(f"joint {name!r} has lower limit {lower} above its upper limit {upper}")
