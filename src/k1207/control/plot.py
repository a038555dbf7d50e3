"""Pictures of a tracked trajectory with matplotlib (optional: ``pip install 'k1207[plot]'``)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .track import TrackResult

__all__ = ["plot_track"]


def plot_track(result: TrackResult, path: str | Path, title: str = "", epsilon: float | None = None) -> Path:
    """Four panels against time, saved as PNG: pose and ψ errors (log scale); ψ and ψ_d; the joint
    angles; σ_min(J^A) (with ε, and the samples where damping or a limit was active)."""
    try:
        from matplotlib.figure import Figure
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError("plotting needs matplotlib: pip install 'k1207[plot]'") from exc
    t = result.t
    fig = Figure(figsize=(10, 9), layout="constrained")
    ax_err, ax_psi, ax_q, ax_s = fig.subplots(4, 1, sharex=True, height_ratios=(3, 2, 3, 2))
    tiny = 1e-17  # log axes: exact zeros drawn at the bottom
    ax_err.semilogy(t, np.maximum(result.position_error, tiny), label="position ‖p_d − p‖ [m]")
    ax_err.semilogy(t, np.maximum(result.orientation_error, tiny), label="orientation ‖log(R_d Rᵀ)‖ [rad]")
    ax_err.semilogy(t, np.maximum(result.psi_error, tiny), label="elbow |ψ_d − ψ| [rad]")
    ax_err.set_ylabel("tracking error")
    ax_err.set_ylim(bottom=1e-12)
    ax_err.set_title(title or "configuration control on J^A", fontsize="medium")
    ax_psi.plot(t, np.rad2deg(np.unwrap(result.psi_d)), "k--", lw=1, label="ψ_d")
    ax_psi.plot(t, np.rad2deg(np.unwrap(result.psi)), lw=1.5, alpha=0.8, label="ψ")
    ax_psi.set_ylabel("elbow angle [deg]")
    for j in range(result.q.shape[1]):
        ax_q.plot(t, np.rad2deg(result.q[:, j]), label=f"θ{j + 1}")
    ax_q.set_ylabel("joint angle [deg]")
    ax_s.plot(t, result.sigma_min, label="σ_min(J^A)")
    if epsilon is not None:
        ax_s.axhline(epsilon, color="0.4", ls=":", label=f"ε = {epsilon:g}")
    top = float(np.nanmax(result.sigma_min)) if np.isfinite(result.sigma_min).any() else 1.0
    for mask, colour, name in (
        (result.damping_active, "tab:orange", "damping on"),
        (result.limit_active, "tab:red", "limit on"),
    ):
        if mask.any():
            ax_s.fill_between(t, 0, top * 1.05, where=mask, color=colour, alpha=0.2, step="mid", label=name)
    ax_s.set_ylabel("σ_min(J^A)")
    ax_s.set_ylim(bottom=0)
    ax_s.set_xlabel("time [s]")
    for ax in (ax_err, ax_psi, ax_q, ax_s):
        ax.grid(alpha=0.3)
        ax.legend(loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize="small")
    path = Path(path)
    fig.savefig(path, dpi=100)
    return path
