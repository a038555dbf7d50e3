"""Text and JSON summaries of the kinematics at one configuration (used by ``k1207 fk``)."""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from ._checks import joint_vector
from .arm import SEWArm
from .exceptions import ElbowAngleUndefined
from .robot import K1207

__all__ = [
    "fk_report",
    "fk_summary",
    "ik_arguments",
    "matrix_from_quaternion",
    "matrix_from_rpy",
    "pose_forms",
    "quaternion_from_matrix",
    "rpy_from_matrix",
]


# -- pose forms: 4×4, xyz + roll-pitch-yaw (URDF), xyz + unit quaternion ---------------------------


def matrix_from_rpy(rpy: Any) -> np.ndarray:
    """R = Rz(yaw)·Ry(pitch)·Rx(roll) (the URDF ``rpy`` convention), angles in radians."""
    r, p, y = (float(v) for v in rpy)
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def rpy_from_matrix(R: Any) -> np.ndarray:
    """(roll, pitch, yaw) with R = Rz(yaw)·Ry(pitch)·Rx(roll), pitch in [−π/2, π/2] (yaw = 0 at gimbal lock)."""
    R = np.asarray(R, dtype=np.float64)
    pitch = np.arctan2(-R[2, 0], np.hypot(R[0, 0], R[1, 0]))
    if np.hypot(R[0, 0], R[1, 0]) < 1e-12:  # cos(pitch) = 0: only roll ∓ yaw is defined
        return np.array([np.arctan2(-R[1, 2], R[1, 1]), pitch, 0.0])
    return np.array([np.arctan2(R[2, 1], R[2, 2]), pitch, np.arctan2(R[1, 0], R[0, 0])])


def quaternion_from_matrix(R: Any) -> np.ndarray:
    """Unit quaternion (w, x, y, z), w ≥ 0, of a rotation matrix (Shepperd's method)."""
    R = np.asarray(R, dtype=np.float64)
    t = np.trace(R)
    k = int(np.argmax([t, R[0, 0], R[1, 1], R[2, 2]]))
    if k == 0:
        s = 2.0 * np.sqrt(1.0 + t)
        q = np.array([s / 4, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s])
    elif k == 1:
        s = 2.0 * np.sqrt(1.0 + 2 * R[0, 0] - t)
        q = np.array([(R[2, 1] - R[1, 2]) / s, s / 4, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s])
    elif k == 2:
        s = 2.0 * np.sqrt(1.0 + 2 * R[1, 1] - t)
        q = np.array([(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, s / 4, (R[1, 2] + R[2, 1]) / s])
    else:
        s = 2.0 * np.sqrt(1.0 + 2 * R[2, 2] - t)
        q = np.array([(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, s / 4])
    q /= np.linalg.norm(q)
    return -q if q[0] < 0 else q


def matrix_from_quaternion(wxyz: Any) -> np.ndarray:
    """Rotation matrix of a unit quaternion (w, x, y, z)."""
    w, x, y, z = (float(v) for v in wxyz)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def pose_forms(T: Any) -> dict[str, list[float]]:
    """A pose 4×4 as ``T`` (16 numbers, row-major), ``xyz`` (m), ``rpy`` (rad) and ``quat`` (w, x, y, z)."""
    T = np.asarray(T, dtype=np.float64)
    return {
        "T": T.reshape(-1).tolist(),
        "xyz": T[:3, 3].tolist(),
        "rpy": rpy_from_matrix(T[:3, :3]).tolist(),
        "quat": quaternion_from_matrix(T[:3, :3]).tolist(),
    }


def ik_arguments(T: Any, psi: float | None, digits: int = 9) -> str:
    """``--xyz X,Y,Z --rpy R,P,Y [--psi PSI]``: the options of ``k1207 ik`` that ask for pose T (and ψ)."""
    forms = pose_forms(T)

    def fmt(v: float) -> str:
        text = f"{v:.{digits}f}"
        return text[1:] if text.startswith("-") and text.strip("-0.") == "" else text  # no "-0.000…"

    text = "--xyz " + ",".join(map(fmt, forms["xyz"]))
    text += " --rpy " + ",".join(map(fmt, forms["rpy"]))
    return text + (f" --psi {fmt(psi)}" if psi is not None else "")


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
        "pose": pose_forms(st.end_effector),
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


def fk_report(
    q: np.ndarray, zero_offset: bool = False, as_json: bool = False, arm: SEWArm | None = None, arm_flags: str = ""
) -> str:
    """The summary as JSON or as a readable table, for ``arm`` (default: the K-1207).

    The table ends with the ``k1207 ik`` command that asks for this pose and ψ (``arm_flags``, e.g.
    ``--panda``, are appended to it).
    """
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
    command = f"k1207 ik {ik_arguments(s['T07'], s['psi'])}" + (f" {arm_flags}" if arm_flags else "")
    if s["psi"] is None:
        command += " --psi PSI"
    lines += ["pose as ik input (xyz in m, rpy = URDF roll, pitch, yaw in rad):", "  " + command]
    return "\n".join(lines)
