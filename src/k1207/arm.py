"""SEWArm: a 7-DOF arm as a chain evaluator plus a SEW angle.

The arm owns the names (link frames, S, E, W, end effector), checks ``point``/``frame``
arguments and hands every evaluation to its evaluator (:mod:`k1207.evaluators`: the compiled
kernels, or Pinocchio for models they cannot take). The SEW angle (:mod:`k1207.sew`) says what ψ
is. Redundancy resolution (:mod:`k1207.ik`) is a client of the arm.

No evaluation state is kept on the arm: one arm may be shared between threads.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ._checks import index_in_range, unit_vector
from .evaluators import ArmState, FrameSet, make_evaluator
from .evaluators.base import ThreadData
from .exceptions import UnknownFrame
from .sew import ConventionalSEW, SEWAngle, SEWGeometry, make_sew
from .sew.base import ElbowTolerances
from .spatial import jacobian_from_state

__all__ = ["ArmState", "SEWArm"]

_IK_NATIVE: list[Any] = []  # k1207.ik.native once imported: arm.ik skips the import statement per call


def _ik_native() -> Any:
    from .ik import native  # k1207.solutions (imported by the package) registered its search there

    _IK_NATIVE[:] = [native]
    return native


Array = NDArray[np.float64]
FrameRef = int | str | None
_PASSED_ON = ("fk", "link_transforms", "elbow_angle", "elbow_jacobian")  # the evaluator's, on each arm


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
        sew: which SEW angle ψ is: a name from :data:`k1207.sew.CONVENTIONS` (``"conventional"``,
            eq. 6 about ``vertical``; ``"stereographic"``, singular half-line along −``vertical``)
            or an instance such as :class:`~k1207.sew.StereographicSEW`.
        evaluator: ``"auto"`` (the compiled kernels when they take the model, else Pinocchio),
            ``"compiled"`` or ``"pinocchio"`` (:mod:`k1207.evaluators`).

    Attributes ``urdf`` (text), ``urdf_path``, ``locked_joints`` and ``package_dirs`` describe
    where the model came from (set by :meth:`from_urdf`; ``urdf`` also by :class:`~k1207.K1207`).

    Raises :class:`~k1207.UnknownFrame` for frame names the model lacks, and ``ValueError`` for a
    model that is not 7-DOF or S, E, W that coincide.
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
        evaluator: str = "auto",
    ) -> None:
        if model.nq != 7 or model.nv != 7:
            raise ValueError(
                f"SEWArm needs a 7-DOF model (nq = nv = 7), got nq = {model.nq}, nv = {model.nv} "
                f"(joints: {', '.join(model.names[1:])}); lock extra joints with SEWArm.from_urdf(locked_joints=...) "
                "or pinocchio.buildReducedModel"
            )
        if not isinstance(tolerances, ElbowTolerances):
            raise ValueError(f"tolerances must be an ElbowTolerances(collinear=…, vertical=…), got {tolerances!r}")
        self.model = model
        self.tolerances = tolerances
        self.sew: SEWAngle = make_sew(sew, vertical)
        up = unit_vector(vertical)
        if isinstance(self.sew, ConventionalSEW):  # one V̂: the angle's
            given = not np.array_equal(np.asarray(vertical, dtype=np.float64), (0.0, 0.0, 1.0))
            if given and np.max(np.abs(up - self.sew.vertical)) > 1e-12:
                raise ValueError(f"vertical {tuple(up.tolist())} contradicts the vertical of {self.sew!r}: give one")
            up = self.sew.vertical
        self.vertical = up
        if link_frames is None:
            link_frames = [model.frames[self._base_frame()].name] + [
                model.frames[i].name for i in self._joint_child_frames()
            ]
        self.link_frame_names = tuple(link_frames)
        self._link_ids = tuple(self._frame_id(n, "link frame") for n in self.link_frame_names)
        base = model.frames[self._link_ids[0]]  # F_0: ^0J needs no rotation when it is the world frame
        base_is_world = base.parentJoint == 0 and np.array_equal(base.placement.homogeneous, np.eye(4))
        self._frame0 = -1 if base_is_world else 0
        self.shoulder, self.elbow, self.wrist, self.end_effector = shoulder, elbow, wrist, end_effector
        roles = ((shoulder, "shoulder"), (elbow, "elbow"), (wrist, "wrist"))
        self._sew_ids = [self._frame_id(n, role) for n, role in roles]
        self._ee_id = self._frame_id(end_effector, "end_effector")
        frames = FrameSet(self._link_ids, self._sew_ids[0], self._sew_ids[1], self._sew_ids[2], self._ee_id)
        self.evaluator = make_evaluator(model, frames, self.sew, tolerances, evaluator)
        # The methods below that only pass q on are replaced on the instance by the evaluator's own
        # functions: each saves a Python call (~40 ns, a tenth of a single compiled call). Not when
        # a subclass overrides one.
        for name in _PASSED_ON:
            if getattr(type(self), name) is getattr(SEWArm, name):
                setattr(self, name, getattr(self.evaluator, name))
        self._ee_is_link = [i == self._ee_id for i in self._link_ids]
        self._point_rows = tuple(-1 if ee else a for a, ee in enumerate(self._ee_is_link))  # _point() of an int
        self._data = ThreadData(model)  # the user's; the Pinocchio evaluator keeps its own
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
        (``link_frames``, ``tolerances``, ``evaluator``) go to :class:`SEWArm`. The URDF is checked
        first (:func:`k1207.urdf_checks.check_urdf`): unit axes, lower ≤ upper limits, a bounded chain.
        """
        from .urdf_checks import check_urdf

        path = Path(path)
        if not path.is_file():
            raise ValueError(f"URDF file {str(path)!r} " + ("is not a file" if path.exists() else "does not exist"))
        text = path.read_text(encoding="utf-8")
        check_urdf(text, str(path))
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
        )  # fmt: skip
        arm.urdf = text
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

    # -- what evaluates ------------------------------------------------------------------------------

    @property
    def compiled(self) -> Any:
        """The kernels' data (``.chain``, ``.sew``: k1207.kernels.task_jacobian); None when Pinocchio evaluates."""
        return self.evaluator.compiled  # type: ignore[attr-defined]

    @property
    def backend(self) -> str:
        """``"fast"`` when the compiled kernels evaluate, ``"pinocchio"`` otherwise."""
        return "fast" if self.compiled is not None else "pinocchio"

    @property
    def data(self) -> pin.Data:
        """A ``pinocchio.Data`` of :attr:`model` for the calling thread (one per thread).

        Not the Data the Pinocchio evaluator computes in, so evaluating the arm never overwrites
        what a caller left in it.
        """
        return self._data.get()

    # -- frames --------------------------------------------------------------------------------------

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
        g = self.evaluator.geometry(qs)
        gaps = np.column_stack(
            (np.linalg.norm(g.e, axis=-1), np.linalg.norm(g.w - g.e, axis=-1), np.linalg.norm(g.w, axis=-1))
        )  # |E − S|, |W − E|, |S − W|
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

    def _point(self, point: FrameRef) -> int:
        """The evaluators' point: a link index, or −1 for the end effector (also when the link is it)."""
        if point is None:
            return -1
        if point.__class__ is int and 0 <= point < len(self._point_rows):  # type: ignore[operator]
            return self._point_rows[point]  # type: ignore[index]
        a = self._link_index(point, -1, "point")
        return -1 if self._ee_is_link[a] else a

    def _frame(self, frame: FrameRef) -> int:
        """The evaluators' frame: a link index, or −1 for the world (link 0 when it is the world)."""
        if frame is None:
            return self._frame0
        if frame.__class__ is int and 0 <= frame < len(self._point_rows):  # type: ignore[operator]
            return self._frame0 if frame == 0 else frame  # type: ignore[return-value]
        r = self._link_index(frame, 0, "frame")
        return self._frame0 if r == 0 else r

    # -- quantities ----------------------------------------------------------------------------------

    def state(self, q: ArrayLike) -> ArmState:
        """Evaluate everything at q, shape (7,) or (N, 7) (N = 0 gives empty stacked arrays)."""
        return self.evaluator.state(q)

    def fk(self, q: ArrayLike) -> Array:
        """^0T_ee, (4, 4) or (N, 4, 4)."""
        return self.evaluator.fk(q)

    def link_transforms(self, q: ArrayLike) -> Array:
        """^0T_i of every link frame, (F, 4, 4) or (N, F, 4, 4)."""
        return self.evaluator.link_transforms(q)

    def jacobian(self, q: ArrayLike, point: FrameRef = None, frame: FrameRef = None) -> Array:
        """^rJ_a, rows [ω; v] as in eq. 7 (Pinocchio orders [v; ω]), (6, 7) or (N, 6, 7).

        The velocity of an end-effector-fixed frame instantaneously at the origin of link frame
        ``point`` (default: the end effector), represented in link frame ``frame`` (default: the
        base F_0). Both are indices into :attr:`link_frame_names` or names from it.
        """
        return self.evaluator.jacobian(q, self._point(point), self._frame(frame))

    def elbow_angle(self, q: ArrayLike) -> Any:
        """ψ (eq. 6, or the angle of :attr:`sew`) in (−π, π]: a float, or (N,) with NaN where undefined.

        Raises :class:`k1207.ElbowAngleUndefined` for a single configuration where ψ is undefined.
        """
        return self.evaluator.elbow_angle(q)

    def elbow_jacobian(self, q: ArrayLike) -> Array:
        """J^ψ (eq. 20 for the conventional angle), (7,) or (N, 7) with NaN rows where ψ is undefined."""
        return self.evaluator.elbow_jacobian(q)

    def augmented_jacobian(
        self, q: ArrayLike, point: FrameRef = None, frame: FrameRef = None, *, out: Array | None = None
    ) -> Array:
        """J^A = [^rJ_a; J^ψ], rows [ω; v; ψ̇], (7, 7) or (N, 7, 7); the top block as in :meth:`jacobian`.

        ``out``: a float64, C-contiguous, writeable array of the result's shape to write J^A into
        (it is returned; on an error its contents are unspecified). Reusing one buffer over the
        chunks of a large map saves allocating and first touching 392 bytes a row.
        """
        if out is None:
            if point is None and frame is None:  # the hot path: no index conversions
                return self.evaluator.augmented_jacobian(q, -1, self._frame0)
            return self.evaluator.augmented_jacobian(q, self._point(point), self._frame(frame))
        return self.evaluator.augmented_jacobian(q, self._point(point), self._frame(frame), out)

    def jacobian_of(self, state: ArmState, point: FrameRef = None, frame: FrameRef = None) -> Array:
        """^rJ_a [ω; v] from an evaluated :meth:`state`, as :meth:`jacobian` would give it at state.q."""
        return jacobian_from_state(
            state.frames, state.end_effector, state.jacobian0, self._point(point), self._frame(frame)
        )

    _jacobian_from = jacobian_of

    def geometry(self, q: ArrayLike) -> SEWGeometry:
        """S, E, W geometry and ψ at q (the vectors of section 2.2; k1207.sew.SEWGeometry)."""
        return self.evaluator.geometry(q)

    def margins(self, q: ArrayLike) -> dict[str, Any]:
        """Distances to the sets where ψ is undefined.

        ``p_norm`` is ‖p‖ in metres (distance of E from line SW); ``vertical_margin`` is
        ‖ŵ × V̂‖ (sine of the angle between SW and the vertical line) for the conventional angle,
        ``singular_margin`` is ‖ŵ − ê_t‖ for the stereographic one; ``w_norm`` is ‖w‖ = |SW| in
        metres (J^ψ grows like 1/‖w‖ as W nears S, and ψ is undefined at W = S); ``defined`` is
        False where any is at or below :attr:`tolerances`.
        """
        return self.evaluator.geometry(q).margins()

    # -- redundancy resolution (k1207.ik) -------------------------------------------------------

    def ik(self, T: ArrayLike, psi: float, q0: ArrayLike | None = None, tol: float = 1e-12, **kwargs: Any) -> Any:
        """q with 0T_ee(q) = T and ψ(q) = psi: an ``IKResult`` (:func:`k1207.ik.solve`, arguments of
        :func:`k1207.ik.solve_ik`; the compiled loop when the kernels take this arm, else Python).

        Batch form: ``ik(Ts (N, 4, 4), psis (N,), q0s=None)`` → :class:`k1207.ik.IKBatchResult`
        (:func:`k1207.ik.solve_batch`, rows over both cores).
        """
        native = _IK_NATIVE[0] if _IK_NATIVE else _ik_native()
        if type(T) is not np.ndarray or T.ndim != 2:  # the common single call skips np.ndim
            if np.ndim(T) == 3:
                return native.solve_batch(self, T, psi, q0s=kwargs.pop("q0s", q0), tol=tol, **kwargs)
        return native.solve(self, T, psi, q0, tol, **kwargs) if kwargs else native.solve(self, T, psi, q0, tol)

    def self_motion(self, q: ArrayLike, psis: ArrayLike, **kwargs: Any) -> Array:
        """Configurations along the self-motion of 0T_ee(q) at each ψ: :func:`k1207.ik.self_motion`."""
        from . import ik

        return ik.self_motion(self, q, psis, **kwargs)

    def self_motion_loops(self, T: ArrayLike, **kwargs: Any) -> Any:
        """Every self-motion loop of the pose T: :func:`k1207.solutions.self_motion_loops`."""
        from . import solutions

        return solutions.self_motion_loops(self, T, **kwargs)

    def ik_all(self, T: ArrayLike, psi: float, tol: float = 1e-12, **kwargs: Any) -> Array:
        """Every configuration in the joint limits with pose T and ψ, (M, 7): :func:`k1207.solutions.ik_all`."""
        from . import solutions

        return solutions.ik_all(self, T, psi, tol=tol, **kwargs)

    def psi_intervals(self, T: ArrayLike, **kwargs: Any) -> list[tuple[float, float]]:
        """Every ψ reachable at pose T inside the joint limits: :func:`k1207.solutions.psi_intervals`."""
        from . import solutions

        return solutions.psi_intervals(self, T, **kwargs)

    def singularities(self, q: ArrayLike, **kwargs: Any) -> Any:
        """Manipulability, σ_min of J^ee and J^A, margins, classification: :func:`k1207.ik.singularities`."""
        from . import ik

        return ik.singularities(self, q, **kwargs)
