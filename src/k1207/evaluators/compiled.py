"""The compiled evaluator: k1207.kernels over the arm's chain data.

A single call passes q straight to a kernel, which checks q's length and finiteness itself;
anything the kernel refuses (a list, another dtype, a read-only array, a batch, a bad value, an
undefined ψ) goes to :meth:`CompiledEvaluator._slow`, which validates with the package's messages,
runs the batch kernel and raises where needed. Batches of ≥ ``kernels.PARALLEL_MIN_ROWS`` rows
are split over the cores; every row is the same computation as a single call (bit for bit).
No state is kept between calls: one evaluator may be used from any number of threads.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from .. import kernels
from ..chain import Chain, chain_from_model
from ..kernels import _api
from ..sew import SEWAngle, SEWGeometry, packed
from ..sew.base import G_SIZE, ElbowTolerances
from .base import ArmState, FrameSet, writable_q

__all__ = ["CompiledData", "CompiledEvaluator"]

Array = NDArray[np.float64]
_empty = np.empty


@dataclass(frozen=True)
class CompiledData:
    """The kernels' inputs for one arm: the chain vector (k1207.chain) and the SEW parameter vector.

    Both are writable float64 arrays because numba's kernels take writable arrays; never change them.
    """

    chain: Array
    sew: Array


def _entry(kernel: Any) -> Any:
    """The compiled function of a kernel's one signature (k1207.kernels.load compiled it)."""
    return kernel.overloads[kernel.signatures[0]].entry_point


def _single(q: Any) -> bool:
    """q can go straight to an entry point: a 1-D, contiguous float64 ndarray (its length and values
    are the kernel's check). The entry points reinterpret any 8-byte dtype and ignore strides."""
    return q.__class__ is np.ndarray and q.dtype is _F64 and q.strides == _STRIDE


_STRIDE, _F64 = (8,), np.dtype(np.float64)


