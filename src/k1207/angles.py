"""Angles into (−π, π]: one home for every wrap in the package.

* :func:`wrap` — a difference of angles (a few π at most), with the float 2π;
* :func:`reduce_angle` — any finite angle a user gives (a ψ target), reduced exactly;
* :func:`wrap_angles` — arrays, elementwise, as :func:`wrap`;
* :func:`wrap_angle` — the compiled form (numba, inlined into compiled loops), for any magnitude.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._numba import inline

__all__ = ["reduce_angle", "wrap", "wrap_angle", "wrap_angles"]


# 2π as a fixed-point integer with _FIX_BITS fractional bits, from Machin's formula in integers:
# enough for an exact reduction of every finite double (|x| < 2^1024 needs 1024 + 53 + guard bits).
_FIX_BITS = 1200
_TWO_PI_FIX: list[int] = []  # computed on first use


def _atan_inv_fix(n: int, bits: int) -> int:
    """atan(1/n) · 2^bits (rounded down, error a few units) by its Taylor series in integers."""
    one = 1 << bits
    term = one // n
    total, k, n2 = term, 1, n * n
    while term:
        term //= n2
        k += 2
        total += -(term // k) if k % 4 == 3 else term // k
    return total


def _two_pi_fix() -> int:
    if not _TWO_PI_FIX:
        guard = 64
        pi = 16 * _atan_inv_fix(5, _FIX_BITS + guard) - 4 * _atan_inv_fix(239, _FIX_BITS + guard)  # Machin
        _TWO_PI_FIX.append((2 * pi) >> guard)
    return _TWO_PI_FIX[0]


_C1 = 2 * math.pi  # fl(2π); 2π = _C1 + _C2 to ~1e-32
_C2 = 2.4492935982947064e-16


def wrap(angle: float) -> float:
    """A difference of angles wrapped into (−π, π] with the float 2π (``math.remainder``).

    For differences (|angle| ≤ a few π) the subtraction that formed them already rounds by up to an
    ulp of 2π, so this is as accurate as they are; ψ targets given by the user go through the exact
    :func:`reduce_angle` instead (:func:`psi_value`).
    """
    w = math.remainder(angle, 2 * math.pi)
    return math.pi if w == -math.pi else w


def reduce_angle(angle: float) -> float:
    """angle reduced into (−π, π] with the reduction by 2π exact to the last bit.

    |angle| ≤ π is returned as is; up to 5π the two-part constant 2π = C1 + C2 (k·C1 exact for
    |k| ≤ 2, so the result is within an ulp of the true one); beyond, the integer multiple is removed
    in exact fixed-point integer arithmetic (2π to 1200 bits), so ψ = 1e6 or 1e15 reduce to the
    correctly rounded residue (the float 2π alone errs by k · 2.4e-16: 3.9e-11 at 1e6).
    """
    if -math.pi < angle <= math.pi:
        return angle
    if abs(angle) <= 5 * math.pi:
        k = round(angle / _C1)
        w = (angle - k * _C1) - k * _C2
    else:
        num, den = angle.as_integer_ratio()  # den is a power of two ≤ 2^52 here
        x = (num << _FIX_BITS) // den  # exact: den divides 2^_FIX_BITS
        two_pi = _two_pi_fix()
        k = (2 * x + two_pi) // (2 * two_pi)  # round(x / 2π)
        w = (x - k * two_pi) / (1 << _FIX_BITS)  # correctly rounded (int true division)
    if w <= -math.pi:
        return w + _C1 if w < -math.pi else math.pi
    if w > math.pi:
        return w - _C1
    return w


def wrap_angles(angles: ArrayLike) -> NDArray[np.float64]:
    """Each angle wrapped into (−π, π] with the float 2π, as :func:`wrap` does for one (to rounding:
    ``wrap`` is ``math.remainder``, exact; this is (a + π) mod 2π − π)."""
    w = np.remainder(np.asarray(angles, dtype=np.float64) + np.pi, 2 * np.pi) - np.pi  # [−π, π)
    return np.where(w == -np.pi, np.pi, w)


@inline
def wrap_angle(a):  # type: ignore[no-untyped-def]
    """a wrapped into (−π, π], compiled (any finite magnitude, with the float 2π)."""
    w = a - 2.0 * np.pi * np.floor((a + np.pi) / (2.0 * np.pi))  # [−π, π)
    if w <= -np.pi:
        w += 2.0 * np.pi
    return w
