"""The Pinocchio evaluator: the reference, and the fallback for models the kernels cannot take.

Poses and Jacobians come from Pinocchio (``computeJointJacobians``, ``getFrameJacobian``); ψ and
J^ψ from the SEW angle's one compiled formula (k1207.sew) on Pinocchio's S, E, W and their point
Jacobians. Each thread gets its own ``pinocchio.Data``, so one evaluator may be shared between
threads.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from .._checks import output_array
from ..sew import SEWAngle, SEWGeometry, sew_geometry
from ..sew._formula import psi_jacobian_rows
from ..sew.base import ElbowTolerances
from ..spatial import jacobian_from_state, omega_v
from .base import ArmState, FrameSet, ThreadData, writable_q

__all__ = ["PinocchioEvaluator"]

Array = NDArray[np.float64]


class PinocchioEvaluator:
    """Every quantity of the arm from Pinocchio (any 7-DOF model)."""

    name = "pinocchio"

    def __init__(self, model: pin.Model, frames: FrameSet, sew: SEWAngle, tolerances: ElbowTolerances) -> None:
        from .. import kernels

        kernels.load()  # ψ and J^ψ run k1207.sew's compiled formula
        self.model, self.frames, self.sew, self.tolerances = model, frames, sew, tolerances
        self._data = ThreadData(model)

    @property
    def compiled(self) -> None:
        return None

    @property
    def data(self) -> pin.Data:
        """The calling thread's ``pinocchio.Data`` (one per thread: Pinocchio writes into it)."""
        return self._data.get()

    def placements(self, q: Array, ids: Sequence[int]) -> Array:
        """^0T of frames ``ids`` by forward kinematics alone, for a validated q (7,) or (N, 7)."""
        model, data = self.model, self.data
        Q = np.atleast_2d(q)
        out = np.empty((len(Q), len(ids), 4, 4))
        for n, qi in enumerate(Q):
            pin.framesForwardKinematics(model, data, qi)
            for k, i in enumerate(ids):
                out[n, k] = data.oMf[i].homogeneous
        return out[0] if q.ndim == 1 else out

    def _evaluate(self, q: Array) -> tuple[Array, Array, Array, Array, Array]:
        """One Pinocchio pass: link frames, ^0T_ee, ^0J_ee [ω; v], S/E/W points and point Jacobians."""
        model, data, f = self.model, self.data, self.frames
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        links = np.array([data.oMf[i].homogeneous for i in f.links])
        ee = data.oMf[f.end_effector].homogeneous
        J_ee = omega_v(pin.getFrameJacobian(model, data, f.end_effector, pin.LOCAL_WORLD_ALIGNED))
        ids = (f.shoulder, f.elbow, f.wrist)
        points = np.array([data.oMf[i].translation for i in ids])
        J_points = np.array([pin.getFrameJacobian(model, data, i, pin.LOCAL_WORLD_ALIGNED)[:3] for i in ids])
        return links, ee, J_ee, points, J_points  # eqs. 17, 18: the linear Jacobians of S, E, W

    def state(self, q: ArrayLike) -> ArmState:
        Q = writable_q(q)
        rows = [self._evaluate(qi) for qi in np.atleast_2d(Q)] or [self._evaluate(pin.neutral(self.model))]
        links, ee, J_ee, points, J_points = (np.array([r[k] for r in rows])[: len(np.atleast_2d(Q))] for k in range(5))
        g = sew_geometry(self.sew, points[:, 0], points[:, 1], points[:, 2], self.tolerances)
        jpsi = np.empty((len(links), 7))
        psi_jacobian_rows(g.rows, np.ascontiguousarray(J_points), jpsi)  # eq. 20
        if Q.ndim == 1:
            links, ee, J_ee, jpsi = links[0], ee[0], J_ee[0], jpsi[0]
            g = SEWGeometry.from_rows(self.sew, g.rows[0], self.tolerances)
        return ArmState(Q, links, ee, J_ee, g, jpsi)

    def geometry(self, q: ArrayLike) -> SEWGeometry:
        f = self.frames
        P = self.placements(writable_q(q), (f.shoulder, f.elbow, f.wrist))[..., :3, 3]
        return sew_geometry(self.sew, P[..., 0, :], P[..., 1, :], P[..., 2, :], self.tolerances)

    def fk(self, q: ArrayLike) -> Array:
        return self.placements(writable_q(q), [self.frames.end_effector])[..., 0, :, :]

    def link_transforms(self, q: ArrayLike) -> Array:
        return self.placements(writable_q(q), self.frames.links)

    def _jacobian_from(self, st: ArmState, point: int, frame: int) -> Array:
        if point >= 0 and self.frames.links[point] == self.frames.end_effector:
            point = -1
        return jacobian_from_state(st.frames, st.end_effector, st.jacobian0, point, frame)

    def jacobian(self, q: ArrayLike, point: int, frame: int) -> Array:
        return self._jacobian_from(self.state(q), point, frame)

    def elbow_angle(self, q: ArrayLike) -> Any:
        g = self.geometry(q)
        if np.ndim(g.psi) == 0:
            g.raise_if_undefined()
            return float(g.psi)
        return g.psi

    def _defined_state(self, q: ArrayLike) -> ArmState:
        st = self.state(q)
        if not st.batched:
            st.elbow.raise_if_undefined()
        return st

    def elbow_jacobian(self, q: ArrayLike) -> Array:
        return self._defined_state(q).elbow_jacobian

    def augmented_jacobian(self, q: ArrayLike, point: int, frame: int, out: Array | None = None) -> Array:
        Q = writable_q(q)
        if out is not None:
            output_array(out, Q.shape[:-1] + (7, 7), Q)
        st = self._defined_state(Q)
        J = np.concatenate((self._jacobian_from(st, point, frame), st.elbow_jacobian[..., None, :]), axis=-2)
        if out is None:
            return J
        out[...] = J
        return out
