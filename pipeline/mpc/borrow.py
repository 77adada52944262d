"""A view of an array without its reference count, for compiled kernels whose arrays all outlive the call.

numba counts the references to every array (an atomic add and subtract, ~10 ns each on this machine) each time
one is sliced, reshaped, passed to a function that is not inlined or returned from one. In a kernel that makes
hundreds of such views per call (the general PLDP entry: 16-variable QPs in 1-4 us) the counting was most of the
time (``perf``: NRT_incref and NRT_decref 36 % of a warm solve loop's samples, the kernel's own code 19 %). A view
made by :func:`borrowed` carries no reference (a null meminfo, as a view of foreign memory has), so every view
derived from it skips the counting (numba's NRT_incref and NRT_decref are still called, and return at once on a
null meminfo). It is safe only while the array it was made from stays alive: the caller of the compiled function
holds its arguments for the call's duration, so a kernel borrows its arguments, never an array it allocates
itself. A borrowed view must never be returned, boxed or stored: Python would get an array that does not keep its
memory alive.
"""

from __future__ import annotations

from numba.core import cgutils, types
from numba.extending import intrinsic


@intrinsic
def borrowed(typingctx, array):  # pragma: no cover - compiled
    """The array ``array`` (any numba array type) as a view of the same memory without a reference count."""
    if not isinstance(array, types.Array):
        return None

    def codegen(context, builder, signature, arguments):
        source = context.make_array(array)(context, builder, value=arguments[0])
        view = context.make_array(array)(context, builder)
        for name in ("data", "shape", "strides", "itemsize", "nitems"):
            setattr(view, name, getattr(source, name))
        view.meminfo = cgutils.get_null_value(view.meminfo.type)
        view.parent = cgutils.get_null_value(view.parent.type)
        return view._getvalue()

    return array(array), codegen


def _pointer_to(dtype):
    @intrinsic
    def pointer(typingctx, address):  # pragma: no cover - compiled
        if not isinstance(address, types.Integer):
            return None

        def codegen(context, builder, signature, arguments):
            return builder.inttoptr(arguments[0], context.get_value_type(signature.return_type))

        return types.CPointer(dtype)(address), codegen

    return pointer


float_pointer = _pointer_to(types.float64)
"""``float_pointer(address)``: the integer ``address`` as a ``float64*`` (for ``numba.carray``: an array over foreign
memory, with no reference count, as :func:`borrowed` makes)."""
int_pointer = _pointer_to(types.int64)
"""``int_pointer(address)``: the integer ``address`` as an ``int64*``."""
