"""One NMEA sentence's fields, parsed in place from the receive buffer (no substrings).

``split`` finds the comma-separated fields of the sentence body in ``buf[0:n]`` (a slot of the
receiver's queue, ``nmea``); the readers take field ``k`` as a number or an angle (``ddmm.mmmm`` +
hemisphere, thesis eq. 20: integer degrees + minutes / 60 in double) into a float array
(``compat.float_array``).  A field that does not parse clears ``ok`` (the sentence is
then malformed) and reads as 0.  Digits become small integers first (``digits``) and a number is
made once from them: on a board by ``nmea_thumb`` on the FPU, so a fix makes no float object.
"""
import math
from array import array

from mcu_twin.compat import const
from mcu_twin.twofloat import FLOAT32

try:                                    # a Cortex-M4F board: the numbers on its FPU (nmea_thumb)
    from mcu_twin.drivers.nmea_thumb import angle as _angle, angle_lo as _angle_lo, dec as _dec, negate as _negate
    from mcu_twin.drivers.nmea_thumb import digits as _digits, split as _split
except (ImportError, SyntaxError, ValueError):      # CPython; a MicroPython without the Thumb assembler
    _angle = _angle_lo = _dec = _negate = _digits = _split = None

NMEA_MAX = const(96)          # NMEA 0183 allows 82; u-blox high-precision modes a little more
MAX_FIELDS = const(24)
K_ONE = array("f", [1.0])               # unit factors of ``num_into`` (exact: 1.0 changes nothing)
K_MINUTES = array("f", [60.0])          # [minutes per degree]


