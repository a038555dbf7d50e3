"""IK through the compiled loop (:mod:`k1207.ik.compiled`) for every arm the kernels take.

Per arm, built once and kept in memory (weakly keyed by the arm, thread-safe):

* the chain and SEW parameter vectors of ``arm.compiled`` and the joint limits;
* a cheap rigorous reach check (:func:`~k1207.ik.reach.wrist_interval` on a coarse grid, ~10 ms):
  the target position against the end effector's interval (**unreachable**), and the wrist point
  W = p_t − R_t t it implies against W's interval (**orientation not reachable** at that position);
* a seed table (:data:`TABLE_SIZE` configurations uniform inside the limits with their 0T_ee and ψ,
  ~5 ms), built at the first call without a seed: the starts are its entries nearest to the target
  in (position / reach, ‖R − R_t‖_F, ψ) — a start on the right IK branch and near the right ψ.

A solve runs the loop from q0 (then, with ``restarts``, the table's nearest entries) or from the
``seeds`` nearest entries, all inside one compiled call. Only when every start fails does the
Python solver (:func:`k1207.ik.solve.solve_ik`: self-motion walks, branch flips, the tight reach
interval) take over, for a solution or a reason. Batches split their rows over a thread pool; the
compiled call releases the GIL, and each row runs exactly the computation of the single call, so
a batch row equals the single result bit for bit.
"""

from __future__ import annotations

import itertools
import math
import os
import threading
import time
import weakref
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._checks import joint_vector
from .limits import JointLimits
from .reach import FAST_DIRECTIONS, FAST_GRID, wrist_interval
from .solve import N_SEEDS, IKResult, solve_ik
from .task import RIGID_TOL, flag, positive_int, positive_real, psi_value, rigid_transform

if TYPE_CHECKING:
    from ..arm import SEWArm

__all__ = ["TABLE_SIZE", "IKBatchResult", "compiled_data", "solve", "solve_batch", "table_build_seconds"]

Array = NDArray[np.float64]
TABLE_SIZE = 4096  # seed-table configurations per arm
W_PSI = 0.25  # weight of wrap(ψ − ψ_t)² in the table distance (orientation weighs ‖ΔR‖²_F / 8)
BATCH_CHUNK = 16  # rows per task of the batch thread pool
FALLBACKS = [0]  # how many solves the Python solver finished (for benchmarks/ik.py)
_MARGIN = 1e-9  # m added to the reach intervals for rounding in the distance itself


def compiled_data(arm: SEWArm) -> tuple[Array, Array] | None:
    """(chain, sew) parameter vectors of ``arm.compiled`` for the kernels, or None (Python path)."""
    c = getattr(arm, "compiled", None)
    if c is None:
        return None
    chain, sew = getattr(c, "chain", None), getattr(c, "sew", None)
    if not (isinstance(chain, np.ndarray) and isinstance(sew, np.ndarray)):
        return None
    return (
        np.ascontiguousarray(chain, dtype=np.float64).copy(),
        np.ascontiguousarray(sew, dtype=np.float64).copy(),
    )


@dataclass
class _ArmIK:
    chain: Array
    sew: Array
    lower: Array
    upper: Array
    wrap: NDArray[np.bool_]
    origin: Array
    w_lo: float
    w_hi: float
    offset: Array | None
    delta: float
    reach: float
    offset_vec: Array = field(default_factory=lambda: np.zeros(3))
    table_q: Array | None = None
    table_feat: Array | None = None
    table_seconds: float = math.nan
    lock: threading.Lock = field(default_factory=threading.Lock)

    def table(self) -> tuple[Array, Array]:
        if self.table_feat is None:
            with self.lock:
                if self.table_feat is None:
                    from .compiled import table_features

                    start = time.perf_counter()
                    lo = np.where(np.isfinite(self.lower), self.lower, -np.pi)
                    hi = np.where(np.isfinite(self.upper), self.upper, np.pi)
                    Q = np.random.default_rng(1207).uniform(lo, hi, (TABLE_SIZE, 7))
                    feat = np.empty((TABLE_SIZE, 13))
                    table_features(self.chain, self.sew, Q, feat)
                    self.table_q = Q
                    self.table_seconds = time.perf_counter() - start
                    self.table_feat = feat
        assert self.table_q is not None and self.table_feat is not None
        return self.table_q, self.table_feat


