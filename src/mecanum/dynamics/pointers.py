"""Raw data pointers of arrays inside compiled code, for hot loops.

Numba counts references to every array a function binds: when a leaf function that takes
an array is inlined into a loop, each rebinding of the array costs an ``NRT_incref`` /
``NRT_decref`` pair that numba's pruning cannot always remove (docs/models.md,
performance notes). A typed pointer (``numba.types.CPointer``) is a plain value: indexing
it, ``ptr[i]``, is the same load as ``arr[i]`` on a contiguous array, and binding it costs
nothing. The caller keeps the array alive for as long as the pointer is used.
"""

from __future__ import annotations

from numba import types
from numba.core import cgutils
from numba.core.errors import TypingError
from numba.extending import intrinsic


@intrinsic
def data_pointer(typingctx, arr):
    """``data_pointer(arr)``: a ``CPointer(arr.dtype)`` to the first element of a
    C-contiguous array (a typing error for any other layout: the pointer's ``[i]`` is the
    i-th element only when the elements are adjacent). For a boolean array a
    ``CPointer(uint8)``: numpy and numba store a boolean as one byte, 0 or 1, and that is
    what the pointer reads and must write."""
    if not isinstance(arr, types.Array) or arr.layout != "C":
        raise TypingError(f"data_pointer needs a C-contiguous array, got {arr}")
    dtype = types.uint8 if arr.dtype == types.boolean else arr.dtype
    sig = types.CPointer(dtype)(arr)

    def codegen(context, builder, signature, args):
        ary = cgutils.create_struct_proxy(signature.args[0])(context, builder, value=args[0])
        return builder.bitcast(ary.data, context.get_value_type(signature.return_type))

    return sig, codegen