class NmeaFields:
    def __init__(self):
        self.buf = bytearray(NMEA_MAX)           # the body (the parser points it at a queue slot)
        self.n = 0                                 # body length in buf
        self.fs = array("H", [0] * MAX_FIELDS)     # field start offsets
        self.fe = array("H", [0] * MAX_FIELDS)     # field end offsets
        self.nf = 0
        self.ok = True
        self.ints = array("i", [0, 0, 0, 0])       # ``digits``: whole, frac, scale, negative
        self.lo_ints = array("i", [0, 0, 0])       # ``nmea_thumb.angle_lo``: d, m, 60 S

    def split(self):
        """Field offsets of the body; False when it has more than ``MAX_FIELDS`` fields."""
        if _split is not None:                  # a board: the same scan in its assembler
            nf = _split(self.buf, self.fs, self.fe, self.n)
            if nf == 0:
                return False
            self.nf = nf
            self.ok = True
            return True
        buf = self.buf
        nf = 0
        start = 0
        for i in range(self.n):
            if buf[i] == 0x2C:                          # ','
                if nf >= MAX_FIELDS:
                    return False
                self.fs[nf] = start
                self.fe[nf] = i
                nf += 1
                start = i + 1
        if nf >= MAX_FIELDS:
            return False
        self.fs[nf] = start
        self.fe[nf] = self.n
        self.nf = nf + 1
        self.ok = True
        return True

    def empty(self, k):
        return self.fs[k] == self.fe[k]

    def char(self, k):
        """The first byte of field k (0 when it is empty)."""
        return 0 if self.fs[k] == self.fe[k] else self.buf[self.fs[k]]

    def digits(self, s, e):
        """``buf[s:e]`` (sign, digits, one '.') into ``ints``: [whole, frac, scale, negative] --
        small integers, no float made; False (and ``ok`` cleared) when it does not parse.  More
        than 9 integer digits do not parse (no NMEA field has them; a board's small int holds 9);
        decimals past the 9th are dropped (1e-9 of the unit: below what a float32 or a fix holds)."""
        if _digits is not None:                 # a board: the same rules in its assembler
            if _digits(self.buf, self.ints, s, e):
                return True
            self.ok = False
            return False
        buf = self.buf
        if s >= e:
            self.ok = False
            return False
        neg = 0
        if buf[s] == 0x2D:
            neg = 1
            s += 1
        whole = 0
        frac = 0
        scale = 1
        dot = False
        digits = 0
        for i in range(s, e):
            c = buf[i]
            if 0x30 <= c <= 0x39:
                digits += 1
                if dot:
                    if scale < 1000000000:
                        frac = frac * 10 + (c - 0x30)
                        scale *= 10
                elif whole < 100000000:
                    whole = whole * 10 + (c - 0x30)
                else:
                    self.ok = False
                    return False
            elif c == 0x2E and not dot:
                dot = True
            else:
                self.ok = False
                return False
        if digits == 0:
            self.ok = False
            return False
        n = self.ints
        n[0] = whole
        n[1] = frac
        n[2] = scale
        n[3] = neg
        return True

    def store(self, dst, i, k):
        """dst[i] = the number in ``ints`` times k[0] (``K_ONE``, ``K_KNOT``...)."""
        if _dec is None:
            n = self.ints
            v = n[0] + n[1] / n[2]
            dst[i] = (-v if n[3] else v) * k[0]
        else:                                   # the same on the FPU, no float object
            _dec(dst, i, self.ints, k)

    def num_into(self, k, dst, i, unit=K_ONE):
        """dst[i] = field k as a number (times ``unit[0]``); 0 (and ``ok`` cleared) when it does not
        parse.  ``dst``: a float array (``compat.float_array``)."""
        if self.digits(self.fs[k], self.fe[k]):
            self.store(dst, i, unit)
        else:
            dst[i] = 0.0

    def opt_into(self, k, default, dst, i, unit=K_ONE):
        """``num_into``, or dst[i] = ``default`` when the field is empty."""
        if self.fs[k] == self.fe[k]:
            dst[i] = default
        else:
            self.num_into(k, dst, i, unit)

    def int_opt(self, k, default):
        """Field k as an integer (truncated toward zero), or ``default`` when it is empty."""
        if self.fs[k] == self.fe[k]:
            return default
        if not self.digits(self.fs[k], self.fe[k]):
            return 0
        return -self.ints[0] if self.ints[3] else self.ints[0]

    def position_into(self, k, dst, i_lat, i_lon, i_lat_lo, i_lon_lo):
        """dst[i_lat], dst[i_lon] [deg] from the four fields lat, N/S, lon, E/W starting at field k;
        on a float32 board what they cannot hold in dst[i_lat_lo], dst[i_lon_lo] (0 on a host)."""
        self.lat_into(k, dst, i_lat, i_lat_lo)
        self.lon_into(k + 2, dst, i_lon, i_lon_lo)

    def lat_into(self, k, dst, i, i_lo):
        """``position_into``'s latitude: fields k (ddmm.mmmm), k + 1 (N/S)."""
        self.angle_into(k, 2, k + 1, 0x53, dst, i, i_lo)      # 'S'

    def lon_into(self, k, dst, i, i_lo):
        """``position_into``'s longitude: fields k (dddmm.mmmm), k + 1 (E/W)."""
        self.angle_into(k, 3, k + 1, 0x57, dst, i, i_lo)      # 'W'

    def angle_into(self, k, deg_digits, hemi_k, neg_char, dst, i, i_lo):
        """ddmm.mmmm (or dddmm.mmmm) + hemisphere -> signed degrees in dst[i] (thesis eq. 20:
        integer degrees + minutes / 60, in double on a host); on a float32 board the remainder in
        dst[i_lo] (``twofloat``), else 0."""
        dst[i] = 0.0
        dst[i_lo] = 0.0
        s = self.fs[k]
        e = self.fe[k]
        buf = self.buf
        if e - s < deg_digits + 2:
            self.ok = False
            return
        d = 0
        for j in range(s, s + deg_digits):
            c = buf[j]
            if not 0x30 <= c <= 0x39:
                self.ok = False
                return
            d = d * 10 + (c - 0x30)
        n = self.ints
        if not self.digits(s + deg_digits, e) or n[3] or n[0] >= 60:      # minutes: 0 <= mm < 60
            self.ok = False
            dst[i] = 0.0
            return
        self.store(dst, i, K_ONE)                                       # the minutes
        if _angle is None:
            dst[i] = d + dst[i] / 60.0
            if FLOAT32 and self.ok:
                dst[i_lo] = self._angle_lo(s + deg_digits, e, d, dst[i])
        else:                                                            # the same, no float objects
            _angle(dst, i, d, K_MINUTES)
            if self.ok:
                sc = n[2]
                m = n[1]
                while sc > 100000:                                       # five decimals: A and m float32-exact
                    sc //= 10
                    m //= 10
                a = self.lo_ints
                a[0] = d
                a[1] = n[0] * sc + m
                a[2] = 60 * sc
                _angle_lo(dst, i | (i_lo << 8), a, 0)
        if self.fe[hemi_k] - self.fs[hemi_k] != 1:
            self.ok = False
            dst[i] = 0.0
            dst[i_lo] = 0.0
            return
        if buf[self.fs[hemi_k]] == neg_char:
            if _negate is None:
                dst[i] = -dst[i]
                dst[i_lo] = -dst[i_lo]
            else:
                _negate(dst, i)
                _negate(dst, i_lo)

    def _angle_lo(self, s, e, d, v):
        """On a float32 board: (d + mm.mmmm / 60) - v exactly enough, by integers (v's error)."""
        buf = self.buf
        m = 0
        scale = 1
        dot = False
        for i in range(s, e):
            c = buf[i]
            if c == 0x2E:
                dot = True
            else:
                m = m * 10 + (c - 0x30)
                if dot:
                    scale *= 10
        g = v - d                                  # exact: v and d are within a factor of 2 (or d = 0)
        if g == 0.0:
            return m / (60.0 * scale)
        f, ex = math.frexp(g)
        mg = int(f * 16777216.0)                   # g = mg 2^(ex - 24)
        sh = 24 - ex                               # > 0: g < 1
        num = (m << sh) - mg * 60 * scale
        return num / (60.0 * scale) / (1 << sh) if sh < 60 else 0.0
