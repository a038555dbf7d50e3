"""URDF of a modified D-H chain: link frame ``link_i`` is exactly the D-H frame F_i.

Visual geometry is made of primitives (a housing along every joint axis z_i and a cylinder along
every nonzero offset a_i and d_i), and the inertials are *estimates* computed from that same
geometry at :data:`DENSITY`, not manufacturer data; consumers such as MuJoCo refuse massless
bodies.
"""

from __future__ import annotations

import functools
import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from .dh import dh_table, twist_cos_sin

__all__ = ["DENSITY", "JOINT_LIMIT", "JOINT_NAMES", "joint_range", "urdf_text", "write_urdf"]

DENSITY = 2700.0  # kg/m^3, solid aluminium: primitives are treated as solid
JOINT_LIMIT = np.pi  # rad, ± about every axis: one turn, no clipping inside the kinematics
EFFORT_LIMIT = 100.0  # N·m, placeholder required by the URDF schema
VELOCITY_LIMIT = 1.0  # rad/s, placeholder required by the URDF schema

LINK_RADIUS = 0.035  # m
HOUSING_RADIUS = 0.05  # m
HOUSING_LENGTH = 0.11  # m
BASE_RADIUS, BASE_HEIGHT = 0.09, 0.25  # m
FLANGE_RADIUS, FLANGE_LENGTH = 0.04, 0.06  # m

_COLOURS = {"housing": (0.95, 0.55, 0.1, 1.0), "link": (0.75, 0.77, 0.8, 1.0), "base": (0.3, 0.3, 0.33, 1.0)}


@dataclass(frozen=True)
class _Cylinder:
    """A solid cylinder in a link frame: centre, axis direction as roll about x, radius, length."""

    centre: tuple[float, float, float]
    rpy: tuple[float, float, float]
    radius: float
    length: float
    material: str

    def rotation(self) -> NDArray[np.float64]:
        roll, pitch, _ = self.rpy
        cr, sr = np.cos(roll), np.sin(roll)
        cp, sp = np.cos(pitch), np.sin(pitch)
        rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
        ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
        return ry @ rx  # URDF rpy = Rz(yaw) Ry(pitch) Rx(roll), yaw is always 0 here

    def mass(self) -> float:
        return DENSITY * np.pi * self.radius**2 * self.length

    def inertia_about_centre(self) -> NDArray[np.float64]:
        m, r, h = self.mass(), self.radius, self.length
        local = np.diag([m * (3 * r**2 + h**2) / 12, m * (3 * r**2 + h**2) / 12, m * r**2 / 2])
        R = self.rotation()
        return R @ local @ R.T


def _link_geometry(i: int, table: NDArray[np.float64]) -> list[_Cylinder]:
    """Primitives of link i in F_i: housing of joint i, then the offset a_i and the length d_{i+1}."""
    parts: list[_Cylinder] = []
    if i == 0:
        parts.append(_Cylinder((0.0, 0.0, -BASE_HEIGHT / 2), (0.0, 0.0, 0.0), BASE_RADIUS, BASE_HEIGHT, "base"))
    else:
        parts.append(_Cylinder((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), HOUSING_RADIUS, HOUSING_LENGTH, "housing"))
    if i == 7:
        centre = (0.0, 0.0, HOUSING_LENGTH / 2 + FLANGE_LENGTH / 2)
        parts.append(_Cylinder(centre, (0.0, 0.0, 0.0), FLANGE_RADIUS, FLANGE_LENGTH, "link"))
        return parts
    alpha, a, d = table[i]  # row i+1 holds α_i, a_i, d_{i+1}: the geometry carried by link i
    if a != 0.0:
        parts.append(_Cylinder((a / 2, 0.0, 0.0), (0.0, np.pi / 2, 0.0), LINK_RADIUS, abs(a), "link"))
    if d != 0.0:
        ca, sa = (float(x) for x in twist_cos_sin(np.array(alpha)))
        centre = (a, -sa * d / 2, ca * d / 2)  # from (a_i, 0, 0) along z_{i+1} to O_{i+1}
        parts.append(_Cylinder(centre, (float(alpha), 0.0, 0.0), LINK_RADIUS, abs(d), "link"))
    return parts


