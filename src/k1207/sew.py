"""SEW-angle conventions: the paper's conventional elbow angle and the stereographic SEW angle.

Both measure ψ the same way: the angle, right-handed about ŵ = (W − S)/‖W − S‖, from a reference
vector x ⊥ ŵ to p = (I − ŵŵᵀ)(E − S), the direction from the line SW to the elbow. They differ
only in the reference vector x(ŵ):

* conventional (Kreutz-Delgado, Long and Seraji, eqs. 2–6): x = ℓ = (w × V̂) × w, the direction
  in the vertical plane through SW. Undefined on the whole vertical line through S (ŵ = ±V̂).
* stereographic (Elias and Wen, "Redundancy parameterization and inverse kinematics of 7-DOF
  revolute manipulators", arXiv 2307.13122): x = ((ŵ − ê_t) × ê_r) × ŵ with a singular direction
  ê_t and a reference direction ê_r ⊥ ê_t. ‖x‖ = 1 − ê_tᵀŵ, so it is undefined only for ŵ = ê_t:
  the half-line from S along ê_t. At ŵ = −ê_t the reference is ê_r itself.

Pure geometry, batched like :mod:`k1207.elbow`: points (…, 3), point Jacobians (…, 3, n).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._checks import unit_vector
from .elbow import (
    ElbowGeometry,
    ElbowTolerances,
    _cross,
    _defined_only,
    _dot,
    _unit,
    _wrap_pi,
    elbow_geometry,
    elbow_jacobian,
    elbow_plane,
    raise_if_undefined,
)
from .exceptions import ElbowAngleUndefined

__all__ = [
    "ConventionalSEW",
    "SEWAngle",
    "StereographicGeometry",
    "StereographicSEW",
    "check_defined",
    "make_sew",
    "stereographic_geometry",
    "stereographic_jacobian",
]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class StereographicGeometry:
    """w, e, p, the reference vector x, their unit vectors and the stereographic ψ, batched (…).

    ``psi`` is NaN where :attr:`defined` is False. ``singular_margin`` is ‖ŵ − ê_t‖ (≈ the angle
    between SW and the singular direction); ``p_norm`` is ‖p‖ in metres.
    """

    singular_direction: Array
    reference_direction: Array
    w: Array
    e: Array
    d: Array
    p: Array
    x: Array
    w_hat: Array
    p_hat: Array
    x_hat: Array
    psi: Array
    p_norm: Array
    singular_margin: Array
    tolerances: ElbowTolerances

    collinear = ElbowGeometry.collinear  # p_norm ≤ tolerances.collinear

    @property
    def on_singular_half_line(self) -> Array:
        """True where SW points (within tolerance) along the singular direction ê_t."""
        return self.singular_margin <= self.tolerances.stereographic

    @property
    def defined(self) -> Array:
        return ~(self.collinear | self.on_singular_half_line)

    # The names of ElbowGeometry, so code drawing the conventional reference (ℓ̂, the plane through
    # SW containing V̂, "up") draws the stereographic one: x̂, the plane spanned by ŵ and x̂, −ê_t.
    @property
    def ell(self) -> Array:
        return self.x

    @property
    def ell_hat(self) -> Array:
        return self.x_hat

    @property
    def on_vertical(self) -> Array:
        return self.on_singular_half_line

    @property
    def vertical(self) -> Array:
        return 0.0 - self.singular_direction


def stereographic_geometry(
    S: Array,
    E: Array,
    W: Array,
    singular_direction: Array,
    reference_direction: Array,
    tolerances: ElbowTolerances = ElbowTolerances(),
) -> StereographicGeometry:
    """The stereographic ψ from S, E, W (…, 3), unit ê_t and unit ê_r ⊥ ê_t (3,)."""
    t, r = np.asarray(singular_direction, np.float64), np.asarray(reference_direction, np.float64)
    w, e, _, w_hat, d, p = elbow_plane(S, E, W)
    with np.errstate(invalid="ignore"):  # W = S: ŵ is NaN, reported undefined below
        x = _cross(_cross(w_hat - t, np.broadcast_to(r, w.shape)), w_hat)  # k_x = ((ŵ − ê_t) × ê_r) × ŵ
        x_norm = np.linalg.norm(x, axis=-1)  # = 1 − ê_tᵀŵ
        x_hat = _unit(x, x_norm)
        psi = np.arctan2(_dot(w_hat, _cross(x_hat, p)), _dot(x_hat, p))  # as eq. 3 with ℓ → x
    p_norm = np.linalg.norm(p, axis=-1)
    singular_margin = np.linalg.norm(w_hat - t, axis=-1)
    singular_margin = np.where(np.isfinite(singular_margin), singular_margin, 0.0)[()]  # W = S: no direction
    psi = _wrap_pi(psi)  # range (−π, π]
    geometry = StereographicGeometry(
        singular_direction=t,
        reference_direction=r,
        w=w,
        e=e,
        d=d,
        p=p,
        x=x,
        w_hat=w_hat,
        p_hat=_unit(p, p_norm),
        x_hat=x_hat,
        psi=psi,
        p_norm=p_norm,
        singular_margin=singular_margin,
        tolerances=tolerances,
    )
    object.__setattr__(geometry, "psi", _defined_only(geometry, psi))
    return geometry


def stereographic_jacobian(geometry: StereographicGeometry, J_S: Array, J_E: Array, J_W: Array) -> Array:
    """J^ψ of the stereographic angle from the linear point Jacobians of S, E, W (…, 3, n).

    eq. 19a with x in place of ℓ; −(ŵ × x̂)ᵀẋ/‖x‖ = [(ŵᵀ(ê_t × ê_r)) x̂ + (ŵᵀê_r)(ŵ × x̂)]ᵀ ẇ / (‖w‖ ‖x‖)
    (derived in the README, "Bring your own arm"). NaN where ψ is undefined.
    """
    g = geometry
    t, r = g.singular_direction, g.reference_direction
    scale = np.linalg.norm(g.w, axis=-1) * np.linalg.norm(g.x, axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        along_x = g.x_hat * _dot(g.w_hat, np.cross(t, r))[..., None]
        along_y = _cross(g.w_hat, g.x_hat) * _dot(g.w_hat, r)[..., None]
        row = (along_x + along_y) / scale[..., None]
    return elbow_jacobian(g, J_S, J_E, J_W, reference_row=row)  # type: ignore[arg-type]


def _perpendicular(v: Array, to: Array) -> Array:
    return v - to * float(v @ to)


@dataclass(frozen=True)
class ConventionalSEW:
    """The paper's elbow angle (eq. 6): reference plane = the vertical plane through SW."""

    vertical: Array

    name = "conventional"

    def __init__(self, vertical: ArrayLike = (0.0, 0.0, 1.0)) -> None:
        object.__setattr__(self, "vertical", unit_vector(vertical, "vertical"))

    def geometry(self, S: Array, E: Array, W: Array, tolerances: ElbowTolerances) -> ElbowGeometry:
        return elbow_geometry(S, E, W, self.vertical, tolerances)

    def jacobian(self, geometry: ElbowGeometry, J_S: Array, J_E: Array, J_W: Array) -> Array:
        return elbow_jacobian(geometry, J_S, J_E, J_W)

    def raise_if_undefined(self, geometry: ElbowGeometry) -> None:
        raise_if_undefined(geometry)

    def margins(self, geometry: ElbowGeometry) -> dict[str, Any]:
        return {
            "p_norm": geometry.p_norm,
            "vertical_margin": geometry.vertical_margin,
            "w_norm": _norm(geometry.w),
            "defined": geometry.defined,
        }

    def __repr__(self) -> str:
        return f"ConventionalSEW(vertical={tuple(self.vertical.tolist())})"


