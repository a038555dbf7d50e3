"""Elias and Wen's stereographic SEW angle ("Redundancy parameterization and inverse kinematics of
7-DOF revolute manipulators", arXiv 2307.13122): singular only on a half-line.

Reference vector x = ((ŵ − ê_t) × ê_r) × ŵ with a singular direction ê_t and a reference direction
ê_r ⊥ ê_t; ‖x‖ = 1 − ê_tᵀŵ, so ψ is undefined only for ŵ = ê_t (the half-line from S along ê_t).
At ŵ = −ê_t the reference is ê_r itself.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._checks import unit_vector
from .._numba import cross, dot, inline
from ..exceptions import ElbowAngleUndefined
from .base import MARGIN_CASE, P_DIR1, P_DIR2, P_SIZE, ElbowTolerances, SEWConvention, raise_collinear

__all__ = ["StereographicSEW", "reference"]

CODE = 1


@inline
def reference(prm, w0, w1, w2, w_norm, h0, h1, h2):  # type: ignore[no-untyped-def]
    """x, the atan2 reference u = x̂, the margin ‖ŵ − ê_t‖ and ψ's row for ẇ from x.

    The row is −(ŵ × x̂)ᵀẋ/‖x‖ per unit ẇ (eq. 19a with x in place of ℓ), which works out to
    [(ŵᵀ(ê_t × ê_r)) x̂ + (ŵᵀê_r)(ŵ × x̂)]ᵀ / (‖w‖ ‖x‖) (docs/elbow-angle.md).
    """
    t0, t1, t2 = prm[P_DIR1], prm[P_DIR1 + 1], prm[P_DIR1 + 2]
    r0, r1, r2 = prm[P_DIR2], prm[P_DIR2 + 1], prm[P_DIR2 + 2]
    k0, k1, k2 = cross(h0 - t0, h1 - t1, h2 - t2, r0, r1, r2)
    x0, x1, x2 = cross(k0, k1, k2, h0, h1, h2)  # x = ((ŵ − ê_t) × ê_r) × ŵ
    x_norm = np.sqrt(x0 * x0 + x1 * x1 + x2 * x2)  # = 1 − ê_tᵀŵ
    u0, u1, u2 = x0 / x_norm, x1 / x_norm, x2 / x_norm
    margin = np.sqrt((h0 - t0) ** 2 + (h1 - t1) ** 2 + (h2 - t2) ** 2)
    if not margin == margin:  # W = S: no direction ŵ
        margin = 0.0
    c0, c1, c2 = cross(t0, t1, t2, r0, r1, r2)
    along_x = dot(h0, h1, h2, c0, c1, c2)
    along_y = dot(h0, h1, h2, r0, r1, r2)
    y0, y1, y2 = cross(h0, h1, h2, u0, u1, u2)
    scale = w_norm * x_norm
    return (
        x0,
        x1,
        x2,
        u0,
        u1,
        u2,
        margin,
        (along_x * u0 + along_y * y0) / scale,
        (along_x * u1 + along_y * y1) / scale,
        (along_x * u2 + along_y * y2) / scale,
    )


class StereographicSEW(SEWConvention):
    """The stereographic SEW angle: singular only for SW along ``singular_direction``.

    Args:
        singular_direction: ê_t, the direction from S along which ψ is undefined; point it out of
            the workspace (default straight down).
        reference_direction: ê_r, perpendicular to ê_t: the reference of ψ when SW points along
            −ê_t. The default −x makes ψ equal the conventional angle (V̂ = −ê_t) whenever SW lies
            in the half-plane spanned by +z and +x (an arm reaching forward along +x).
    """

    name = "stereographic"
    code = CODE
    margin_name = "singular_margin"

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
        t.flags.writeable = r.flags.writeable = False
        self.singular_direction: NDArray[np.float64] = t
        self.reference_direction: NDArray[np.float64] = r

    @property
    def up(self) -> NDArray[np.float64]:
        return 0.0 - self.singular_direction  # 0.0 − avoids −0.0

    @property
    def packed(self) -> NDArray[np.float64]:
        out = np.zeros(P_SIZE)
        out[0] = CODE
        out[P_DIR1 : P_DIR1 + 3] = self.singular_direction
        out[P_DIR2 : P_DIR2 + 3] = self.reference_direction
        return out

    def margin_tolerance(self, tolerances: ElbowTolerances) -> float:
        return tolerances.stereographic

    def raise_for(self, p_norm: float, margin: float, w_norm: float, case: int, tolerances: ElbowTolerances) -> None:
        if case == MARGIN_CASE:
            raise ElbowAngleUndefined("stereographic", margin, tolerances.stereographic)
        if case != 0:
            raise_collinear(p_norm, tolerances)

    def legend(self) -> dict[str, str]:
        return {
            "plane": "reference plane through SW containing x̂ (translucent)",
            "reference": "x̂ (direction of x = ((ŵ − ê_t) × ê_r) × ŵ, stereographic)",
            "up": "−ê_t (away from the singular half-line)",
            "arc": "arc x̂ → p̂ about ŵ: ψ",
        }

    def __eq__(self, other: object) -> bool:
        return (
            isinstance(other, StereographicSEW)
            and bool(np.array_equal(self.singular_direction, other.singular_direction))
            and bool(np.array_equal(self.reference_direction, other.reference_direction))
        )

    def __hash__(self) -> int:
        return hash((self.name, self.singular_direction.tobytes(), self.reference_direction.tobytes()))

    def __repr__(self) -> str:
        t, r = (tuple(v.tolist()) for v in (self.singular_direction, self.reference_direction))
        return f"StereographicSEW(singular_direction={t}, reference_direction={r})"
