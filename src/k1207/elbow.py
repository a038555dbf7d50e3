"""The elbow angle ψ and its Jacobian J^ψ from points S, E, W and a vertical V̂ (eqs. 2–6, 17–20).

Pure geometry: nothing here knows Pinocchio or the K-1207, so any arm can use it. Every function
accepts leading batch axes: points (…, 3), point Jacobians (…, 3, n).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .exceptions import ElbowAngleUndefined

__all__ = [
    "ElbowGeometry",
    "ElbowTolerances",
    "elbow_geometry",
    "elbow_jacobian",
    "elbow_plane",
    "raise_for_margins",
    "raise_if_undefined",
]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class ElbowTolerances:
    """Below these margins ψ is reported undefined.

    ``collinear`` bounds ‖p‖ in metres (the distance of E from the line SW), and ‖w‖ (W = S leaves
    no line SW, reported as the vertical case since then ℓ = 0); ``vertical`` bounds
    ‖ŵ × V̂‖, the sine of the angle between SW and the vertical line. Rounding alone perturbs ψ by
    about 1e-16 m / ‖p‖ and 1e-16 / ‖ŵ × V̂‖ rad, and J^ψ grows like 1/‖p‖ and 1/‖ℓ‖.
    ``stereographic`` bounds ‖ŵ − ê_t‖ for the stereographic angle (:mod:`k1207.sew`), about the
    angle between SW and its singular direction ê_t; there J^ψ grows like 2/(‖w‖ ‖ŵ − ê_t‖).
    """

    collinear: float = 1e-9
    vertical: float = 1e-9
    stereographic: float = 1e-9

    def __post_init__(self) -> None:
        for name in ("collinear", "vertical", "stereographic"):
            value = getattr(self, name)
            number = isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)
            if not (number and np.isfinite(value) and value >= 0):
                raise ValueError(f"tolerance {name} must be a finite number >= 0, got {value!r}")


def _cross(a: Array, b: Array) -> Array:
    # np.cross is slow on small arrays; explicit components keep batches vectorised
    return np.stack(
        (
            a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
            a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
            a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0],
        ),
        axis=-1,
    )


def _dot(a: Array, b: Array) -> Array:
    return np.einsum("...i,...i->...", a, b)


def _unit(v: Array, norm: Array) -> Array:
    with np.errstate(invalid="ignore", divide="ignore"):
        return v / norm[..., None]


@dataclass(frozen=True)
class ElbowGeometry:
    """The vectors of section 2.2 and ψ, with leading batch axes (…).

    ``psi`` is NaN where :attr:`defined` is False; :attr:`p_norm` and :attr:`vertical_margin` are
    the margins to the two sets where ψ is undefined.
    """

    vertical: Array
    w: Array
    e: Array
    d: Array
    p: Array
    ell: Array
    w_hat: Array
    p_hat: Array
    ell_hat: Array
    psi: Array
    p_norm: Array
    vertical_margin: Array
    tolerances: ElbowTolerances

    @property
    def collinear(self) -> Array:
        """True where S, E, W are (within tolerance) collinear: p = 0, or W = S (‖w‖ = 0)."""
        tol = self.tolerances.collinear
        return (self.p_norm <= tol) | (np.linalg.norm(self.w, axis=-1) <= tol)

    @property
    def on_vertical(self) -> Array:
        """True where W is (within tolerance) on the vertical line through S: ℓ = 0."""
        return self.vertical_margin <= self.tolerances.vertical

    @property
    def defined(self) -> Array:
        return ~(self.collinear | self.on_vertical)


def elbow_plane(S: Array, E: Array, W: Array) -> tuple[Array, Array, Array, Array, Array, Array]:
    """w = W − S, e = E − S, ‖w‖, ŵ, d = ŵ(ŵᵀe) and p = (I − ŵŵᵀ)e (section 2.2), batched."""
    w = W - S
    e = E - S
    w_norm = np.linalg.norm(w, axis=-1)
    w_hat = _unit(w, w_norm)
    d = w_hat * _dot(w_hat, e)[..., None]  # projection of e onto w
    return w, e, w_norm, w_hat, d, e - d  # p = (I - ŵŵᵀ) e


def elbow_geometry(
    S: Array, E: Array, W: Array, vertical: Array, tolerances: ElbowTolerances = ElbowTolerances()
) -> ElbowGeometry:
    """w, e, d, p, ℓ, their unit vectors and ψ (eq. 6) from S, E, W (…, 3) and a unit V̂ (3,)."""
    w, e, w_norm, w_hat, d, p = elbow_plane(S, E, W)
    ell = _cross(_cross(w, np.broadcast_to(vertical, w.shape)), w)  # ℓ = (w × V̂) × w
    p_norm = np.linalg.norm(p, axis=-1)
    ell_norm = np.linalg.norm(ell, axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        vertical_margin = ell_norm / w_norm**2  # = ‖ŵ × V̂‖ since ‖ℓ‖ = ‖w‖² ‖ŵ × V̂‖
    vertical_margin = np.where(w_norm > tolerances.collinear, vertical_margin, 0.0)[()]  # W = S: ℓ = 0, no line SW
    psi = np.arctan2(_dot(w_hat, _cross(np.broadcast_to(vertical, p.shape), p)), _dot(vertical, p))  # eq. 6
    psi = _wrap_pi(psi)  # range (−π, π]
    geometry = ElbowGeometry(
        vertical=np.asarray(vertical, dtype=np.float64),
        w=w,
        e=e,
        d=d,
        p=p,
        ell=ell,
        w_hat=w_hat,
        p_hat=_unit(p, p_norm),
        ell_hat=_unit(ell, ell_norm),
        psi=psi,
        p_norm=p_norm,
        vertical_margin=vertical_margin,
        tolerances=tolerances,
    )
    object.__setattr__(geometry, "psi", _defined_only(geometry, psi))
    return geometry


def _wrap_pi(psi: Array) -> Array:
    """ψ in (−π, π]: atan2's −π reported as +π."""
    return np.where(psi == -np.pi, np.pi, psi)


