"""Large batch outputs: fresh pages populated ahead of the kernel, streaming (non-temporal) stores.

A fresh output (``np.empty``) has no memory behind it yet: the operating system zeroes each page
at its first write, ≈ 80 ns per J^A row here, and two threads faulting at once are slower than
one. :func:`populate` asks the kernel for all the pages at once (Linux's MADV_POPULATE_WRITE,
cheaper than the faults, and run by one thread while the other computes rows); elsewhere it does
nothing and the kernel's first writes fault as before.

A batch's output that does not fit in the last-level cache is written once and not read back by
the kernel: an ordinary store first reads each cache line from memory (to own it) and later
writes it back, twice the traffic of a streaming store, which writes whole lines from the
processor's write-combining buffers. The kernels use :func:`store_stream` for such outputs and
end with :func:`store_fence`, which orders the streaming stores before anything the thread
does next (the pool's hand-back of the result).
"""

from __future__ import annotations

import ctypes
import platform
import sys
from typing import Any

import numpy as np
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

__all__ = ["populate", "store_fence", "store_stream"]

_MADV_POPULATE_WRITE = 23  # Linux ≥ 5.14
_PAGE = 4096
_madvise: Any = None


def _load_madvise() -> Any:
    global _madvise
    if _madvise is None:
        _madvise = False
        if sys.platform.startswith("linux"):
            try:
                f = ctypes.CDLL(None, use_errno=True).madvise
                f.argtypes, f.restype = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_int], ctypes.c_int
                _madvise = f
            except (OSError, AttributeError):
                pass
    return _madvise


def populate(array: np.ndarray) -> None:
    """Back a fresh array's pages with memory now, without changing its contents (GIL released).

    Safe while other threads write into the array (populating a present page does nothing). On
    other systems, or a kernel without MADV_POPULATE_WRITE, does nothing.
    """
    global _madvise
    madvise = _load_madvise()
    if not madvise or array.nbytes == 0:
        return
    start = array.ctypes.data & ~(_PAGE - 1)
    if madvise(start, array.ctypes.data + array.nbytes - start, _MADV_POPULATE_WRITE) != 0:
        _madvise = False  # EINVAL: not supported here; the first writes fault as without it


@intrinsic
def store_stream(typingctx: Any, arr: Any, index: Any, value: Any) -> Any:
    """arr[index] = value (arr a 1-D contiguous float64 array, 0 ≤ index < len, unchecked) as a
    non-temporal store."""
    if not (isinstance(arr, types.Array) and arr.dtype == types.float64 and arr.ndim == 1 and arr.layout == "C"):
        return None
    if not isinstance(index, types.Integer) or value != types.float64:
        return None

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        ary = context.make_array(signature.args[0])(context, builder, args[0])
        i = context.cast(builder, args[1], signature.args[1], types.intp)
        store = builder.store(args[2], builder.gep(ary.data, [i]))
        store.set_metadata("nontemporal", builder.module.add_metadata([ir.Constant(ir.IntType(32), 1)]))
        return context.get_dummy_value()

    return types.void(arr, index, value), codegen


_X86 = platform.machine().lower() in ("x86_64", "amd64", "i386", "i686")


@intrinsic
def store_fence(typingctx: Any) -> Any:
    """Every streaming store before it is visible before any store after it: sfence on x86 (the
    fence that orders them there), LLVM's sequentially consistent fence elsewhere."""

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        if _X86:
            fnty = ir.FunctionType(ir.VoidType(), [])
            builder.call(cgutils.get_or_insert_function(builder.module, fnty, "llvm.x86.sse.sfence"), [])
        else:
            builder.fence("seq_cst")
        return context.get_dummy_value()

    return types.void(), codegen
