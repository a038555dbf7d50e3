"""Validation of user input: one place for the error messages."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["index_in_range", "joint_vector", "output_array", "unit_vector"]


def joint_vector(q: Any, nq: int = 7, *, batch: bool = False, name: str = "q") -> NDArray[np.float64]:
    """Return ``q`` as a float array of shape (nq,) or, with ``batch``, (nq,) or (N, nq).

    Raises ``ValueError`` naming the expected shape for anything else, and for NaN/inf,
    non-numeric or boolean entries (True is not an angle). N = 0 is an empty batch.
    """
    raw = np.asarray(q)
    if raw.dtype.kind not in "iuf":
        raise ValueError(f"{name} must be real numbers (joint angles in radians), got dtype {raw.dtype}")
    arr = raw.astype(np.float64, copy=False)
    shape_ok = arr.shape == (nq,) or (batch and arr.ndim == 2 and arr.shape[1] == nq)
    if not shape_ok:
        expected = f"({nq},) or (N, {nq})" if batch else f"({nq},)"
        raise ValueError(f"{name} must have shape {expected} (joint angles in radians), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr)).tolist()
        raise ValueError(f"{name} must be finite; NaN or inf at index {bad[:5]}")
    return arr


def output_array(out: Any, shape: tuple[int, ...], q: NDArray[np.float64], name: str = "out") -> NDArray[np.float64]:
    """``out`` when a float64 result of ``shape`` can be written into it in place: a writeable,
    C-contiguous float64 ndarray of exactly that shape that does not overlap ``q``; else
    ``ValueError`` saying which of these it is not."""
    if not isinstance(out, np.ndarray):
        raise ValueError(f"{name} must be a numpy array of shape {shape}, got {type(out).__name__}")
    if out.shape != shape:
        raise ValueError(f"{name} must have shape {shape} for q of shape {q.shape}, got shape {out.shape}")
    if out.dtype != np.float64:
        raise ValueError(f"{name} must have dtype float64 (native byte order), got dtype {out.dtype}")
    if not out.flags.c_contiguous:
        raise ValueError(f"{name} must be C-contiguous (np.empty({shape}), not a strided view)")
    if not out.flags.writeable:
        raise ValueError(f"{name} must be writeable")
    if np.may_share_memory(out, q):
        raise ValueError(f"{name} must not overlap q")
    return out


def index_in_range(value: Any, count: int, name: str) -> int:
    """Return ``value`` as an int in 0 … count-1, or raise ``ValueError`` saying so."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name} must be an integer in 0…{count - 1}, got {value!r}")
    if not 0 <= int(value) < count:
        raise ValueError(f"{name} must be in 0…{count - 1}, got {value}")
    return int(value)


def unit_vector(v: Any, name: str = "vertical") -> NDArray[np.float64]:
    """Return ``v`` normalised, or raise if it is not a finite nonzero 3-vector."""
    try:
        arr = np.asarray(v, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a 3-vector, got {v!r}") from exc
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be a finite 3-vector, got {v!r}")
    norm = float(np.linalg.norm(arr))
    if norm < 1e-12:
        raise ValueError(f"{name} must be nonzero, got {v!r}")
    return arr / norm
