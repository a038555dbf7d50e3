"""Compiled (numba) kinematics of any serial 7R chain, taken as data (k1207.chain, k1207.sew).

* :mod:`k1207.kernels._chain`: inlinable building blocks — joint frames (eq. 1), frame poses,
  ^rJ_a (eq. 7), point Jacobians (eqs. 17, 18), ψ and J^ψ through k1207.sew's one formula.
* :mod:`k1207.kernels._api`: entry points for one configuration and for batches, and the
  inlinable ``task_jacobian(chain, sew, q, T, JA) -> (status, ψ)`` and ``pose(chain, q, T)`` that
  compiled loops (IK, control) call per iteration.
* :mod:`k1207.kernels._structured`: the same quantities for chains with Table 1's structure (the
  K-1207: twists ±90°, S, E, W on joints 1, 4, 7), the structure fixed in the code: the J^A batch,
  rows side by side in vector instructions, and a single ψ; bit for bit the generic kernels' rows.
* :mod:`k1207.kernels._stream`: large outputs (pages populated ahead, streaming stores).
* :mod:`k1207.kernels.paper`: the K-1207's ^3J_3 route (eqs. 11–16), for the paper's claim.

:func:`load` compiles every entry point for its one signature (or loads it from numba's disk
cache) once per process; afterwards the kernels refuse other argument types with ``TypeError``
instead of compiling, which the evaluators use as their cheap type check.
"""

from __future__ import annotations

import itertools
import logging
import os
import threading
import time
import warnings
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import Any

from . import _api
from ._api import (
    AUGMENTED,
    BAD_Q,
    ELBOW,
    ELBOW_JACOBIAN,
    END_EFFECTOR,
    FRAMES,
    JACOBIAN,
    OK,
    UNDEFINED,
    pose,
    task_jacobian,
)

__all__ = [
    "AUGMENTED",
    "BAD_Q",
    "ELBOW",
    "ELBOW_JACOBIAN",
    "END_EFFECTOR",
    "FRAMES",
    "JACOBIAN",
    "OK",
    "UNDEFINED",
    "load",
    "parallel_rows",
    "pose",
    "task_jacobian",
]

logger = logging.getLogger("k1207")

_V1, _M2, _M3, _M4 = "float64[::1]", "float64[:, ::1]", "float64[:, :, ::1]", "float64[:, :, :, ::1]"
# q of a single call: 1-D of any stride (the evaluators then test only its dtype and ndim), and
# the arm vector (chain, then SEW parameters)
_ARGS = f"float64[:], {_V1}"


def _signatures() -> dict[Any, list[str]]:
    from ..sew import _formula
    from . import _structured

    return {
        _api.fk1: [f"int64({_ARGS}, {_M2})"],
        _api.links1: [f"int64({_ARGS}, {_M3})"],
        _api.jacobian1: [f"int64({_ARGS}, int64, int64, {_M2})"],
        _api.psi1: [f"float64({_ARGS})"],
        _api.elbow_jacobian1: [f"int64({_ARGS}, {_V1})"],
        _api.augmented1: [f"int64({_ARGS}, int64, int64, {_M2})"],
        _api.batch: [f"void({_M2}, {_V1}, int64, int64, int64, {_M4}, {_M3}, {_M3}, {_M2}, {_M2})"],
        _structured.augmented_batch: [f"void({_M2}, {_V1}, {_M3}, boolean)"],
        _structured.psi1: [f"float64({_ARGS})"],
        _formula.geometry_rows: [f"void({_M3}, {_V1}, {_M2})"],
        _formula.psi_jacobian_rows: [f"void({_M2}, {_M4}, {_M2})"],
    }


_lock = threading.Lock()
_loaded = False
FIRST_COMPILE_SECONDS = 50  # measured: `k1207 fk` from a fresh clone took 48 s of CPU (docs/performance.md)


