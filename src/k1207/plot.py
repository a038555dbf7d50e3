"""Pictures with matplotlib (optional: ``pip install 'k1207[plot]'``)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from collections.abc import Sequence

    from matplotlib.figure import Figure

    from .ik import SelfMotionSweep
    from .solutions import SelfMotionLoop

__all__ = ["plot_self_motion", "plot_self_motion_loops", "torus_polyline"]


def _figure_class() -> type[Figure]:
    try:
        from matplotlib.figure import Figure
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError("plotting needs matplotlib: pip install 'k1207[plot]'") from exc
    return Figure


def plot_self_motion(sweep: SelfMotionSweep, path: str | Path, title: str = "") -> Path:
    """Joint angles against ψ (top); manipulability and σ_min(J^A) against ψ (bottom); saved as PNG."""
    Figure = _figure_class()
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


def torus_polyline(
    x: np.ndarray, y: np.ndarray, closed: bool = True, wrap_y: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """Angles x (and y, when ``wrap_y``) in rad wrapped to (−π, π] and in degrees, NaN where they wrap.

    A step of more than π in a wrapped coordinate is a wrap (loop rows are at most ``max_step``
    apart), so the line is broken there instead of crossing the plot. ``closed`` repeats the first
    row at the end (a self-motion loop is closed). Without ``wrap_y``, y is returned as given.
    """
    from .angles import wrap_angles

    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if closed and len(x):
        x, y = np.append(x, x[0]), np.append(y, y[0])
    xw = wrap_angles(x)
    yw = wrap_angles(y) if wrap_y else y
    jump = np.abs(np.diff(xw)) > np.pi
    if wrap_y:
        jump |= np.abs(np.diff(yw)) > np.pi
    at = np.flatnonzero(jump) + 1
    return np.rad2deg(np.insert(xw, at, np.nan)), np.insert(np.rad2deg(yw) if wrap_y else yw, at, np.nan)


def _first_with_folds(loops: Sequence[SelfMotionLoop]) -> int | None:
    return next((i for i, loop in enumerate(loops) if len(loop.folds)), None)


def plot_self_motion_loops(
    loops: Sequence[SelfMotionLoop],
    path: str | Path | None = None,
    *,
    start_q: np.ndarray | None = None,
    start_psi: float | None = None,
    start_loop: int | None = None,
    intervals: Sequence[tuple[float, float]] = (),
    sigma_min: Sequence[np.ndarray] | None = None,
    title: str = "",
) -> Figure:
    """Every self-motion loop of a pose in the (ψ, θ_j) plane, one panel per joint; returns the figure.

    Each loop has its own colour (line gid ``loop<i>``, one line per panel, broken at the ±π wraps);
    its folds are black markers (gid ``folds<i>``); loop ``start_loop`` is drawn thicker and labelled
    "start loop", ``start_q`` at ``start_psi`` is a star; the feasible ψ ``intervals`` (rad) are
    shaded bands (gid ``feasible``). With ``sigma_min`` (one array per loop, σ_min(J^A) per row) an
    eighth panel shows it against ψ: it vanishes at the folds. Saved as PNG when ``path`` is given.
    """
    from matplotlib import colormaps

    from .angles import wrap_angles

    Figure = _figure_class()
    first_fold = _first_with_folds(loops)
    fig = Figure(figsize=(11, 11), layout="constrained")
    axes = fig.subplots(4, 2, sharex=True).ravel()
    cmap = colormaps["tab10" if len(loops) <= 10 else "tab20"]
    colours = [cmap(k) for k in range(cmap.N)]
    panels = [(j, axes[j]) for j in range(7)]
    for i, loop in enumerate(loops):
        start = i == start_loop
        style = {"color": colours[i % len(colours)], "lw": 2.6 if start else 1.1, "zorder": 3 if start else 2}
        label = f"loop {i + 1}" + (" (start loop)" if start else "") + f", {len(loop.folds)} folds"
        for j, ax in panels:
            x, y = torus_polyline(loop.psi, loop.q[:, j])
            ax.plot(x, y, gid=f"loop{i}", label=label if j == 0 else None, **style)
            if len(loop.folds):
                ax.plot(
                    np.rad2deg(wrap_angles(loop.folds)),
                    np.rad2deg(wrap_angles(loop.fold_q[:, j])),
                    "o",
                    color="k",
                    ms=4,
                    gid=f"folds{i}",
                    zorder=4,
                    label="fold (ψ extremum)" if j == 0 and i == first_fold else None,
                )
        if sigma_min is not None:
            axes[7].plot(*torus_polyline(loop.psi, sigma_min[i], wrap_y=False), gid=f"loop{i}", **style)
            if len(loop.folds):  # σ_min(J^A) = 0 at a fold: det J^A = 0 there
                axes[7].plot(
                    np.rad2deg(wrap_angles(loop.folds)),
                    np.zeros(len(loop.folds)),
                    "o",
                    color="k",
                    ms=4,
                    gid=f"folds{i}",
                    zorder=4,
                )
    for ax in axes[:7] if sigma_min is None else axes:
        for lo, hi in intervals:
            ax.axvspan(np.rad2deg(lo), np.rad2deg(hi), color="tab:green", alpha=0.08, lw=0, gid="feasible", zorder=0)
    if start_q is not None and start_psi is not None:
        for j, ax in panels:
            ax.plot(
                np.rad2deg(wrap_angles(start_psi)),
                np.rad2deg(wrap_angles(start_q[j])),
                "*",
                color="k",
                ms=11,
                gid="start",
                zorder=5,
                label="start q" if j == 0 else None,
            )
    for j, ax in panels:
        ax.set_ylabel(f"θ{j + 1} [deg]")
        ax.set_ylim(-180, 180)
        ax.set_yticks(np.arange(-180, 181, 90))
        ax.grid(alpha=0.3)
    if sigma_min is None:
        axes[7].set_axis_off()
    else:
        axes[7].set_ylabel("σ_min(J^A)")
        axes[7].set_ylim(bottom=0)
        axes[7].grid(alpha=0.3)
    for ax in axes[-2:]:
        ax.set_xlabel("elbow angle ψ [deg]")
    axes[0].set_xlim(-180, 180)
    axes[0].set_xticks(np.arange(-180, 181, 90))
    handles, labels = axes[0].get_legend_handles_labels()
    if intervals:
        from matplotlib.patches import Patch

        handles.append(Patch(color="tab:green", alpha=0.2))
        labels.append("feasible ψ (joint limits)")
    fig.legend(handles, labels, loc="outside lower center", ncols=3, fontsize="small")
    fig.suptitle(title or f"{len(loops)} self-motion loops of one end-effector pose", fontsize="medium")
    if path is not None:
        fig.savefig(Path(path), dpi=100)
    return fig