def _fmt(values: tuple[float, ...] | NDArray[np.float64]) -> str:
    return " ".join(repr(float(v) + 0.0) for v in values)  # + 0.0 turns -0.0 into 0.0


def _add_inertial(link: ET.Element, parts: list[_Cylinder]) -> None:
    masses = np.array([p.mass() for p in parts])
    centres = np.array([p.centre for p in parts])
    mass = float(masses.sum())
    com = masses @ centres / mass
    inertia = np.zeros((3, 3))
    for part, m, c in zip(parts, masses, centres, strict=True):
        r = c - com
        inertia += part.inertia_about_centre() + m * (r @ r * np.eye(3) - np.outer(r, r))  # parallel axis
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "origin", xyz=_fmt(np.round(com, 12)), rpy="0 0 0")
    ET.SubElement(inertial, "mass", value=repr(round(mass, 9)))
    names = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    entries = (inertia[0, 0], inertia[0, 1], inertia[0, 2], inertia[1, 1], inertia[1, 2], inertia[2, 2])
    values = {n: repr(round(float(v), 12) + 0.0) for n, v in zip(names, entries, strict=True)}
    ET.SubElement(inertial, "inertia", values)


def _add_visual(link: ET.Element, part: _Cylinder) -> None:
    visual = ET.SubElement(link, "visual")
    ET.SubElement(visual, "origin", xyz=_fmt(part.centre), rpy=_fmt(part.rpy))
    geometry = ET.SubElement(visual, "geometry")
    ET.SubElement(geometry, "cylinder", radius=repr(part.radius), length=repr(float(part.length)))
    ET.SubElement(visual, "material", name=part.material)


def urdf_text(zero_offset: bool = False, limits: Mapping[str, tuple[float, float]] | None = None) -> str:
    """URDF of the K-1207 (or its zero-offset arm) generated from Table 1, as a string.

    ``limits``: joint ranges (rad) by joint name, e.g. ``{"joint_2": (-1.5, 1.5)}``; the joints not
    named keep the placeholder ±π (the paper gives no limits).
    """
    return _urdf_text(bool(zero_offset), _limit_items(limits))


JOINT_NAMES = tuple(f"joint_{i}" for i in range(1, 8))


def joint_range(name: str, bounds: object) -> tuple[float, float]:
    """(lower, upper) of a range for joint ``name``, checked: a known joint, finite, lower ≤ upper (rad)."""
    if name not in JOINT_NAMES:
        raise ValueError(f"unknown joint {name!r}; the joints are {', '.join(JOINT_NAMES)}")
    try:
        lower, upper = (float(b) for b in bounds)  # type: ignore[attr-defined]
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected (lower, upper) in rad, got {bounds!r}") from None
    if not (math.isfinite(lower) and math.isfinite(upper) and lower <= upper):
        raise ValueError(f"{name}: expected finite lower <= upper (rad), got ({lower!r}, {upper!r})")
    return lower, upper


def _limit_items(limits: Mapping[str, tuple[float, float]] | None) -> tuple[tuple[str, float, float], ...]:
    """The checked limits as sorted (name, lower, upper) items (hashable, for the cache)."""
    if limits is None:
        return ()
    if not isinstance(limits, Mapping):
        raise ValueError(f"limits must map joint names to (lower, upper) in rad, got {type(limits).__name__}")
    try:
        return tuple(sorted((name, *joint_range(name, bounds)) for name, bounds in limits.items()))
    except ValueError as exc:
        raise ValueError(f"limits: {exc}") from None


