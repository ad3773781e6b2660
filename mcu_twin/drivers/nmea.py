"""NMEA 0183 receiver (SPEC.md 3.4): ``$ttsss,d1,d2,...*hh\\r\\n`` fed byte by byte.

The checksum is the XOR of the bytes between ``$`` and ``*``, two hex digits.  GGA, RMC, VTG and
GLL of any talker update the fix; the fields are read in place by ``nmea_fields.NmeaFields``.
"""
from mcu_twin.compat import const
from mcu_twin.drivers.nmea_fields import NMEA_MAX, NmeaFields


def nmea_checksum(buf, start, end):
    """XOR of ``buf[start:end]`` (the bytes between ``$`` and ``*``)."""
    c = 0
    for i in range(start, end):
        c ^= buf[i]
    return c


NEW_GGA = const(1)
NEW_RMC = const(2)
NEW_VTG = const(4)
NEW_GLL = const(8)
KNOT_MPS = 0.514444444444     # [m/s per knot] (1852 m / 3600 s)

_T_GGA = b"GGA"
_T_RMC = b"RMC"
_T_VTG = b"VTG"
_T_GLL = b"GLL"


class NmeaParser:
    """Byte-fed NMEA receiver for GGA/RMC/VTG/GLL (any talker: GP, GN, GL, ...).

    State machine: ``$`` starts a sentence (and abandons a truncated one),
    the body is collected into a preallocated buffer with a running XOR,
    ``*hh`` closes it.  A sentence of a type the driver does not use is skipped
    (``skipped``) whatever its length and field count (long GSA, PUBX, PMTK...); one it
    uses that is too long, truncated, or has a field that does not parse -- an impossible
    time or date included -- is counted (``malformed``) and changes nothing: every field
    is parsed and checked before any result is stored.
    Numbers are parsed from the buffer in place (no substrings); latitude and
    longitude as integer degrees + minutes/60 in double (thesis eq. 20).
    Results: ``utc_hhmmss`` (as sent, hhmmss.ss), ``utc_s`` (seconds of day),
    ``lat_deg``, ``lon_deg``, ``alt_msl_m``, ``geoid_sep_m``, ``quality``
    (0 = no fix), ``num_sats``, ``hdop``, ``rmc_valid``, ``speed_mps``,
    ``course_deg`` (None-free: ``course_ok`` says whether it was given);
    ``new`` is a bit mask of NEW_GGA/NEW_RMC/NEW_VTG/NEW_GLL, cleared by the reader.
    """

    def __init__(self):
        self.f = NmeaFields()
        self.state = 0
        self.ck = 0
        self.hi = 0
        self.good = 0
        self.bad_checksum = 0
        self.malformed = 0
        self.skipped = 0
        self.long = False              # the body overflowed the buffer (only its start is kept)
        self.new = 0
        self.utc_hhmmss = 0.0
        self.utc_s = 0.0
        self.lat_deg = 0.0
        self.lon_deg = 0.0
        self.lat_lo = 0.0               # [deg] what a float32 lat_deg cannot hold (mcu_twin.twofloat)
        self.lon_lo = 0.0
        self.alt_msl_m = 0.0
        self.geoid_sep_m = 0.0
        self.quality = 0
        self.num_sats = 0
        self.hdop = 0.0
        self.rmc_valid = False
        self.speed_mps = 0.0
        self.course_deg = 0.0
        self.course_ok = False

    def feed(self, data, n=-1):
        """Feed ``n`` bytes of ``data`` (all when n < 0)."""
        if n < 0:
            n = len(data)
        for i in range(n):
            self.byte(data[i])

    def byte(self, b):
        st = self.state
        f = self.f
        if b == 0x24:                                  # '$'
            if st != 0:
                self.malformed += 1                    # truncated sentence
            self.state = 1
            f.n = 0
            self.ck = 0
            self.long = False
            return
        if st == 1:
            if b == 0x2A:                              # '*'
                self.state = 2
            elif b < 0x20 or b > 0x7E:
                self.malformed += 1
                self.state = 0
            else:
                if f.n < NMEA_MAX:
                    f.buf[f.n] = b
                    f.n += 1
                else:
                    self.long = True                   # keep the checksum; the type is in the kept start
                self.ck ^= b
        elif st == 2:
            h = _hex(b)
            if h < 0:
                self.malformed += 1
                self.state = 0
            else:
                self.hi = h
                self.state = 3
        elif st == 3:
            self.state = 0
            h = _hex(b)
            if h < 0:
                self.malformed += 1
            elif (self.hi << 4) | h != self.ck:
                self.bad_checksum += 1
            else:
                self._sentence()

    def _clock(self, k):
        """Field k as hhmmss.ss: (hhmmss.ss, seconds of day); clears ``f.ok`` for an impossible time."""
        f = self.f
        t = f.num(k)
        hh = int(t // 10000)
        mm = int(t // 100) % 100
        ss = t - hh * 10000 - mm * 100
        if not (0.0 <= t and hh < 24 and mm < 60 and ss < 61.0):     # 60: a leap second
            f.ok = False
        return t, hh * 3600 + mm * 60 + ss

    def _date_ok(self, k):
        """Field k, ddmmyy when given, is a possible date."""
        f = self.f
        if f.empty(k):
            return True
        d = f.num(k)
        dd = int(d // 10000)
        mo = int(d // 100) % 100
        return f.ok and f.fe[k] - f.fs[k] == 6 and 1 <= dd <= 31 and 1 <= mo <= 12

    # ------------------------------------------------------------------ sentences
    def _sentence(self):
        f = self.f
        if f.type_is(_T_GGA):
            handler, min_fields = self._gga, 12
        elif f.type_is(_T_RMC):
            handler, min_fields = self._rmc, 10
        elif f.type_is(_T_VTG):
            handler, min_fields = self._vtg, 9
        elif f.type_is(_T_GLL):
            handler, min_fields = self._gll, 7
        else:
            self.skipped += 1                          # another sentence type: not an error
            return
        if self.long or not f.split() or f.nf < min_fields:
            self.malformed += 1
            return
        if handler():
            self.good += 1
        else:
            self.malformed += 1

    def _gga(self):
        f = self.f
        q = int(f.opt(6, 0))
        if not f.ok:
            return False
        if q == 0 or f.empty(2):                       # receiver has no fix: fields empty
            t = s = 0.0
            if not f.empty(1):
                t, s = self._clock(1)
            if not f.ok:
                return False
            if not f.empty(1):
                self.utc_hhmmss, self.utc_s = t, s
            self.quality = 0
            self.new |= NEW_GGA
            return True
        t, s = self._clock(1)
        lat, lon = f.position(2)
        alt = f.num(9)
        sep = f.opt(11, 0.0)
        sats = int(f.opt(7, 0))
        hdop = f.opt(8, 0.0)
        if not f.ok:
            return False
        self.utc_hhmmss, self.utc_s = t, s
        self.lat_deg = lat
        self.lon_deg = lon
        self.lat_lo = f.lat_lo
        self.lon_lo = f.lon_lo
        self.alt_msl_m = alt
        self.geoid_sep_m = sep
        self.quality = q
        self.num_sats = sats
        self.hdop = hdop
        self.new |= NEW_GGA
        return True

    def _rmc(self):
        f = self.f
        if f.char(2) != 0x41:                          # not 'A': void
            self.rmc_valid = False
            self.new |= NEW_RMC
            return True
        t, s = self._clock(1)
        lat, lon = f.position(3)
        spd = f.opt(7, 0.0) * KNOT_MPS
        crs_ok = not f.empty(8)
        crs = f.opt(8, 0.0)
        if not (f.ok and self._date_ok(9)):
            return False
        self.utc_hhmmss, self.utc_s = t, s
        self.lat_deg = lat
        self.lon_deg = lon
        self.lat_lo = f.lat_lo
        self.lon_lo = f.lon_lo
        self.rmc_valid = True
        self.speed_mps = spd
        self.course_ok = crs_ok
        self.course_deg = crs
        self.new |= NEW_RMC
        return True

    def _vtg(self):
        f = self.f
        if f.empty(5):
            return True
        spd = f.num(5) * KNOT_MPS
        crs_ok = not f.empty(1)
        crs = f.opt(1, 0.0)
        if not f.ok:
            return False
        self.speed_mps = spd
        self.course_ok = crs_ok
        self.course_deg = crs
        self.new |= NEW_VTG
        return True

    def _gll(self):
        f = self.f
        if f.char(6) != 0x41:     # status not 'A'
            return True
        lat, lon = f.position(1)
        t, s = self._clock(5)
        if not f.ok:
            return False
        self.utc_hhmmss, self.utc_s = t, s
        self.lat_deg = lat
        self.lon_deg = lon
        self.lat_lo = f.lat_lo
        self.lon_lo = f.lon_lo
        self.new |= NEW_GLL
        return True


def _hex(b):
    if 0x30 <= b <= 0x39:
        return b - 0x30
    if 0x41 <= b <= 0x46:
        return b - 0x37
    if 0x61 <= b <= 0x66:
        return b - 0x57
    return -1
