"""u-blox NEO-6 GPS: UBX configuration messages and NMEA framing (SPEC.md 3.4).

UBX frame: 0xB5 0x62, class, id, length (u16 LE), payload, CK_A, CK_B
(8-bit Fletcher over class..payload).  The two configuration messages are
built from their fields here and must equal the thesis' u-center bytes
(tests check them).  NMEA: ``$ttsss,d1,...*hh\\r\\n`` with the XOR of the
bytes between ``$`` and ``*``.
"""
import struct
from array import array
from mcu_twin.compat import const

BAUD = const(115200)
BITS_PER_CHAR = const(10)   # 8N1
BAUD_RATES = (4800, 9600, 19200, 38400, 57600, 115200)   # tried by baud detection
FACTORY_BAUD = const(9600)
RATE_MS = const(200)        # 5 Hz

SYNC1 = const(0xB5)
SYNC2 = const(0x62)
CLS_ACK = const(0x05)
ID_ACK_NAK = const(0x00)
ID_ACK_ACK = const(0x01)
CLS_CFG = const(0x06)
ID_CFG_PRT = const(0x00)
ID_CFG_RATE = const(0x08)

# CFG-PRT payload layout (20 bytes): portID, reserved0, txReady, mode, baudRate,
# inProtoMask, outProtoMask, flags, reserved5
CFG_PRT_FMT = "<BBHIIHHHH"
CFG_PRT_UART1 = const(1)
CFG_PRT_MODE_8N1 = const(0x08D0)
CFG_RATE_FMT = "<HHH"       # measRate [ms], navRate [cycles], timeRef (1 = GPS)


def ubx_checksum(buf, start, end):
    """8-bit Fletcher (CK_A, CK_B) over ``buf[start:end]``."""
    a = 0
    b = 0
    for i in range(start, end):
        a = (a + buf[i]) & 0xFF
        b = (b + a) & 0xFF
    return a, b


def ubx_frame(cls, msg_id, payload):
    """A complete UBX frame (configuration time only: allocates)."""
    n = len(payload)
    body = bytes((cls, msg_id, n & 0xFF, n >> 8)) + bytes(payload)
    a, b = ubx_checksum(body, 0, len(body))
    return bytes((SYNC1, SYNC2)) + body + bytes((a, b))


def cfg_prt(baud):
    """CFG-PRT for UART1, 8N1 at ``baud``, UBX+NMEA in, UBX+NMEA out."""
    return ubx_frame(CLS_CFG, ID_CFG_PRT,
                     struct.pack(CFG_PRT_FMT, CFG_PRT_UART1, 0, 0, CFG_PRT_MODE_8N1,
                                 baud, 0x0007, 0x0003, 0, 0))


def cfg_rate(meas_ms):
    """CFG-RATE: one measurement every ``meas_ms``, navRate 1, GPS time."""
    return ubx_frame(CLS_CFG, ID_CFG_RATE, struct.pack(CFG_RATE_FMT, meas_ms, 1, 1))


def ack(cls, msg_id, ok):
    """ACK-ACK (ok) or ACK-NAK for the message ``cls``/``msg_id``."""
    return ubx_frame(CLS_ACK, ID_ACK_ACK if ok else ID_ACK_NAK, bytes((cls, msg_id)))


CFG_PRT_115200 = cfg_prt(BAUD)
CFG_RATE_200MS = cfg_rate(RATE_MS)


def nmea_checksum(buf, start, end):
    """XOR of ``buf[start:end]`` (the bytes between ``$`` and ``*``)."""
    c = 0
    for i in range(start, end):
        c ^= buf[i]
    return c


# ----------------------------------------------------------------------------- NMEA receiver
NEW_GGA = const(1)
NEW_RMC = const(2)
NEW_VTG = const(4)
NEW_GLL = const(8)
NMEA_MAX = const(96)          # NMEA 0183 allows 82; u-blox high-precision modes a little more
MAX_FIELDS = const(24)
KNOT_MPS = 0.514444444444     # [m/s per knot] (1852 m / 3600 s)

_T_GGA = b"GGA"
_T_RMC = b"RMC"
_T_VTG = b"VTG"
_T_GLL = b"GLL"


