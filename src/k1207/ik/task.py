"""The task error of IK for (0T_ee, ψ) and the small geometry every IK module shares.

The task error at q for a target (R_t, p_t, ψ_t) is the 7-vector, in the rows of J^A = [ω; v; ψ̇]
(all in F_0, velocity point O_ee):

    e = [log(R_t R(q)ᵀ); p_t − p(q); wrap(ψ_t − ψ(q))]

with log the rotation-vector log map (accurate near 0 and π) and wrap into (−π, π]. Its norms
are the residuals: orientation [rad], position [m], ψ [rad].
"""

from __future__ import annotations

import math
import numbers
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..angles import reduce_angle, wrap

if TYPE_CHECKING:
    from ..arm import ArmState, SEWArm

__all__ = [
    "GAIN_TOL",
    "RANK_TOL",
    "PSI_ROUNDING",
    "RIGID_TOL",
    "augmented",
    "converged",
    "error_jacobian",
    "flag",
    "margins_of",
    "null_direction",
    "positive_int",
    "positive_real",
    "psi_certification",
    "psi_value",
    "real_number",
    "reduce_angle",
    "residuals",
    "rigid_transform",
    "state_valid",
    "task_error",
    "uncertified_psi",
    "wrap",
]

Array = NDArray[np.float64]

RIGID_TOL = 1e-9  # max |RᵀR − I|, |det R − 1| and |bottom row − (0,0,0,1)| accepted for a target T
RANK_TOL = 1e-9  # σ_min/σ_max at or below which a Jacobian counts as rank-deficient
GAIN_TOL = 1e-9  # |J^ψ n| [rad/rad] at or below which the ψ task is dependent (algorithmic)


def rigid_transform(T: ArrayLike, name: str = "T") -> Array:
    """Return T as a (4, 4) rigid transform with its rotation projected exactly onto SO(3).

    Raises ``ValueError`` unless T is a finite 4×4 matrix with bottom row (0, 0, 0, 1) and a
    rotation block orthonormal with det +1, each within :data:`RIGID_TOL`. The projection (polar
    decomposition) moves R by at most about that tolerance; IK residuals are measured against the
    projected R, which :attr:`IKResult.target` holds.
    """
    raw = np.asarray(T)
    if raw.dtype.kind not in "iuf" or raw.shape != (4, 4):
        raise ValueError(
            f"{name} must be a 4x4 homogeneous transform (metres), got shape {raw.shape}, dtype {raw.dtype}"
        )
    M = raw.astype(np.float64)
    if not np.all(np.isfinite(M)):
        raise ValueError(f"{name} must be finite; NaN or inf at {np.argwhere(~np.isfinite(M)).tolist()[:5]}")
    if np.max(np.abs(M[3] - (0.0, 0.0, 0.0, 1.0))) > RIGID_TOL:
        raise ValueError(f"{name} must have bottom row (0, 0, 0, 1), got {M[3].tolist()}")
    R = M[:3, :3]
    ortho = float(np.max(np.abs(R.T @ R - np.eye(3))))
    det = float(np.linalg.det(R))
    if ortho > RIGID_TOL or abs(det - 1.0) > RIGID_TOL:
        raise ValueError(
            f"{name}[:3, :3] must be a rotation (RᵀR = I, det R = +1 within {RIGID_TOL:g}); "
            f"got max|RᵀR − I| = {ortho:.2e}, det R = {det:.9f}"
        )
    U, _, Vt = np.linalg.svd(R)
    out = np.eye(4)
    out[:3, :3] = U @ Vt
    out[:3, 3] = M[:3, 3]
    return out


def real_number(value: Any, name: str, what: str) -> float:
    """``value`` as a float: Python/numpy integers and floats (any width) and 0-d numeric arrays.

    Raises ``ValueError`` naming ``name`` and ``what`` it stands for otherwise: strings and bytes
    (``"0.5"`` is not an angle), booleans (True is not 1 rad), NaN and ±inf.
    """
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value[()]
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (numbers.Real, np.integer, np.floating)):
        raise ValueError(f"{name} must be a real number ({what}), got {value!r} of type {type(value).__name__}")
    out = float(value)
    if not math.isfinite(out):
        raise ValueError(f"{name} must be finite ({what}), got {value!r}")
    return out


def positive_real(value: Any, name: str, what: str, upper: float = math.inf) -> float:
    """:func:`real_number`, also required to lie in (0, ``upper``]."""
    out = real_number(value, name, what)
    if not 0.0 < out <= upper:
        bound = f"in (0, {upper:g}]" if math.isfinite(upper) else "positive"
        raise ValueError(f"{name} must be {bound} ({what}), got {value!r}")
    return out


