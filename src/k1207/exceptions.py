"""Exceptions raised by k1207. Every one is a ``ValueError`` so callers can catch bad input in one place."""

from __future__ import annotations

__all__ = [
    "ElbowAngleUndefined",
    "IncompleteSearch",
    "K1207Error",
    "ModelNotSupported",
    "SelfMotionDiscontinuity",
    "UnknownFrame",
]


class K1207Error(ValueError):
    """Base class of every k1207-specific error."""


class UnknownFrame(K1207Error):
    """A point or frame index or name that the arm does not have."""


class ModelNotSupported(K1207Error):
    """A model the compiled kernels cannot take (not 7 revolute joints in one chain); the arm then
    evaluates through Pinocchio. The message says which joint and why."""


class ElbowAngleUndefined(K1207Error):
    """The elbow angle ψ (eq. 6) has no value at this configuration.

    Attributes:
        case: ``"vertical"`` when W lies on the vertical line through S (ℓ = 0),
            ``"collinear"`` when S, E, W are collinear (p = 0), ``"stereographic"`` when the
            stereographic angle's SW direction is its singular direction (ŵ = ê_t).
        margin: the margin that fell below its tolerance (see :meth:`k1207.SEWArm.margins`).
        tolerance: the tolerance it was compared with.
    """

    def __init__(self, case: str, margin: float, tolerance: float, detail: str = "") -> None:
        self.case = case
        self.margin = float(margin)
        self.tolerance = float(tolerance)
        reasons = {
            "vertical": "the wrist W lies on the vertical line through the shoulder S "
            "(l = (w x V) x w = 0), so the vertical reference plane is not defined",
            "collinear": "S, E and W are collinear (p = 0), so the plane SEW is not defined",
            "stereographic": "the shoulder-wrist direction w_hat is the stereographic angle's singular "
            "direction e_t, where its reference direction is not defined",
        }
        what = {"vertical": "|w_hat x V_hat|", "collinear": "|p| [m]", "stereographic": "|w_hat - e_t|"}[case]
        message = (
            f"elbow angle undefined: {reasons[case]}; margin {what} = {self.margin:.3e} "
            f"is below the tolerance {self.tolerance:.1e}"
        )
        super().__init__(message + (f" ({detail})" if detail else ""))


class SelfMotionDiscontinuity(K1207Error):
    """Continuation along a self-motion manifold cannot reach the requested ψ on the same branch.

    Attributes:
        psi_reached: the last ψ [rad] reached on the branch.
        q_reached: the configuration there, (7,).
        rows: the configurations for the requested ψ values completed before the stop, (k, 7).
    """

    def __init__(self, message: str, psi_reached: float, q_reached: object, rows: object) -> None:
        import numpy as np

        self.psi_reached = float(psi_reached)
        self.q_reached = np.asarray(q_reached, dtype=np.float64)
        self.rows = np.asarray(rows, dtype=np.float64).reshape(-1, self.q_reached.shape[-1])
        super().__init__(f"self-motion stopped: {message}")


class IncompleteSearch(K1207Error):
    """The global search could not trace a self-motion loop whole (a singular pose, or ψ undefined on it),
    so a list of every loop, solution or feasible ψ would not be complete."""
