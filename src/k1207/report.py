"""Text and JSON summaries of the kinematics at one configuration (used by ``k1207 fk``)."""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from ._checks import joint_vector
from .arm import SEWArm
from .exceptions import ElbowAngleUndefined
from .robot import K1207

__all__ = ["fk_report", "fk_summary"]


def fk_summary(arm: SEWArm, q: np.ndarray) -> dict[str, Any]:
    """0T7, ^0J7 [ω; v], ψ, J^ψ, J^A and the margins at q; ψ entries are None with a reason when undefined.

    For an arm other than the K-1207, "T07" and "J07" are 0T_ee and ^0J_ee of its end-effector frame.
    """
    q = joint_vector(q, arm.model.nq)  # one configuration
    st = arm.state(q)
    margins = arm.sew.margins(st.elbow)  # type: ignore[arg-type]
    summary: dict[str, Any] = {
        "q": q.tolist(),
        "T07": st.end_effector.tolist(),
        "J07": arm._jacobian_from(st, None, 0).tolist(),
        "margins": {k: float(v) for k, v in margins.items() if k != "defined"},
    }
    try:
        arm.sew.raise_if_undefined(st.elbow)  # type: ignore[arg-type]
    except ElbowAngleUndefined as exc:
        summary.update(psi=None, J_psi=None, J_A=None, psi_undefined=str(exc))
    else:
        J_A = np.vstack((summary["J07"], st.elbow_jacobian))
        summary.update(psi=float(st.elbow.psi), J_psi=st.elbow_jacobian.tolist(), J_A=J_A.tolist())
    return summary


def _matrix(rows: Any, indent: str = "  ") -> str:
    return "\n".join(indent + " ".join(f"{v:+.6f}" for v in row) for row in np.atleast_2d(rows))


_MARGIN_LABELS = {
    "p_norm": "|p| = {:.6f} m",
    "vertical_margin": "|ŵ × V̂| = {:.6f}",
    "singular_margin": "|ŵ − ê_t| = {:.6f}",
    "w_norm": "|w| = {:.6f} m",
}


def fk_report(q: np.ndarray, zero_offset: bool = False, as_json: bool = False, arm: SEWArm | None = None) -> str:
    """The summary as JSON or as a readable table, for ``arm`` (default: the K-1207)."""
    arm = K1207(zero_offset=zero_offset) if arm is None else arm
    s = fk_summary(arm, q)
    if as_json:
        return json.dumps(s, indent=2)
    lines = [
        f"{arm!r}",
        "q [rad]      " + " ".join(f"{v:+.4f}" for v in s["q"]),
        "0T7 (metres):",
        _matrix(s["T07"]),
        "0J7, rows [ω; v] (paper's order, eq. 7):",
        _matrix(s["J07"]),
        "margins: " + ", ".join(_MARGIN_LABELS[k].format(v) for k, v in s["margins"].items()),
    ]
    if s["psi"] is None:
        lines.append(f"ψ: undefined — {s['psi_undefined']}")
    else:
        lines += [
            f"ψ = {s['psi']:+.9f} rad ({np.rad2deg(s['psi']):+.4f}°)",
            "J^ψ (eq. 20):",
            _matrix([s["J_psi"]]),
            "J^A = [0J7; J^ψ]:",
            _matrix(s["J_A"]),
        ]
    return "\n".join(lines)
