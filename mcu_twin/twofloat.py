"""Two-float numbers: positions a board's float32 cannot hold (issue 17).

A latitude in degrees to 1 cm is 1e-7 of it; float32 resolves 6e-8 relative (0.4 m at 50 deg),
and a 10 ms step of a car (~1e-7 deg) is below half its spacing, so a float32 latitude would not
move at all.  A two-float ``p = [hi, lo]`` holds hi + lo: ``add`` is Knuth's TwoSum (error-free
in any binary floating point with round to nearest, no FMA needed), so on a float32 board the
pair carries ~48 bits and on CPython ~106 -- the same code, the same numerics.

``FLOAT32``: this interpreter's floats are single precision (a board).  ``pack_f64`` /
``unpack_f64``: a pair to and from IEEE-754 double bytes without double arithmetic (16-bit
words, small integers only), for the lossless latitude/longitude of the CAN frames 0x152/0x153
and of the extended output layout.
"""
import math
import struct

from mcu_twin.compat import FLOAT32      # noqa: F401  [bool] single-precision floats: a board's MicroPython


def add(p, d):
    """p += d in place (``p`` a two-float [hi, lo], ``d`` a float)."""
    hi = p[0]
    s = hi + d
    bb = s - hi
    e = (hi - (s - bb)) + (d - bb)          # TwoSum: s + e == hi + d exactly
    lo = p[1] + e
    t = s + lo
    p[1] = lo - (t - s)
    p[0] = t


def set_pair(p, hi, lo=0.0):
    p[0] = hi + lo
    p[1] = lo - (p[0] - hi)


def diff(p, hi, lo):
    """(p - (hi + lo)) as a float: exact in the high parts for values within a factor of 2."""
    return (p[0] - hi) + (p[1] - lo)


def pack_f64(buf, off, hi, lo):
    """hi + lo as a little-endian IEEE-754 double into ``buf[off:off+8]`` (|lo| <= half an ulp of
    ``hi``, as ``add`` keeps it)."""
    if not FLOAT32:
        struct.pack_into("<d", buf, off, hi + lo)
    else:
        pack_f64_words(buf, off, hi, lo)


def pack_f64_words(buf, off, hi, lo):
    """``pack_f64`` by integers, for float32 ``hi`` and ``lo`` (the board's path; a host test
    feeds it float32 values)."""
    if hi == 0.0:
        struct.pack_into("<d", buf, off, lo)          # a float32 value is exact in a double
        return
    neg = hi < 0.0
    if neg:
        hi, lo = -hi, -lo
    f, e = math.frexp(hi)
    m1 = int(f * 16777216.0)                          # hi = m1 2^(e-24), 2^23 <= m1 < 2^24
    e1 = e - 24
    r = int(math.ldexp(lo, 29 - e1))                  # lo in units of 2^(e1-29): an integer, |r| <= 2^28
    _pack_significand(buf, off, neg, m1, e1, r)


def _pack_significand(buf, off, neg, m1, e1, r):
    """The double (-1)^neg (m1 2^29 + r) 2^(e1-29) into ``buf[off:off+8]``: 2^23 <= m1 < 2^24,
    |r| < 2^29 (a negative r borrows from m1), small integers only."""
    if r < 0:
        m1 -= 1
        r += 536870912                                # 2^29
        if m1 < 8388608:                              # below 2^23: one bit down
            m1 = (m1 << 1) | (r >> 28)
            r = (r << 1) & 536870911
            e1 -= 1
    # significand S = m1 2^29 + r (53 bits), value = S 2^(e1-29) = 1.frac x 2^(e1+23)
    ex = e1 + 23 + 1023
    top = (m1 >> 3) & 0xFFFFF                         # the 20 high fraction bits
    w0 = r & 0xFFFF
    w1 = (r >> 16) | ((m1 & 7) << 13)
    struct.pack_into("<HHHH", buf, off, w0, w1, top & 0xFFFF, (0x8000 if neg else 0) | (ex << 4) | (top >> 16))


def pack_f64_bits(buf, off, b):
    """``pack_f64`` of the float32 pair whose bytes are ``b[0:8]`` (hi then lo, little-endian: a
    view of the float32 array holding them, ``compat.byte_view``), by small integers only: no
    float is read, so a board makes no float object (``pack_f64_words`` makes several).  The
    same bits as ``pack_f64_words`` (lo's bits beyond the double's, if any, truncated as there);
    hi and lo normal or zero."""
    sh, eh, fh = b[3] >> 7, ((b[3] & 0x7F) << 1) | (b[2] >> 7), ((b[2] & 0x7F) << 16) | (b[1] << 8) | b[0]
    sl, el, fl = b[7] >> 7, ((b[7] & 0x7F) << 1) | (b[6] >> 7), ((b[6] & 0x7F) << 16) | (b[5] << 8) | b[4]
    if eh == 0:                                       # hi = 0: lo alone, widened
        if el == 0:
            struct.pack_into("<HHHH", buf, off, 0, 0, 0, sl << 15)
            return
        sh, eh, fh, el = sl, el, fl, 0
    m1 = fh | 0x800000                                # hi = m1 2^(e1), 2^23 <= m1 < 2^24
    e1 = eh - 150
    r = 0                                             # lo in units of 2^(e1-29)
    if el:
        k = (el - 150) - (e1 - 29)                    # lo = (fl | 2^23) 2^(el-150); <= 5 for |lo| <= ulp(hi)/2
        ml = fl | 0x800000
        r = ml << k if k >= 0 else (ml >> -k if k > -24 else 0)
        if sl != sh:
            r = -r
    _pack_significand(buf, off, sh, m1, e1, r)


def unpack_f64(buf, off):
    """(hi, lo) of the little-endian double at ``buf[off:off+8]``: on a board its 24 high
    significand bits and the rest (~48 bits kept); on CPython (value, 0.0)."""
    if not FLOAT32:
        return struct.unpack_from("<d", buf, off)[0], 0.0
    return unpack_f64_words(buf, off)


def unpack_f64_words(buf, off):
    """``unpack_f64`` by integers: hi of 24 significand bits, lo the other 29 (the board's path)."""
    w0, w1, w2, w3 = struct.unpack_from("<HHHH", buf, off)
    ex = (w3 >> 4) & 0x7FF
    if ex == 0 or ex == 0x7FF:                        # zero, subnormal, inf, nan: float32 has them as they are
        return struct.unpack_from("<d", buf, off)[0], 0.0
    s21 = (((w3 & 0xF) << 16) | w2) | 0x100000      # the 21 high significand bits (implicit 1)
    hi_int = (s21 << 3) | (w1 >> 13)                # 24 bits
    rem = ((w1 & 0x1FFF) << 16) | w0                # 29 bits
    hi = math.ldexp(float(hi_int), ex - 1075 + 29)
    lo = math.ldexp(float(rem), ex - 1075)
    if w3 & 0x8000:
        return -hi, -lo
    return hi, lo
