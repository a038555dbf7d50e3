"""Deprecated home of the conventional elbow angle's geometry; use :mod:`k1207.sew`.

Kept so that ``k1207.elbow.elbow_geometry`` and friends keep working: each is a thin call into
k1207.sew's one compiled formula (eqs. 2–6, 17–20), for points S, E, W (…, 3).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .sew import ConventionalSEW, SEWGeometry, psi_jacobian, sew_geometry
from .sew.base import ElbowTolerances

__all__ = ["ElbowGeometry", "ElbowTolerances", "elbow_geometry", "elbow_jacobian", "raise_if_undefined"]

ElbowGeometry = SEWGeometry
Array = NDArray[np.float64]


def elbow_geometry(
    S: ArrayLike, E: ArrayLike, W: ArrayLike, vertical: ArrayLike, tolerances: ElbowTolerances = ElbowTolerances()
) -> SEWGeometry:
    """w, e, d, p, ℓ, their unit vectors and ψ (eq. 6) from S, E, W (…, 3) and V̂ (3,)."""
    return sew_geometry(ConventionalSEW(vertical), S, E, W, tolerances)


def elbow_jacobian(geometry: SEWGeometry, J_S: ArrayLike, J_E: ArrayLike, J_W: ArrayLike) -> Array:
    """J^ψ (eq. 20) from the linear point Jacobians of S, E, W (…, 3, n); NaN where ψ is undefined."""
    return psi_jacobian(geometry, J_S, J_E, J_W)


def raise_if_undefined(geometry: SEWGeometry) -> None:
    """Raise :class:`~k1207.ElbowAngleUndefined` for an unbatched geometry where ψ is undefined."""
    geometry.raise_if_undefined()
