"""Singularity measures and classification at a configuration."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._checks import joint_vector
from .task import GAIN_TOL, RANK_TOL, augmented, margins_of, null_direction, real_number, state_valid

if TYPE_CHECKING:
    from ..arm import SEWArm

__all__ = ["SingularityReport", "singularities"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class SingularityReport:
    """Singularity measures at q.

    ``manipulability`` = √det(J Jᵀ) of J^ee (eq. 9: independent of velocity point and frame).
    ``sigma_min_ee`` / ``sigma_min_augmented``: smallest singular values of ^0J_ee [ω; v] and of
    J^A = [^0J_ee; J^ψ] (these depend on the point and frame; mixed units rad/rad and m/rad).
    ``psi_gain`` = |J^ψ n|, n the unit null vector of J^ee: the ψ rate per unit self-motion speed
    (rad/rad); |det J^A| = psi_gain · manipulability.
    Classification, first that applies: ``"kinematic"`` when σ_min/σ_max of J^ee ≤ ``rank_tol``;
    ``"psi_undefined"`` when ψ is undefined (margins below ``arm.tolerances``); ``"algorithmic"``
    when psi_gain ≤ ``gain_tol`` (J^A singular with J^ee of full rank); else ``"regular"``.
    """

    q: Array
    manipulability: float
    sigma_min_ee: float
    sigma_min_augmented: float
    psi_gain: float
    margins: dict[str, float]
    psi_defined: bool
    kinematic: bool
    algorithmic: bool
    classification: str
    rank_tol: float
    gain_tol: float

    def as_dict(self) -> dict[str, Any]:
        out = {k: getattr(self, k) for k in self.__dataclass_fields__}
        out["q"] = self.q.tolist()
        return out


def singularities(
    arm: SEWArm, q: ArrayLike, rank_tol: float = RANK_TOL, gain_tol: float = GAIN_TOL
) -> SingularityReport:
    """Manipulability, σ_min of J^ee and J^A, ψ margins and a classification at q (7,).

    ``rank_tol`` (a ratio σ_min/σ_max) must be a finite number in [0, 1), ``gain_tol`` (rad/rad) a
    finite number ≥ 0; anything else (NaN would classify every q as regular) raises ``ValueError``.
    """
    q = joint_vector(q, 7)
    rank_tol = real_number(rank_tol, "rank_tol", "ratio sigma_min / sigma_max of J^ee")
    if not 0.0 <= rank_tol < 1.0:
        raise ValueError(f"rank_tol must be in [0, 1) (ratio sigma_min / sigma_max of J^ee), got {rank_tol!r}")
    gain_tol = real_number(gain_tol, "gain_tol", "|J^psi n| in rad/rad")
    if gain_tol < 0.0:
        raise ValueError(f"gain_tol must be >= 0 (|J^psi n| in rad/rad), got {gain_tol!r}")
    st = arm.state(q)
    J = st.jacobian0
    s = np.linalg.svd(J, compute_uv=False)
    manipulability = float(np.prod(s))  # eq. 9: √det(J Jᵀ) = σ_1 ⋯ σ_6, accurate also near 0
    kinematic = bool(s[-1] <= rank_tol * s[0])
    g = st.elbow
    margins = margins_of(arm, g)
    defined = state_valid(st)
    if defined:
        sigma_a = float(np.linalg.svd(augmented(st), compute_uv=False)[-1])
        n, _ = null_direction(J)
        gain = float(abs(st.elbow_jacobian @ n))
    else:
        sigma_a = gain = math.nan
    algorithmic = bool(defined and not kinematic and gain <= gain_tol)
    if kinematic:
        label = "kinematic"
    elif not defined:
        label = "psi_undefined"
    elif algorithmic:
        label = "algorithmic"
    else:
        label = "regular"
    return SingularityReport(
        q=q,
        manipulability=manipulability,
        sigma_min_ee=float(s[-1]),
        sigma_min_augmented=sigma_a,
        psi_gain=gain,
        margins=margins,
        psi_defined=defined,
        kinematic=kinematic,
        algorithmic=algorithmic,
        classification=label,
        rank_tol=rank_tol,
        gain_tol=gain_tol,
    )