class CompiledEvaluator:
    """Every quantity of the arm from the compiled kernels (raises ModelNotSupported for other models)."""

    name = "compiled"

    def __init__(self, model: pin.Model, frames: FrameSet, sew: SEWAngle, tolerances: ElbowTolerances) -> None:
        self.chain_model: Chain = chain_from_model(
            model, frames.links, (frames.shoulder, frames.elbow, frames.wrist), frames.end_effector
        )
        kernels.load()
        self.sew, self.tolerances = sew, tolerances
        chain = self.chain_model.packed
        self._prm = np.concatenate((chain, packed(sew, tolerances)))  # the arm vector; never changed after this
        self._c, self._s = self._prm[: len(chain)], self._prm[len(chain) :]
        # numba's compiled entry points, past its dispatcher (which costs as much as the kernel):
        # they unbox any float64 ndarray as C-contiguous 1-D, so _single() lets only such q through
        self._fk1, self._links1, self._jacobian1 = (_entry(k) for k in (_api.fk1, _api.links1, _api.jacobian1))
        self._psi1, self._elbow_jacobian1 = _entry(_api.psi1), _entry(_api.elbow_jacobian1)
        self._augmented1 = _entry(_api.augmented1)
        self._ee = self.chain_model.end_effector
        self._n_links = self.chain_model.n_links

    @property
    def compiled(self) -> CompiledData:
        """What compiled loops (IK, control) pass to ``kernels.task_jacobian``: ``.chain``, ``.sew``."""
        return CompiledData(self._c, self._s)

    def _row(self, point: int) -> int:
        return self._ee if point < 0 else point

    # -- batches, validation and errors ------------------------------------------------------------

    def _batch(self, Q: Array, what: int, a: int = -1, r: int = -1) -> dict[str, Array]:
        n = len(Q)

        def out(bit: int, *shape: int) -> Array:
            return _empty((n if what & bit else 0, *shape))

        res = {
            "frames": out(kernels.FRAMES, self._n_links, 4, 4),
            "ee": out(kernels.END_EFFECTOR, 4, 4),
            "jac": out(kernels.JACOBIAN | kernels.AUGMENTED, 7 if what & kernels.AUGMENTED else 6, 7),
            "geom": out(kernels.ELBOW, G_SIZE),
            "jpsi": out(kernels.ELBOW_JACOBIAN, 7),
        }
        row, prm = self._row(a), self._prm

        def run(start: int, stop: int) -> None:
            _api.batch(Q[start:stop], prm, row, r, what, *(v[start:stop] for v in res.values()))

        kernels.parallel_rows(run, n)
        return res

    def _slow(self, name: str, q: Any, a: int = -1, r: int = -1) -> Any:
        q = writable_q(q)
        single = q.ndim == 1
        what, key = {
            "fk": (kernels.END_EFFECTOR, "ee"),
            "link_transforms": (kernels.FRAMES, "frames"),
            "jacobian": (kernels.JACOBIAN, "jac"),
            "elbow_angle": (kernels.ELBOW, "geom"),
            "elbow_jacobian": (kernels.ELBOW_JACOBIAN, "jpsi"),
            "augmented_jacobian": (kernels.AUGMENTED, "jac"),
        }[name]
        if name in ("elbow_jacobian", "augmented_jacobian"):
            what |= kernels.ELBOW  # the geometry says why ψ is undefined
        res = self._batch(q[None] if single else q, what, a, r)
        if what & kernels.ELBOW:
            g = SEWGeometry.from_rows(self.sew, res["geom"][0] if single else res["geom"], self.tolerances)
            if single:
                g.raise_if_undefined()
            if name == "elbow_angle":
                return float(g.psi) if single else g.psi
        return res[key][0] if single else res[key]

    # -- single calls: kernel first ------------------------------------------------------------------
    # The wrappers repeat one pattern on purpose: a shared helper would add a Python call
    # (~70 ns, a tenth of a single call) to the path the benchmark holds against Pinocchio.

    def fk(self, q: ArrayLike) -> Array:
        out = _empty((4, 4))
        if _single(q):
            try:
                if self._fk1(q, self._prm, out) == 0:
                    return out
            except TypeError:  # not unboxable
                pass
        return self._slow("fk", q)

    def link_transforms(self, q: ArrayLike) -> Array:
        out = _empty((self._n_links, 4, 4))
        if _single(q):
            try:
                if self._links1(q, self._prm, out) == 0:
                    return out
            except TypeError:  # not unboxable
                pass
        return self._slow("link_transforms", q)

    def jacobian(self, q: ArrayLike, point: int, frame: int) -> Array:
        out = _empty((6, 7))
        if _single(q):
            try:
                if self._jacobian1(q, self._prm, self._ee if point < 0 else point, frame, out) == 0:
                    return out
            except TypeError:  # not unboxable
                pass
        return self._slow("jacobian", q, point, frame)

    def elbow_angle(self, q: ArrayLike) -> Any:
        if _single(q):
            try:
                psi = self._psi1(q, self._prm)
                if psi == psi:  # not NaN
                    return psi
            except TypeError:  # not unboxable
                pass
        return self._slow("elbow_angle", q)

    def elbow_jacobian(self, q: ArrayLike) -> Array:
        out = _empty(7)
        if _single(q):
            try:
                if self._elbow_jacobian1(q, self._prm, out) == 0:
                    return out
            except TypeError:  # not unboxable
                pass
        return self._slow("elbow_jacobian", q)

    def augmented_jacobian(self, q: ArrayLike, point: int, frame: int) -> Array:
        out = _empty((7, 7))
        if _single(q):
            try:
                if self._augmented1(q, self._prm, self._ee if point < 0 else point, frame, out) == 0:
                    return out
            except TypeError:  # not unboxable
                pass
        return self._slow("augmented_jacobian", q, point, frame)

    # -- everything at once --------------------------------------------------------------------------

    def geometry(self, q: ArrayLike) -> SEWGeometry:
        Q = writable_q(q)
        res = self._batch(np.atleast_2d(Q), kernels.ELBOW)
        G = res["geom"][0] if Q.ndim == 1 else res["geom"]
        return SEWGeometry.from_rows(self.sew, G, self.tolerances)

    def state(self, q: ArrayLike) -> ArmState:
        Q = writable_q(q)
        what = kernels.FRAMES | kernels.END_EFFECTOR | kernels.JACOBIAN | kernels.ELBOW | kernels.ELBOW_JACOBIAN
        res = self._batch(np.atleast_2d(Q), what)
        if Q.ndim == 1:
            res = {k: v[0] for k, v in res.items()}
        g = SEWGeometry.from_rows(self.sew, res["geom"], self.tolerances)
        return ArmState(Q, res["frames"], res["ee"], res["jac"], g, res["jpsi"])
