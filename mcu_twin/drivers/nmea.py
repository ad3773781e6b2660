"""NMEA 0183 receiver (SPEC.md 3.4): ``$ttsss,d1,d2,...*hh\\r\\n`` fed byte by byte.

The checksum is the XOR of the bytes between ``$`` and ``*``, two hex digits.  GGA, RMC, VTG and
GLL of any talker update the fix; the fields are read in place by ``nmea_fields.NmeaFields``.

Two halves (issue 17): the receive callback only frames -- the body into a free one of ``QUEUE``
slots, the checksum, the type -- and queues a checked sentence of a used type; the parse runs
from the main loop, ``work()`` a slice at a time (a GGA in 5 slices of <= ~30 k instructions on a
Cortex-M4F board, where the whole parse in the callback took ~134 k and a burst's three sentences
~414 k).  ``feed`` (a host's, and the tests') parses each sentence as soon as it is checked.
"""
from array import array

from mcu_twin.compat import const, float_array
from mcu_twin.drivers.nmea_fields import K_ONE, NMEA_MAX, NmeaFields

try:                                    # a Cortex-M4F board: float32 values copied, not read (scale_thumb)
    from mcu_twin.dsp.scale_thumb import copy as _copy
except (ImportError, SyntaxError, ValueError):      # CPython; a MicroPython without the Thumb assembler
    _copy = None
try:                                    # ... and the framing at once (nmea_thumb.frame)
    from mcu_twin.drivers.nmea_thumb import frame as _frame
except (ImportError, SyntaxError, ValueError):
    _frame = None
FRAME_AT_ONCE = _frame is not None      # [bool] ``take`` frames bytes (a board); elsewhere: none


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

QUEUE = const(5)          # body slots: 4 checked sentences waiting (an epoch's GGA, RMC, VTG,
                          # GLL) and the one being framed
Q_MOD = const(10)         # the queue's counters count modulo this multiple of QUEUE (a slot is
                          # counter % QUEUE on both sides of the counters' wrap)
MIN_FIELDS = bytes((0, 12, 10, 0, 9, 0, 0, 0, 7))    # by type (NEW_*): fewer is malformed
MORE = const(0)           # a slice's result: more to do / stored / malformed
DONE = const(1)
BAD = const(2)