class NmeaParser:
    """Byte-fed NMEA receiver for GGA/RMC/VTG/GLL (any talker: GP, GN, GL, ...).

    State machine: ``$`` starts a sentence (and abandons a truncated one),
    the body is collected into a preallocated buffer with a running XOR,
    ``*hh`` closes it; a checksum mismatch, an overlong or truncated body,
    or a field that does not parse is counted and the sentence dropped.
    Numbers are parsed from the buffer in place (no substrings); latitude and
    longitude as integer degrees + minutes/60 in double (thesis eq. 20).
    Results: ``utc_hhmmss`` (as sent, hhmmss.ss), ``utc_s`` (seconds of day),
    ``lat_deg``, ``lon_deg``, ``alt_msl_m``, ``geoid_sep_m``, ``quality``
    (0 = no fix), ``num_sats``, ``hdop``, ``rmc_valid``, ``speed_mps``,
    ``course_deg`` (None-free: ``course_ok`` says whether it was given);
    ``new`` is a bit mask of NEW_GGA/NEW_RMC/NEW_VTG/NEW_GLL, cleared by the reader.
    """

    def __init__(self):
        self.buf = bytearray(NMEA_MAX)
        self.fs = array("H", [0] * MAX_FIELDS)     # field start offsets
        self.fe = array("H", [0] * MAX_FIELDS)     # field end offsets
        self.nf = 0
        self.n = 0
        self.state = 0
        self.ck = 0
        self.hi = 0
        self.good = 0
        self.bad_checksum = 0
        self.malformed = 0
        self.new = 0
        self.utc_hhmmss = 0.0
        self.utc_s = 0.0
        self.lat_deg = 0.0
        self.lon_deg = 0.0
        self.alt_msl_m = 0.0
        self.geoid_sep_m = 0.0
        self.quality = 0
        self.num_sats = 0
        self.hdop = 0.0
        self.rmc_valid = False
        self.speed_mps = 0.0
        self.course_deg = 0.0
        self.course_ok = False
        self._ok = True

    def feed(self, data, n=-1):
        """Feed ``n`` bytes of ``data`` (all when n < 0)."""
        if n < 0:
            n = len(data)
        for i in range(n):
            self.byte(data[i])

    def byte(self, b):
        st = self.state
        if b == 0x24:                                  # '$'
            if st != 0:
                self.malformed += 1                    # truncated sentence
            self.state = 1
            self.n = 0
            self.ck = 0
            return
        if st == 1:
            if b == 0x2A:                              # '*'
                self.state = 2
            elif b < 0x20 or b > 0x7E or self.n >= NMEA_MAX:
                self.malformed += 1
                self.state = 0
            else:
                self.buf[self.n] = b
                self.n += 1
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

    # ------------------------------------------------------------------ fields
    def _split(self):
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
        return True

    def _is(self, k, tag):
        s = self.fs[k]
        e = self.fe[k]
        return e - s >= 5 and self.buf[s + 2] == tag[0] and self.buf[s + 3] == tag[1] and self.buf[s + 4] == tag[2]

    def _empty(self, k):
        return self.fs[k] == self.fe[k]

    def _num(self, k):
        """Field k as a float (sign, digits, one '.'); sets self._ok False if it does not parse."""
        return self._num_at(self.fs[k], self.fe[k])

    def _num_at(self, s, e):
        buf = self.buf
        if s >= e:
            self._ok = False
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
                self._ok = False
                return 0.0
        if digits == 0:
            self._ok = False
            return 0.0
        v = whole + frac / scale
        return -v if neg else v

    def _opt(self, k, default):
        """Field k as a number, or ``default`` when the field is empty."""
        return default if self.fs[k] == self.fe[k] else self._num(k)

    def _position(self, k):
        """(lat, lon) [deg] from the four fields lat, N/S, lon, E/W starting at field k."""
        return self._angle(k, 2, k + 1, 0x53), self._angle(k + 2, 3, k + 3, 0x57)   # 'S', 'W'

    def _angle(self, k, deg_digits, hemi_k, neg_char):
        """ddmm.mmmm (or dddmm.mmmm) + hemisphere -> signed degrees, in double."""
        s = self.fs[k]
        e = self.fe[k]
        buf = self.buf
        if e - s < deg_digits + 2:
            self._ok = False
            return 0.0
        d = 0
        for i in range(s, s + deg_digits):
            c = buf[i]
            if not 0x30 <= c <= 0x39:
                self._ok = False
                return 0.0
            d = d * 10 + (c - 0x30)
        minutes = self._num_at(s + deg_digits, e)
        if minutes >= 60.0:
            self._ok = False
        v = d + minutes / 60.0
        if self.fe[hemi_k] - self.fs[hemi_k] != 1:
            self._ok = False
            return 0.0
        return -v if buf[self.fs[hemi_k]] == neg_char else v

    def _time(self, k):
        t = self._num(k)
        if self._ok:
            self.utc_hhmmss = t
            hh = int(t // 10000)
            mm = int(t // 100) % 100
            self.utc_s = hh * 3600 + mm * 60 + (t - hh * 10000 - mm * 100)

    # ------------------------------------------------------------------ sentences
    def _sentence(self):
        if not self._split():
            self.malformed += 1
            return
        self._ok = True
        if self._is(0, _T_GGA) and self.nf >= 12:
            self._gga()
        elif self._is(0, _T_RMC) and self.nf >= 10:
            self._rmc()
        elif self._is(0, _T_VTG) and self.nf >= 9:
            self._vtg()
        elif self._is(0, _T_GLL) and self.nf >= 7:
            self._gll()
        else:
            return                                     # another sentence type: ignored, not an error
        if self._ok:
            self.good += 1
        else:
            self.malformed += 1

    def _gga(self):
        q = int(self._opt(6, 0))
        if not self._ok:
            return
        if q == 0 or self._empty(2):
            self.quality = 0                           # receiver has no fix: fields empty
            self.new |= NEW_GGA
            if not self._empty(1):
                self._time(1)
            return
        lat, lon = self._position(2)
        alt = self._num(9)
        sep = self._opt(11, 0.0)
        sats = int(self._opt(7, 0))
        hdop = self._opt(8, 0.0)
        if not self._ok:
            return
        self._time(1)
        self.lat_deg = lat
        self.lon_deg = lon
        self.alt_msl_m = alt
        self.geoid_sep_m = sep
        self.quality = q
        self.num_sats = sats
        self.hdop = hdop
        self.new |= NEW_GGA

    def _rmc(self):
        st = self.buf[self.fs[2]] if not self._empty(2) else 0
        if st != 0x41:                                  # not 'A': void
            self.rmc_valid = False
            self.new |= NEW_RMC
            return
        lat, lon = self._position(3)
        spd = self._opt(7, 0.0) * KNOT_MPS
        crs_ok = not self._empty(8)
        crs = self._opt(8, 0.0)
        if not self._ok:
            return
        self._time(1)
        self.lat_deg = lat
        self.lon_deg = lon
        self.rmc_valid = True
        self.speed_mps = spd
        self.course_ok = crs_ok
        self.course_deg = crs
        self.new |= NEW_RMC

    def _vtg(self):
        if self._empty(5):
            return
        spd = self._num(5) * KNOT_MPS
        crs_ok = not self._empty(1)
        crs = self._opt(1, 0.0)
        if not self._ok:
            return
        self.speed_mps = spd
        self.course_ok = crs_ok
        self.course_deg = crs
        self.new |= NEW_VTG


    def _gll(self):
        if self._empty(6) or self.buf[self.fs[6]] != 0x41:     # status not 'A'
            return
        lat, lon = self._position(1)
        if not self._ok:
            return
        self._time(5)
        self.lat_deg = lat
        self.lon_deg = lon
        self.new |= NEW_GLL


def _hex(b):
    if 0x30 <= b <= 0x39:
        return b - 0x30
    if 0x41 <= b <= 0x46:
        return b - 0x37
    if 0x61 <= b <= 0x66:
        return b - 0x57
    return -1


# ----------------------------------------------------------------------------- UBX ACK receiver + driver
class UbxAckParser:
    """Byte-fed UBX receiver for ACK-ACK / ACK-NAK (other frames are skipped by length).

    ``in_frame`` is True while bytes belong to a UBX frame (the driver then keeps
    them away from the NMEA parser).  Results: ``acked`` / ``naked`` hold
    (cls << 8) | id of the last acknowledged / rejected message, -1 for none.
    """

    def __init__(self):
        self.hdr = bytearray(6)          # sync1 sync2 class id len_lo len_hi
        self.state = 0
        self.i = 0
        self.left = 0
        self.a = 0
        self.b = 0
        self.p0 = 0
        self.p1 = 0
        self.acked = -1
        self.naked = -1
        self.bad = 0
        self.in_frame = False

    def byte(self, c):
        st = self.state
        if st == 0:
            if c == SYNC1:
                self.state = 1
                self.in_frame = True
            return
        if st == 1:
            if c == SYNC2:
                self.state = 2
                self.i = 2
                self.a = 0
                self.b = 0
            else:
                self.state = 0
                self.in_frame = False
            return
        if st == 2:                                   # class, id, length
            self.hdr[self.i] = c
            self.i += 1
            self.a = (self.a + c) & 0xFF
            self.b = (self.b + self.a) & 0xFF
            if self.i == 6:
                self.left = self.hdr[4] | (self.hdr[5] << 8)
                self.i = 0
                self.state = 3 if self.left > 0 else 4
                if self.left > 512:
                    self.bad += 1
                    self.state = 0
                    self.in_frame = False
            return
        if st == 3:                                   # payload
            if self.i == 0:
                self.p0 = c
            elif self.i == 1:
                self.p1 = c
            self.i += 1
            self.a = (self.a + c) & 0xFF
            self.b = (self.b + self.a) & 0xFF
            self.left -= 1
            if self.left == 0:
                self.state = 4
            return
        if st == 4:
            self.state = 5 if c == self.a else 0
            if self.state == 0:
                self.bad += 1
                self.in_frame = False
            return
        # st == 5: CK_B
        self.state = 0
        self.in_frame = False
        if c != self.b:
            self.bad += 1
            return
        if self.hdr[2] == CLS_ACK and self.hdr[4] == 2:
            key = (self.p0 << 8) | self.p1
            if self.hdr[3] == ID_ACK_ACK:
                self.acked = key
            elif self.hdr[3] == ID_ACK_NAK:
                self.naked = key


G_SEARCH = const(0)
G_RATE = const(1)
G_RUNNING = const(2)
G_FAILED = const(3)
ACK_TIMEOUT_MS = const(300)
SEARCH_ROUNDS = const(3)

_KEY_PRT = (CLS_CFG << 8) | ID_CFG_PRT
_KEY_RATE = (CLS_CFG << 8) | ID_CFG_RATE


class Neo6Driver:
    """Baud detection and configuration of the NEO-6, then NMEA (SPEC.md 3.4).

    For each rate in BAUD_RATES: set the UART to it and send CFG-PRT(115200);
    the rate at which ACK-ACK comes back is the module's stored one
    (``baud_found``).  Then UART -> 115200 and CFG-RATE 200 ms until acknowledged
    (``MAX_RATE_TRIES``).  Up to ``SEARCH_ROUNDS`` full searches, then failed.
    ``on_burst(buf, n)`` is the UART rx callback; ``poll(now_ms)`` advances the
    state machine from the main loop.  ``nmea`` holds the fix.
    """

    MAX_RATE_TRIES = 3

    def __init__(self, uart):
        self.uart = uart
        self.ubx = UbxAckParser()
        self.nmea = NmeaParser()
        self.state = G_SEARCH
        self.baud_found = 0
        self._i = 0
        self._round = 0
        self._tries = 0
        self._sent_ms = -1

    def on_burst(self, buf, n):
        ubx = self.ubx
        nm = self.nmea
        for k in range(n):
            c = buf[k]
            if ubx.in_frame or c == SYNC1:
                ubx.byte(c)
            else:
                nm.byte(c)

    def poll(self, now_ms):
        st = self.state
        if st == G_SEARCH:
            if self._sent_ms < 0:
                self.ubx.acked = -1
                self.uart.set_baud(BAUD_RATES[self._i])
                self.uart.write(CFG_PRT_115200)
                self._sent_ms = now_ms
            elif self.ubx.acked == _KEY_PRT:
                self.baud_found = BAUD_RATES[self._i]
                self.uart.set_baud(BAUD)
                self.state = G_RATE
                self._sent_ms = -1
            elif now_ms - self._sent_ms >= ACK_TIMEOUT_MS:
                self._sent_ms = -1
                self._i += 1
                if self._i >= len(BAUD_RATES):
                    self._i = 0
                    self._round += 1
                    if self._round >= SEARCH_ROUNDS:
                        self.state = G_FAILED
        elif st == G_RATE:
            if self._sent_ms < 0:
                self.ubx.acked = -1
                self.uart.write(CFG_RATE_200MS)
                self._sent_ms = now_ms
            elif self.ubx.acked == _KEY_RATE:
                self.state = G_RUNNING
            elif now_ms - self._sent_ms >= ACK_TIMEOUT_MS:
                self._tries += 1
                self._sent_ms = -1
                if self._tries >= self.MAX_RATE_TRIES:
                    self.state = G_FAILED
