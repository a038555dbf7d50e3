"""IK through the compiled loop (:mod:`k1207.ik.compiled`) for every arm the kernels take.

Per arm, built once and kept in memory (weakly keyed by the arm, thread-safe):

* the chain and SEW parameter vectors of ``arm.compiled``, the joint limits and the reach bounds,
  packed into one vector for the compiled call (:func:`k1207.ik.compiled.pack_arm`);
* a cheap rigorous reach check (:func:`~k1207.ik.reach.wrist_interval` on a coarse grid, 5–10 ms
  compiled): the target position against the end effector's interval (**unreachable**), and the
  wrist point W = p_t − R_t t it implies against W's interval (**orientation not reachable**).
  It is built at the first solve whose compiled starts all fail (a converged q needs no bound),
  which is then solved again with it; until then the kernel's reach interval is (−∞, ∞);
* a seed table (:data:`TABLE_SIZE` configurations uniform inside the limits with their 0T_ee and ψ,
  filled by the solve kernel in 2–5 ms) built at the first call that needs it (no q0, or a q0 that
  failed): the starts are its entries nearest to the target in (position / reach, ‖R − R_t‖_F, ψ),
  weighted by :data:`W_POS`, 1/8 and :data:`W_PSI` — a start on the right IK branch and near the
  right ψ (reach: the loose :func:`~k1207.ik.reach.reach_bound`, a scale only).

A solve runs the loop from q0 (then, with ``restarts``, the table's nearest entries) or from the
``seeds`` nearest entries, then the next ones up to the :data:`WIDE`·``seeds`` nearest (the wide
starts), all inside one compiled call — the wide starts skipped where the every-solution search
follows and is cheap (:meth:`_ArmIK.wide`). When every start fails, the search (with ``restarts``)
gives a solution or the reason there is none; where it gives neither (an arm or a pose it cannot
take), the wide starts run if they were skipped. Only then does the Python solver
(:func:`k1207.ik.solve.solve_ik`: self-motion walks, branch flips, the tight reach interval) take
over, for a solution or a reason. Batches split their rows over a thread pool; the compiled call
releases the GIL, and each row runs exactly the computation of the single call, so a batch row
equals the single result bit for bit.
"""

from __future__ import annotations

import itertools
import math
import os
import threading
import time
import weakref
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._checks import joint_vector
from .limits import JointLimits
from .reach import FAST_DIRECTIONS, FAST_GRID, reach_bound, wrist_interval
from .solve import N_SEEDS, IKResult, solve_ik
from .task import (
    PSI_ROUNDING,
    RIGID_TOL,
    flag,
    positive_int,
    positive_real,
    psi_certification,
    psi_value,
    rigid_transform,
)

if TYPE_CHECKING:
    from ..arm import SEWArm

__all__ = ["TABLE_SIZE", "IKBatchResult", "compiled_data", "solve", "solve_batch", "table_build_seconds"]

