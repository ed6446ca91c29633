"""The raw-pointer view of arrays that the compiled hot loops use (dynamics/pointers.py)."""

import numba as nb
import numpy as np
import pytest

from mecanum.dynamics.pointers import data_pointer


@nb.njit
def _read_write(a, i, value):
    q = data_pointer(a)
    old = q[i]
    q[i] = value
    return old


def test_pointer_reads_and_writes_the_arrays_elements():
    a = np.arange(12.0).reshape(3, 4)  # a C-contiguous 2-d array: element (r, c) at 4 r + c
    assert _read_write(a, 6, -1.0) == 6.0
    assert a[1, 2] == -1.0
    assert np.count_nonzero(a != np.arange(12.0).reshape(3, 4)) == 1


def test_a_strided_array_is_refused_at_compile_time():
    with pytest.raises(nb.core.errors.TypingError, match="C-contiguous"):
        _read_write(np.arange(12.0)[::2], 0, 0.0)


@nb.njit
def _set_flag(flags, i, on):
    q = data_pointer(flags)
    q[i] = 1 if on else 0
    return q[i]


def test_a_boolean_arrays_pointer_reads_and_writes_its_bytes():
    flags = np.zeros(4, dtype=np.bool_)
    assert _set_flag(flags, 2, True) == 1
    assert flags.tolist() == [False, False, True, False]
    assert _set_flag(flags, 2, False) == 0
    assert not flags.any()
