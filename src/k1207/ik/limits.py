"""Joint limits of an arm's model as IK uses them: wrapped or clamped joints, seeds."""

from __future__ import annotations

import weakref
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..angles import wrap_angles

if TYPE_CHECKING:
    from ..arm import SEWArm

__all__ = ["JointLimits"]

Array = NDArray[np.float64]
_REVOLUTE: weakref.WeakKeyDictionary[Any, NDArray[np.bool_]] = weakref.WeakKeyDictionary()  # per arm: joint types


def _revolute(model: Any) -> NDArray[np.bool_]:
    """Which of the 7 joints are bounded revolute joints (Pinocchio's joint types)."""
    revolute = np.zeros(7, dtype=bool)
    for j in range(1, model.njoints):
        joint = model.joints[j]
        name = joint.shortname()
        if joint.nq == 1 and name.startswith("JointModelR") and "Unbounded" not in name:
            revolute[joint.idx_q] = True
    return revolute


@dataclass(frozen=True)
class JointLimits:
    lower: Array
    upper: Array
    wrap: NDArray[np.bool_]  # revolute with a range ≥ 2π: wrap into [lower, lower + 2π)
    clamp: NDArray[np.bool_]  # finite range otherwise: clamp

    @classmethod
    def of(cls, arm: SEWArm) -> JointLimits:
        model = arm.model
        lo = np.array(model.lowerPositionLimit, dtype=np.float64)
        hi = np.array(model.upperPositionLimit, dtype=np.float64)
        finite = np.isfinite(lo) & np.isfinite(hi) & (hi - lo < 1e300)
        # the joint types are read once per arm (most of the cost); the limits are read every time
        try:
            revolute = _REVOLUTE.get(arm)
        except TypeError:  # not weakly referable
            revolute = None
        if revolute is None:
            revolute = _revolute(model)
            try:
                _REVOLUTE[arm] = revolute
            except TypeError:
                pass
        wrap = finite & revolute & (hi - lo >= 2 * np.pi - 1e-3)  # ±π, also when written with few digits
        return cls(lo, hi, wrap, finite & ~wrap)

    def project(self, q: Array) -> Array:
        q = q.copy()
        w = self.wrap
        q[w] = self.lower[w] + np.mod(q[w] - self.lower[w], 2 * np.pi)
        c = self.clamp | self.wrap  # clip after wrapping too: a range just short of 2π loses a sliver
        q[c] = np.clip(q[c], self.lower[c], self.upper[c])
        return q

    def difference(self, a: Array, b: Array) -> Array:
        """a − b, (…, 7), with the wrapped joints' differences taken into (−π, π]."""
        d = a - b
        d[..., self.wrap] = wrap_angles(d[..., self.wrap])
        return d

    def seeds(self, count: int) -> Array:
        lo = np.where(self.wrap | self.clamp, self.lower, -np.pi)
        hi = np.where(self.wrap | self.clamp, self.upper, np.pi)
        rng = np.random.default_rng(1207)  # deterministic seeds
        first = self.project(0.5 * (lo + hi))
        return np.vstack((first, rng.uniform(lo, hi, size=(count - 1, 7))))