_ARMS: weakref.WeakKeyDictionary[Any, _ArmIK] = weakref.WeakKeyDictionary()
_ARMS_LOCK = threading.Lock()


def _arm_ik(arm: SEWArm) -> _ArmIK | None:
    data = _ARMS.get(arm)
    if data is not None:
        return data
    kernel_data = compiled_data(arm)
    if kernel_data is None:
        return None
    with _ARMS_LOCK:
        data = _ARMS.get(arm)
        if data is None:
            limits = JointLimits.of(arm)
            origin, w_lo, w_hi, offset = wrist_interval(arm, FAST_GRID, FAST_DIRECTIONS)
            delta = float(np.linalg.norm(offset)) if offset is not None else 0.0
            data = _ArmIK(
                kernel_data[0],
                kernel_data[1],
                limits.lower.copy(),
                limits.upper.copy(),
                np.ascontiguousarray(limits.wrap),
                origin,
                w_lo - _MARGIN,
                w_hi + _MARGIN,
                offset,
                delta,
                max(w_hi + delta, 1e-3),
                np.zeros(3) if offset is None else np.ascontiguousarray(offset, dtype=np.float64),
            )
            _ARMS[arm] = data
    return data


def table_build_seconds(arm: SEWArm) -> float:
    """Seconds the seed table of ``arm`` took to build (NaN before its first unseeded solve)."""
    data = _arm_ik(arm)
    return math.nan if data is None else data.table_seconds


# -- fast failure ----------------------------------------------------------------------------------


def _reason(data: _ArmIK, code: int, info: Array) -> str:
    """The failure reason for :func:`k1207.ik.compiled.prepare`'s codes 4 and 5 (rigorous bounds)."""
    if code == 4:
        lo, hi = max(0.0, data.w_lo - data.delta), data.w_hi + data.delta
        return (
            f"unreachable: the target position is {info[0]:.6f} m from the first joint's origin, outside the "
            f"interval [{lo:.6f}, {hi:.6f}] m that bounds every end-effector position (reach_interval)"
        )
    return (
        f"orientation not reachable: at this position and orientation the wrist point W = p - R t "
        f"(t = {data.delta:.6f} m from W to the end effector) is {info[1]:.6f} m from the first joint's "
        f"origin, outside the interval [{max(0.0, data.w_lo):.6f}, {data.w_hi:.6f}] m of every W "
        "(wrist_interval, reach_interval)"
    )


def _target(data: _ArmIK, T: ArrayLike, name: str = "T") -> tuple[Array, str | None]:
    """(target with R projected onto SO(3), reason it is infeasible or None); ValueError if malformed."""
    from .compiled import prepare

    raw = T if isinstance(T, np.ndarray) and T.dtype == np.float64 and T.shape == (4, 4) else None
    if raw is None:
        raw = rigid_transform(T, name)  # the checks and messages of the Python path
    out = np.empty((4, 4))
    info = np.zeros(3)
    code = prepare(
        np.ascontiguousarray(raw), out, data.origin, data.w_lo, data.w_hi, data.offset_vec, data.delta, RIGID_TOL, info
    )
    if code in (1, 2, 3):
        rigid_transform(T, name)  # raises with its message
        raise AssertionError("rigid_transform accepted what prepare refused")  # pragma: no cover
    return out, (_reason(data, code, info) if code else None)


# -- starts ------------------------------------------------------------------------------------------


def _table_starts(data: _ArmIK, target: Array, psi: float, seeds: int) -> Array:
    """(K, 7): the ``seeds`` table entries nearest to (target, ψ), nearest first."""
    from .compiled import nearest

    table_q, feat = data.table()
    idx = np.zeros(min(int(seeds), len(table_q)), dtype=np.int64)
    nearest(feat, target, psi, 1.0 / data.reach**2, W_PSI, idx)
    return table_q[idx]


def _result(target: Array, psi: float, tol: float, q: Array, res: Array) -> IKResult:
    ori, pos, dpsi, iterations, tried, code = (float(x) for x in res)
    ok = code == 0 and max(ori, pos, dpsi) <= tol
    return IKResult(
        q=q.copy(),
        success=bool(ok),
        iterations=int(iterations),
        position_residual=pos,
        orientation_residual=ori,
        psi_residual=dpsi,
        reason="converged" if ok else "no start converged",
        tol=float(tol),
        target=target,
        psi=psi,
        seeds_tried=int(tried),
    )