Array = NDArray[np.float64]
TABLE_SIZE = 4096  # seed-table configurations per arm
# the table's own random stream: benchmarks and tests draw targets from small integer seeds (1207 among
# them), and a table holding the very targets would make unseeded solves trivial
TABLE_SEED = 0x7AB1E5
W_PSI = 0.25  # weight of wrap(ψ − ψ_t)² in the table distance (orientation weighs ‖ΔR‖²_F / 8)
W_POS = 4.0  # weight of (‖p − p_t‖ / reach)² in it: 4 rather than 1 cut the unseeded 99th percentile of
# evaluations by 10–49 % on the K-1207 and the Panda; the seeded one moved within its spread (docs/ik-benchmark.md)
WIDE = 8  # when the `seeds` nearest table entries fail, the compiled loop tries the next ones up to WIDE·seeds
BATCH_CHUNK = 16  # rows per task of the batch thread pool
# The every-solution search (k1207.solutions registers it; ik does not import it): (search, takes, cheap).
# search is called when the compiled starts fail and returns (q or None, (pos, ori, dψ) residuals, reason)
# or None to fall back to Python; takes(arm) tells whether it can take the arm at all; cheap(arm), without
# loading its kernels, whether it costs less than failing wide starts (which it then replaces).
COMPLETE_SEARCH: list[tuple[Callable[..., Any], Callable[[Any], bool], Callable[[Any], bool]]] = []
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
    P: Array  # the arm for the compiled call (k1207.ik.compiled.pack_arm)
    arm: weakref.ref[Any]  # the arm itself, for the reach bounds built later
    w_lo: float = -math.inf  # the wrist interval (m, with _MARGIN), (−∞, ∞) until bounded()
    w_hi: float = math.inf
    delta: float = 0.0
    bounded_: bool = False
    table_array: Array | None = None  # (20, TABLE_SIZE): per column q, then 0T_ee and ψ (compiled.TABLE_COLUMNS)
    table_seconds: float = math.nan
    searchable_: bool | None = None
    search_first_: bool | None = None
    lock: threading.Lock = field(default_factory=threading.Lock)

    def wide(self, restarts: bool) -> bool:
        """Whether the wide starts run: not when the every-solution search follows a failure (``restarts``)
        and costs less than failing wide starts (≈ 5 ms): it is complete, so it decides instead.

        Until a failure has asked the search, the arm is taken to be one it takes (telling loads the
        search's kernels: 10 ms that a first call need not pay); :func:`_row_result` then solves again
        with the wide starts if it was not.
        """
        if not restarts or not COMPLETE_SEARCH or self.searchable_ is False:
            return True
        if self.search_first_ is None:
            arm = self.arm()
            self.search_first_ = arm is not None and COMPLETE_SEARCH[0][2](arm)
        return not self.search_first_

    def bounded(self) -> bool:
        """Put the rigorous reach bounds into P (once; :func:`wrist_interval` on the coarse grid).

        Returns False when they were there already (a failed solve then stands), True when they
        were just added (the failed solve is run again, now checked against them).
        """
        if self.bounded_:
            return False
        with self.lock:
            if self.bounded_:
                return False
            arm = self.arm()
            if arm is None:  # pragma: no cover (a solve holds its arm)
                return False
            origin, w_lo, w_hi, offset = wrist_interval(arm, FAST_GRID, FAST_DIRECTIONS)
            delta = float(np.linalg.norm(offset)) if offset is not None else 0.0
            P = self.P.copy()
            b = _limits_at(P) + 21  # [O (3), w_lo, w_hi, δ, t (3)] (k1207.ik.compiled.pack_arm)
            P[b : b + 3] = origin
            P[b + 3 : b + 6] = w_lo - _MARGIN, w_hi + _MARGIN, delta
            P[b + 6 : b + 9] = np.zeros(3) if offset is None else offset
            self.w_lo, self.w_hi, self.delta = w_lo - _MARGIN, w_hi + _MARGIN, delta
            self.P = P  # one assignment: a concurrent solve reads the old or the new vector, both valid
            self.bounded_ = True
        return True

    def table(self) -> Array:
        """The seed table, built at the first call that needs it (features computed by the solve kernel)."""
        if self.table_array is None:
            with self.lock:
                if self.table_array is None:
                    from .compiled import OPT_FILL, OPT_SIZE, OUT_SIZE, TABLE_COLUMNS, solve_rows

                    start = time.perf_counter()
                    limits = self.P[_limits_at(self.P) : _limits_at(self.P) + 14]
                    lower, upper = limits[:7], limits[7:]
                    lo = np.where(np.isfinite(lower), lower, -np.pi)
                    hi = np.where(np.isfinite(upper), upper, np.pi)
                    table = np.full((TABLE_COLUMNS, TABLE_SIZE), np.nan)
                    table[:7] = np.random.default_rng(TABLE_SEED).uniform(lo, hi, (TABLE_SIZE, 7)).T
                    opts = np.zeros(OPT_SIZE)
                    opts[OPT_FILL] = 1.0
                    solve_rows(self.P, table, _NO_T, _NO_PSI, _NO_Q, opts, np.empty((0, OUT_SIZE)), 0, 0)
                    self.table_seconds = time.perf_counter() - start
                    self.table_array = table
        return self.table_array