@functools.lru_cache(maxsize=8)
def _urdf_text(zero_offset: bool, limits: tuple[tuple[str, float, float], ...] = ()) -> str:
    """The generator behind :func:`urdf_text`, once per (arm, limits) (every ``K1207()`` builds its model from it)."""
    ranges = {name: (lower, upper) for name, lower, upper in limits}
    # an XML comment may not hold "--": the options are named, not spelled
    options = " and the limit options " + " ".join(f"{n}={lo!r},{hi!r}" for n, (lo, hi) in ranges.items())
    regenerate = "Do not edit: regenerate with 'k1207 urdf'" + (options if ranges else "") + ". "
    if not ranges:
        limit_note = "Joint limits of +-pi and the effort/velocity limits are placeholders: the paper gives none. "
    else:
        rest = "" if len(ranges) == len(JOINT_NAMES) else "; +-pi placeholders elsewhere"
        limit_note = (
            f"Joint limits set for {', '.join(ranges)}{rest}; the effort/velocity limits are placeholders: "
            "the paper gives none. "
        )
    table = dh_table(zero_offset)
    name = "k1207_zero_offset" if zero_offset else "k1207"
    robot = ET.Element("robot", name=name)
    robot.append(
        ET.Comment(
            " Generated by k1207 from Table 1 of Kreutz-Delgado, Long, Seraji, 'Kinematic functions for "
            "the 7 DOF Robotics Research arm'. Link frame link_i is the modified (Craig) D-H frame F_i. "
            f"Inertials are ESTIMATES from the primitive visual geometry at a density of {DENSITY:g} kg/m^3, "
            "not manufacturer data. " + limit_note + regenerate
        )
    )
    mujoco = ET.SubElement(robot, "mujoco")  # MuJoCo's URDF extension; other consumers ignore it
    ET.SubElement(mujoco, "compiler", discardvisual="false", fusestatic="false", balanceinertia="true")
    for material, rgba in _COLOURS.items():
        ET.SubElement(ET.SubElement(robot, "material", name=material), "color", rgba=_fmt(rgba))
    for i in range(8):
        link = ET.SubElement(robot, "link", name=f"link_{i}")
        parts = _link_geometry(i, table)
        _add_inertial(link, parts)
        for part in parts:
            _add_visual(link, part)
    for i, (alpha, a, d) in enumerate(table, start=1):
        ca, sa = (float(x) for x in twist_cos_sin(np.array(alpha)))
        joint = ET.SubElement(robot, "joint", name=f"joint_{i}", type="revolute")
        # Rot_x(α) Trans_x(a) Rot_z(θ) Trans_z(d) = Trans(a, -sα d, cα d) Rot_x(α) Rot_z(θ)
        ET.SubElement(joint, "origin", xyz=_fmt((a, -sa * d + 0.0, ca * d)), rpy=_fmt((alpha, 0.0, 0.0)))
        ET.SubElement(joint, "parent", link=f"link_{i - 1}")
        ET.SubElement(joint, "child", link=f"link_{i}")
        ET.SubElement(joint, "axis", xyz="0 0 1")
        ET.SubElement(
            joint,
            "limit",
            lower=repr(ranges.get(f"joint_{i}", (-JOINT_LIMIT, JOINT_LIMIT))[0]),
            upper=repr(ranges.get(f"joint_{i}", (-JOINT_LIMIT, JOINT_LIMIT))[1]),
            effort=repr(EFFORT_LIMIT),
            velocity=repr(VELOCITY_LIMIT),
        )
    ET.indent(robot, space="  ")
    return '<?xml version="1.0" encoding="utf-8"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"


def write_urdf(
    path: str | Path, zero_offset: bool = False, limits: Mapping[str, tuple[float, float]] | None = None
) -> Path:
    """Write :func:`urdf_text` (with its ``limits``) to ``path`` and return the path."""
    path = Path(path)
    path.write_text(urdf_text(zero_offset, limits), encoding="utf-8")
    return path
