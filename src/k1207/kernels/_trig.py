"""sin and cos together, a few ulp from libm and several times faster (used by every kernel)."""

from __future__ import annotations

import numpy as np

from .._numba import inline, jit

__all__ = ["cos_sin", "cos_sin_array", "cos_sin_block"]

# -- sin and cos together --------------------------------------------------------------------
# libm's sin and cos cost ~11 ns each here and dominated the kernels; one shared argument
# reduction (Cody–Waite, fdlibm's three-part π/2) and fdlibm's minimax polynomials on
# [−π/4, π/4] give both in a few ns, within a few ulp of libm (tested against numpy). Beyond
# |θ| = 2^19·π/2 the kernels fall back to libm.

_INV_PIO2 = 6.36619772367581382433e-01
_PIO2_1, _PIO2_2, _PIO2_3 = 1.57079632673412561417e00, 6.07710050630396597660e-11, 2.02226624871116645580e-21
_PIO2_3T = 8.47842766036889956997e-32
_REDUCE_MAX = 823549.6654  # 2^19 · π/2: n·_PIO2_k stays exact (33-bit constants, n < 2^20)
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11


@inline
def _cos_sin_poly(x):  # type: ignore[no-untyped-def]
    """(cos x, sin x) for |x| < _REDUCE_MAX, branch-free so that loops over it vectorise."""
    n = np.rint(x * _INV_PIO2)
    r = ((x - n * _PIO2_1) - n * _PIO2_2) - n * _PIO2_3 - n * _PIO2_3T
    z = r * r
    w = z * z
    v = z * r
    sin_r = r + v * (_S1 + z * (_S2 + z * (_S3 + z * _S4) + z * w * (_S5 + z * _S6)))  # fdlibm k_sin
    poly = z * (_C1 + z * (_C2 + z * _C3)) + w * w * (_C4 + z * (_C5 + z * _C6))
    hz = 0.5 * z
    one_minus = 1.0 - hz
    cos_r = one_minus + (((1.0 - one_minus) - hz) + z * poly)  # fdlibm k_cos
    # quadrant k = n mod 4: (cos, sin) = (c, s), (−s, c), (−c, −s), (s, −c); selects and exact
    # sign flips instead of branches, which random angles would mispredict
    k = np.int64(n) & 3
    odd = (k & 1) == 1
    c = sin_r if odd else cos_r
    s = cos_r if odd else sin_r
    return c * (1.0 - 2.0 * (((k + 1) >> 1) & 1)), s * (1.0 - 2.0 * (k >> 1))


@inline
def cos_sin(x):  # type: ignore[no-untyped-def]
    """(cos x, sin x) for finite x, within a few ulp of libm."""
    if abs(x) < _REDUCE_MAX:
        return _cos_sin_poly(x)
    return np.cos(x), np.sin(x)


@inline
def cos_sin_block(x, C, S):  # type: ignore[no-untyped-def]
    """C, S = cos x, sin x elementwise over flat arrays; the same bits as :func:`cos_sin`."""
    for k in range(x.shape[0]):
        C[k], S[k] = _cos_sin_poly(x[k])
    for k in range(x.shape[0]):
        if not abs(x[k]) < _REDUCE_MAX:
            C[k], S[k] = np.cos(x[k]), np.sin(x[k])


@jit
def cos_sin_array(x, out):  # type: ignore[no-untyped-def]
    """(cos, sin) of every element of x into out (n, 2); for the tests."""
    for k in range(x.shape[0]):
        out[k, 0], out[k, 1] = cos_sin(x[k])