def _defined_only(geometry: ElbowGeometry | Any, psi: Array) -> Array:
    """ψ with NaN where ``geometry`` says it is undefined; a scalar for one configuration."""
    return np.where(geometry.defined, psi, np.nan)[()]


def raise_if_undefined(geometry: ElbowGeometry) -> None:
    """Raise :class:`ElbowAngleUndefined` for an unbatched geometry where ψ is undefined."""
    w_norm = float(np.linalg.norm(geometry.w))
    raise_for_margins(float(geometry.p_norm), float(geometry.vertical_margin), w_norm, geometry.tolerances)


def raise_for_margins(p_norm: float, vertical_margin: float, w_norm: float, tol: ElbowTolerances) -> None:
    """Raise :class:`ElbowAngleUndefined` if ‖p‖, ‖w‖ or ‖ŵ × V̂‖ is at or below its tolerance."""
    collinear = p_norm <= tol.collinear or w_norm <= tol.collinear
    if vertical_margin <= tol.vertical:
        detail = "S, E, W are also collinear" if collinear else ""
        if w_norm <= tol.collinear:
            detail = f"W coincides with S: |w| = {w_norm:.3e} m"
        raise ElbowAngleUndefined("vertical", vertical_margin, tol.vertical, detail)
    if collinear:
        raise ElbowAngleUndefined("collinear", p_norm, tol.collinear)


def elbow_jacobian(
    geometry: ElbowGeometry, J_S: Array, J_E: Array, J_W: Array, reference_row: Array | None = None
) -> Array:
    """J^ψ (eq. 20) from the linear point Jacobians of S, E, W (…, 3, n) in the frame of the points.

    Eqs. 17–18 take S fixed (S = O_1 lies on joint 1's axis); for a general arm the shoulder may
    move, so ė = (J_E − J_S) θ̇ and ẇ = (J_W − J_S) θ̇. NaN where ψ is undefined.
    ``reference_row`` (…, 3) is −(ŵ × x̂)ᵀ ẋ / ‖x‖ per unit ẇ for another reference vector x
    (eq. 19a); by default x = ℓ, giving (V̂ᵀw / ‖ℓ‖)(ŵ × ℓ̂)ᵀ as in eq. 20.
    """
    g = geometry
    E_jac = J_E - J_S  # eq. 17 (relative to a possibly moving S)
    W_jac = J_W - J_S  # eq. 18
    w_norm = np.linalg.norm(g.w, axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        wxp = _cross(g.w_hat, g.p_hat) / g.p_norm[..., None]
        if reference_row is None:
            ell_norm = np.linalg.norm(g.ell, axis=-1)
            reference_row = _cross(g.w_hat, g.ell_hat) * (_dot(g.vertical, g.w) / ell_norm)[..., None]
        w_row = reference_row - wxp * (_dot(g.w_hat, g.e) / w_norm)[..., None]
    jac = np.einsum("...i,...ij->...j", wxp, E_jac) + np.einsum("...i,...ij->...j", w_row, W_jac)  # eq. 20
    return np.where(g.defined[..., None], jac, np.nan)
