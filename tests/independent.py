"""Quantities recomputed in the tests, independently of the code under test.

Poses come from the reference D-H iteration :func:`k1207.dh.link_transforms` (pure numpy, eq. 1),
never from Pinocchio or the compiled kernels; ψ is eq. 6 written out here; residuals are those
IK and self-motion promise: position [m], orientation [rad] (angle of R_t Rᵀ), ψ [rad].
"""

from __future__ import annotations

import numpy as np

from k1207.dh import link_transforms

UP = np.array([0.0, 0.0, 1.0])


def wrap(angle: np.ndarray | float) -> np.ndarray:
    """Angle differences mapped to (−π, π] (through the unit circle, not the code's own wrap)."""
    return np.angle(np.exp(1j * np.asarray(angle, dtype=float)))


def psi_eq6(T: np.ndarray, vertical: np.ndarray = UP) -> np.ndarray:
    """ψ (eq. 6) from link frames (…, 8, 4, 4) with S = O_1, E = O_4, W = O_7."""
    S, E, W = T[..., 1, :3, 3], T[..., 4, :3, 3], T[..., 7, :3, 3]
    w, e = W - S, E - S
    w_hat = w / np.linalg.norm(w, axis=-1, keepdims=True)
    p = e - w_hat * np.sum(w_hat * e, axis=-1, keepdims=True)
    V = np.broadcast_to(np.asarray(vertical, dtype=float), p.shape)
    return np.arctan2(np.sum(w_hat * np.cross(V, p), axis=-1), np.sum(V * p, axis=-1))


def rotation_angle(Ra: np.ndarray, Rb: np.ndarray) -> np.ndarray:
    """Angle of Ra Rbᵀ from the chord ‖Ra − Rb‖_F = 2√2 sin(θ/2) (accurate near 0, no log map)."""
    chord = np.linalg.norm(Ra - Rb, axis=(-2, -1)) / (2 * np.sqrt(2))
    return 2 * np.arcsin(np.minimum(1.0, chord))


def residuals(
    q: np.ndarray, target: np.ndarray, psi: float | np.ndarray, zero_offset: bool = False, vertical: np.ndarray = UP
) -> np.ndarray:
    """(position [m], orientation [rad], |ψ − psi| [rad]) of q (…, 7) against (target 0T7, psi), (…, 3)."""
    T = link_transforms(q, zero_offset)
    pos = np.linalg.norm(T[..., 7, :3, 3] - target[..., :3, 3], axis=-1)
    ori = rotation_angle(T[..., 7, :3, :3], target[..., :3, :3])
    dpsi = np.abs(wrap(psi_eq6(T, vertical) - psi))
    return np.stack(np.broadcast_arrays(pos, ori, dpsi), axis=-1)