_ARMS: weakref.WeakKeyDictionary[Any, _ArmIK] = weakref.WeakKeyDictionary()
_ARMS_LOCK = threading.Lock()
_NO_T, _NO_PSI, _NO_Q = np.zeros((0, 4, 4)), np.zeros(0), np.zeros((1, 7))
_NO_TABLE = np.zeros((20, 1))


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
            from .compiled import pack_arm

            limits = JointLimits.of(arm)
            origin, reach = reach_bound(arm)
            reach = max(reach, 1e-3)
            P = pack_arm(
                kernel_data[0],
                kernel_data[1],
                limits.lower,
                limits.upper,
                limits.wrap,
                origin,
                -math.inf,  # no reach interval before the first failure (_ArmIK.bounded)
                math.inf,
                0.0,
                np.zeros(3),
                W_POS / reach**2,
                W_PSI,
                RIGID_TOL,
            )
            data = _ArmIK(P, weakref.ref(arm))
            _ARMS[arm] = data
    return data


_OUT_SIZE = 34  # k1207.ik.compiled.OUT_SIZE (checked when the kernel module is first imported)
O_TARGET = 18  # k1207.ik.compiled.O_TARGET: where the target starts in an output row (checked with it)
_F64 = np.dtype(np.float64)  # numpy's own float64 dtype: `dtype is _F64` is the cheap test of the common case
_PI = math.pi
_KERNEL: list[Any] = []
_ENTRY: list[Any] = []  # solve_rows' compiled entry point for solve's argument types (_entry)
_LOCAL = threading.local()  # per thread: the (1,) ψ array of a single solve (read by the kernel, never kept)


def _kernel() -> Any:
    """k1207.ik.compiled.solve_rows, imported at the first solve (numba loads its library then)."""
    if not _KERNEL:
        from .compiled import O_TARGET as KERNEL_O_TARGET
        from .compiled import OUT_SIZE, solve_rows

        assert OUT_SIZE == _OUT_SIZE and KERNEL_O_TARGET == O_TARGET
        _KERNEL.append(solve_rows)
    return _KERNEL[0]


def _entry() -> Any:
    """The compiled solve_rows for the only argument types :func:`solve` passes (C-contiguous writeable
    float64 arrays, two int64), called without the dispatcher's type resolution (about 1 µs per call).

    Only :func:`solve` calls it, after checking every array it did not make itself.
    """
    if not _ENTRY:
        from numba import types

        c1, c2, c3 = types.float64[::1], types.float64[:, ::1], types.float64[:, :, ::1]
        entry = _kernel().compile((c1, c2, c3, c1, c2, c1, c2, types.int64, types.int64))
        with _ARMS_LOCK:
            if not _ENTRY:
                _ENTRY.append(entry)
    return _ENTRY[0]


def _psi_array(psi: float) -> Array:
    """This thread's (1,) array holding psi (a fresh array would cost more than the rest of the call)."""
    try:
        a: Array = _LOCAL.psi
    except AttributeError:
        a = _LOCAL.psi = np.empty(1)
    a[0] = psi
    return a


def _plain_array(a: Array) -> bool:
    """C-contiguous and writeable: the layout the kernel is compiled for (any other would load another copy)."""
    flags = a.flags
    return bool(flags.c_contiguous and flags.writeable)


def _limits_at(P: Array) -> int:
    """Where the joint limits start in a packed arm vector (k1207.ik.compiled.pack_arm)."""
    return 2 + int(P[0]) + int(P[1])


def table_build_seconds(arm: SEWArm) -> float:
    """Seconds the seed table of ``arm`` took to build (NaN before its first call that needs it)."""
    data = _arm_ik(arm)
    return math.nan if data is None else data.table_seconds


# -- fast failure ----------------------------------------------------------------------------------


def _reason(data: _ArmIK, code: int, info: list[float]) -> str:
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