def _cached(kernel: Any) -> bool:
    """Whether numba's disk cache holds entries for this kernel's source as it is now (a warm start).

    numba's index reader gives {} for a missing index and for one stamped with an older source.
    """
    cache_file = getattr(getattr(kernel, "_cache", None), "_cache_file", None)
    try:
        return bool(cache_file._load_index())  # type: ignore[union-attr]
    except Exception:  # no cache (NullCache) or an unreadable index: the compile is cold
        return False


def _compile(kernel: Any, signature: str) -> None:
    """Compile ``signature`` or load it from the disk cache; an unreadable cache entry is rewritten."""
    try:
        kernel.compile(signature)
        return
    except Exception as exc:  # a corrupt or incompatible cache file (UnpicklingError, EOFError, …)
        warnings.warn(
            f"k1207: numba's cached copy of {kernel.__name__} could not be loaded ({type(exc).__name__}: {exc}); "
            "compiling it again and replacing the cache entry",
            RuntimeWarning,
            stacklevel=4,
        )
    try:
        kernel._cache.flush()  # an empty index: the next compile writes a good entry
        kernel.compile(signature)
    except Exception:
        from numba.core.caching import NullCache

        kernel._cache = NullCache()  # the cache cannot be repaired: compile in memory
        kernel.compile(signature)


def load() -> None:
    """Compile (or load from numba's on-disk cache) every kernel for its one signature, once per process.

    Thread-safe. A cold compile (first use on a machine, about :data:`FIRST_COMPILE_SECONDS` s) is
    announced on the ``k1207`` logger at INFO; the CLI prints it on stderr.
    """
    global _loaded
    if _loaded:
        return
    with _lock:
        if _loaded:
            return
        signatures = _signatures()
        cold = not all(_cached(k) for k in signatures)
        if cold:
            logger.info("compiling kernels (first use on this machine, about %d s)…", FIRST_COMPILE_SECONDS)
        start = time.perf_counter()
        for kernel, sigs in signatures.items():
            for signature in sigs:
                _compile(kernel, signature)
            kernel.disable_compile()
        if cold:
            logger.info("kernels compiled in %.1f s (cached for later runs)", time.perf_counter() - start)
        _loaded = True


# -- batches over both cores ------------------------------------------------------------------------

PARALLEL_MIN_ROWS = 4096  # below this one thread is faster than two (thread start-up ~20 µs)
_CHUNKS_PER_WORKER = 8  # chunks per thread: load balance against ~5 µs of Python per chunk
_MIN_CHUNK = 1024
_pool: ThreadPoolExecutor | None = None


def _workers() -> int:
    return max(1, min(8, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1))


def parallel_rows(run: Callable[[int, int], None], n: int, prepare: Callable[[], None] | None = None) -> None:
    """Call run(start, stop) over [0, n) in chunks shared out between one thread per core; run must
    release the GIL.

    The threads take chunks as they finish the previous one, so a thread that the OS deschedules
    (a loaded machine) holds up only its current chunk. Every row is computed by the same code
    whatever the split, so results do not depend on it. ``prepare`` (e.g. populating a fresh
    output's pages, :func:`k1207.kernels._stream.populate`) runs first on the calling thread while
    the others already take chunks; it must not change what run computes.
    """
    global _pool
    workers = _workers()
    if n < PARALLEL_MIN_ROWS or workers == 1:
        if prepare is not None:
            prepare()
        run(0, n)
        return
    if _pool is None:
        with _lock:
            if _pool is None:
                _pool = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="k1207")
    chunk = max(_MIN_CHUNK, -(-n // (_CHUNKS_PER_WORKER * workers)))
    starts = itertools.count(0, chunk)  # next() is atomic (C code under the GIL): each chunk runs once

    def work() -> None:
        for start in starts:
            if start >= n:
                return
            run(start, min(n, start + chunk))

    futures = [_pool.submit(work) for _ in range(workers - 1)]
    if prepare is not None:
        prepare()
    work()
    for f in futures:
        f.result()
