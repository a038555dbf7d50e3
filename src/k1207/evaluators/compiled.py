"""The compiled evaluator: k1207.kernels over the arm's chain data.

A single call passes a 1-D float64 ndarray q straight to a kernel, which checks q's length and
finiteness itself; anything else (a list, another dtype, a batch) and anything the kernel
refuses (a bad value, an undefined ψ) goes to :meth:`CompiledEvaluator._slow`, which validates
with the package's messages, runs the batch kernel and raises where needed. Batches of
≥ ``kernels.PARALLEL_MIN_ROWS`` rows are split over the cores; every row is the same computation
as a single call (bit for bit).
No state is kept between calls: one evaluator may be used from any number of threads.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from .. import kernels
from .._checks import output_array
from ..chain import Chain, chain_from_model
from ..kernels import _api, _structured
from ..kernels._stream import populate
from ..sew import SEWAngle, SEWGeometry, packed
from ..sew.base import G_PSI, G_SIZE, ElbowTolerances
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


# A single call's q can go straight to an entry point when it is a 1-D float64 ndarray of any
# stride (its length and values are the kernel's check). The entry points test only that q is an
# ndarray (TypeError otherwise) with 8-byte items: they would reinterpret another 8-byte dtype,
# and write past their stack for ndim > 1. The wrappers below test dtype and ndim, written out;
# an object without them raises AttributeError. (Two attribute reads: the strides tuple that a
# contiguity test would build costs as much as both.)
_F64 = np.dtype(np.float64)
_NOT_AN_ARRAY = (AttributeError, TypeError)
_JA = (7, 7)


class CompiledEvaluator:
    """Every quantity of the arm from the compiled kernels (raises ModelNotSupported for other models)."""

    name = "compiled"
    fk: Callable[[Any], Array]
    link_transforms: Callable[[Any], Array]
    jacobian: Callable[[Any, int, int], Array]
    elbow_angle: Callable[[Any], Any]
    elbow_jacobian: Callable[[Any], Array]
    augmented_jacobian: Callable[..., Array]  # (q, point, frame, out=None)

    def __init__(self, model: pin.Model, frames: FrameSet, sew: SEWAngle, tolerances: ElbowTolerances) -> None:
        self.chain_model: Chain = chain_from_model(
            model, frames.links, (frames.shoulder, frames.elbow, frames.wrist), frames.end_effector
        )
        kernels.load()
        self.sew, self.tolerances = sew, tolerances
        chain = self.chain_model.packed
        self._prm = np.concatenate((chain, packed(sew, tolerances)))  # the arm vector; never changed after this
        self._c, self._s = self._prm[: len(chain)], self._prm[len(chain) :]
        self._ee = self.chain_model.end_effector
        self._n_links = self.chain_model.n_links
        self._augmented1 = _entry(_api.augmented1)
        # Table 1's structure (the K-1207): J^A batches and single ψ from the structured kernels
        self._structured = _structured.fits(chain)
        for name, function in _single_calls(self).items():
            setattr(self, name, function)

    @property
    def compiled(self) -> CompiledData:
        """What compiled loops (IK, control) pass to ``kernels.task_jacobian``: ``.chain``, ``.sew``."""
        return CompiledData(self._c, self._s)

    def _row(self, point: int) -> int:
        return self._ee if point < 0 else point

    # -- batches, validation and errors ------------------------------------------------------------

    def _batch(self, Q: Array, what: int, a: int = -1, r: int = -1, jac: Array | None = None) -> dict[str, Array]:
        """Every output the bits of ``what`` ask for, over the rows of a validated Q; ``jac`` (checked
        by the caller) receives the Jacobian rows instead of a new array."""
        n = len(Q)

        def out(bit: int, *shape: int) -> Array:
            return _empty((n if what & bit else 0, *shape))

        res = {
            "frames": out(kernels.FRAMES, self._n_links, 4, 4),
            "ee": out(kernels.END_EFFECTOR, 4, 4),
            "jac": out(kernels.JACOBIAN | kernels.AUGMENTED, 7 if what & kernels.AUGMENTED else 6, 7)
            if jac is None
            else jac,
            "geom": out(kernels.ELBOW, G_SIZE),
            "jpsi": out(kernels.ELBOW_JACOBIAN, 7),
        }
        row, prm = self._row(a), self._prm
        prepare = None
        if what == kernels.AUGMENTED and r < 0 and self._structured and _structured.on_last_joint(self._c, row):
            J, stream = res["jac"], n >= _structured.STREAM_MIN_ROWS

            def run(start: int, stop: int) -> None:
                _structured.augmented_batch(Q[start:stop], prm, J[start:stop], stream)

            if stream and jac is None:  # a large fresh output: its pages populated by one thread

                def prepare() -> None:
                    populate(J)

        else:

            def run(start: int, stop: int) -> None:
                _api.batch(Q[start:stop], prm, row, r, what, *(v[start:stop] for v in res.values()))

        kernels.parallel_rows(run, n, prepare)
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
        if single and name in ("elbow_jacobian", "augmented_jacobian"):
            what |= kernels.ELBOW  # the geometry says why ψ is undefined
        res = self._batch(q[None] if single else q, what, a, r)
        if single and what & kernels.ELBOW:
            g = SEWGeometry.from_rows(self.sew, res["geom"][0], self.tolerances)
            g.raise_if_undefined()
            if name == "elbow_angle":
                return float(g.psi)
        elif name == "elbow_angle":  # the kernel wrote NaN where ψ is undefined
            return np.ascontiguousarray(res["geom"][:, G_PSI])
        return res[key][0] if single else res[key]

    # -- single calls: kernel first ------------------------------------------------------------------
    # fk, link_transforms, jacobian, elbow_angle, elbow_jacobian and augmented_jacobian are the
    # closures of _single_calls, set in __init__ (attributes, so that SEWArm can bind the ones it
    # only passes q to).

    def _augmented_into(self, q: ArrayLike, point: int, frame: int, out: Any) -> Array:
        """J^A written into the caller's ``out`` ((7, 7) or (N, 7, 7), checked), which is returned."""
        Q = writable_q(q)
        output_array(out, Q.shape[:-1] + _JA, Q)
        if Q.ndim == 2:
            self._batch(Q, kernels.AUGMENTED, point, frame, jac=out)
        elif self._augmented1(Q, self._prm, self._row(point), frame, out) != _api.OK:
            return self._slow("augmented_jacobian", Q, point, frame)  # ψ undefined: raises why
        return out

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