# -- results ------------------------------------------------------------------------------------------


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


_OPTIONS: dict[tuple[bool, bool, int, float, int, bool], Array] = {}


def _options(use_q0: bool, restarts: bool, k_near: int, tol: float, max_iter: int, wide: bool) -> Array:
    """The opts vector of :func:`k1207.ik.compiled.solve_rows` (the last 64 kept: no array per call).

    Writeable, as every array passed to the kernel: numba types a read-only array apart, so it would
    load (or compile) a second copy of the kernel for it.
    """
    key = (use_q0, restarts, k_near, tol, max_iter, wide)
    opts = _OPTIONS.get(key)
    if opts is None:
        from .compiled import POLISH

        k_wide = min(TABLE_SIZE, WIDE * k_near) if wide else k_near
        opts = np.array((use_q0, restarts, k_near, tol, max_iter, 0.0, k_wide, POLISH), dtype=np.float64)  # read only
        if len(_OPTIONS) >= 64:
            _OPTIONS.clear()
        _OPTIONS[key] = opts
    return opts


def _rows(
    data: _ArmIK,
    Ts: Array,
    psis: Array,
    q0s: Array | None,
    restarts: bool,
    seeds: int,
    tol: float,
    max_iter: int,
    pool: bool,
    wide: bool,
) -> Array:
    """The compiled solve of every row of Ts (N, 4, 4) C-contiguous float64: the rows of ``out``."""
    solve_rows = _kernel()
    n = len(Ts)
    table = data.table() if q0s is None or restarts else _NO_TABLE
    opts = _options(q0s is not None, restarts, min(seeds, table.shape[1]), tol, max_iter, wide)
    out = np.empty((n, _OUT_SIZE))
    q0 = _NO_Q if q0s is None else q0s

    def run(lo: int, hi: int) -> None:
        solve_rows(data.P, table, Ts, psis, q0, opts, out, lo, hi)

    bounds = [*range(0, n, BATCH_CHUNK), n]
    if pool and len(bounds) > 2:
        for f in [_pool().submit(run, a, b) for a, b in itertools.pairwise(bounds)]:
            f.result()
    else:
        run(0, n)
    return out


def _converged(v: list[float], tol: float) -> bool:
    """Whether an output row (its first :data:`O_TARGET` entries, as floats) is a success: the loop
    converged, every residual ≤ tol, and ψ is certified to tol at q (:func:`psi_certification`)."""
    return (
        v[0] == 0.0 and v[13] == 0.0 and v[8] <= tol and v[9] <= tol and v[10] <= tol
        and v[14] > 0.0 and PSI_ROUNDING / v[14] <= tol
    )  # fmt: skip


def _target(row: Array) -> Array:
    """The row's target, projected onto SE(3) by the kernel (a view: each row has its own)."""
    return row[O_TARGET:].reshape(4, 4)


