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


def central_differences(f, q: np.ndarray, step: float, difference=np.subtract) -> np.ndarray:
    """(difference(f(q + h e_k), f(q − h e_k))) / 2h for every joint k, stacked on a new last axis.

    ``q`` is (…, n); ``difference`` lets angles be subtracted with wrapping.
    """
    columns = []
    for k in range(q.shape[-1]):
        dq = np.zeros(q.shape[-1])
        dq[k] = step
        columns.append(difference(f(q + dq), f(q - dq)) / (2 * step))
    return np.stack(columns, axis=-1)


def fd_twist(fk, q: np.ndarray, step: float, offset: np.ndarray | None = None) -> np.ndarray:
    """Central differences of the pose ``fk(q)`` (4, 4) as a Jacobian [ω; v] (6, n) in the base frame.

    v is the velocity of the point fixed to the moving frame at ``offset`` (in that frame's axes).
    """
    R = fk(q)[:3, :3]
    dT = central_differences(fk, q, step)  # (4, 4, n)
    W = np.einsum("ijk,lj->ilk", dT[:3, :3], R)  # ω̃ = Ṙ Rᵀ per column
    omega = np.stack((W[2, 1], W[0, 2], W[1, 0]))
    v = dT[:3, 3] if offset is None else np.einsum("ijk,j->ik", dT[:3, :3], offset) + dT[:3, 3]
    return np.concatenate((omega, v))


# -- optional extras: skip loudly locally, fail in CI ---------------------------------------------

PANDA_MISSING = "example-robot-data is not installed, so the Franka Panda tests cannot run: pip install 'k1207[panda]'"


def panda_available() -> bool:
    """True when example-robot-data (the ``panda`` extra) provides panda.urdf."""
    from k1207 import arms

    try:
        arms.panda_urdf_path()
    except (ModuleNotFoundError, FileNotFoundError):
        return False
    return True


def missing_extra(message: str) -> None:
    """Skip with ``message``; under CI (env CI set, where every extra is installed) fail instead."""
    import os

    import pytest

    if os.environ.get("CI"):
        pytest.fail(f"CI is set but {message}")
    pytest.skip(message)


def panda_marker():
    """skipif for the Panda tests: skip (reason :data:`PANDA_MISSING`) when the extra is missing, except in CI.

    Under CI the tests run regardless, so a missing extra fails them (with arms' install hint);
    ``test_panda_extra_is_installed`` says why in one line.
    """
    import os

    import pytest

    return pytest.mark.skipif(not panda_available() and not os.environ.get("CI"), reason=PANDA_MISSING)
