"""The paper's elbow angle (eqs. 2–6, 19–20): the reference plane is the vertical plane through SW.

Reference vector ℓ = (w × V̂) × w, the direction in the vertical plane orthogonal to w. ψ is
undefined on the whole vertical line through S (ŵ = ±V̂, ℓ = 0) and where S, E, W are collinear.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._checks import unit_vector
from .._numba import cross, dot, inline
from ..exceptions import ElbowAngleUndefined
from .base import MARGIN_CASE, P_DIR1, P_SIZE, P_TOL_COLLINEAR, ElbowTolerances, SEWConvention, raise_collinear

__all__ = ["ConventionalSEW", "reference"]

CODE = 0


@inline
def reference(prm, w0, w1, w2, w_norm, h0, h1, h2):  # type: ignore[no-untyped-def]
    """x = ℓ, the atan2 reference u = V̂ (eq. 6), the margin ‖ŵ × V̂‖ and ψ's row for ẇ from ℓ (eq. 20)."""
    V0, V1, V2 = prm[P_DIR1], prm[P_DIR1 + 1], prm[P_DIR1 + 2]
    g0, g1, g2 = cross(w0, w1, w2, V0, V1, V2)
    l0, l1, l2 = cross(g0, g1, g2, w0, w1, w2)  # ℓ = (w × V̂) × w
    l_norm = np.sqrt(l0 * l0 + l1 * l1 + l2 * l2)
    # ‖ℓ‖ = ‖w‖² ‖ŵ × V̂‖; W = S (‖w‖ within the collinear tolerance) leaves no line SW: margin 0
    margin = l_norm / (w_norm * w_norm) if w_norm > prm[P_TOL_COLLINEAR] else 0.0
    f = dot(V0, V1, V2, w0, w1, w2) / l_norm
    r0, r1, r2 = cross(h0, h1, h2, l0 / l_norm, l1 / l_norm, l2 / l_norm)
    return l0, l1, l2, V0, V1, V2, margin, f * r0, f * r1, f * r2  # eq. 20: (V̂ᵀw/‖ℓ‖)(ŵ × ℓ̂)


class ConventionalSEW(SEWConvention):
    """The paper's elbow angle (eq. 6), about the vertical ``vertical`` (V̂, normalised here)."""

    name = "conventional"
    code = CODE
    margin_name = "vertical_margin"

    def __init__(self, vertical: ArrayLike = (0.0, 0.0, 1.0)) -> None:
        self.vertical: NDArray[np.float64] = unit_vector(vertical, "vertical")
        self.vertical.flags.writeable = False

    @property
    def up(self) -> NDArray[np.float64]:
        return self.vertical

    @property
    def packed(self) -> NDArray[np.float64]:
        out = np.zeros(P_SIZE)
        out[0] = CODE
        out[P_DIR1 : P_DIR1 + 3] = self.vertical
        return out

    def margin_tolerance(self, tolerances: ElbowTolerances) -> float:
        return tolerances.vertical

    def raise_for(self, p_norm: float, margin: float, w_norm: float, case: int, tolerances: ElbowTolerances) -> None:
        collinear = p_norm <= tolerances.collinear or w_norm <= tolerances.collinear
        if case == MARGIN_CASE:
            detail = "S, E, W are also collinear" if collinear else ""
            if w_norm <= tolerances.collinear:
                detail = f"W coincides with S: |w| = {w_norm:.3e} m"
            raise ElbowAngleUndefined("vertical", margin, tolerances.vertical, detail)
        if case != 0:
            raise_collinear(p_norm, tolerances)

    def legend(self) -> dict[str, str]:
        return {
            "plane": "vertical plane through SW containing V̂ (translucent)",
            "reference": "ℓ̂ (direction of ℓ = (w × V̂) × w)",
            "up": "V̂ (vertical)",
            "arc": "arc ℓ̂ → p̂ about ŵ: ψ",
        }

    def __eq__(self, other: object) -> bool:
        return isinstance(other, ConventionalSEW) and bool(np.array_equal(self.vertical, other.vertical))

    def __hash__(self) -> int:
        return hash((self.name, self.vertical.tobytes()))

    def __repr__(self) -> str:
        return f"ConventionalSEW(vertical={tuple(self.vertical.tolist())})"
