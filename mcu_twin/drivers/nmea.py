"""NMEA 0183 receiver (SPEC.md 3.4): ``$ttsss,d1,d2,...*hh\\r\\n`` fed byte by byte.

The checksum is the XOR of the bytes between ``$`` and ``*``, two hex digits.  GGA, RMC, VTG and
GLL of any talker update the fix; the fields are read in place by ``nmea_fields.NmeaFields``.
"""
from array import array

from mcu_twin.compat import const, float_array
from mcu_twin.drivers.nmea_fields import K_ONE, NMEA_MAX, NmeaFields

try:                                    # a Cortex-M4F board: float32 values copied, not read (scale_thumb)
    from mcu_twin.dsp.scale_thumb import copy as _copy
except (ImportError, SyntaxError, ValueError):      # CPython; a MicroPython without the Thumb assembler
    _copy = None
try:                                    # ... and a sentence's body taken at once (nmea_thumb.body)
    from mcu_twin.drivers.nmea_thumb import body as _body
except (ImportError, SyntaxError, ValueError):
    _body = None
BODY_AT_ONCE = _body is not None        # [bool] ``take_body`` takes bytes (a board); elsewhere: none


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
_K_KNOT = float_array(1)
_K_KNOT[0] = KNOT_MPS

# the fix's numbers: indices of ``NmeaParser.v`` (and of its scratch ``f.sv``)
V_UTC = const(0)          # hhmmss.ss as sent
V_UTC_S = const(1)        # [s] of the day
V_LAT = const(2)          # [deg]
V_LON = const(3)
V_LAT_LO = const(4)       # [deg] what a float32 latitude cannot hold (mcu_twin.twofloat)
V_LON_LO = const(5)
V_ALT = const(6)          # [m] above mean sea level
V_SEP = const(7)          # [m] geoid separation
V_HDOP = const(8)
V_SPEED = const(9)        # [m/s]
V_COURSE = const(10)      # [deg]
NV = const(11)

_T_GGA = b"GGA"
_T_RMC = b"RMC"
_T_VTG = b"VTG"
_T_GLL = b"GLL"


class NmeaFramer:
    """The sentences of an NMEA byte stream: ``$`` starts one (and abandons a truncated one), the
    body is collected into ``f.buf`` (``NmeaFields``) with a running XOR, ``*hh`` closes it; a
    body whose checksum matches goes to ``_sentence`` (``NmeaParser``'s).  Counts a sentence cut
    short or with a byte that cannot be in it (``malformed``) and a wrong checksum (``bad_checksum``)."""

    def __init__(self):
        self.f = NmeaFields()
        self.state = 0                  # 0 between sentences, 1 in a body, 2/3 the checksum's digits
        self.ck = 0
        self.hi = 0
        self.bad_checksum = 0
        self.malformed = 0
        self.long = False               # the body overflowed the buffer (only its start is kept)
        self.bst = array("i", [0] * 5)  # ``take_body``'s state for the kernel

    def feed(self, data, n=-1):
        """Feed ``n`` bytes of ``data`` (all when n < 0)."""
        if n < 0:
            n = len(data)
        for i in range(n):
            self.byte(data[i])

    def take_body(self, buf, k, n):
        """Inside a sentence's body: bytes ``k``.. of ``buf`` (up to ``n``) as ``byte`` would take
        them, up to the first that is not plain body ('$', '*', not printable: the state machine's),
        at once by the Thumb assembler (``nmea_thumb.body``: ~15 instructions a byte, ``byte`` ~5 k).
        Returns the offset of the first byte not taken (``k``: none, or not a board)."""
        if self.state != 1 or _body is None:
            return k
        f = self.f
        st = self.bst
        st[0] = k
        st[1] = n
        st[2] = f.n
        st[3] = self.ck
        st[4] = 0
        k = _body(buf, f.buf, st)
        f.n = st[2]
        self.ck = st[3]
        if st[4]:
            self.long = True
        return k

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


