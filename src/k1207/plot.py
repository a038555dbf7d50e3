"""Pictures with matplotlib (optional: ``pip install 'k1207[plot]'``)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .ik import SelfMotionSweep

__all__ = ["plot_self_motion"]


def plot_self_motion(sweep: SelfMotionSweep, path: str | Path, title: str = "") -> Path:
    """Joint angles against ψ (top); manipulability and σ_min(J^A) against ψ (bottom); saved as PNG."""
    try:
        from matplotlib.figure import Figure
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError("plotting needs matplotlib: pip install 'k1207[plot]'") from exc
    psi_deg = np.rad2deg(sweep.psis)
    fig = Figure(figsize=(9, 7), layout="constrained")
    top, bottom = fig.subplots(2, 1, sharex=True, height_ratios=(3, 2))
    for j in range(sweep.q.shape[1]):
        top.plot(psi_deg, np.rad2deg(sweep.q[:, j]), label=f"θ{j + 1}")
    top.axvline(np.rad2deg(sweep.psi_start), color="0.5", linestyle=":", label="start")
    top.set_ylabel("joint angle [deg] (continuous, not wrapped)")
    top.legend(loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize="small")
    top.grid(alpha=0.3)
    top.set_title(title or "self-motion at a fixed end-effector pose", fontsize="medium")
    bottom.plot(psi_deg, sweep.manipulability, label="manipulability\n√det(J Jᵀ) (eq. 9)")
    bottom.plot(psi_deg, sweep.sigma_min_augmented, label="σ_min(J^A)\nJ^A = [⁰J_ee; J^ψ]")
    bottom.set_xlabel("elbow angle ψ [deg]")
    bottom.set_ylim(bottom=0)
    bottom.legend(loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize="small")
    bottom.grid(alpha=0.3)
    bottom.set_xlim(-180, 180)
    bottom.set_xticks(np.arange(-180, 181, 45))
    path = Path(path)
    fig.savefig(path, dpi=110)
    return path
