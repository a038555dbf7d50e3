"""Table 1 of the paper and the modified (Craig) D-H link iteration, eq. (1).

This module is the single source of truth for the K-1207 geometry: the URDF, the Pinocchio
model, the closed forms and the tests all derive from :data:`TABLE1_INCHES`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._checks import index_in_range, joint_vector

__all__ = [
    "INCH",
    "TABLE1_INCHES",
    "twist_cos_sin",
    "DHRow",
    "dh_table",
    "interlink_transform",
    "link_transforms",
    "link_lengths_inches",
    "reference_jacobian",
]

INCH = 0.0254  # metres per inch, exact by definition

#: Link offsets and lengths as printed in Table 1, in inches.
_A_INCHES = {"a1": 4.850, "a2": -4.250, "a3": -3.125, "a4": 3.125, "a5": -1.937, "a6": 1.937}
_D_INCHES = {"d3": 21.5, "d5": 21.5}


@dataclass(frozen=True)
class DHRow:
    """One row i of Table 1: α_{i-1} in degrees, a_{i-1} and d_i in inches."""

    i: int
    alpha_deg: float
    a_name: str | None
    d_name: str | None

    def a_inches(self, zero_offset: bool = False) -> float:
        return 0.0 if self.a_name is None or zero_offset else _A_INCHES[self.a_name]

    def d_inches(self) -> float:
        return 0.0 if self.d_name is None else _D_INCHES[self.d_name]


#: Table 1 (modified D-H: α_{i-1}, a_{i-1}, d_i, θ_i), rows i = 1 … 7.
TABLE1_INCHES: tuple[DHRow, ...] = (
    DHRow(1, 0.0, None, None),
    DHRow(2, -90.0, "a1", None),
    DHRow(3, +90.0, "a2", "d3"),
    DHRow(4, -90.0, "a3", None),
    DHRow(5, +90.0, "a4", "d5"),
    DHRow(6, -90.0, "a5", None),
    DHRow(7, +90.0, "a6", None),
)


def link_lengths_inches(zero_offset: bool = False) -> dict[str, float]:
    """The named lengths a1 … a6, d3, d5 in inches (offsets zeroed for the zero-offset arm)."""
    lengths = {k: (0.0 if zero_offset else v) for k, v in _A_INCHES.items()}
    lengths.update(_D_INCHES)
    return lengths


def dh_table(zero_offset: bool = False) -> NDArray[np.float64]:
    """Table 1 in SI units: array (7, 3) of rows (α_{i-1} [rad], a_{i-1} [m], d_i [m]).

    ``zero_offset=True`` gives the zero-offset arm of the paper (a1 … a6 = 0).
    """
    return np.array(
        [(np.deg2rad(row.alpha_deg), row.a_inches(zero_offset) * INCH, row.d_inches() * INCH) for row in TABLE1_INCHES]
    )


def twist_cos_sin(alpha: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """cos and sin of twist angles, exact for multiples of 90° (every α of Table 1)."""
    quarter = alpha / (np.pi / 2)
    exact = np.isclose(quarter, np.round(quarter), atol=1e-12)
    k = np.round(quarter).astype(int) % 4
    cos = np.where(exact, np.array([1.0, 0.0, -1.0, 0.0])[k], np.cos(alpha))
    sin = np.where(exact, np.array([0.0, 1.0, 0.0, -1.0])[k], np.sin(alpha))
    return cos, sin


def interlink_transform(alpha: float, a: float, d: float, theta: ArrayLike) -> NDArray[np.float64]:
    """^{i-1}T_i of the modified D-H convention, for θ of any shape (…) → (…, 4, 4).

    This is the paper's matrix with its (1, 4) entry corrected from α_{i-1} to a_{i-1}:
    ^{i-1}T_i = Rot_x(α_{i-1}) · Trans_x(a_{i-1}) · Rot_z(θ_i) · Trans_z(d_i).
    """
    theta = np.asarray(theta, dtype=np.float64)
    ca, sa = (float(x) for x in twist_cos_sin(np.array(alpha)))
    ct, st = np.cos(theta), np.sin(theta)
    T = np.zeros(theta.shape + (4, 4))
    T[..., 0, 0] = ct
    T[..., 0, 1] = -st
    T[..., 0, 3] = a
    T[..., 1, 0] = st * ca
    T[..., 1, 1] = ct * ca
    T[..., 1, 2] = -sa
    T[..., 1, 3] = -sa * d
    T[..., 2, 0] = st * sa
    T[..., 2, 1] = ct * sa
    T[..., 2, 2] = ca
    T[..., 2, 3] = ca * d
    T[..., 3, 3] = 1.0
    return T


def link_transforms(q: ArrayLike, zero_offset: bool = False) -> NDArray[np.float64]:
    """Reference link iteration, eq. (1): ^0T_i = ^0T_{i-1} · ^{i-1}T_i for i = 1 … 7.

    Pure numpy, independent of Pinocchio. ``q`` has shape (7,) or (N, 7); the result has shape
    (8, 4, 4) or (N, 8, 4, 4) holding ^0T_0 (the identity) … ^0T_7.
    """
    q = joint_vector(q, batch=True)
    table = dh_table(zero_offset)
    out = np.empty(q.shape[:-1] + (8, 4, 4))
    out[..., 0, :, :] = np.eye(4)
    for i, (alpha, a, d) in enumerate(table, start=1):
        out[..., i, :, :] = out[..., i - 1, :, :] @ interlink_transform(alpha, a, d, q[..., i - 1])  # eq. 1
    return out


def reference_jacobian(q: ArrayLike, point: int = 7, frame: int = 0, zero_offset: bool = False) -> NDArray[np.float64]:
    """^rJ_a from eq. (7) on the reference iteration: column i = [ẑ_i; ẑ_i × (O_a − O_i)], rows [ω; v].

    ``point`` a and ``frame`` r are link indices 0 … 7. Shape (6, 7) or (N, 6, 7).
    """
    point, frame = index_in_range(point, 8, "point"), index_in_range(frame, 8, "frame")
    T = link_transforms(q, zero_offset)
    z = T[..., 1:, :3, 2]  # ẑ_1 … ẑ_7 in F_0, (…, 7, 3)
    origins = T[..., 1:, :3, 3]
    lever = T[..., point, None, :3, 3] - origins  # P_{a,i} = a − O_i (eq. 7)
    J = np.concatenate((z, np.cross(z, lever)), axis=-1)  # (…, 7, 6)
    J = np.swapaxes(J, -1, -2)
    R = np.swapaxes(T[..., frame, :3, :3], -1, -2)  # ^rR_0
    return np.concatenate((R @ J[..., :3, :], R @ J[..., 3:, :]), axis=-2)