@dataclass(frozen=True)
class StereographicSEW:
    """Elias and Wen's stereographic SEW angle: singular only for SW along ``singular_direction``.

    Args:
        singular_direction: ê_t (their e_t), the direction from S along which ψ is undefined; point
            it out of the workspace (default straight down).
        reference_direction: ê_r (their e_r), perpendicular to ê_t: the reference of ψ when SW points
            along −ê_t. The default −x makes ψ equal the conventional angle (V̂ = −ê_t) whenever SW
            lies in the half-plane spanned by +z and +x (an arm reaching forward along +x).
    """

    singular_direction: Array
    reference_direction: Array

    name = "stereographic"

    def __init__(
        self, singular_direction: ArrayLike = (0.0, 0.0, -1.0), reference_direction: ArrayLike = (-1.0, 0.0, 0.0)
    ) -> None:
        t = unit_vector(singular_direction, "singular_direction")
        r = unit_vector(reference_direction, "reference_direction")
        if abs(float(t @ r)) > 1e-9:
            raise ValueError(
                f"reference_direction must be perpendicular to singular_direction; their unit vectors have "
                f"dot product {float(t @ r):.3g} (project it out, e.g. r - (r·t) t)"
            )
        object.__setattr__(self, "singular_direction", t)
        object.__setattr__(self, "reference_direction", r)

    def geometry(self, S: Array, E: Array, W: Array, tolerances: ElbowTolerances) -> StereographicGeometry:
        return stereographic_geometry(S, E, W, self.singular_direction, self.reference_direction, tolerances)

    def jacobian(self, geometry: StereographicGeometry, J_S: Array, J_E: Array, J_W: Array) -> Array:
        return stereographic_jacobian(geometry, J_S, J_E, J_W)

    def raise_if_undefined(self, geometry: StereographicGeometry) -> None:
        check_defined(geometry)

    def margins(self, geometry: StereographicGeometry) -> dict[str, Any]:
        return {
            "p_norm": geometry.p_norm,
            "singular_margin": geometry.singular_margin,
            "w_norm": _norm(geometry.w),
            "defined": geometry.defined,
        }

    def __repr__(self) -> str:
        t, r = (tuple(v.tolist()) for v in (self.singular_direction, self.reference_direction))
        return f"StereographicSEW(singular_direction={t}, reference_direction={r})"


