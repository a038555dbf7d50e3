"""Jacobian row order and re-expression: the one place Pinocchio's [v; ω] meets the paper's [ω; v]."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["express", "jacobian_from_state", "omega_v"]

Array = NDArray[np.float64]


def omega_v(J_pinocchio: Array) -> Array:
    """Pinocchio's [v; ω] rows reordered to the paper's [ω; v] (eq. 7)."""
    return np.concatenate((J_pinocchio[..., 3:, :], J_pinocchio[..., :3, :]), axis=-2)


def express(J: Array, offset: Array | None, R: Array | None) -> Array:
    """The one frame re-expression of a Jacobian [ω; v] (…, 6, n), in numpy.

    ``offset`` (…, 3) = a − b moves the velocity point from b to a (eq. 8: v_a = v_b + ω × (a − b));
    ``R`` (…, 3, 3) = ^rR_0 then represents both blocks in frame r. Either may be None.
    """
    out = np.array(J, dtype=np.float64, copy=True)
    if offset is not None:
        omega = out[..., :3, :]
        out[..., 3:, :] += np.cross(omega, offset[..., :, None], axisa=-2, axisb=-2, axisc=-2)
    if R is not None:
        out[..., :3, :] = R @ out[..., :3, :]
        out[..., 3:, :] = R @ out[..., 3:, :]
    return out


def jacobian_from_state(frames: Array, end_effector: Array, J0: Array, point: int, frame: int) -> Array:
    """^rJ_a from evaluated link frames (…, F, 4, 4), ^0T_ee and ^0J_ee at O_ee [ω; v].

    ``point`` a is a link index (−1: the end effector itself), ``frame`` r a link index (−1: the world).
    """
    offset = None if point < 0 else frames[..., point, :3, 3] - end_effector[..., :3, 3]
    R = None if frame < 0 else np.swapaxes(frames[..., frame, :3, :3], -1, -2)  # ^rR_0
    return express(J0, offset, R)
