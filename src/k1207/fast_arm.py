"""The fast backend of an :class:`~k1207.arm.SEWArm` built from a D-H table: thin wrappers over :mod:`k1207.fast`.

A single call passes q straight to a compiled kernel, which checks q's length and finiteness
itself; anything the kernel refuses (wrong type, shape, NaN, undefined ψ) goes to
:meth:`FastArmMixin._fast_slow`, which validates with the same messages as the Pinocchio path and
raises. Batches (N, 7) return NaN in ψ and J^ψ rows where ψ is undefined, as the Pinocchio path
does; ``margins(q)["defined"]`` is the matching mask. numba is imported only when a fast arm is
built, so ``import k1207`` does not pay for it.
"""

from __future__ import annotations

from types import ModuleType
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from . import elbow as _elbow
from ._checks import joint_vector
from .arm import ArmState, Array, FrameRef, SEWArm

__all__ = ["FastArmMixin"]

_empty = np.empty


def _index(arm: SEWArm, ref: FrameRef, default: int, role: str) -> int:
    """``arm._link_index``, with a shortcut for None and plain ints 0 … 7 (the hot path)."""
    if ref is None:
        return default
    if ref.__class__ is int and 0 <= ref <= 7:  # type: ignore[operator]
        return ref  # type: ignore[return-value]
    return arm._link_index(ref, default, role)