SEWAngle = ConventionalSEW | StereographicSEW


def _norm(w: Array) -> Any:
    """‖w‖ = |SW| in metres: a float for one configuration, (N,) for a batch."""
    return np.linalg.norm(w, axis=-1)[()]


def check_defined(geometry: ElbowGeometry | StereographicGeometry) -> None:
    """Raise :class:`ElbowAngleUndefined` for an unbatched geometry of either angle where ψ is undefined."""
    if not isinstance(geometry, StereographicGeometry):
        raise_if_undefined(geometry)
        return
    tol = geometry.tolerances
    if bool(geometry.on_singular_half_line):
        raise ElbowAngleUndefined("stereographic", float(geometry.singular_margin), tol.stereographic)
    if bool(geometry.collinear):
        raise ElbowAngleUndefined("collinear", float(geometry.p_norm), tol.collinear)


def make_sew(sew: str | SEWAngle, vertical: ArrayLike = (0.0, 0.0, 1.0)) -> SEWAngle:
    """The SEW angle for ``sew``: ``"conventional"`` (about ``vertical``), ``"stereographic"``, or an instance.

    ``"stereographic"`` puts the singular half-line along −``vertical`` and takes as reference the
    base −x axis made perpendicular to it (−y if ``vertical`` is along x).
    """
    if isinstance(sew, (ConventionalSEW, StereographicSEW)):
        return sew
    if sew == "conventional":
        return ConventionalSEW(vertical)
    if sew == "stereographic":
        t = 0.0 - unit_vector(vertical, "vertical")  # 0.0 − avoids printing −0.0
        r = _perpendicular(np.array([-1.0, 0.0, 0.0]), t)
        if np.linalg.norm(r) < 1e-6:
            r = _perpendicular(np.array([0.0, -1.0, 0.0]), t)
        return StereographicSEW(t, r)
    raise ValueError(
        f"sew must be 'conventional', 'stereographic', a ConventionalSEW or a StereographicSEW, got {sew!r}"
    )