def _run(data: _ArmIK, target: Array, psi: float, starts: Array, tol: float, max_iter: int) -> tuple[Array, Array]:
    from .compiled import solve_many

    q = np.zeros(7)
    res = np.zeros(6)
    solve_many(data.chain, data.sew, target, psi, starts, data.lower, data.upper, data.wrap, tol, max_iter, q, res)
    return q, res


def _combine(first: Array, second: Array) -> Array:
    """Residuals of the second stage with the iterations and starts of both."""
    out = second.copy()
    out[3] += first[3]
    out[4] += first[4]
    return out


def _failure(target: Array, psi: float, tol: float, reason: str) -> IKResult:
    inf = math.inf
    return IKResult(None, False, 0, inf, inf, inf, reason, float(tol), target, psi, 0)


def _checked(tol: Any, max_iter: Any, seeds: Any, restarts: Any) -> tuple[float, int, int, bool]:
    return (
        positive_real(tol, "tol", "success threshold per residual, metres and radians"),
        positive_int(max_iter, "max_iter", "LM iterations per seed"),
        positive_int(seeds, "seeds", "number of seeds"),
        flag(restarts, "restarts", "whether the seeds follow a failed q0"),
    )


def _python(
    arm: SEWArm,
    target: Array,
    psi: float,
    q0: Array | None,
    tol: float,
    max_iter: int,
    seeds: int,
    restarts: bool,
    first: IKResult | None,
) -> IKResult:
    """The Python solver after the compiled starts failed; its iterations and seeds add to theirs."""
    with _ARMS_LOCK:
        FALLBACKS[0] += 1
    r = solve_ik(arm, target, psi, q0=q0, tol=tol, max_iter=max_iter, seeds=seeds, restarts=restarts)
    if first is None:
        return r
    if not r.success and first.q is not None and r.q is None:
        return first
    return IKResult(
        r.q,
        r.success,
        r.iterations + first.iterations,
        r.position_residual,
        r.orientation_residual,
        r.psi_residual,
        r.reason,
        r.tol,
        r.target,
        r.psi,
        r.seeds_tried + first.seeds_tried,
    )


def solve(
    arm: SEWArm,
    T: ArrayLike,
    psi: Any,
    q0: ArrayLike | None = None,
    tol: Any = 1e-12,
    max_iter: Any = 50,
    seeds: Any = N_SEEDS,
    restarts: Any = True,
) -> IKResult:
    """:func:`k1207.ik.solve_ik` with the compiled loop when ``arm.compiled`` is set (same arguments, result)."""
    data = _arm_ik(arm)
    if data is None:
        return solve_ik(arm, T, psi, q0=q0, tol=tol, max_iter=max_iter, seeds=seeds, restarts=restarts)
    target, why = _target(data, T)
    psi_t = psi if type(psi) is float and -math.pi < psi <= math.pi else psi_value(psi)
    if (
        type(tol) is float
        and type(max_iter) is int
        and type(seeds) is int
        and type(restarts) is bool
        and tol > 0.0
        and math.isfinite(tol)
        and max_iter >= 1
        and seeds >= 1
    ):
        tol_f, max_iter_i, seeds_i, restarts_b = tol, max_iter, seeds, restarts
    else:
        tol_f, max_iter_i, seeds_i, restarts_b = _checked(tol, max_iter, seeds, restarts)
    start = None if q0 is None else joint_vector(q0, 7, name="q0").copy()
    if why is not None:
        return _failure(target, psi_t, tol_f, why)
    q, res = _stages(data, target, psi_t, start, tol_f, max_iter_i, seeds_i, restarts_b)
    r = _result(target, psi_t, tol_f, q, res)
    if r.success:
        return r
    return _python(arm, target, psi_t, start, tol_f, max_iter_i, seeds_i, restarts_b, r)


def _stages(
    data: _ArmIK, target: Array, psi: float, start: Array | None, tol: float, max_iter: int, seeds: int, restarts: bool
) -> tuple[Array, Array]:
    """q0 alone first; then (with restarts, or without q0) the table's nearest entries."""
    first = None
    if start is not None:
        q, res = _run(data, target, psi, start[None, :], tol, max_iter)
        if res[5] == 0 or not restarts:
            return q, res
        first = res
    q2, res2 = _run(data, target, psi, _table_starts(data, target, psi, seeds), tol, max_iter)
    return _pick(q if first is not None else None, first, q2, res2)