def _row_result(
    arm: SEWArm,
    data: _ArmIK,
    raw: Any,
    row: Array,
    psi: float,
    q0: Any,
    tol: float,
    max_iter: int,
    seeds: int,
    restarts: bool,
    name: str,
    wide: bool,
    searched: bool = False,
) -> IKResult:
    """The IKResult of one output row of :func:`k1207.ik.compiled.solve_rows` (the layout ``O_*`` there);
    ``wide``: whether the row's solve ran the wide starts; ``searched``: the every-solution search gave
    no answer for it already."""
    v = row[:O_TARGET].tolist()
    code = v[0]
    target = _target(row)
    if code != 0.0:
        if code == 6.0:
            joint_vector(q0, 7, name="q0")  # raises with the message of the Python path
        elif code < 4.0:
            rigid_transform(raw, name)  # raises with the Python path's message
        else:
            return _failure(target, psi, tol, _reason(data, int(code), v[15:18]))
        raise AssertionError("the Python checks accepted what the compiled check refused")  # pragma: no cover
    res = v[8:14]
    ori, pos, dpsi = res[0], res[1], res[2]
    if _converged(v, tol):
        return IKResult.of(row[1:8], True, int(res[3]), pos, ori, dpsi, "converged", tol, target, psi, int(res[4]))
    if res[5] == 0 and ori <= tol and pos <= tol and dpsi <= tol:  # converged, but ψ is not certified
        why = psi_certification(v[14], tol)
        return IKResult.of(row[1:8], False, int(res[3]), pos, ori, dpsi, why, tol, target, psi, int(res[4]))
    q = None if res[5] < 0 else row[1:8].copy()  # no start could be evaluated: no q
    r = IKResult(q, False, int(res[3]), pos if q is not None else math.inf, ori if q is not None else math.inf,
                 dpsi if q is not None else math.inf, "no start converged", tol, target, psi, int(res[4]))  # fmt: skip
    start = None if q0 is None else joint_vector(q0, 7, name="q0").copy()
    if COMPLETE_SEARCH and restarts and not searched:  # full effort asked (restarts): the search decides
        search, takes, _ = COMPLETE_SEARCH[0]
        found = search(arm, target, psi, start, tol)
        if found is None:
            if data.searchable_ is None:
                data.searchable_ = takes(arm)
            if not wide:  # no answer, and the wide starts were skipped for it: they run now (the same row
                # as a solve that ran them at once, as later solves of an arm the search refuses do)
                return solve(arm, raw, psi, q0, tol, max_iter, seeds, restarts, wide=True, searched=True)
        else:  # a solution, or why there is none (with the nearest feasible configuration)
            data.searchable_ = True
            q_all, (pos_a, ori_a, dpsi_a), why = found
            if q_all is not None and why == "converged":
                return IKResult.of(q_all, True, int(res[3]), pos_a, ori_a, dpsi_a, why, tol, target, psi, int(res[4]))
            return IKResult(q_all, False, int(res[3]), pos_a, ori_a, dpsi_a, why, tol, target, psi, int(res[4]))
    return _python(arm, target, psi, start, tol, max_iter, seeds, restarts, r)


