"""Scratch arrays on the stack of the compiled function, so that a single call allocates nothing.

numba's ``np.empty`` goes through its reference-counted allocator (about 50 ns per call, a tenth
of a single-call kernel); :func:`stack_array` reserves the space in the calling function's frame
instead (an LLVM ``alloca`` in its entry block); ``numba.carray(stack_buffer(N), (N,))`` views
it as an array. N must be a literal or a module constant (numba freezes globals) in the function
that calls it, not an argument passed down. The array must not outlive the compiled function that
made it: use it for scratch only, never return it.
"""

from __future__ import annotations

from typing import Any

from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

__all__ = ["stack_buffer"]


@intrinsic
def stack_buffer(typingctx: Any, n: Any) -> Any:
    """A pointer to ``n`` float64 on the stack; ``n`` must be a compile-time constant."""
    if not isinstance(n, types.IntegerLiteral):
        return None
    size = n.literal_value

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        return cgutils.alloca_once(builder, context.get_value_type(types.float64), size=size)

    return types.CPointer(types.float64)(n), codegen