def _pick(q1: Array | None, res1: Array | None, q2: Array, res2: Array) -> tuple[Array, Array]:
    """The better of the two stages (the second's if it converged), with the iterations and starts of both."""
    if q1 is None or res1 is None:
        return q2, res2
    if res2[5] != 0 and res1[5] >= 0 and (res2[5] < 0 or math.hypot(*res1[:3]) < math.hypot(*res2[:3])):
        return q1, _combine(res2, res1)  # the first stage's q stays the best
    return q2, _combine(res1, res2)


# -- batches -------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class IKBatchResult:
    """Stacked outcome of ``arm.ik(Ts, psis)``: row n is what ``arm.ik(Ts[n], psis[n], q0s[n])`` returns.

    ``q`` (N, 7) is NaN in rows without a configuration; residuals (N,) are inf there; ``reasons``
    holds each row's reason ("converged" on success). ``results(n)`` gives row n as an IKResult.
    """

    q: Array
    success: NDArray[np.bool_]
    iterations: NDArray[np.int64]
    position_residual: Array
    orientation_residual: Array
    psi_residual: Array
    reasons: tuple[str, ...]
    tol: float
    targets: Array = field(repr=False)
    psis: Array = field(repr=False)
    seeds_tried: NDArray[np.int64] = field(repr=False)

    def __len__(self) -> int:
        return len(self.success)

    @property
    def max_residual(self) -> Array:
        return np.maximum(np.maximum(self.position_residual, self.orientation_residual), self.psi_residual)

    def result(self, n: int) -> IKResult:
        q = self.q[n]
        return IKResult(
            None if not np.all(np.isfinite(q)) else q.copy(),
            bool(self.success[n]),
            int(self.iterations[n]),
            float(self.position_residual[n]),
            float(self.orientation_residual[n]),
            float(self.psi_residual[n]),
            self.reasons[n],
            self.tol,
            self.targets[n],
            float(self.psis[n]),
            int(self.seeds_tried[n]),
        )


_POOL: list[ThreadPoolExecutor] = []


def _pool() -> ThreadPoolExecutor:
    if not _POOL:
        with _ARMS_LOCK:
            if not _POOL:
                workers = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
                _POOL.append(ThreadPoolExecutor(max_workers=max(1, min(8, workers)), thread_name_prefix="k1207-ik"))
    return _POOL[0]


def _kernel_rows(
    data: _ArmIK,
    targets: Array,
    psis: Array,
    starts: Array,
    rows: list[int],
    tol: float,
    max_iter: int,
    Q: Array,
    R: Array,
) -> None:
    """The compiled loop on rows ``rows`` (starts (N, K, 7)) into Q, R, chunks of BATCH_CHUNK rows over the pool."""
    from .compiled import solve_batch as kernel

    idx = np.array(rows, dtype=np.int64)
    T_sub = np.ascontiguousarray(targets[idx])
    P_sub = np.ascontiguousarray(psis[idx])
    S_sub = np.ascontiguousarray(starts[idx])
    Q_sub, R_sub = np.zeros((len(idx), 7)), np.zeros((len(idx), 6))

    def run(lo: int, hi: int) -> None:
        kernel(
            data.chain,
            data.sew,
            T_sub,
            P_sub,
            S_sub,
            data.lower,
            data.upper,
            data.wrap,
            tol,
            max_iter,
            Q_sub,
            R_sub,
            lo,
            hi,
        )

    bounds = [*range(0, len(idx), BATCH_CHUNK), len(idx)]
    if len(bounds) > 2:
        for f in [_pool().submit(run, a, b) for a, b in itertools.pairwise(bounds)]:
            f.result()
    else:
        run(0, len(idx))
    Q[idx], R[idx] = Q_sub, R_sub


