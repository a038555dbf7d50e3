"""SEWArm: a 7-DOF arm as a Pinocchio model plus the frames whose origins are S, E, W.

One evaluation per configuration: :meth:`SEWArm.state` runs Pinocchio once
(``computeJointJacobians`` and the frame placements) and returns an immutable :class:`ArmState`
from which every quantity (0T_ee, ^rJ_a, ψ, J^ψ, J^A, the margins) is read.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ._checks import index_in_range, joint_vector, unit_vector
from .elbow import ElbowGeometry, ElbowTolerances
from .exceptions import UnknownFrame
from .sew import ConventionalSEW, SEWAngle, StereographicGeometry, make_sew

__all__ = ["ArmState", "SEWArm"]

Array = NDArray[np.float64]
FrameRef = int | str | None
_UP = np.array([0.0, 0.0, 1.0])  # the default V̂


def _omega_v(J_pinocchio: Array) -> Array:
    """Pinocchio's [v; ω] rows reordered to the paper's [ω; v] (eq. 7). The only place this happens."""
    return np.concatenate((J_pinocchio[..., 3:, :], J_pinocchio[..., :3, :]), axis=-2)


def _skew(r: Array) -> Array:
    """r̃ with r̃ y = r × y, batched over leading axes."""
    S = np.zeros(r.shape[:-1] + (3, 3))
    S[..., 0, 1], S[..., 0, 2] = -r[..., 2], r[..., 1]
    S[..., 1, 0], S[..., 1, 2] = r[..., 2], -r[..., 0]
    S[..., 2, 0], S[..., 2, 1] = -r[..., 1], r[..., 0]
    return S


@dataclass(frozen=True)
class ArmState:
    """Everything the arm computes at q (leading axis N when q was a batch).

    Attributes:
        q: the configuration(s), (…, nq).
        frames: ^0T of every link frame, (…, F, 4, 4).
        end_effector: ^0T_ee, (…, 4, 4).
        jacobian0: ^0J_ee, the end-effector Jacobian at O_ee in F_0, rows [ω; v], (…, 6, nv).
        elbow: S, E, W geometry and ψ (NaN where undefined); a StereographicGeometry for that angle.
        elbow_jacobian: J^ψ, (…, nv), NaN where ψ is undefined.
    """

    q: Array
    frames: Array
    end_effector: Array
    jacobian0: Array
    elbow: ElbowGeometry | StereographicGeometry
    elbow_jacobian: Array

    @property
    def batched(self) -> bool:
        return self.q.ndim == 2


class SEWArm:
    """A 7-DOF serial arm with shoulder, elbow and wrist points for the elbow angle ψ.

    Args:
        model: Pinocchio model with 7 degrees of freedom.
        shoulder, elbow, wrist: names of frames whose origins are S, E, W.
        end_effector: name of the end-effector frame.
        vertical: V̂, the reference direction of ψ, in the base frame (normalised here).
        link_frames: frames that ``point``/``frame`` indices refer to; the first is the base
            F_0. Defaults to the base link plus the child link of every joint. Poses (``fk``,
            ``link_transforms``), S, E, W and V̂ are in the model's world frame, which is F_0
            whenever the first link frame is the root link (the default).
        tolerances: margins below which ψ is reported undefined.
        sew: which SEW angle ψ is: ``"conventional"`` (eq. 6, about ``vertical``),
            ``"stereographic"`` (Elias and Wen; singular half-line along −``vertical``), or a
            :class:`~k1207.sew.ConventionalSEW` / :class:`~k1207.sew.StereographicSEW`.

    Attributes ``urdf`` (text), ``urdf_path``, ``locked_joints`` and ``package_dirs`` describe
    where the model came from (set by :meth:`from_urdf`; ``urdf`` also by :class:`~k1207.K1207`).

    Raises :class:`~k1207.UnknownFrame` for frame names the model lacks, and ``ValueError`` for a
    model that is not 7-DOF or S, E, W that coincide (:meth:`_check_distinct_points`).
    """

    urdf: str | None = None
    urdf_path: Path | None = None
    locked_joints: tuple[str, ...] = ()
    package_dirs: tuple[str, ...] = ()

    def __init__(
        self,
        model: pin.Model,
        *,
        shoulder: str,
        elbow: str,
        wrist: str,
        end_effector: str,
        vertical: ArrayLike = (0.0, 0.0, 1.0),
        link_frames: Sequence[str] | None = None,
        tolerances: ElbowTolerances = ElbowTolerances(),
        sew: str | SEWAngle = "conventional",
    ) -> None:
        if model.nq != 7 or model.nv != 7:
            raise ValueError(
                f"SEWArm needs a 7-DOF model (nq = nv = 7), got nq = {model.nq}, nv = {model.nv} "
                f"(joints: {', '.join(model.names[1:])}); lock extra joints with SEWArm.from_urdf(locked_joints=...) "
                "or pinocchio.buildReducedModel"
            )
        self.model = model
        self.data = model.createData()
        self.vertical = unit_vector(vertical)
        if not isinstance(tolerances, ElbowTolerances):
            raise ValueError(f"tolerances must be an ElbowTolerances(collinear=…, vertical=…), got {tolerances!r}")
        self.tolerances = tolerances
        self.sew = make_sew(sew, self.vertical)
        if isinstance(self.sew, ConventionalSEW):  # one V̂: the angle's (the fast kernels read self.vertical)
            if not np.array_equal(self.vertical, self.sew.vertical) and not np.array_equal(self.vertical, _UP):
                raise ValueError(
                    f"vertical {tuple(self.vertical.tolist())} contradicts the vertical of {self.sew!r}: give one"
                )
            self.vertical = self.sew.vertical
        if link_frames is None:
            link_frames = [model.frames[self._base_frame()].name] + [
                model.frames[i].name for i in self._joint_child_frames()
            ]
        self.link_frame_names = tuple(link_frames)
        self._link_ids = [self._frame_id(n, "link frame") for n in self.link_frame_names]
        base = model.frames[self._link_ids[0]]  # F_0: ^0J needs no rotation when it is the world frame
        self._base_is_world = base.parentJoint == 0 and np.array_equal(base.placement.rotation, np.eye(3))
        self.shoulder, self.elbow, self.wrist, self.end_effector = shoulder, elbow, wrist, end_effector
        roles = ((shoulder, "shoulder"), (elbow, "elbow"), (wrist, "wrist"))
        self._sew_ids = [self._frame_id(n, role) for n, role in roles]
        self._ee_id = self._frame_id(end_effector, "end_effector")
        self._check_distinct_points()

    @classmethod
    def from_urdf(
        cls,
        path: str | Path,
        *,
        shoulder: str,
        elbow: str,
        wrist: str,
        end_effector: str,
        vertical: ArrayLike = (0.0, 0.0, 1.0),
        sew: str | SEWAngle = "conventional",
        locked_joints: Sequence[str] = (),
        package_dirs: Sequence[str | Path] = (),
        **kwargs: Any,
    ) -> SEWArm:
        """An arm from a URDF file; S, E, W and the end effector are URDF link (or joint) names.

        ``locked_joints`` are fixed at their neutral value (e.g. gripper fingers) so that 7 remain.
        The URDF text, its path, the locked joints and ``package_dirs`` (where ``package://`` mesh
        paths resolve) are kept as :attr:`urdf`, :attr:`urdf_path`, :attr:`locked_joints` and
        :attr:`package_dirs` so a viewer can rebuild the visual model. Other keyword arguments
        (``link_frames``, ``tolerances``) go to :class:`SEWArm`.
        """
        path = Path(path)
        if not path.is_file():
            raise ValueError(f"URDF file {str(path)!r} " + ("is not a file" if path.exists() else "does not exist"))
        model = pin.buildModelFromUrdf(str(path))
        unknown = [n for n in locked_joints if not model.existJointName(n)]
        if unknown:
            joints = ", ".join(model.names[1:])
            raise UnknownFrame(f"locked joints {unknown} are not in {path.name}; its joints: {joints}")
        if locked_joints:
            ids = [model.getJointId(n) for n in locked_joints]
            model = pin.buildReducedModel(model, ids, pin.neutral(model))
        arm = cls(
            model, shoulder=shoulder, elbow=elbow, wrist=wrist, end_effector=end_effector, vertical=vertical, sew=sew,
            **kwargs,
        )
        arm.urdf = path.read_text(encoding="utf-8")
        arm.urdf_path = path
        arm.locked_joints = tuple(locked_joints)
        arm.package_dirs = tuple(str(p) for p in package_dirs)
        return arm

    def __repr__(self) -> str:
        source = f"{self.urdf_path.name!r}" if self.urdf_path is not None else f"<{self.model.name or 'model'}>"
        return (
            f"SEWArm({source}, shoulder={self.shoulder!r}, elbow={self.elbow!r}, wrist={self.wrist!r}, "
            f"end_effector={self.end_effector!r}, sew={self.sew!r})"
        )

    # -- frames ---------------------------------------------------------------------------------

    def _joint_child_frames(self) -> list[int]:
        ids = []
        for joint_id in range(1, self.model.njoints):
            bodies = [
                i for i, f in enumerate(self.model.frames) if f.parentJoint == joint_id and f.type == pin.FrameType.BODY
            ]
            ids.append(bodies[0] if bodies else self.model.getFrameId(self.model.names[joint_id]))
        return ids

    def _base_frame(self) -> int:
        """The root link's frame (a body frame on the universe joint), else the universe frame."""
        bodies = [i for i, f in enumerate(self.model.frames) if f.parentJoint == 0 and f.type == pin.FrameType.BODY]
        return bodies[0] if bodies else 0

    def _frame_id(self, name: str, role: str) -> int:
        if not isinstance(name, str) or not self.model.existFrame(name):
            links = ", ".join(f.name for f in self.model.frames if f.type == pin.FrameType.BODY)
            raise UnknownFrame(f"{role} frame {name!r} is not in the model; its links: {links}")
        return int(self.model.getFrameId(name))

    def _check_distinct_points(self, tol: float = 1e-9) -> None:
        """Raise if two of S, E, W coincide generically: within ``tol`` m at the neutral configuration
        and at four seeded random ones. (Meeting at a few special configurations is allowed: ψ is then
        undefined there, reported by the margins.)"""
        qs = np.array([pin.neutral(self.model), *np.random.default_rng(7).uniform(-np.pi, np.pi, (4, 7))])
        points = self._placements(qs, self._sew_ids)[..., :3, 3][:, [0, 1, 2, 0]]  # S, E, W, S per q
        gaps = np.linalg.norm(np.diff(points, axis=1), axis=-1)  # |E − S|, |W − E|, |S − W|
        names = ((self.shoulder, self.elbow), (self.elbow, self.wrist), (self.wrist, self.shoulder))
        for k, (a, b) in enumerate(names):
            if np.all(gaps[:, k] <= tol):
                raise ValueError(
                    f"the origins of {a!r} and {b!r} coincide (distance <= {tol:g} m at the neutral and at random "
                    "configurations): S, E and W must be three distinct points"
                )

    def _link_index(self, ref: FrameRef, default: int, role: str) -> int:
        if ref is None:
            return default
        if isinstance(ref, str):
            if ref not in self.link_frame_names:
                raise UnknownFrame(f"{role} {ref!r} is not a link frame; expected one of {self.link_frame_names}")
            return self.link_frame_names.index(ref)
        return index_in_range(ref, len(self.link_frame_names), role)

    # -- the one evaluation ---------------------------------------------------------------------

    def _evaluate(self, q: Array) -> tuple[Array, Array, Array, Array]:
        """One Pinocchio pass: link frames, ^0T_ee, ^0J_ee [ω; v], and S/E/W points and point Jacobians."""
        model, data = self.model, self.data
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        frames = np.array([data.oMf[i].homogeneous for i in self._link_ids])
        ee = data.oMf[self._ee_id].homogeneous
        J_ee = _omega_v(pin.getFrameJacobian(model, data, self._ee_id, pin.LOCAL_WORLD_ALIGNED))
        sew = np.array(
            [
                np.column_stack(
                    (
                        data.oMf[i].translation,
                        pin.getFrameJacobian(model, data, i, pin.LOCAL_WORLD_ALIGNED)[:3],
                    )
                )
                for i in self._sew_ids
            ]
        )  # (3 points, 3, 1 + nv): each point and its linear Jacobian (eqs. 17, 18)
        return frames, ee, J_ee, sew

    def _placements(self, q: Array, ids: Sequence[int]) -> Array:
        """^0T of the frames ``ids`` by forward kinematics alone (no Jacobians), for a validated q (nq,) or (N, nq):
        (len(ids), 4, 4) or (N, len(ids), 4, 4)."""
        model, data = self.model, self.data
        Q = np.atleast_2d(q)
        out = np.empty((len(Q), len(ids), 4, 4))
        for n, qi in enumerate(Q):
            pin.framesForwardKinematics(model, data, qi)
            for k, i in enumerate(ids):
                out[n, k] = data.oMf[i].homogeneous
        return out[0] if q.ndim == 1 else out

    def _geometry(self, q: ArrayLike) -> ElbowGeometry | StereographicGeometry:
        """S, E, W geometry and ψ at q from forward kinematics alone (what ψ and the margins need)."""
        P = self._placements(joint_vector(q, self.model.nq, batch=True), self._sew_ids)[..., :3, 3]
        return self.sew.geometry(P[..., 0, :], P[..., 1, :], P[..., 2, :], self.tolerances)

    def state(self, q: ArrayLike) -> ArmState:
        """Evaluate everything at q, shape (7,) or (N, 7) (N = 0 gives empty stacked arrays)."""
        q = joint_vector(q, self.model.nq, batch=True)
        Q = np.atleast_2d(q)
        rows = [self._evaluate(qi) for qi in Q] or [self._evaluate(pin.neutral(self.model))]  # N = 0: shapes only
        frames, ee, J_ee, sew = (np.array([r[k] for r in rows])[: len(Q)] for k in range(4))
        if q.ndim == 1:
            frames, ee, J_ee, sew = frames[0], ee[0], J_ee[0], sew[0]
        points, jacobians = sew[..., 0], sew[..., 1:]
        geometry = self.sew.geometry(points[..., 0, :], points[..., 1, :], points[..., 2, :], self.tolerances)
        J_S, J_E, J_W = (jacobians[..., k, :, :] for k in range(3))
        J_psi = self.sew.jacobian(geometry, J_S, J_E, J_W)  # type: ignore[arg-type]
        return ArmState(q, frames, ee, J_ee, geometry, J_psi)

    def _defined_state(self, q: ArrayLike) -> ArmState:
        """The state, raising ElbowAngleUndefined for a single configuration where ψ is undefined."""
        st = self.state(q)
        if not st.batched:
            self.sew.raise_if_undefined(st.elbow)  # type: ignore[arg-type]
        return st

    # -- quantities -----------------------------------------------------------------------------

    def fk(self, q: ArrayLike) -> Array:
        """^0T_ee, (4, 4) or (N, 4, 4)."""
        return self._placements(joint_vector(q, self.model.nq, batch=True), [self._ee_id])[..., 0, :, :]

    def link_transforms(self, q: ArrayLike) -> Array:
        """^0T_i of every link frame, (F, 4, 4) or (N, F, 4, 4)."""
        return self._placements(joint_vector(q, self.model.nq, batch=True), self._link_ids)

    def _jacobian_from(self, st: ArmState, point: FrameRef, frame: FrameRef) -> Array:
        a = self._link_index(point, -1, "point")
        r = self._link_index(frame, 0, "frame")
        J = st.jacobian0
        if point is not None and self._link_ids[a] != self._ee_id:  # (K1207's default point 7 is the end effector)
            offset = st.frames[..., a, :3, 3] - st.end_effector[..., :3, 3]
            J = J.copy()
            J[..., 3:, :] -= _skew(offset) @ J[..., :3, :]  # v_a = v_ee + ω × (O_a − O_ee), eq. 8
        if r != 0 or not self._base_is_world:
            R = np.swapaxes(st.frames[..., r, :3, :3], -1, -2)  # ^rR_0
            J = np.concatenate((R @ J[..., :3, :], R @ J[..., 3:, :]), axis=-2)
        return J

    def jacobian(self, q: ArrayLike, point: FrameRef = None, frame: FrameRef = None) -> Array:
        """^rJ_a, rows [ω; v] as in eq. 7 (Pinocchio orders [v; ω]), (6, 7) or (N, 6, 7).

        The velocity of an end-effector-fixed frame instantaneously at the origin of link frame
        ``point`` (default: the end effector), represented in link frame ``frame`` (default: the
        base F_0). Both are indices into :attr:`link_frame_names` or names from it.
        """
        return self._jacobian_from(self.state(q), point, frame)

    def elbow_angle(self, q: ArrayLike) -> Any:
        """ψ (eq. 6, or the stereographic angle: :attr:`sew`) in (−π, π]: a float, or (N,) with NaN
        where undefined (see :meth:`margins`).

        Raises :class:`k1207.ElbowAngleUndefined` for a single configuration where ψ is undefined.
        """
        geometry = self._geometry(q)
        psi = geometry.psi
        if np.ndim(psi) == 0:
            self.sew.raise_if_undefined(geometry)  # type: ignore[arg-type]
            return float(psi)
        return psi

    def elbow_jacobian(self, q: ArrayLike) -> Array:
        """J^ψ (eq. 20 for the conventional angle), (7,) or (N, 7) with NaN rows where ψ is undefined."""
        return self._defined_state(q).elbow_jacobian

    def augmented_jacobian(self, q: ArrayLike, point: FrameRef = None, frame: FrameRef = None) -> Array:
        """J^A = [^rJ_a; J^ψ], rows [ω; v; ψ̇], (7, 7) or (N, 7, 7); the top block as in :meth:`jacobian`."""
        st = self._defined_state(q)
        top = self._jacobian_from(st, point, frame)
        return np.concatenate((top, st.elbow_jacobian[..., None, :]), axis=-2)

    def margins(self, q: ArrayLike) -> dict[str, Any]:
        """Distances to the sets where ψ is undefined.

        ``p_norm`` is ‖p‖ in metres (distance of E from line SW); ``vertical_margin`` is
        ‖ŵ × V̂‖ (sine of the angle between SW and the vertical line) for the conventional angle,
        ``singular_margin`` is ‖ŵ − ê_t‖ for the stereographic one; ``w_norm`` is ‖w‖ = |SW| in
        metres (J^ψ grows like 1/‖w‖ as W nears S, and ψ is undefined at W = S); ``defined`` is
        False where any is at or below :attr:`tolerances`.
        """
        return self.sew.margins(self._geometry(q))  # type: ignore[arg-type]

    # -- redundancy resolution (k1207.ik) -------------------------------------------------------

    def ik(self, T: ArrayLike, psi: float, q0: ArrayLike | None = None, tol: float = 1e-12, **kwargs: Any) -> Any:
        """q with 0T_ee(q) = T and ψ(q) = psi: an ``IKResult`` (:func:`k1207.ik.solve`, arguments of
        :func:`k1207.ik.solve_ik`; the compiled loop when the kernels take this arm, else Python).

        Batch form: ``ik(Ts (N, 4, 4), psis (N,), q0s=None)`` → :class:`k1207.ik.IKBatchResult`
        (:func:`k1207.ik.solve_batch`, rows over both cores).
        """
        from . import ik

        if np.ndim(T) == 3:
            return ik.solve_batch(self, T, psi, q0s=kwargs.pop("q0s", q0), tol=tol, **kwargs)
        return ik.solve(self, T, psi, q0=q0, tol=tol, **kwargs)

    def self_motion(self, q: ArrayLike, psis: ArrayLike, **kwargs: Any) -> Array:
        """Configurations along the self-motion of 0T_ee(q) at each ψ: :func:`k1207.ik.self_motion`."""
        from . import ik

        return ik.self_motion(self, q, psis, **kwargs)

    def singularities(self, q: ArrayLike, **kwargs: Any) -> Any:
        """Manipulability, σ_min of J^ee and J^A, margins, classification: :func:`k1207.ik.singularities`."""
        from . import ik

        return ik.singularities(self, q, **kwargs)