def _single_calls(ev: CompiledEvaluator) -> dict[str, Callable[..., Any]]:
    """The evaluator's single-call methods, kernel first: closures over numba's compiled entry
    points (past its dispatcher, which costs as much as the kernel) and the arm vector.

    They repeat one pattern on purpose, with the entry-point test written out: a shared helper, or
    reading the entry point and the arm vector off ``self``, would add ~20–70 ns (a tenth of a
    single call) to the path the benchmark holds against Pinocchio. Nothing is allocated but the
    result.
    """
    prm, ee, n_links, slow = ev._prm, ev._ee, ev._n_links, ev._slow
    fk1, links1, jacobian1 = _entry(_api.fk1), _entry(_api.links1), _entry(_api.jacobian1)
    psi1 = _entry(_structured.psi1 if ev._structured else _api.psi1)
    elbow_jacobian1, augmented1 = _entry(_api.elbow_jacobian1), _entry(_api.augmented1)
    into = ev._augmented_into

    def fk(q: Any) -> Array:
        out = _empty((4, 4))
        try:
            if q.dtype is _F64 and q.ndim == 1:
                if fk1(q, prm, out) == 0:
                    return out
        except _NOT_AN_ARRAY:
            pass
        return slow("fk", q)  # type: ignore[no-any-return]

    def link_transforms(q: Any) -> Array:
        out = _empty((n_links, 4, 4))
        try:
            if q.dtype is _F64 and q.ndim == 1:
                if links1(q, prm, out) == 0:
                    return out
        except _NOT_AN_ARRAY:
            pass
        return slow("link_transforms", q)  # type: ignore[no-any-return]

    def jacobian(q: Any, point: int, frame: int) -> Array:
        out = _empty((6, 7))
        try:
            if q.dtype is _F64 and q.ndim == 1:
                if jacobian1(q, prm, ee if point < 0 else point, frame, out) == 0:
                    return out
        except _NOT_AN_ARRAY:
            pass
        return slow("jacobian", q, point, frame)  # type: ignore[no-any-return]

    def elbow_angle(q: Any) -> Any:
        try:
            if q.dtype is _F64 and q.ndim == 1:
                psi = psi1(q, prm)
                if psi == psi:  # not NaN
                    return psi
        except _NOT_AN_ARRAY:
            pass
        return slow("elbow_angle", q)

    def elbow_jacobian(q: Any) -> Array:
        out = _empty(7)
        try:
            if q.dtype is _F64 and q.ndim == 1:
                if elbow_jacobian1(q, prm, out) == 0:
                    return out
        except _NOT_AN_ARRAY:
            pass
        return slow("elbow_jacobian", q)  # type: ignore[no-any-return]

    def augmented_jacobian(q: Any, point: int, frame: int, out: Array | None = None) -> Array:
        if out is not None:
            return into(q, point, frame, out)
        out = _empty(_JA)
        try:
            if q.dtype is _F64 and q.ndim == 1:
                if augmented1(q, prm, ee if point < 0 else point, frame, out) == 0:
                    return out
        except _NOT_AN_ARRAY:
            pass
        return slow("augmented_jacobian", q, point, frame)  # type: ignore[no-any-return]

    return {
        "fk": fk,
        "link_transforms": link_transforms,
        "jacobian": jacobian,
        "elbow_angle": elbow_angle,
        "elbow_jacobian": elbow_jacobian,
        "augmented_jacobian": augmented_jacobian,
    }