class NmeaFramer:
    """The sentences of an NMEA byte stream: ``$`` starts one (and abandons a truncated one), the
    body is collected into ``f.buf`` (``NmeaFields``) with a running XOR, ``*hh`` closes it; a
    body whose checksum matches goes to ``_sentence`` (``NmeaParser``'s).  Counts a sentence cut
    short or with a byte that cannot be in it (``malformed``) and a wrong checksum (``bad_checksum``)."""

    def __init__(self):
        self.f = NmeaFields()           # the parse's fields (``f.buf``: the slot being parsed)
        self.slots = [bytearray(NMEA_MAX) for _ in range(QUEUE)]
        self.q_n = array("H", [0] * QUEUE)      # each slot's body length
        self.q_kind = array("B", [0] * QUEUE)   # ... and its type (NEW_*)
        self.q_in = 0                   # sentences queued (mod Q_MOD; written only by the framer)
        self.q_out = 0                  # ... and parsed (written only by ``work``): the two sides
        self.wbuf = self.slots[0]       # the body being framed: slot q_in % QUEUE
        self.wn = 0                     # its length
        self.state = 0                  # 0 between sentences, 1 in a body, 2/3 the checksum's digits
        self.ck = 0
        self.hi = 0
        self.bad_checksum = 0
        self.malformed = 0
        self.skipped = 0
        self.dropped = 0                # checked sentences with no free slot (the parse behind)
        self.long = False               # the body overflowed the buffer (only its start is kept)
        self.bst = array("i", [0] * 10)     # ``take``'s state for the kernel

    def feed(self, data, n=-1):
        """Feed ``n`` bytes of ``data`` (all when n < 0), each checked sentence parsed at once (a
        host's reading; the firmware frames in its callback and parses with ``work``)."""
        if n < 0:
            n = len(data)
        for i in range(n):
            self.byte(data[i])
            if self.q_in != self.q_out:
                self.finish()

    def pending(self):
        """Checked sentences not yet parsed."""
        return (self.q_in - self.q_out) % Q_MOD

    def finish(self):
        """Every queued sentence parsed (``work`` until it has nothing left)."""
        while self.work():
            pass

    def work(self):
        """One slice of the parse (NmeaParser); False: nothing queued."""
        return False

    def _checked(self):
        """The body in ``wbuf`` passed its checksum: queued when of a type the parser uses."""
        kind = _kind(self.wbuf, self.wn)
        if kind == 0:
            self.skipped += 1                          # another sentence type: not an error
        elif self.long:
            self.malformed += 1                        # one it uses, too long
        elif self.pending() >= QUEUE - 1:              # the last free slot is the one being framed
            self.dropped += 1
        else:
            i = self.q_in % QUEUE
            self.q_n[i] = self.wn
            self.q_kind[i] = kind
            self.q_in = (self.q_in + 1) % Q_MOD
            self.wbuf = self.slots[self.q_in % QUEUE]

    def take(self, buf, k, n):
        """Bytes ``k``.. of ``buf`` (up to ``n``) as ``byte`` would take them, up to a UBX sync byte
        (0xB5, the driver's), at once by the Thumb assembler (``nmea_thumb.frame``: ~15 instructions
        a byte, ``byte`` ~8 k), each checked sentence queued on the way.  Returns the offset of the
        first byte not taken (``k``: not a board)."""
        if _frame is None:
            return k
        st = self.bst
        st[0] = k
        st[1] = n
        st[2] = self.wn
        st[3] = self.ck
        st[4] = 1 if self.long else 0
        st[5] = self.state
        st[6] = self.hi
        st[7] = 0
        st[8] = 0
        while True:
            st[9] = 0
            k = _frame(buf, self.wbuf, st)
            self.wn = st[2]
            self.long = st[4] != 0
            if not st[9]:
                break
            self._checked()                            # (its queue moves ``wbuf`` on)
        self.ck = st[3]
        self.state = st[5]
        self.hi = st[6]
        self.malformed += st[7]
        self.bad_checksum += st[8]
        return k

    def byte(self, b):
        st = self.state
        if b == 0x24:                                  # '$'
            if st != 0:
                self.malformed += 1                    # truncated sentence
            self.state = 1
            self.wn = 0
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
                if self.wn < NMEA_MAX:
                    self.wbuf[self.wn] = b
                    self.wn += 1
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
                self._checked()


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
        self.new = 0
        self.stage = 0                  # the parse's slice of the sentence at q_out (0: not begun)
        self.kind = 0
        self.s_quality = 0                  # values kept between its slices: quality, satellites, course given
        self.s_sats = 0
        self.s_crs = False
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

    # ------------------------------------------------------------------ sentences, a slice at a time
    def work(self):
        """One slice of the oldest queued sentence's parse (each <= ~30 k instructions on a board:
        a GGA or RMC takes 5 calls, a GLL 4, a VTG 1); False when nothing is queued.  Every field
        is parsed and checked before any result is stored (the last slice stores)."""
        if self.q_in == self.q_out:
            return False
        f = self.f
        stage = self.stage
        if stage == 0:                                 # a new sentence: its fields
            i = self.q_out % QUEUE
            f.buf = self.slots[i]
            f.n = self.q_n[i]
            self.kind = kind = self.q_kind[i]
            if not f.split() or f.nf < MIN_FIELDS[kind]:
                self._done(False)
                return True
        kind = self.kind
        stage += 1
        # called in place (``self._gga`` as a value would be a bound method: an object a sentence)
        if kind == NEW_GGA:
            r = self._gga(stage)
        elif kind == NEW_RMC:
            r = self._rmc(stage)
        elif kind == NEW_VTG:
            r = self._vtg(stage)
        else:
            r = self._gll(stage)
        if r == MORE:
            self.stage = stage
        else:
            self._done(r == DONE)
        return True

    def _done(self, ok):
        if ok:
            self.good += 1
        else:
            self.malformed += 1
        self.stage = 0
        self.q_out = (self.q_out + 1) % Q_MOD

    def _gga(self, stage):
        f = self.f
        sv = self.sv
        if stage == 1:
            q = f.int_opt(6, 0)
            if not f.ok:
                return BAD
            if q == 0 or f.empty(2):                   # receiver has no fix: fields empty
                if not f.empty(1):
                    self._clock(1)
                if not f.ok:
                    return BAD
                if not f.empty(1):
                    self._keep(V_UTC)
                    self._keep(V_UTC_S)
                self.quality = 0
                self.new |= NEW_GGA
                return DONE
            self.s_quality = q
            self._clock(1)
        elif stage <= 3:
            self._position(stage, 2)
        elif stage == 4:
            f.num_into(9, sv, V_ALT)
            f.opt_into(11, 0.0, sv, V_SEP)
            self.s_sats = f.int_opt(7, 0)
            f.opt_into(8, 0.0, sv, V_HDOP)
        else:
            if not f.ok:
                return BAD
            for i in (V_UTC, V_UTC_S, V_LAT, V_LON, V_LAT_LO, V_LON_LO, V_ALT, V_SEP, V_HDOP):
                self._keep(i)
            self.quality = self.s_quality
            self.num_sats = self.s_sats
            self.new |= NEW_GGA
            return DONE
        return MORE

    def _rmc(self, stage):
        f = self.f
        sv = self.sv
        if stage == 1:
            if f.char(2) != 0x41:                      # not 'A': void
                self.rmc_valid = False
                self.new |= NEW_RMC
                return DONE
            self._clock(1)
        elif stage <= 3:
            self._position(stage, 3)
        elif stage == 4:
            f.opt_into(7, 0.0, sv, V_SPEED, _K_KNOT)
            self.s_crs = not f.empty(8)
            f.opt_into(8, 0.0, sv, V_COURSE)
            if not (f.ok and self._date_ok(9)):
                return BAD
        else:
            for i in (V_UTC, V_UTC_S, V_LAT, V_LON, V_LAT_LO, V_LON_LO, V_SPEED, V_COURSE):
                self._keep(i)
            self.rmc_valid = True
            self.course_ok = self.s_crs
            self.new |= NEW_RMC
            return DONE
        return MORE

    def _position(self, stage, k):
        """Slices 2 and 3 of a sentence whose position starts at field k: its latitude (fields k,
        k + 1), then its longitude (k + 2, k + 3)."""
        if stage == 2:
            self.f.lat_into(k, self.sv, V_LAT, V_LAT_LO)
        else:
            self.f.lon_into(k + 2, self.sv, V_LON, V_LON_LO)

    def _vtg(self, stage):
        f = self.f
        if f.empty(5):
            return DONE
        f.num_into(5, self.sv, V_SPEED, _K_KNOT)
        crs_ok = not f.empty(1)
        f.opt_into(1, 0.0, self.sv, V_COURSE)
        if not f.ok:
            return BAD
        self._keep(V_SPEED)
        self._keep(V_COURSE)
        self.course_ok = crs_ok
        self.new |= NEW_VTG
        return DONE

    def _gll(self, stage):
        f = self.f
        if stage == 1:
            return DONE if f.char(6) != 0x41 else MORE    # status not 'A': nothing to keep
        if stage <= 3:
            self._position(stage, 1)
            return MORE
        self._clock(5)
        if not f.ok:
            return BAD
        for i in (V_UTC, V_UTC_S, V_LAT, V_LON, V_LAT_LO, V_LON_LO):
            self._keep(i)
        self.new |= NEW_GLL
        return DONE


def _kind(buf, n):
    """The type (NEW_*) of the body ``buf[0:n]`` by its address ``ttSSS`` (any talker tt); 0: a
    type the parser does not use."""
    if n < 5 or (n > 5 and buf[5] != 0x2C):
        return 0
    a, b, c = buf[2], buf[3], buf[4]
    if a == 0x47 and b == 0x47 and c == 0x41:          # GGA
        return NEW_GGA
    if a == 0x52 and b == 0x4D and c == 0x43:          # RMC
        return NEW_RMC
    if a == 0x56 and b == 0x54 and c == 0x47:          # VTG
        return NEW_VTG
    if a == 0x47 and b == 0x4C and c == 0x4C:          # GLL
        return NEW_GLL
    return 0


def _hex(b):
    if 0x30 <= b <= 0x39:
        return b - 0x30
    if 0x41 <= b <= 0x46:
        return b - 0x37
    if 0x61 <= b <= 0x66:
        return b - 0x57
    return -1
