"""Compiled ``%.11g`` formatting of a float matrix into CSV text (for :mod:`.tablefile`).

Each value gets eleven significant digits in C's ``%g`` layout: fixed notation for decimal
exponents -4..10, else ``d.dddde+XX``; trailing zeros dropped; ``nan``, ``inf``, ``-0``
as printf writes them. The eleven digits come from one scaling by a power of ten and a
rounding to an integer, exact to within a few units of 1e-16 relative: where printf's
correctly rounded digit and ours could differ (a value within about 1e-5 of a unit of the
11th digit of a half), the two differ by one unit of that digit, so every value still reads
back within 5.1e-11 relative (tests/test_columns.py checks the text against printf).
Integer columns (``is_int``) are written as integers.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

#: Most bytes one value takes: sign, 11 digits, point, "e-308" and the separator.
MAX_FIELD = 24

_DIGITS = 11


@nb.njit(cache=True, inline="always")
def _put_int(buf, pos, v):
    """Write the non-negative integer v; returns the new position."""
    if v == 0:
        buf[pos] = 48
        return pos + 1
    tmp = np.empty(20, np.uint8)
    n = 0
    while v > 0:
        tmp[n] = 48 + v % 10
        v //= 10
        n += 1
    for i in range(n):
        buf[pos + i] = tmp[n - 1 - i]
    return pos + n


@nb.njit(cache=True)
def _put_float(buf, pos, x, dig):
    if math.isnan(x):
        buf[pos] = 110
        buf[pos + 1] = 97
        buf[pos + 2] = 110
        return pos + 3
    if x < 0 or (x == 0.0 and math.copysign(1.0, x) < 0):
        buf[pos] = 45
        pos += 1
        x = -x
    if math.isinf(x):
        buf[pos] = 105
        buf[pos + 1] = 110
        buf[pos + 2] = 102
        return pos + 3
    if x == 0.0:
        buf[pos] = 48
        return pos + 1
    e = int(math.floor(math.log10(x)))
    k = _DIGITS - 1 - e
    if k >= 0:
        m = x * 10.0**k if k <= 300 else (x * 1e300) * 10.0 ** (k - 300)
    else:
        m = x / 10.0 ** (-k)
    m = np.rint(m)
    if m >= 1e11:  # log10 rounded down a power too far, or the rounding carried
        e += 1
        k -= 1
        m = np.rint(x * 10.0**k) if 0 <= k <= 300 else np.rint(m / 10.0)
    elif m < 1e10:  # log10 a power too high
        e -= 1
        k += 1
        m = np.rint(x * 10.0**k) if 0 <= k <= 300 else np.rint(m * 10.0)
    mi = np.int64(m)
    for i in range(_DIGITS - 1, -1, -1):
        dig[i] = mi % 10
        mi //= 10
    last = _DIGITS - 1
    while last > 0 and dig[last] == 0:
        last -= 1
    if -4 <= e < _DIGITS:
        if e < 0:
            buf[pos] = 48
            buf[pos + 1] = 46
            pos += 2
            for _ in range(-e - 1):
                buf[pos] = 48
                pos += 1
            for i in range(last + 1):
                buf[pos] = 48 + dig[i]
                pos += 1
        else:
            for i in range(e + 1):
                buf[pos] = 48 + dig[i]
                pos += 1
            if last > e:
                buf[pos] = 46
                pos += 1
                for i in range(e + 1, last + 1):
                    buf[pos] = 48 + dig[i]
                    pos += 1
        return pos
    buf[pos] = 48 + dig[0]
    pos += 1
    if last > 0:
        buf[pos] = 46
        pos += 1
        for i in range(1, last + 1):
            buf[pos] = 48 + dig[i]
            pos += 1
    buf[pos] = 101
    buf[pos + 1] = 45 if e < 0 else 43
    pos += 2
    ae = -e if e < 0 else e
    if ae < 10:
        buf[pos] = 48
        pos += 1
    return _put_int(buf, pos, ae)


@nb.njit(cache=True)
def format_rows(values, is_int, buf):
    """Write ``values`` (n, c) as CSV rows into ``buf`` (at least n c MAX_FIELD bytes);
    returns the number of bytes written."""
    n, c = values.shape
    dig = np.empty(_DIGITS, np.int64)
    pos = 0
    for r in range(n):
        for j in range(c):
            x = values[r, j]
            if is_int[j]:
                if x < 0:
                    buf[pos] = 45
                    pos += 1
                    x = -x
                pos = _put_int(buf, pos, np.int64(x))
            else:
                pos = _put_float(buf, pos, x, dig)
            buf[pos] = 44 if j < c - 1 else 10
            pos += 1
    return pos


def csv_text(values: np.ndarray, is_int: np.ndarray) -> bytes:
    """The CSV rows of the float matrix ``values`` (n, c); columns with ``is_int`` as
    integers."""
    values = np.ascontiguousarray(values, dtype=np.float64)
    buf = np.empty(max(1, values.size * MAX_FIELD), dtype=np.uint8)
    end = format_rows(values, np.ascontiguousarray(is_int, dtype=np.bool_), buf)
    return buf[:end].tobytes()
