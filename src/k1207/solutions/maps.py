"""Batch forms over many poses, for maps: :func:`count_map`, :func:`feasible_fraction_map`,
:func:`psi_intervals_batch`.

Each pose is solved by the single-pose call (:func:`~k1207.solutions.ik_all`,
:func:`~k1207.solutions.psi_intervals`) on the IK thread pool, one task per pose: the loop tracer
releases the GIL, so the poses share both cores, and every result equals the single-pose call's.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import IncompleteSearch
from ..ik.native import _pool
from ..ik.task import rigid_transform
from .every import ik_all
from .intervals import psi_intervals

if TYPE_CHECKING:
    from ..arm import SEWArm

__all__ = ["count_map", "feasible_fraction_map", "fraction", "psi_intervals_batch"]

Array = NDArray[np.float64]
R = TypeVar("R")


def _poses(Ts: ArrayLike) -> Array:
    """Ts as (N, 4, 4) float64 rigid transforms (each projected like a single-pose call), or ValueError."""
    raw = np.asarray(Ts)
    if raw.dtype.kind not in "iuf" or raw.ndim != 3 or raw.shape[1:] != (4, 4):
        raise ValueError(
            f"Ts must be an (N, 4, 4) array of homogeneous transforms, got shape {raw.shape}, dtype {raw.dtype}"
        )
    if not np.all(np.isfinite(raw)):
        raise ValueError(f"Ts must be finite; NaN or inf at index {np.argwhere(~np.isfinite(raw)).tolist()[:5]}")
    out = np.empty(raw.shape)
    for i, T in enumerate(raw):
        out[i] = rigid_transform(T, name=f"Ts[{i}]")
    return out


def _psis(psi: float | ArrayLike, n: int) -> Array:
    """ψ as (N,) float64: one angle for every pose or one per pose, finite, or ValueError."""
    raw = np.asarray(psi)
    if raw.dtype.kind not in "iuf":
        raise ValueError(f"psi must be real numbers (radians), got dtype {raw.dtype}")
    if raw.shape not in ((), (n,)):
        raise ValueError(f"psi must be one angle or one per pose, shape () or ({n},), got shape {raw.shape}")
    arr = np.broadcast_to(raw.astype(np.float64), (n,))
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"psi must be finite; NaN or inf at index {np.flatnonzero(~np.isfinite(arr)).tolist()[:5]}")
    return arr


def _each(fn: Callable[[int], R], n: int, threads: bool) -> list[R | None]:
    """[fn(0), …, fn(n − 1)] on the pool (one task per pose: a pose takes milliseconds, a task
    tens of µs); None for a pose whose loops cannot be traced whole (IncompleteSearch)."""

    def safe(i: int) -> R | None:
        try:
            return fn(i)
        except IncompleteSearch:
            return None

    if not threads or n < 2:
        return [safe(i) for i in range(n)]
    return [f.result() for f in [_pool().submit(safe, i) for i in range(n)]]


def _complete(results: list[R | None], incomplete: bool) -> None:
    if not incomplete and any(r is None for r in results):
        bad = [i for i, r in enumerate(results) if r is None]
        raise IncompleteSearch(
            f"the self-motion loops of poses {bad[:5]} could not be traced whole (singular poses?); "
            "pass incomplete=True to mark them instead"
        )


def count_map(
    arm: SEWArm, Ts: ArrayLike, psi: float | ArrayLike, *, incomplete: bool = False, threads: bool = True
) -> NDArray[np.int64]:
    """Number of configurations inside the joint limits with pose Ts[i] and elbow angle ψ, (N,) int:
    ``len(arm.ik_all(Ts[i], psi[i]))`` per pose (ψ one angle or one per pose); 0 out of reach.

    A pose whose loops cannot be traced whole raises :class:`~k1207.exceptions.IncompleteSearch`,
    or with ``incomplete=True`` counts −1. ``threads=False`` solves the poses one by one.
    """
    poses = _poses(Ts)
    psis = _psis(psi, len(poses))
    found = _each(lambda i: len(ik_all(arm, poses[i], float(psis[i]))), len(poses), threads)
    _complete(found, incomplete)
    return np.array([-1 if m is None else m for m in found], dtype=np.int64)


def psi_intervals_batch(
    arm: SEWArm, Ts: ArrayLike, *, incomplete: bool = False, threads: bool = True
) -> list[list[tuple[float, float]] | None]:
    """``arm.psi_intervals(Ts[i])`` for every pose: a list of N lists of (lo, hi); with
    ``incomplete=True`` None for a pose whose loops cannot be traced whole (else IncompleteSearch)."""
    poses = _poses(Ts)
    found = _each(lambda i: psi_intervals(arm, poses[i]), len(poses), threads)
    _complete(found, incomplete)
    return found


def feasible_fraction_map(arm: SEWArm, Ts: ArrayLike, *, incomplete: bool = False, threads: bool = True) -> Array:
    """Fraction of the ψ circle feasible inside the joint limits at each pose, (N,) in [0, 1]: the
    total length of ``arm.psi_intervals(Ts[i])`` / 2π; 0 out of reach; NaN with ``incomplete=True``
    for a pose whose loops cannot be traced whole (else IncompleteSearch)."""
    found = psi_intervals_batch(arm, Ts, incomplete=incomplete, threads=threads)
    return np.array([np.nan if iv is None else fraction(iv) for iv in found])


def fraction(intervals: list[tuple[float, float]]) -> float:
    """Total length of disjoint (lo, hi) ψ intervals / 2π."""
    return float(sum(hi - lo for lo, hi in intervals) / (2 * np.pi))
