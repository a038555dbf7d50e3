"""The whole self-motion of a pose sampled on a ψ grid, with singularity measures."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._checks import joint_vector
from ..exceptions import SelfMotionDiscontinuity
from .continuation import self_motion
from .singularity import singularities

if TYPE_CHECKING:
    from ..arm import SEWArm

__all__ = ["SelfMotionSweep", "sweep_self_motion"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class SelfMotionSweep:
    """The self-motion of 0T_ee(q) sampled on a ψ grid over (−π, π], continued both ways from q.

    ``q`` rows are NaN for grid values the continuation could not reach on q's branch, with the
    reasons in ``stopped``; ``manipulability`` and ``sigma_min_augmented`` follow :func:`singularities`.
    """

    start: Array
    psi_start: float
    psis: Array
    q: Array
    manipulability: Array
    sigma_min_augmented: Array
    stopped: tuple[str, ...]

    def as_dict(self) -> dict[str, Any]:
        def listed(a: Array) -> list[Any]:
            return [None if not np.isfinite(v) else float(v) for v in a.reshape(-1)]

        return {
            "start": self.start.tolist(),
            "psi_start": self.psi_start,
            "psis": self.psis.tolist(),
            "q": [listed(row) for row in self.q],
            "manipulability": listed(self.manipulability),
            "sigma_min_augmented": listed(self.sigma_min_augmented),
            "stopped": list(self.stopped),
        }


def sweep_self_motion(arm: SEWArm, q: ArrayLike, n: int = 181, max_step: float = 0.05) -> SelfMotionSweep:
    """:func:`self_motion` from q up to π and down to −π on the grid linspace(−π, π, n)."""
    if not (isinstance(n, (int, np.integer)) and n >= 2):
        raise ValueError(f"n must be an integer >= 2 (number of psi samples), got {n!r}")
    q = joint_vector(q, 7)
    psi0 = arm.elbow_angle(q)
    grid = np.linspace(-np.pi, np.pi, int(n))
    rows = np.full((len(grid), 7), np.nan)
    stopped: list[str] = []
    for mask, order in ((grid >= psi0, 1), (grid < psi0, -1)):
        index = np.flatnonzero(mask)[::order]
        try:
            rows[index] = self_motion(arm, q, grid[index], max_step=max_step)
        except SelfMotionDiscontinuity as exc:
            rows[index[: len(exc.rows)]] = exc.rows
            stopped.append(str(exc))
    manip = np.full(len(grid), np.nan)
    sigma = np.full(len(grid), np.nan)
    for k, row in enumerate(rows):
        if np.all(np.isfinite(row)):
            rep = singularities(arm, row)
            manip[k], sigma[k] = rep.manipulability, rep.sigma_min_augmented
    return SelfMotionSweep(q, float(psi0), grid, rows, manip, sigma, tuple(stopped))
