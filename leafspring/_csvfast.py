"""Numba kernel behind :func:`leafspring.io.write_csv`'s fast path: numbers to ``%.<d>e`` text.

Writes the ASCII bytes of ``"%.<d>e"``-formatted floats (comma-separated, one row per line)
into a byte buffer. The mantissa is rint(|v| 10^(d - e)) with one correctly rounded scaling,
so it equals C's printf except, rarely, for a value within one ulp of a half-way case, where
the last digit may differ by one (tested in ``tests/test_io_csv.py``).
"""
from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def _put_int(buf, pos, v, width):
    """Write the non-negative int ``v`` with at least ``width`` digits at buf[pos:]; new position."""
    nd = 1
    t = v
    while t >= 10:
        t //= 10
        nd += 1
    if nd < width:
        nd = width
    for i in range(nd - 1, -1, -1):
        buf[pos + i] = 48 + v % 10
        v //= 10
    return pos + nd


@njit(cache=True, nogil=True)
def _put_float(buf, pos, v, digits, pow10):
    if v != v:
        buf[pos] = 110
        buf[pos + 1] = 97
        buf[pos + 2] = 110
        return pos + 3
    if v < 0:
        buf[pos] = 45
        pos += 1
        v = -v
    if v == np.inf:
        buf[pos] = 105
        buf[pos + 1] = 110
        buf[pos + 2] = 102
        return pos + 3
    e = 0
    mant = np.int64(0)
    if v != 0.0:
        e = int(np.floor(np.log10(v)))
        for _ in range(3):                     # log10 may be one off near powers of ten
            s = digits - e
            if 0 <= s <= 22:
                m = np.rint(v * pow10[s])
            elif -22 <= s < 0:
                m = np.rint(v / pow10[-s])
            else:
                m = np.rint(v * 10.0 ** s)
            if m >= pow10[digits + 1]:
                e += 1
            elif m < pow10[digits]:
                e -= 1
            else:
                mant = np.int64(m)
                break
    lead = mant // np.int64(pow10[digits])
    rest = mant - lead * np.int64(pow10[digits])
    buf[pos] = 48 + lead
    pos += 1
    if digits > 0:
        buf[pos] = 46
        pos = _put_int(buf, pos + 1, rest, digits)
    buf[pos] = 101
    if e < 0:
        buf[pos + 1] = 45
        e = -e
    else:
        buf[pos + 1] = 43
    return _put_int(buf, pos + 2, e, 2)


@njit(cache=True, nogil=True)
def format_rows(cols, r0, r1, digits, buf):
    """Rows r0..r1-1 of ``cols`` (n_cols, n) as "%.<digits>e" CSV lines into ``buf``; bytes written."""
    pow10 = np.empty(23)
    p = 1.0
    for i in range(23):
        pow10[i] = p
        p *= 10.0
    pos = 0
    nc = cols.shape[0]
    for r in range(r0, r1):
        for c in range(nc):
            if c > 0:
                buf[pos] = 44
                pos += 1
            pos = _put_float(buf, pos, cols[c, r], digits, pow10)
        buf[pos] = 10
        pos += 1
    return pos
