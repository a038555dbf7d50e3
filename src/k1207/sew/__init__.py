"""The SEW angle ψ: one protocol, one module per convention, one compiled formula.

* :mod:`k1207.sew.base`: the :class:`SEWAngle` protocol, :class:`ElbowTolerances`,
  :class:`SEWGeometry` (the vectors of section 2.2 and ψ).
* :mod:`k1207.sew.conventional`: the paper's angle (eq. 6), about a vertical V̂.
* :mod:`k1207.sew.stereographic`: Elias and Wen's stereographic angle.
* :mod:`k1207.sew._formula`: ψ, the margins and the rows of J^ψ (eq. 20) from S, E, W, compiled;
  the chain kernels inline it.

Adding a convention: a module here with its ``reference`` function and class, its code in
``_formula.geometry``'s switch, and its entry in :data:`CONVENTIONS`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._checks import unit_vector
from .base import ElbowTolerances, SEWAngle, SEWGeometry
from .conventional import ConventionalSEW
from .stereographic import StereographicSEW

__all__ = [
    "CONVENTIONS",
    "ConventionalSEW",
    "ElbowTolerances",
    "SEWAngle",
    "SEWGeometry",
    "StereographicSEW",
    "check_defined",
    "make_sew",
    "packed",
    "psi_jacobian",
    "sew_geometry",
]

#: name → convention class; the CLI's ``--sew`` choices.
CONVENTIONS: dict[str, type] = {"conventional": ConventionalSEW, "stereographic": StereographicSEW}


def make_sew(sew: str | SEWAngle, vertical: ArrayLike = (0.0, 0.0, 1.0)) -> SEWAngle:
    """The SEW angle for ``sew``: a name from :data:`CONVENTIONS` or an instance.

    ``"conventional"`` is about ``vertical``; ``"stereographic"`` puts the singular half-line
    along −``vertical`` and takes as reference the base −x axis made perpendicular to it (−y if
    ``vertical`` is along x).
    """
    if isinstance(sew, SEWAngle) and not isinstance(sew, str):
        return sew
    if sew == "conventional":
        return ConventionalSEW(vertical)
    if sew == "stereographic":
        t = 0.0 - unit_vector(vertical, "vertical")  # 0.0 − avoids printing −0.0
        r = _perpendicular(np.array([-1.0, 0.0, 0.0]), t)
        if np.linalg.norm(r) < 1e-6:
            r = _perpendicular(np.array([0.0, -1.0, 0.0]), t)
        return StereographicSEW(t, r)
    names = ", ".join(repr(n) for n in CONVENTIONS)
    raise ValueError(f"sew must be one of {names} or a SEW angle instance (k1207.sew), got {sew!r}")


def _perpendicular(v: NDArray[np.float64], to: NDArray[np.float64]) -> NDArray[np.float64]:
    return v - to * float(v @ to)


def packed(sew: SEWAngle, tolerances: ElbowTolerances) -> NDArray[np.float64]:
    """The kernels' parameter vector of ``sew`` with the tolerances filled in."""
    from .base import P_TOL_COLLINEAR, P_TOL_MARGIN

    out = sew.packed.copy()
    out[P_TOL_COLLINEAR] = tolerances.collinear
    out[P_TOL_MARGIN] = sew.margin_tolerance(tolerances)
    return out


def sew_geometry(sew: SEWAngle, S: ArrayLike, E: ArrayLike, W: ArrayLike, tolerances: ElbowTolerances) -> SEWGeometry:
    """The geometry of ψ from points S, E, W, each (3,) or (N, 3), in the frame of V̂ (compiled formula)."""
    from ..kernels import load
    from ._formula import geometry_rows
    from .base import G_SIZE

    load()  # compiled once per process (or read from numba's cache), with the cache's fallbacks
    P = np.ascontiguousarray(np.stack(np.broadcast_arrays(*(np.asarray(X, np.float64) for X in (S, E, W))), axis=-2))
    if P.shape[-1] != 3:
        raise ValueError(f"S, E, W must be 3-vectors (metres), got shape {P.shape[:-2] + P.shape[-1:]}")
    rows = P.reshape(-1, 3, 3)
    G = np.empty((len(rows), G_SIZE))
    geometry_rows(rows, packed(sew, tolerances), G)
    return SEWGeometry.from_rows(sew, G.reshape(P.shape[:-2] + (G_SIZE,)), tolerances)


def psi_jacobian(geometry: SEWGeometry, J_S: ArrayLike, J_E: ArrayLike, J_W: ArrayLike) -> NDArray[np.float64]:
    """J^ψ (eq. 20) from a geometry and the linear point Jacobians of S, E, W (…, 3, n); NaN where undefined."""
    from ..kernels import load
    from ._formula import psi_jacobian_rows
    from .base import G_SIZE

    load()
    J = np.stack(np.broadcast_arrays(*(np.asarray(X, np.float64) for X in (J_S, J_E, J_W))), axis=-3)
    lead, n = geometry.rows.shape[:-1], J.shape[-1]
    out = np.empty((*lead, n))
    psi_jacobian_rows(
        np.array(geometry.rows.reshape(-1, G_SIZE), order="C"),
        np.array(np.broadcast_to(J, (*lead, 3, 3, n)).reshape(-1, 3, 3, n), order="C"),
        out.reshape(-1, n),
    )
    return out


def check_defined(geometry: Any) -> None:
    """Raise :class:`~k1207.ElbowAngleUndefined` for an unbatched geometry where ψ is undefined."""
    geometry.raise_if_undefined()
