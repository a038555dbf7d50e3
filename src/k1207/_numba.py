"""numba decorators shared by every compiled formula, with the on-disk cache made safe.

* ``error_model="numpy"``: a float division by zero gives inf/NaN as in numpy, never an exception.
* Cached on disk (``__pycache__`` beside the sources, or ``NUMBA_CACHE_DIR``). numba keys a cache
  entry on its own file only, but our kernels inline formulas from several files (k1207.sew,
  k1207.kernels): :func:`_drop_stale_cache` clears every cached kernel when any of those sources
  changed, so an edit is never hidden by a stale compiled copy.
* Where no cache can be written (a read-only install without ``NUMBA_CACHE_DIR``), numba refuses
  ``cache=True`` at decoration; we then compile in memory with one warning instead.
"""

from __future__ import annotations

import hashlib
import logging
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from numba import njit

__all__ = ["cross", "dot", "inline", "jit", "jit_nogil"]

logger = logging.getLogger("k1207")
_PACKAGE = Path(__file__).resolve().parent
# what compiled kernels are built from (packages, or single files; missing: skipped): every module that
# compiles with numba and every module of ours it imports (tests/test_numba.py checks the closure);
# the Python around the kernels (ik.native, solutions.every, …) is left out, so editing it recompiles nothing
_SOURCES = (
    "_numba.py",
    "_checks.py",
    "angles.py",
    "chain.py",
    "exceptions.py",
    "sew",
    "kernels",
    "control/law.py",
    "ik/compiled.py",
    "ik/reach.py",
    "solutions/_search.py",
    "solutions/_trace.py",
    "solutions/_walk.py",
)
_warned = False


def _sources_digest() -> str:
    h = hashlib.sha256()
    for name in _SOURCES:
        path = _PACKAGE / name
        files = sorted(path.glob("*.py")) if path.is_dir() else [path] if path.is_file() else []
        for f in files:
            h.update(f.name.encode())
            h.update(f.read_bytes())
    return h.hexdigest()[:16]


def _drop_stale_cache() -> None:
    """Remove numba's cache files of our compiled modules when any inlined source changed."""
    try:
        digest = _sources_digest()
        dirs = {_PACKAGE / "__pycache__"} | {
            (_PACKAGE / n if (_PACKAGE / n).is_dir() else (_PACKAGE / n).parent) / "__pycache__" for n in _SOURCES
        }
        stamp = _PACKAGE / "__pycache__" / "k1207-kernels.digest"
        if stamp.is_file() and stamp.read_text() == digest:
            return
        for d in dirs:
            for f in (*d.glob("*.nbi"), *d.glob("*.nbc")):
                f.unlink(missing_ok=True)
        stamp.parent.mkdir(exist_ok=True)
        stamp.write_text(digest)
    except OSError:  # a read-only install: nothing can be stale that we could not have written
        pass


_drop_stale_cache()


def _compile_in_memory_warning(exc: Exception) -> None:
    global _warned
    if not _warned:
        _warned = True
        warnings.warn(
            f"k1207: numba cannot cache the compiled kernels ({exc}); they are compiled in memory on "
            "each start (about a minute). Set NUMBA_CACHE_DIR to a writable directory to keep them.",
            RuntimeWarning,
            stacklevel=3,
        )


def _decorate(**options: Any) -> Callable[[Callable[..., Any]], Any]:
    def decorator(func: Callable[..., Any]) -> Any:
        try:
            return njit(cache=True, error_model="numpy", **options)(func)
        except RuntimeError as exc:  # "cannot cache function …: no locator available"
            _compile_in_memory_warning(exc)
            return njit(error_model="numpy", **options)(func)

    return decorator


jit = _decorate()
inline = _decorate(inline="always")
jit_nogil = _decorate(nogil=True)  # batch kernels release the GIL: a batch is split over threads


@inline
def cross(a0, a1, a2, b0, b1, b2):  # type: ignore[no-untyped-def]
    """a × b from components."""
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@inline
def dot(a0, a1, a2, b0, b1, b2):  # type: ignore[no-untyped-def]
    return a0 * b0 + a1 * b1 + a2 * b2


_ = np  # numpy is what the compiled functions call (np.sqrt, np.arctan2)
