"""A borrowed view (pipeline.mpc.borrow) is the same memory without a reference: its views carry a null meminfo,
so numba skips their counting, while a plain view carries the array's."""

import numba
import numpy as np
import pytest
from numba.core import cgutils, types
from numba.extending import intrinsic

from pipeline.mpc.borrow import borrowed


@intrinsic
def _meminfo_is_null(typingctx, array):
    def codegen(context, builder, signature, arguments):
        view = context.make_array(array)(context, builder, value=arguments[0])
        null = cgutils.get_null_value(view.meminfo.type)
        return builder.icmp_unsigned("==", view.meminfo, null)

    return types.boolean(array), codegen


@numba.njit
def _views(a):
    b = borrowed(a)
    tail, grid = b[2:], b.reshape((3, 4))
    grid[1, 1] = -1.0  # writes go to a's memory
    return (_meminfo_is_null(tail), _meminfo_is_null(grid[1]), _meminfo_is_null(a[2:]), tail.sum(), grid.shape[0],
            b.ctypes.data == a.ctypes.data)


def test_a_borrowed_view_is_the_same_memory_without_a_reference():
    a = np.arange(12.0)
    tail_null, row_null, plain_null, total, rows, same = _views(a)
    assert tail_null and row_null and not plain_null and same and rows == 3
    assert a[5] == -1.0 and total == np.arange(2.0, 12.0).sum() - 5.0 - 1.0


def test_only_arrays_can_be_borrowed():
    @numba.njit
    def scalar(x):
        return borrowed(x)

    with pytest.raises(numba.core.errors.TypingError):
        scalar(1.0)
