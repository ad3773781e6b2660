"""One NMEA sentence's fields, parsed in place from the receive buffer (no substrings).

``split`` finds the comma-separated fields of the sentence body in ``buf[0:n]``; the readers
take field ``k`` as a number or an angle (``ddmm.mmmm`` + hemisphere, thesis eq. 20: integer
degrees + minutes / 60 in double); ``type_is`` reads the sentence type before any split.  A field that does not parse clears ``ok``
(the sentence is then malformed) and reads as 0.
"""
import math
from array import array

from mcu_twin.compat import const
from mcu_twin.twofloat import FLOAT32

NMEA_MAX = const(96)          # NMEA 0183 allows 82; u-blox high-precision modes a little more
MAX_FIELDS = const(24)


class NmeaFields:
    def __init__(self):
        self.buf = bytearray(NMEA_MAX)
        self.n = 0                                 # body length in buf
        self.fs = array("H", [0] * MAX_FIELDS)     # field start offsets
        self.fe = array("H", [0] * MAX_FIELDS)     # field end offsets
        self.nf = 0
        self.ok = True
        self.lo = self.lat_lo = self.lon_lo = 0.0  # [deg] what a float32 angle cannot hold (twofloat)

    def split(self):
        """Field offsets of the body; False when it has more than ``MAX_FIELDS`` fields."""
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

    def type_is(self, tag):
        """The sentence's address ``ttSSS`` (the body up to its first ',') has type SSS == ``tag``
        (any talker tt); needs no ``split``."""
        buf, n = self.buf, self.n
        return (n >= 5 and buf[2] == tag[0] and buf[3] == tag[1] and buf[4] == tag[2]
                and (n == 5 or buf[5] == 0x2C))

    def empty(self, k):
        return self.fs[k] == self.fe[k]

    def char(self, k):
        """The first byte of field k (0 when it is empty)."""
        return 0 if self.fs[k] == self.fe[k] else self.buf[self.fs[k]]

    def num(self, k):
        """Field k as a float (sign, digits, one '.')."""
        return self.num_at(self.fs[k], self.fe[k])

    def num_at(self, s, e):
        buf = self.buf
        if s >= e:
            self.ok = False
            return 0.0
        neg = False
        if buf[s] == 0x2D:
            neg = True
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
                    frac = frac * 10 + (c - 0x30)
                    scale *= 10
                else:
                    whole = whole * 10 + (c - 0x30)
            elif c == 0x2E and not dot:
                dot = True
            else:
                self.ok = False
                return 0.0
        if digits == 0:
            self.ok = False
            return 0.0
        v = whole + frac / scale
        return -v if neg else v

    def opt(self, k, default):
        """Field k as a number, or ``default`` when the field is empty."""
        return default if self.fs[k] == self.fe[k] else self.num(k)

    def position(self, k):
        """(lat, lon) [deg] from the four fields lat, N/S, lon, E/W starting at field k; on a float32
        board what they cannot hold goes to ``lat_lo``, ``lon_lo`` (0 on a host)."""
        lat = self.angle(k, 2, k + 1, 0x53)      # 'S'
        self.lat_lo = self.lo
        lon = self.angle(k + 2, 3, k + 3, 0x57)  # 'W'
        self.lon_lo = self.lo
        return lat, lon

    def angle(self, k, deg_digits, hemi_k, neg_char):
        """ddmm.mmmm (or dddmm.mmmm) + hemisphere -> signed degrees, in double (on a float32 board
        the remainder in ``lo``)."""
        self.lo = 0.0
        s = self.fs[k]
        e = self.fe[k]
        buf = self.buf
        if e - s < deg_digits + 2:
            self.ok = False
            return 0.0
        d = 0
        for i in range(s, s + deg_digits):
            c = buf[i]
            if not 0x30 <= c <= 0x39:
                self.ok = False
                return 0.0
            d = d * 10 + (c - 0x30)
        minutes = self.num_at(s + deg_digits, e)
        if minutes >= 60.0:
            self.ok = False
        v = d + minutes / 60.0
        self.lo = self._angle_lo(s + deg_digits, e, d, v) if FLOAT32 and self.ok else 0.0
        if self.fe[hemi_k] - self.fs[hemi_k] != 1:
            self.ok = False
            return 0.0
        if buf[self.fs[hemi_k]] == neg_char:
            self.lo = -self.lo
            return -v
        return v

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
