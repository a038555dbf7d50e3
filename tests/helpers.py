"""Shared by the ψ tests: angle wrapping and the finite-difference setup for ψ and J^ψ.

Central differences of ψ with step FD_STEP = 3e-6 rad, on configurations whose margins ‖p‖,
‖w‖·‖ŵ × V̂‖ and ‖w‖ are all ≥ FD_MARGIN = 0.05 m (about 1/20 of the 1.1 m reach L):
truncation h²/6 · |ψ'''| with |ψ'''| ≲ (L/m)³ ≈ 1e4 gives ≲ 2e-8; rounding in ψ of about
1e-16 · L/m ≈ 2e-15 rad gives ≈ 1e-9 after division by 2h. Both are below FD_REL = 1e-7 relative
to ‖J^ψ‖ (≳ 1 there). Measured worst on 1000 configurations: about 2e-9.
"""

from __future__ import annotations

import numpy as np

from k1207 import K1207

FD_STEP = 3e-6
FD_REL = 1e-7
FD_MARGIN = 0.05  # m (and m for the sine margin times ‖w‖)
VERTICALS = {"+z": (0.0, 0.0, 1.0), "+x": (1.0, 0.0, 0.0)}


def wrap(angle: np.ndarray) -> np.ndarray:
    """Angle differences mapped to (−π, π]."""
    return np.angle(np.exp(1j * np.asarray(angle)))


def clear_for_fd(arm: K1207, q: np.ndarray) -> np.ndarray:
    """Mask of configurations at least FD_MARGIN from every set where ψ or its derivatives blow up.

    J^ψ grows like 1/‖p‖ and 1/‖ℓ‖ with ‖ℓ‖ = ‖w‖² ‖ŵ × V̂‖, so besides the two margins of
    :meth:`SEWArm.margins` the distance ‖w‖ of W from S matters too.
    """
    g = arm.state(q).elbow
    w_norm = np.linalg.norm(g.w, axis=-1)
    return (g.p_norm > FD_MARGIN) & (g.vertical_margin * w_norm > FD_MARGIN) & (w_norm > FD_MARGIN)