def solve(
    arm: SEWArm,
    T: ArrayLike,
    psi: Any,
    q0: ArrayLike | None = None,
    tol: Any = 1e-12,
    max_iter: Any = 50,
    seeds: Any = N_SEEDS,
    restarts: Any = True,
    *,
    wide: bool | None = None,
    searched: bool = False,
) -> IKResult:
    """:func:`k1207.ik.solve_ik` with the compiled loop when ``arm.compiled`` is set (same arguments, result).

    The checks are cheap on the common path (a float64 (4, 4) T, a float psi in (−π, π], a float64
    (7,) q0): finiteness, the rigid transform and the reach bounds are checked in the compiled call,
    and the Python checks run only to raise their messages. ``wide`` and ``searched`` are for the
    solve again after the every-solution search gave no answer (:func:`_row_result`).
    """
    data = _ARMS.get(arm) or _arm_ik(arm)
    if data is None:
        return solve_ik(arm, T, psi, q0=q0, tol=tol, max_iter=max_iter, seeds=seeds, restarts=restarts)
    if type(T) is np.ndarray and T.dtype is _F64 and T.shape == (4, 4) and _plain_array(T):
        raw = T
    else:
        raw = rigid_transform(T, "T")  # a new C-contiguous writeable array
    psi_t = psi if type(psi) is float and -_PI < psi <= _PI else psi_value(psi)
    if (
        type(tol) is float
        and type(max_iter) is int
        and type(seeds) is int
        and type(restarts) is bool
        and 0.0 < tol < math.inf
        and max_iter >= 1
        and seeds >= 1
    ):
        tol_f, max_iter_i, seeds_i, restarts_b = tol, max_iter, seeds, restarts
    else:
        tol_f, max_iter_i, seeds_i, restarts_b = _checked(tol, max_iter, seeds, restarts)
    solve_rows = _ENTRY[0] if _ENTRY else _entry()  # every array below is C-contiguous writeable float64
    if q0 is None:
        q0s = _NO_Q
    elif type(q0) is np.ndarray and q0.dtype is _F64 and q0.shape == (7,) and _plain_array(q0):
        q0s = q0[None]  # its finiteness is checked in the compiled call
    else:
        q0s = np.array(joint_vector(q0, 7, name="q0"))[None]  # a C-contiguous writeable copy
    out = np.empty((1, _OUT_SIZE))
    Ts, psis = raw[None], _psi_array(psi_t)
    wide_b = data.wide(restarts_b) if wide is None else wide
    if q0 is None:
        table = data.table()
        opts = _options(False, False, min(seeds_i, table.shape[1]), tol_f, max_iter_i, wide_b)
        solve_rows(data.P, table, Ts, psis, q0s, opts, out, 0, 1)
    else:
        table_or_none = data.table_array if restarts_b else _NO_TABLE
        if table_or_none is None:  # restarts allowed but no table yet: q0 alone first, the table only if needed
            solve_rows(data.P, _NO_TABLE, Ts, psis, q0s, _options(True, False, 0, tol_f, max_iter_i, True), out, 0, 1)
            done = out[0, 0] != 0.0 or out[0, 13] == 0.0  # refused, or converged from q0: the same row as with it
            table_or_none = None if done else data.table()
        if table_or_none is not None:  # not done
            table = table_or_none
            opts = _options(True, restarts_b, min(seeds_i, table.shape[1]), tol_f, max_iter_i, wide_b)
            solve_rows(data.P, table, Ts, psis, q0s, opts, out, 0, 1)
    row = out[0]
    v = row[:O_TARGET].tolist()
    if _converged(v, tol_f):  # the common outcome, without the general path's branches
        its, tried = int(v[11]), int(v[12])
        return IKResult.of(row[1:8], True, its, v[9], v[8], v[10], "converged", tol_f, _target(row), psi_t, tried)
    if v[0] == 0.0 and v[13] != 0.0 and data.bounded():  # every start failed: first check the reach
        return solve(arm, T, psi, q0, tol, max_iter, seeds, restarts, wide=wide, searched=searched)
    return _row_result(arm, data, T, row, psi_t, q0, tol_f, max_iter_i, seeds_i, restarts_b, "T", wide_b, searched)


# -- batches -------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class IKBatchResult:
    """Stacked outcome of ``arm.ik(Ts, psis)``: row n is what ``arm.ik(Ts[n], psis[n], q0s[n])`` returns.

    ``q`` (N, 7) is NaN in rows without a configuration; residuals (N,) are inf there; ``reasons``
    holds each row's reason ("converged" on success). ``result(n)`` gives row n as an IKResult.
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
    if data is not None:
        data.bounded()  # the reach bounds up front (a single call adds them at its first failure: the same rows)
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
                raw[k],
                psi_t[k],
                q0=None if starts0 is None else starts0[k],
                tol=tol_f,
                max_iter=max_iter_i,
                seeds=seeds_i,
                restarts=restarts_b,
            )
    else:
        # rows as the single call takes them: float64 as is, anything else through rigid_transform
        rows = raw if raw.dtype == np.float64 else np.zeros((n, 4, 4))
        if raw.dtype != np.float64:
            for k in range(n):
                rows[k] = rigid_transform(raw[k], name=f"Ts[{k}]")
        rows = np.require(rows, requirements=("C", "W"))  # the layout of the compiled kernel (_plain_array)
        starts = None if starts0 is None else np.require(starts0, requirements=("C", "W"))
        wide_b = data.wide(restarts_b)
        out = _rows(data, rows, psi_t, starts, restarts_b, seeds_i, tol_f, max_iter_i, True, wide_b)
        for k in range(n):
            results[k] = _row_result(
                arm,
                data,
                raw[k],
                out[k],
                float(psi_t[k]),
                None if starts0 is None else starts0[k],
                tol_f,
                max_iter_i,
                seeds_i,
                restarts_b,
                f"Ts[{k}]",
                wide_b,
            )
    targets = np.array([r.target for r in results if r is not None]).reshape(n, 4, 4)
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