def solve_batch(
    arm: SEWArm,
    Ts: ArrayLike,
    psis: ArrayLike,
    q0s: ArrayLike | None = None,
    tol: Any = 1e-12,
    max_iter: Any = 50,
    seeds: Any = N_SEEDS,
    restarts: Any = True,
) -> IKBatchResult:
    """IK for N targets Ts (N, 4, 4), psis (N,), optional q0s (N, 7): an :class:`IKBatchResult`.

    Rows are solved on a thread pool (both cores) by the compiled loop; rows it cannot solve take
    the single-call path (the Python solver), so every row equals ``solve(arm, Ts[n], psis[n], q0s[n])``.
    """
    raw = np.asarray(Ts)
    if raw.ndim != 3 or raw.shape[1:] != (4, 4):
        raise ValueError(f"Ts must have shape (N, 4, 4) (homogeneous transforms, metres), got shape {raw.shape}")
    n = raw.shape[0]
    psi_raw = np.asarray(psis)
    if psi_raw.shape != (n,):
        raise ValueError(f"psis must have shape ({n},) (one elbow angle per target, radians), got {psi_raw.shape}")
    data = _arm_ik(arm)
    targets = np.zeros((n, 4, 4))
    why: list[str | None] = [None] * n
    for k in range(n):  # row by row as the single call does, so that every target is the same bits
        if data is None:
            targets[k] = rigid_transform(raw[k], name=f"Ts[{k}]")
        else:
            targets[k], why[k] = _target(data, raw[k], name=f"Ts[{k}]")
    psi_t = np.array([psi_value(psi_raw[k]) for k in range(n)], dtype=np.float64)
    tol_f, max_iter_i, seeds_i, restarts_b = _checked(tol, max_iter, seeds, restarts)
    starts0 = None if q0s is None else joint_vector(q0s, 7, batch=True, name="q0s").reshape(-1, 7)
    if starts0 is not None and len(starts0) != n:
        raise ValueError(f"q0s must have shape ({n}, 7) (one initial guess per target), got {starts0.shape}")
    results: list[IKResult | None] = [None] * n
    if data is None:
        for k in range(n):
            results[k] = solve_ik(
                arm,
                targets[k],
                psi_t[k],
                q0=None if starts0 is None else starts0[k],
                tol=tol_f,
                max_iter=max_iter_i,
                seeds=seeds_i,
                restarts=restarts_b,
            )
    else:
        todo: list[int] = []
        for k in range(n):
            reason = why[k]
            if reason is not None:
                results[k] = _failure(targets[k], psi_t[k], tol_f, reason)
            else:
                todo.append(k)
        Q1, R1 = np.zeros((n, 7)), np.full((n, 6), np.nan)
        Q2, R2 = np.zeros((n, 7)), np.full((n, 6), np.nan)
        second = todo
        if starts0 is not None and todo:
            _kernel_rows(data, targets, psi_t, starts0[:, None, :], todo, tol_f, max_iter_i, Q1, R1)
            second = [k for k in todo if restarts_b and R1[k, 5] != 0]
        if second:
            starts = np.zeros((n, min(seeds_i, TABLE_SIZE), 7))
            for k in second:
                starts[k] = _table_starts(data, targets[k], psi_t[k], seeds_i)
            _kernel_rows(data, targets, psi_t, starts, second, tol_f, max_iter_i, Q2, R2)
        in_second = set(second)
        for k in todo:
            if starts0 is None:
                q, res = Q2[k], R2[k]
            elif k in in_second:
                q, res = _pick(Q1[k], R1[k], Q2[k], R2[k])
            else:
                q, res = Q1[k], R1[k]
            r = _result(targets[k], psi_t[k], tol_f, q, res)
            if not r.success:
                q0 = None if starts0 is None else starts0[k].copy()
                r = _python(arm, targets[k], psi_t[k], q0, tol_f, max_iter_i, seeds_i, restarts_b, r)
            results[k] = r
    done = [r for r in results if r is not None]
    assert len(done) == n
    return IKBatchResult(
        q=np.array([r.q if r.q is not None else np.full(7, np.nan) for r in done]).reshape(n, 7),
        success=np.array([r.success for r in done], dtype=bool),
        iterations=np.array([r.iterations for r in done], dtype=np.int64),
        position_residual=np.array([r.position_residual for r in done]),
        orientation_residual=np.array([r.orientation_residual for r in done]),
        psi_residual=np.array([r.psi_residual for r in done]),
        reasons=tuple(r.reason for r in done),
        tol=tol_f,
        targets=targets,
        psis=psi_t,
        seeds_tried=np.array([r.seeds_tried for r in done], dtype=np.int64),
    )