class NmeaParser(NmeaFramer):
    """Byte-fed NMEA receiver for GGA/RMC/VTG/GLL (any talker: GP, GN, GL, ...).

    The sentences framed by ``NmeaFramer``.  A sentence of a type the driver does not use is skipped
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
        NmeaFramer.__init__(self)
        self.good = 0
        self.skipped = 0
        self.new = 0
        self.v = float_array(NV)        # the numbers (``V_*``): no float object per value
        self.sv = float_array(NV)       # a sentence's, before it is checked
        self.quality = 0
        self.num_sats = 0
        self.rmc_valid = False
        self.course_ok = False

    # the numbers by name (a host's reading; the firmware copies from ``v``)
    utc_hhmmss = property(lambda self: self.v[V_UTC])
    utc_s = property(lambda self: self.v[V_UTC_S])
    lat_deg = property(lambda self: self.v[V_LAT])
    lon_deg = property(lambda self: self.v[V_LON])
    lat_lo = property(lambda self: self.v[V_LAT_LO])
    lon_lo = property(lambda self: self.v[V_LON_LO])
    alt_msl_m = property(lambda self: self.v[V_ALT])
    geoid_sep_m = property(lambda self: self.v[V_SEP])
    hdop = property(lambda self: self.v[V_HDOP])
    speed_mps = property(lambda self: self.v[V_SPEED])
    course_deg = property(lambda self: self.v[V_COURSE])

    def _keep(self, i):
        """v[i] = sv[i]: a checked sentence's number."""
        if _copy is None:
            self.v[i] = self.sv[i]
        else:
            _copy(self.v, i, self.sv, i)

    def _clock(self, k):
        """Field k as hhmmss.ss into sv[V_UTC] and its seconds of day into sv[V_UTC_S]; clears
        ``f.ok`` for an impossible time."""
        f = self.f
        sv = self.sv
        if not f.digits(f.fs[k], f.fe[k]) or f.ints[3]:
            f.ok = False
            sv[V_UTC] = sv[V_UTC_S] = 0.0
            return
        n = f.ints
        t = n[0]
        hh = t // 10000
        mm = t // 100 % 100
        ss = t % 100
        if not (hh < 24 and mm < 60 and ss <= 60):      # 60: a leap second
            f.ok = False
        f.store(sv, V_UTC, K_ONE)
        n[0] = hh * 3600 + mm * 60 + ss
        f.store(sv, V_UTC_S, K_ONE)

    def _date_ok(self, k):
        """Field k, ddmmyy when given, is a possible date."""
        f = self.f
        if f.empty(k):
            return True
        if not f.digits(f.fs[k], f.fe[k]):
            return False
        d = f.ints[0]
        dd = d // 10000
        mo = d // 100 % 100
        return f.ok and not f.ints[3] and f.fe[k] - f.fs[k] == 6 and 1 <= dd <= 31 and 1 <= mo <= 12

    # ------------------------------------------------------------------ sentences
    def _sentence(self):
        f = self.f
        if f.type_is(_T_GGA):
            kind, min_fields = NEW_GGA, 12
        elif f.type_is(_T_RMC):
            kind, min_fields = NEW_RMC, 10
        elif f.type_is(_T_VTG):
            kind, min_fields = NEW_VTG, 9
        elif f.type_is(_T_GLL):
            kind, min_fields = NEW_GLL, 7
        else:
            self.skipped += 1                          # another sentence type: not an error
            return
        if self.long or not f.split() or f.nf < min_fields:
            self.malformed += 1
            return
        # called in place (``self._gga`` as a value would be a bound method: an object a sentence)
        if kind == NEW_GGA:
            ok = self._gga()
        elif kind == NEW_RMC:
            ok = self._rmc()
        elif kind == NEW_VTG:
            ok = self._vtg()
        else:
            ok = self._gll()
        if ok:
            self.good += 1
        else:
            self.malformed += 1

    def _gga(self):
        f = self.f
        sv = self.sv
        q = f.int_opt(6, 0)
        if not f.ok:
            return False
        if q == 0 or f.empty(2):                       # receiver has no fix: fields empty
            if not f.empty(1):
                self._clock(1)
            if not f.ok:
                return False
            if not f.empty(1):
                self._keep(V_UTC)
                self._keep(V_UTC_S)
            self.quality = 0
            self.new |= NEW_GGA
            return True
        self._clock(1)
        f.position_into(2, sv, V_LAT, V_LON, V_LAT_LO, V_LON_LO)
        f.num_into(9, sv, V_ALT)
        f.opt_into(11, 0.0, sv, V_SEP)
        sats = f.int_opt(7, 0)
        f.opt_into(8, 0.0, sv, V_HDOP)
        if not f.ok:
            return False
        for i in (V_UTC, V_UTC_S, V_LAT, V_LON, V_LAT_LO, V_LON_LO, V_ALT, V_SEP, V_HDOP):
            self._keep(i)
        self.quality = q
        self.num_sats = sats
        self.new |= NEW_GGA
        return True

    def _rmc(self):
        f = self.f
        sv = self.sv
        if f.char(2) != 0x41:                          # not 'A': void
            self.rmc_valid = False
            self.new |= NEW_RMC
            return True
        self._clock(1)
        f.position_into(3, sv, V_LAT, V_LON, V_LAT_LO, V_LON_LO)
        f.opt_into(7, 0.0, sv, V_SPEED, _K_KNOT)
        crs_ok = not f.empty(8)
        f.opt_into(8, 0.0, sv, V_COURSE)
        if not (f.ok and self._date_ok(9)):
            return False
        for i in (V_UTC, V_UTC_S, V_LAT, V_LON, V_LAT_LO, V_LON_LO, V_SPEED, V_COURSE):
            self._keep(i)
        self.rmc_valid = True
        self.course_ok = crs_ok
        self.new |= NEW_RMC
        return True

    def _vtg(self):
        f = self.f
        if f.empty(5):
            return True
        f.num_into(5, self.sv, V_SPEED, _K_KNOT)
        crs_ok = not f.empty(1)
        f.opt_into(1, 0.0, self.sv, V_COURSE)
        if not f.ok:
            return False
        self._keep(V_SPEED)
        self._keep(V_COURSE)
        self.course_ok = crs_ok
        self.new |= NEW_VTG
        return True

    def _gll(self):
        f = self.f
        if f.char(6) != 0x41:     # status not 'A'
            return True
        f.position_into(1, self.sv, V_LAT, V_LON, V_LAT_LO, V_LON_LO)
        self._clock(5)
        if not f.ok:
            return False
        for i in (V_UTC, V_UTC_S, V_LAT, V_LON, V_LAT_LO, V_LON_LO):
            self._keep(i)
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