def positive_int(value: Any, name: str, what: str) -> int:
    """``value`` as an int ≥ 1 (Python or numpy integer, not bool), else ``ValueError``."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name} must be a positive integer ({what}), got {value!r}")
    return int(value)


def flag(value: Any, name: str, what: str) -> bool:
    """``value`` as a bool (Python or numpy bool only), else ``ValueError``."""
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be True or False ({what}), got {value!r}")
    return bool(value)


def psi_value(psi: Any) -> float:
    """The target elbow angle as a float reduced exactly into (−π, π] (:func:`reduce_angle`)."""
    return reduce_angle(real_number(psi, "psi", "elbow angle in radians"))


def task_error(st: ArmState, target: Array, psi: float) -> Array:
    """e = [log(R_t Rᵀ); p_t − p; wrap(ψ_t − ψ)] in the rows [ω; v; ψ̇] of J^A (NaN ψ row if undefined)."""
    T = st.end_effector
    e = np.empty(7)
    e[:3] = pin.log3(target[:3, :3] @ T[:3, :3].T)  # rotation vector in F_0, accurate near 0
    e[3:6] = target[:3, 3] - T[:3, 3]
    e[6] = wrap(psi - float(st.elbow.psi)) if np.isfinite(st.elbow.psi) else np.nan
    return e


def residuals(e: Array) -> tuple[float, float, float]:
    """(position [m], orientation [rad], ψ [rad]) from a task error."""
    return float(np.linalg.norm(e[3:6])), float(np.linalg.norm(e[:3])), float(abs(e[6]))


def augmented(st: ArmState) -> Array:
    """J^A = [^0J_ee; J^ψ], rows [ω; v; ψ̇], from an evaluated state."""
    return np.vstack((st.jacobian0, st.elbow_jacobian))


def error_jacobian(st: ArmState, target: Array) -> Array:
    """−de/dq: J^A with the ω rows mapped by the log's Jacobian (= J^A at the solution, e = 0).

    With M = R_t Rᵀ and Ṙ = ω̃ R, Ṁ = −M ω̃, so d log M / dt = −J_log(M) ω (right Jacobian inverse).
    """
    J = augmented(st)
    M = target[:3, :3] @ st.end_effector[:3, :3].T
    J[:3] = pin.Jlog3(M) @ J[:3]
    return J


PSI_ROUNDING = 2e-16  # m: ψ's rounding error is about this over ‖p‖ (measured 1.1e-16 m; sew.base)


def uncertified_psi(arm: SEWArm, q: Array, tol: float) -> str:
    """Why ψ at q cannot be certified to ``tol``, or "" when it can.

    Rounding alone moves ψ by about 1e-16 m / ‖p‖: near S, E, W collinear a ψ residual ≤ tol is
    then not a statement about the true ψ, and success must not be claimed on it.
    """
    return psi_certification(float(arm.margins(q)["p_norm"]), tol)


def psi_certification(p_norm: float, tol: float) -> str:
    """:func:`uncertified_psi` from ‖p‖ (m) at the solution: "" when ψ is computed to ``tol`` there."""
    accuracy = PSI_ROUNDING / p_norm if p_norm > 0 else math.inf
    if accuracy <= tol:
        return ""
    return (
        f"psi cannot be certified to tol = {tol:g} at the solution found: S, E, W are nearly collinear "
        f"(|p| = {p_norm:.3e} m), where psi itself is computed only to about {accuracy:.1e} rad; "
        "ask for a larger tol"
    )


def margins_of(arm: SEWArm, g: Any) -> dict[str, float]:
    """The ψ margins of ``arm.sew`` as floats, without the ``defined`` flag."""
    return {k: float(v) for k, v in arm.sew.margins(g).items() if k != "defined"}


def state_valid(st: ArmState) -> bool:
    return bool(np.isfinite(st.elbow.psi)) and bool(np.all(np.isfinite(st.elbow_jacobian)))


def converged(e: Array, tol: float) -> bool:
    return bool(np.all(np.isfinite(e))) and max(residuals(e)) <= tol


def null_direction(J: Array) -> tuple[Array, float]:
    """Unit n with J n = 0 for a 6×7 J, and σ_6/σ_1 (0 when J is rank-deficient)."""
    _, s, Vt = np.linalg.svd(J)
    return Vt[-1], float(s[-1] / s[0])
