"""What every SEW angle is: the :class:`SEWAngle` protocol, its tolerances, and the geometry it returns.

Every convention measures ψ the same way: the angle, right-handed about ŵ = (W − S)/‖W − S‖, from
a reference vector x ⊥ ŵ to p = (I − ŵŵᵀ)(E − S), the direction from the line SW to the elbow.
A convention is only its reference x(ŵ), the row of J^ψ that x contributes, and the set where x
is undefined. Its formula is one numba function (``reference`` in its own module), compiled into
the chain kernels and used, compiled, for the Pinocchio path and the viewer too.

Layouts shared with the kernels (plain ints, frozen into the compiled code):

* parameter vector (:attr:`SEWAngle.packed`): [code, collinear tolerance, margin tolerance,
  direction 1 (3), direction 2 (3)];
* geometry vector of one configuration (``G_*`` offsets): w, e, d, p, x, ŵ, p̂, x̂, ψ, ‖p‖,
  margin, ‖w‖, defined, case, and the two rows of J^ψ (eq. 20): a (for ė) and b (for ẇ).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import ElbowAngleUndefined

__all__ = ["CASES", "ElbowTolerances", "SEWAngle", "SEWConvention", "SEWGeometry", "raise_collinear"]

Array = NDArray[np.float64]

# parameter vector
P_CODE, P_TOL_COLLINEAR, P_TOL_MARGIN, P_DIR1, P_DIR2, P_SIZE = 0, 1, 2, 3, 6, 9
# geometry vector
G_W, G_E, G_D, G_P, G_X, G_W_HAT, G_P_HAT, G_X_HAT = 0, 3, 6, 9, 12, 15, 18, 21
G_PSI, G_P_NORM, G_MARGIN, G_W_NORM, G_DEFINED, G_CASE, G_ROW_E, G_ROW_W, G_SIZE = 24, 25, 26, 27, 28, 29, 30, 33, 36
# G_CASE values: why ψ is undefined
DEFINED, MARGIN_CASE, COLLINEAR_CASE = 0, 1, 2
CASES = ("", "margin", "collinear")


@dataclass(frozen=True)
class ElbowTolerances:
    """Below these margins ψ is reported undefined.

    ``collinear`` bounds ‖p‖ in metres (the distance of E from the line SW) and ‖w‖ = |SW| (W = S
    leaves no line SW). ``vertical`` bounds ‖ŵ × V̂‖ (sine of the angle between SW and the vertical
    line) for the conventional angle; ``stereographic`` bounds ‖ŵ − ê_t‖ for the stereographic one.
    Rounding alone perturbs ψ by about 1e-16 m / ‖p‖ and 1e-16 / ‖ŵ × V̂‖ rad; J^ψ grows like
    1/‖p‖ and 1/(‖w‖ ‖ŵ × V̂‖), and its rounding error like 1e-16 / ‖w‖² relative.
    """

    collinear: float = 1e-9
    vertical: float = 1e-9
    stereographic: float = 1e-9

    def __post_init__(self) -> None:
        for name in ("collinear", "vertical", "stereographic"):
            value = getattr(self, name)
            real = isinstance(value, (int, float, np.integer, np.floating))
            number = real and not isinstance(value, (bool, np.bool_))
            if not (number and np.isfinite(value) and value >= 0):
                raise ValueError(f"tolerance {name} must be a finite number >= 0, got {value!r}")


@dataclass(frozen=True)
class SEWGeometry:
    """The vectors of section 2.2 and ψ at one configuration or a batch (leading axes …).

    ``x``/``x_hat`` is the convention's reference vector (ℓ of eq. 4 for the conventional angle;
    ``ell``/``ell_hat`` are the same arrays). ``psi`` is NaN where :attr:`defined` is False.
    ``margin`` is the convention's distance to its reference singularity (``vertical_margin`` =
    ‖ŵ × V̂‖ or ``singular_margin`` = ‖ŵ − ê_t‖). ``row_e``, ``row_w`` are the rows of eq. 20:
    J^ψ = row_e (J_E − J_S) + row_w (J_W − J_S).
    """

    sew: SEWAngle
    w: Array
    e: Array
    d: Array
    p: Array
    x: Array
    w_hat: Array
    p_hat: Array
    x_hat: Array
    psi: Any
    p_norm: Any
    margin: Any
    w_norm: Any
    defined: Any
    case: Any
    row_e: Array
    row_w: Array
    tolerances: ElbowTolerances
    rows: Array = field(repr=False, default_factory=lambda: np.empty((0, G_SIZE)))  # G as the kernels wrote it

    @classmethod
    def from_rows(cls, sew: SEWAngle, G: Array, tolerances: ElbowTolerances) -> SEWGeometry:
        """From geometry vectors G (…, G_SIZE) as the kernels write them."""

        def vec(k: int) -> Array:
            return G[..., k : k + 3]

        def num(k: int) -> Any:
            return G[..., k][()]

        defined = (G[..., G_DEFINED] != 0.0)[()]
        return cls(
            sew=sew,
            w=vec(G_W),
            e=vec(G_E),
            d=vec(G_D),
            p=vec(G_P),
            x=vec(G_X),
            w_hat=vec(G_W_HAT),
            p_hat=vec(G_P_HAT),
            x_hat=vec(G_X_HAT),
            psi=np.where(defined, G[..., G_PSI], np.nan)[()],
            p_norm=num(G_P_NORM),
            margin=num(G_MARGIN),
            w_norm=num(G_W_NORM),
            defined=defined,
            case=G[..., G_CASE].astype(np.int64)[()],
            row_e=vec(G_ROW_E),
            row_w=vec(G_ROW_W),
            tolerances=tolerances,
            rows=G,
        )

    # the names of the conventional angle (viewer, older code)
    @property
    def ell(self) -> Array:
        return self.x

    @property
    def ell_hat(self) -> Array:
        return self.x_hat

    @property
    def vertical(self) -> Array:
        """The direction drawn as "up" for the reference plane: V̂, or −ê_t (stereographic)."""
        return self.sew.up

    @property
    def vertical_margin(self) -> Any:
        return self.margin

    @property
    def singular_margin(self) -> Any:
        return self.margin

    @property
    def collinear(self) -> Any:
        """True where S, E, W are (within tolerance) collinear: p = 0, or W = S."""
        tol = self.tolerances.collinear
        return ((self.p_norm <= tol) | (self.w_norm <= tol))[()]

    @property
    def on_vertical(self) -> Any:
        """True where the reference x is undefined (W on the vertical through S; SW along ê_t)."""
        return (self.case == MARGIN_CASE)[()] | (np.asarray(self.margin) <= self.sew.margin_tolerance(self.tolerances))

    on_singular_half_line = on_vertical

    def raise_if_undefined(self) -> None:
        """Raise :class:`~k1207.ElbowAngleUndefined` for one configuration where ψ is undefined."""
        if np.ndim(self.psi) != 0:
            raise ValueError("raise_if_undefined takes the geometry of one configuration, not a batch")
        self.sew.raise_for(float(self.p_norm), float(self.margin), float(self.w_norm), int(self.case), self.tolerances)

    def margins(self) -> dict[str, Any]:
        """``p_norm``, the convention's margin (by its name), ``w_norm`` and ``defined``."""
        return {
            "p_norm": self.p_norm,
            self.sew.margin_name: self.margin,
            "w_norm": self.w_norm,
            "defined": self.defined,
        }