class FastArmMixin(SEWArm):
    """Mixin for an SEWArm whose link frames 0 … 7 are the D-H frames of a 7R table.

    :meth:`_use_fast` switches the arm to the compiled kernels; without it every method is the
    Pinocchio one.
    """

    _kernels: ModuleType | None = None
    _prm: Array | None = None

    def _use_fast(self, table: Array) -> None:
        """Switch to the kernels for D-H ``table``; link frames 0 … 7 must be its frames F_0 … F_7."""
        try:
            from . import fast
        except ImportError as exc:  # numba is a dependency, but an environment may lack it
            raise ImportError(
                f"backend='fast' needs numba ({exc}): pip install numba, or use backend='pinocchio'"
            ) from exc

        names = self.link_frame_names
        if len(names) != 8 or self.end_effector != names[7]:
            raise ValueError(f"the fast backend needs 8 link frames with the end effector last, got {names}")
        self._sew = tuple(names.index(n) for n in (self.shoulder, self.elbow, self.wrist))
        fast.load()
        self._kernels = fast
        # the single-call kernels as attributes: one lookup on the hot path
        self._fk1, self._links1, self._jacobian1 = fast._fk1, fast._links1, fast._jacobian1
        self._psi1, self._elbow_jacobian1, self._augmented1 = fast._psi1, fast._elbow_jacobian1, fast._augmented1
        self._prm = fast.pack(table, self.vertical, self.tolerances, self._sew)

    @property
    def backend(self) -> str:
        return "pinocchio" if self._prm is None else "fast"

    # -- slow path: validation, batches and errors ----------------------------------------------

    def _fast_batch(self, Q: Array, what: int, a: int = 7, r: int = 0) -> dict[str, Array]:
        """Run the batch kernel on a validated (N, 7) array for the outputs in ``what``."""
        k = self._kernels
        n = len(Q)

        def out(bit: int, *shape: int) -> Array:
            return _empty((n if what & bit else 0, *shape))

        res = {
            "frames": out(k.FRAMES, 8, 4, 4),
            "ee": out(k.END_EFFECTOR, 4, 4),
            "jac": out(k.JACOBIAN | k.AUGMENTED, 7 if what & k.AUGMENTED else 6, 7),
            "psi": out(k.ELBOW),
            "margins": out(k.ELBOW, 3),
            "jpsi": out(k.ELBOW_JACOBIAN, 7),
        }
        k._batch(Q, self._prm, a, r, what, *res.values())
        return res

    def _fast_slow(self, name: str, q: Any, a: int = 7, r: int = 0) -> Any:
        """Validate q, run the batch kernel on (N, 7) or (1, 7), raise for an undefined single ψ."""
        k = self._kernels
        q = np.ascontiguousarray(joint_vector(q, batch=True))  # raises for shape, dtype, NaN
        single = q.ndim == 1
        what, key = {
            "fk": (k.END_EFFECTOR, "ee"),
            "link_transforms": (k.FRAMES, "frames"),
            "jacobian": (k.JACOBIAN, "jac"),
            "elbow_angle": (k.ELBOW, "psi"),
            "elbow_jacobian": (k.ELBOW_JACOBIAN, "jpsi"),
            "augmented_jacobian": (k.AUGMENTED, "jac"),
        }[name]
        if single and name in ("elbow_jacobian", "augmented_jacobian"):
            what |= k.ELBOW  # the margins, to say why ψ is undefined
        res = self._fast_batch(q[None] if single else q, what, a, r)
        if not single:
            return res[key]
        if what & k.ELBOW:
            p_norm, vertical_margin, w_norm = res["margins"][0]
            _elbow.raise_for_margins(p_norm, vertical_margin, w_norm, self.tolerances)
        return float(res[key][0]) if name == "elbow_angle" else res[key][0]

    # -- single calls: kernel first --------------------------------------------------------------
    # The six wrappers repeat one pattern on purpose: a shared helper would add a Python call
    # (~70 ns, a tenth of a single call) to the path that the benchmark holds against Pinocchio.

    def fk(self, q: ArrayLike) -> Array:
        if self._prm is None:
            return super().fk(q)
        out = _empty((4, 4))
        try:
            if self._fk1(q, self._prm, out) == 0:
                return out
        except TypeError:
            pass
        return self._fast_slow("fk", q)

    def link_transforms(self, q: ArrayLike) -> Array:
        if self._prm is None:
            return super().link_transforms(q)
        out = _empty((8, 4, 4))
        try:
            if self._links1(q, self._prm, out) == 0:
                return out
        except TypeError:
            pass
        return self._fast_slow("link_transforms", q)

    def jacobian(self, q: ArrayLike, point: FrameRef = None, frame: FrameRef = None) -> Array:
        if self._prm is None:
            return super().jacobian(q, point, frame)
        # plain ints 0 … 7 inline (K1207.jacobian passes 7 and 0), anything else through _index
        a = point if point.__class__ is int and 0 <= point <= 7 else _index(self, point, 7, "point")  # type: ignore[operator]
        r = frame if frame.__class__ is int and 0 <= frame <= 7 else _index(self, frame, 0, "frame")  # type: ignore[operator]
        out = _empty((6, 7))
        try:
            if self._jacobian1(q, self._prm, a, r, out) == 0:
                return out
        except TypeError:
            pass
        return self._fast_slow("jacobian", q, a, r)

    def elbow_angle(self, q: ArrayLike) -> Any:
        if self._prm is None:
            return super().elbow_angle(q)
        try:
            psi = self._psi1(q, self._prm)
            if psi == psi:  # not NaN
                return psi
        except TypeError:
            pass
        return self._fast_slow("elbow_angle", q)

    def elbow_jacobian(self, q: ArrayLike) -> Array:
        if self._prm is None:
            return super().elbow_jacobian(q)
        out = _empty(7)
        try:
            if self._elbow_jacobian1(q, self._prm, out) == 0:
                return out
        except TypeError:
            pass
        return self._fast_slow("elbow_jacobian", q)

    def augmented_jacobian(self, q: ArrayLike, point: FrameRef = None, frame: FrameRef = None) -> Array:
        if self._prm is None:
            return super().augmented_jacobian(q, point, frame)
        # plain ints 0 … 7 inline (K1207.jacobian passes 7 and 0), anything else through _index
        a = point if point.__class__ is int and 0 <= point <= 7 else _index(self, point, 7, "point")  # type: ignore[operator]
        r = frame if frame.__class__ is int and 0 <= frame <= 7 else _index(self, frame, 0, "frame")  # type: ignore[operator]
        out = _empty((7, 7))
        try:
            if self._augmented1(q, self._prm, a, r, out) == 0:
                return out
        except TypeError:
            pass
        return self._fast_slow("augmented_jacobian", q, a, r)

    # -- everything at once ---------------------------------------------------------------------

    def state(self, q: ArrayLike) -> ArmState:
        """As :meth:`SEWArm.state`; frames, ^0J_7 [ω; v] and J^ψ from the kernel, the geometry from k1207.elbow."""
        if self._prm is None:
            return super().state(q)
        k = self._kernels
        q = np.ascontiguousarray(joint_vector(q, batch=True))
        res = self._fast_batch(np.atleast_2d(q), k.FRAMES | k.JACOBIAN | k.ELBOW_JACOBIAN)
        frames, jac, jpsi = res["frames"], res["jac"], res["jpsi"]
        if q.ndim == 1:
            frames, jac, jpsi = frames[0], jac[0], jpsi[0]
        points = [frames[..., i, :3, 3] for i in self._sew]
        geometry = _elbow.elbow_geometry(*points, self.vertical, self.tolerances)
        return ArmState(q, frames, frames[..., 7, :, :], jac, geometry, jpsi)

    def margins(self, q: ArrayLike) -> dict[str, Any]:
        if self._prm is None:
            return super().margins(q)
        q = np.ascontiguousarray(joint_vector(q, batch=True))
        m = self._fast_batch(np.atleast_2d(q), self._kernels.ELBOW)["margins"]
        if q.ndim == 1:
            m = m[0]
        p_norm, vertical_margin, w_norm = m[..., 0][()], m[..., 1][()], m[..., 2][()]  # scalars when single
        tol = self.tolerances
        defined = ~((p_norm <= tol.collinear) | (w_norm <= tol.collinear) | (vertical_margin <= tol.vertical))
        return {"p_norm": p_norm, "vertical_margin": vertical_margin, "w_norm": w_norm, "defined": defined}
