"""What an evaluator is: the :class:`Evaluator` protocol, :class:`ArmState`, and helpers both use.

An evaluator turns joint angles into every quantity of an arm for one fixed set of frames (link
frames, S, E, W, end effector) and one SEW angle. ``point`` and ``frame`` arguments arrive as
link-frame indices already checked by the arm; ``frame`` −1 means the model's world frame.
Quantities facing the paper are [ω; v] (eq. 7).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from .._checks import joint_vector
from ..sew import SEWAngle, SEWGeometry
from ..sew.base import ElbowTolerances

__all__ = ["ArmState", "Evaluator", "FrameSet", "ThreadData", "writable_q"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class FrameSet:
    """Pinocchio frame ids the arm reads: link frames (F_0 first), S, E, W and the end effector."""

    links: tuple[int, ...]
    shoulder: int
    elbow: int
    wrist: int
    end_effector: int


@dataclass(frozen=True)
class ArmState:
    """Everything the arm computes at q (leading axis N when q was a batch).

    Attributes:
        q: the configuration(s), (…, 7).
        frames: ^0T of every link frame, (…, F, 4, 4).
        end_effector: ^0T_ee, (…, 4, 4).
        jacobian0: ^0J_ee at O_ee in the model's world frame, rows [ω; v], (…, 6, 7).
        elbow: the geometry of ψ (k1207.sew.SEWGeometry; ψ NaN where undefined).
        elbow_jacobian: J^ψ, (…, 7), NaN where ψ is undefined.
    """

    q: Array
    frames: Array
    end_effector: Array
    jacobian0: Array
    elbow: SEWGeometry
    elbow_jacobian: Array

    @property
    def batched(self) -> bool:
        return self.q.ndim == 2


class Evaluator(Protocol):
    """The chain evaluation behind an arm (compiled kernels, or Pinocchio)."""

    name: str
    sew: SEWAngle
    tolerances: ElbowTolerances

    def fk(self, q: ArrayLike) -> Array: ...
    def link_transforms(self, q: ArrayLike) -> Array: ...
    def jacobian(self, q: ArrayLike, point: int, frame: int) -> Array: ...
    def elbow_angle(self, q: ArrayLike) -> Any: ...
    def elbow_jacobian(self, q: ArrayLike) -> Array: ...
    def augmented_jacobian(self, q: ArrayLike, point: int, frame: int, out: Array | None = None) -> Array:
        """J^A; with ``out`` (checked by ``_checks.output_array``) written into it and returned."""
        ...

    def geometry(self, q: ArrayLike) -> SEWGeometry: ...
    def state(self, q: ArrayLike) -> ArmState: ...


class ThreadData:
    """One ``pinocchio.Data`` of a model per thread: Pinocchio writes into its Data, so threads must
    not share one. :meth:`get` creates the calling thread's on first use."""

    def __init__(self, model: pin.Model) -> None:
        self._model = model
        self._local = threading.local()

    def get(self) -> pin.Data:
        d = getattr(self._local, "data", None)
        if d is None:
            d = self._local.data = self._model.createData()
        return d


def writable_q(q: Any) -> Array:
    """q validated (shape (7,) or (N, 7), finite, real) as a C-contiguous, writable float64 array.

    Read-only inputs (``np.frombuffer``, ``flags.writeable = False``) are copied: numba's kernels
    are compiled for writable arrays only.
    """
    arr = joint_vector(q, batch=True)
    if not (arr.flags.c_contiguous and arr.flags.writeable):
        arr = np.array(arr, dtype=np.float64, order="C", copy=True)
    return arr