@runtime_checkable
class SEWAngle(Protocol):
    """A SEW-angle convention: what the arm, the kernels and the viewer need of it."""

    name: str  # "conventional", "stereographic": the CLI's --sew choice
    code: int  # the kernels' switch (k1207.sew._formula.reference)
    margin_name: str  # key of its margin in margins(): "vertical_margin", "singular_margin"

    @property
    def up(self) -> Array:
        """What the viewer draws as "up" of the reference plane."""
        ...

    @property
    def packed(self) -> Array:
        """The parameter vector (P_* layout) without tolerances; the arm fills those in."""
        ...

    def margin_tolerance(self, tolerances: ElbowTolerances) -> float: ...

    def raise_for(self, p_norm: float, margin: float, w_norm: float, case: int, tolerances: ElbowTolerances) -> None:
        """Raise :class:`~k1207.ElbowAngleUndefined` saying why ψ is undefined (case ≠ DEFINED)."""
        ...

    def legend(self) -> dict[str, str]:
        """Viewer legend text for the reference plane, the reference vector, "up" and the arc."""
        ...

    def margins(self, geometry: SEWGeometry) -> dict[str, Any]: ...
    def raise_if_undefined(self, geometry: SEWGeometry) -> None: ...


class SEWConvention:
    """What every convention shares: ψ's geometry and J^ψ through the one compiled formula."""

    def geometry(self, S: ArrayLike, E: ArrayLike, W: ArrayLike, tolerances: ElbowTolerances) -> SEWGeometry:
        """The geometry of ψ from points S, E, W, each (3,) or (N, 3) (k1207.sew.sew_geometry)."""
        from . import sew_geometry

        return sew_geometry(self, S, E, W, tolerances)  # type: ignore[arg-type]

    def jacobian(self, geometry: SEWGeometry, J_S: ArrayLike, J_E: ArrayLike, J_W: ArrayLike) -> Array:
        """J^ψ (eq. 20 and its analogue) from the linear point Jacobians of S, E, W (…, 3, n)."""
        from . import psi_jacobian

        return psi_jacobian(geometry, J_S, J_E, J_W)

    def margins(self, geometry: SEWGeometry) -> dict[str, Any]:
        return geometry.margins()

    def raise_if_undefined(self, geometry: SEWGeometry) -> None:
        geometry.raise_if_undefined()


def raise_collinear(p_norm: float, tolerances: ElbowTolerances) -> None:
    """The collinear case (p = 0), shared by every convention."""
    raise ElbowAngleUndefined("collinear", p_norm, tolerances.collinear)
