"""JN <-> host serial protocol (SPEC.md 6.1): tables, encoder, byte-fed decoder.

    text:  $$;X;id;text;more fields;<ch>;\\r\\n
    data:  ##;X;<X-1 content bytes>;<ch>;\\r\\n

X (decimal ASCII) counts the content bytes from the first byte after ``X;`` up
to and including the ``;`` before ch; ch is one raw byte, the sum of the
content bytes mod 256.  Ids: host -> unit odd (001 GET info, 003 GET status),
unit -> host even (002 info, 004 status).  The info message announces the
data layout (type codes, names with units); a decoder reads the layout from
it (``Layout.from_info``), never from a hard-coded list.  Type codes 1-9 are
the thesis' (u8 u16 u32 u64 f32 i8 i16 i32 i64), 10 = float64 is our
extension (DESIGN 4); all little-endian.
"""
import struct
from array import array

from mcu_twin import twofloat
from mcu_twin.compat import FLOAT32, byte_view, const

try:                                    # a Cortex-M4 board: the sums in its assembler (frames_thumb)
    from mcu_twin.link import frames_thumb as _thumb
except (ImportError, SyntaxError, ValueError):      # CPython; a MicroPython without the Thumb assembler
    _thumb = None

ID_GET_INFO = const(1)
ID_INFO = const(2)
ID_GET_STATUS = const(3)
ID_STATUS = const(4)
UNIT_NAME = "TG-INS_v1.00"

STATUS_WAITING = "Waiting for data of sensors"
STATUS_INIT = "Start init 60 second"
STATUS_EKF = "EKF start"
STATUS_CF = "CF start"
STATUS_LOST = "Sensor data lost - reset unit"

# type code -> (struct format char, size)
TYPES = {1: ("B", 1), 2: ("H", 2), 3: ("I", 4), 4: ("Q", 8), 5: ("f", 4),
         6: ("b", 1), 7: ("h", 2), 8: ("i", 4), 9: ("q", 8), 10: ("d", 8)}

# the thesis layout (SPEC 6.1): time u64, eighteen float32
THESIS_FIELDS = (
    ("time[ms]", 4), ("ACCx[g]", 5), ("ACCy[g]", 5), ("ACCz[g]", 5),
    ("GYRx[deg/s]", 5), ("GYRy[deg/s]", 5), ("GYRz[deg/s]", 5),
    ("MAGx[mGauss]", 5), ("MAGy[mGauss]", 5), ("MAGz[mGauss]", 5),
    ("LAT[deg]", 5), ("LON[deg]", 5), ("ALT[m]", 5),
    ("SPEEDx[m/s]", 5), ("SPEEDy[m/s]", 5), ("SPEEDz[m/s]", 5),
    ("ROLL[deg]", 5), ("PITCH[deg]", 5), ("YAW[deg]", 5),
)

# our extended layout for the USB VCP (DESIGN 4): the thesis fields with LAT/LON as float64 (type
# 10), then the filter's standard deviations (only from a filter that has a covariance), the GPS
# course over ground and the magnetometer's heading
STD_FIELDS = (
    ("STD_N[m]", 5), ("STD_E[m]", 5), ("STD_D[m]", 5),
    ("STD_VN[m/s]", 5), ("STD_VE[m/s]", 5), ("STD_VD[m/s]", 5),
    ("STD_ROLL[deg]", 5), ("STD_PITCH[deg]", 5), ("STD_YAW[deg]", 5))
AIDING_FIELDS = (("GPS_COURSE[deg]", 5), ("MAG_HEADING[deg]", 5))
# the extended layout's last field: a CRC-16 of the whole message up to it ("##;X;" and the content),
# so that a damaged message is rarely accepted (the mod-256 sum of SPEC 6.1 passes ~1 % of
# multi-bit damage and does not cover the kind bytes); announced like any field, so a host that
# does not know it decodes it as a number, and a capture without it has no CRC to check
CRC_FIELD = ("CRC16[-]", 2)
THESIS_F64_FIELDS = tuple((n, 10 if n in ("LAT[deg]", "LON[deg]") else t) for n, t in THESIS_FIELDS)
EXTENDED_FIELDS = THESIS_F64_FIELDS + STD_FIELDS + AIDING_FIELDS + (CRC_FIELD,)


def layout_fields(layout, sigmas=True):
    """The fields of output layout ``layout``: "thesis" (SPEC 6.1) or "extended" (``EXTENDED_FIELDS``;
    without ``STD_FIELDS`` when ``sigmas`` is False: the filter has no covariance to give them)."""
    if layout == "thesis":
        return THESIS_FIELDS
    if layout == "extended":
        return EXTENDED_FIELDS if sigmas else THESIS_F64_FIELDS + AIDING_FIELDS + (CRC_FIELD,)
    raise ValueError("unknown output layout %r" % layout)


MAX_CONTENT = const(512)      # the info message is 257; a false length claim delays <= 44 ms at 115200
_MAX_FRAME = MAX_CONTENT + 16


def _crc_table():
    t = array("H", [0] * 256)
    for i in range(256):
        c = i << 8
        for _ in range(8):
            c = ((c << 1) ^ 0x1021) if c & 0x8000 else (c << 1)
        t[i] = c & 0xFFFF
    return t


CRC_TABLE = _crc_table()


def crc16(buf, start, end, crc=0xFFFF):
    """CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection) of ``buf[start:end]``."""
    t = CRC_TABLE
    if _thumb is not None and crc == 0xFFFF:
        return _thumb.crc16(buf, start, end, t)
    for i in range(start, end):
        crc = ((crc << 8) & 0xFF00) ^ t[((crc >> 8) ^ buf[i]) & 0xFF]
    return crc


def checksum(buf, start, end):
    """Sum of ``buf[start:end]`` mod 256."""
    if _thumb is not None:
        return _thumb.checksum(buf, start, end)
    s = 0
    for i in range(start, end):
        s += buf[i]
    return s & 0xFF


def frame(kind, content):
    """A whole message: ``kind`` b"$" (text) or b"#" (data); ``content`` ends with ';'."""
    ck = checksum(content, 0, len(content))
    return kind + kind + b";" + str(len(content)).encode() + b";" + bytes(content) + bytes((ck,)) + b";\r\n"


def text_message(msg_id, *fields):
    """``$$`` message: id then text fields, each followed by ';'."""
    body = ("%03d;" % msg_id).encode()
    for f in fields:
        body += (f if isinstance(f, bytes) else str(f).encode()) + b";"
    return frame(b"$", body)


def info_message(fields=THESIS_FIELDS, name=UNIT_NAME):
    """The info message (id 002) announcing ``fields`` [(name with unit, type code)]."""
    return text_message(ID_INFO, name, len(fields), *([t for _, t in fields] + [n for n, _ in fields]))


def status_message(text):
    return text_message(ID_STATUS, text)


class Layout:
    """A data-message layout: names and type codes -> struct format and sizes."""

    def __init__(self, fields):
        self.names = tuple(n for n, _ in fields)
        self.types = tuple(t for _, t in fields)
        for t in self.types:
            if t not in TYPES:
                raise ValueError("unknown type code %d" % t)
        self.fmt = "<" + "".join(TYPES[t][0] for t in self.types)
        self.size = struct.calcsize(self.fmt)
        self.crc = len(fields) > 0 and fields[-1][0] == CRC_FIELD[0] and fields[-1][1] == CRC_FIELD[1]
        self.n_values = len(self.names) - (1 if self.crc else 0)       # the values a sender provides
        self.fmt_values = "<" + "".join(TYPES[t][0] for t in self.types[:self.n_values])

    @classmethod
    def from_info(cls, fields):
        """From the decoded fields of an info message: [id, name, n, n codes, n names]."""
        n = int(fields[2])
        if n <= 0 or len(fields) < 3 + 2 * n:
            raise ValueError("info message announces %d fields but carries fewer" % n)
        codes = [int(x) for x in fields[3:3 + n]]
        names = [x.decode() if isinstance(x, bytes) else x for x in fields[3 + n:3 + 2 * n]]
        return cls(list(zip(names, codes)))

    def unpack(self, content):
        """Values of one data message's content (``X`` bytes, the last one ';')."""
        if len(content) != self.size + 1:
            raise ValueError("data message of %d bytes, layout needs %d" % (len(content) - 1, self.size))
        return struct.unpack_from(self.fmt, content, 0)


class DataEncoder:
    """``##`` data messages for one layout into a preallocated buffer (the 100 Hz path); a layout
    ending in ``CRC_FIELD`` gets its CRC-16 computed here (``values`` are the fields before it)."""

    def __init__(self, layout):
        self.layout = layout
        x = layout.size + 1
        head = b"##;" + str(x).encode() + b";"
        self.off = len(head)
        self.buf = bytearray(self.off + x + 4)
        self.buf[:self.off] = head
        self.buf[self.off + layout.size] = 0x3B            # ';' closing the content
        self.buf[self.off + x + 1] = 0x3B
        self.buf[self.off + x + 2] = 0x0D
        self.buf[self.off + x + 3] = 0x0A
        self.n = len(self.buf)
        self.src = None                                    # ``encode_into``'s storage and its views
        self.runs = self.pairs = ()
        self.f64 = []                                      # (value index, byte offset) of the float64 fields
        at = 0
        for k in range(layout.n_values):
            t = layout.types[k]
            if t == 10:
                self.f64.append((k, at))
            at += TYPES[t][1]

    def encode_into(self, ms, f, ll):
        """``encode`` of the firmware's value storage (``nav.output.NavOutput``): ``ms`` the first
        field (the time), ``f[k]`` field k's value (float storage), ``ll`` the float64 fields'
        two-floats in order (hi, lo each).  On a float32 board the message is made from the
        storage's bytes -- the float32 fields copied from views of ``f`` (made at the first call),
        the float64 ones from their two-floats' bits (``twofloat.pack_f64_bits``) -- so nothing is
        allocated (issue 17); where floats are double, ``encode`` of the same values."""
        if not FLOAT32:
            return self.encode(self._values(ms, f))
        buf, off = self.buf, self.off
        if self.src is not f:
            self._views(f, ll)
        struct.pack_into("<Q", buf, off, ms)
        for a, b, v in self.runs:
            buf[a:b] = v
        for a, v in self.pairs:
            twofloat.pack_f64_bits(buf, a, v)
        return self._close()

    def _values(self, ms, f):
        """The layout's values from ``encode_into``'s storage, as a list (not in ``encode_into``
        itself: a comprehension there makes its ``f`` a cell, allocated at every call on a board)."""
        return [ms] + [f[k] for k in range(1, self.layout.n_values)]

    def _views(self, f, ll):
        """The byte views ``encode_into`` copies from: runs of consecutive float32 fields of ``f``,
        the float64 fields' pairs of ``ll``; the time field first (u64)."""
        lay, off = self.layout, self.off
        if lay.types[0] != 4:
            raise ValueError("encode_into: the first field must be the u64 time")
        self.runs, self.pairs, at, j = [], [], TYPES[4][1], 0
        k = 1
        while k < lay.n_values:
            t = lay.types[k]
            if t == 10:
                self.pairs.append((off + at, byte_view(ll, 8 * j, 8)))
                j += 1
                at += 8
                k += 1
                continue
            if t != 5:
                raise ValueError("encode_into: field type %d" % t)
            k0, a0 = k, at
            while k < lay.n_values and lay.types[k] == 5:
                k += 1
                at += 4
            self.runs.append((off + a0, off + at, byte_view(f, 4 * k0, 4 * (k - k0))))
        self.src = f

    def encode(self, values, lo=None):
        """Pack ``values`` (one per field, in order); returns the message buffer (valid until next call).
        ``lo``: per value the low part of a two-float (``mcu_twin.twofloat``, a float32 board), packed
        into the float64 fields exactly."""
        lay, buf, off = self.layout, self.buf, self.off
        struct.pack_into(lay.fmt_values, buf, off, *values)
        if lo is not None:
            for k, at in self.f64:
                twofloat.pack_f64(buf, off + at, values[k], lo[k])
        return self._close()

    def _close(self):
        """The message's CRC (a layout that has one) and checksum; the buffer."""
        lay, buf, off = self.layout, self.buf, self.off
        if lay.crc:
            k = off + lay.size - 2
            struct.pack_into("<H", buf, k, crc16(buf, 0, k))
        x = lay.size + 1
        buf[off + x] = checksum(buf, off, off + x)
        return buf


# decoder states
_S_IDLE = const(0)
_S_START2 = const(1)
_S_SEMI1 = const(2)
_S_LEN = const(3)
_S_BODY = const(4)
_S_CK = const(5)
_S_SEMI2 = const(6)
_S_CR = const(7)
_S_LF = const(8)


class Decoder:
    """Byte-fed receiver of ``$$``/``##`` messages; frames by X, never by delimiters.

    ``on_text(fields)`` gets the content split at ';' (list of bytes: id first);
    ``on_data(buf, x)`` gets the content in ``buf[0:x]`` (valid during the call).
    On any mismatch (a wrong delimiter, a bad length, a bad checksum) the bytes
    of the failed candidate are scanned again from the next ``$``/``#`` after
    its start, so an intact message that follows -- or hides inside -- damage
    is never lost (a false length claim delays it by at most MAX_CONTENT
    bytes; call ``flush()`` at the end of a capture).  The re-scan takes message
    bodies as runs too, and a candidate that fails inside it restarts after its
    first byte without a copy, so damage costs at most one body copy per false
    start: the cost stays linear in the input.  ``data_x`` (0: any): the content
    length a data message must have -- a host sets it from the info message's
    layout, so a false header fails at its length (the thesis checksum does not
    cover the kind bytes: ``$$;`` + noise + ``##;`` would pass as data).
    Counters: ``text``, ``data``, ``bad``.
    """

    def __init__(self, on_text=None, on_data=None):
        self.on_text, self.on_data = on_text, on_data
        self.body = bytearray(MAX_CONTENT)
        self.raw = bytearray(_MAX_FRAME)       # the current candidate's bytes, for re-scanning
        self.scratch = bytearray(_MAX_FRAME)
        self.nraw = 0
        self.state = _S_IDLE
        self.kind = 0
        self.x = 0
        self.nb = 0
        self.ck = 0
        self.text = 0
        self.data = 0
        self.bad = 0
        self.data_x = 0

    def feed(self, data, n=-1):
        """Bytes ``data[0:n]`` (default: all), as they arrive.  A message body -- nothing in it
        can break the candidate -- is taken as one run (a slice copy and a sum) instead of byte
        by byte: the same state, ~10x faster on a capture."""
        self._scan(data, 0, len(data) if n < 0 else n, False)

    def _scan(self, data, i, n, rescan):
        """``data[i:n]`` through the state machine, bodies as runs.  ``rescan``: ``data`` is the
        scratch copy of a failed candidate; one that starts and fails in it restarts after its
        first byte (its bytes are all there); one still open at its end goes on with the input."""
        mv = memoryview(data)
        cand = i
        while i < n:
            st = self.state
            if st == _S_BODY:
                nb = self.nb
                k = self.x - nb
                if k > n - i:
                    k = n - i
                run = mv[i:i + k]
                self.body[nb:nb + k] = run
                r = self.nraw                       # header <= 8 bytes + body <= MAX_CONTENT: fits raw
                self.raw[r:r + k] = run
                self.nraw = r + k
                self.ck += sum(run)
                self.nb = nb + k
                i += k
                if nb + k == self.x:
                    self.state = _S_CK
                continue
            b = data[i]
            if st == _S_IDLE and (b == 0x24 or b == 0x23):
                cand = i
            if not self._advance(b):
                if rescan:
                    self.bad += 1
                    self.state = _S_IDLE
                    self.nraw = 0
                    i = cand + 1
                    continue
                self._rescan()
            i += 1

    def feed_bytewise(self, data, n=-1):
        """``feed`` strictly one byte at a time through the state machine, the body included: the
        reference the run-at-once path is tested and benchmarked against."""
        for i in range(len(data) if n < 0 else n):
            if not self._advance(data[i]):
                self._rescan_bytewise()

    def flush(self, bytewise=False):
        """End of the stream (a capture file): give up the pending candidate and re-scan its bytes."""
        while self.state != _S_IDLE:
            n = self.nraw
            if bytewise:
                self._rescan_bytewise()
            else:
                self._rescan()
            if self.state != _S_IDLE and self.nraw >= n:
                break

    def _advance(self, b):
        """One byte; False when the current candidate is broken (the byte is in ``raw``)."""
        st = self.state
        if st == _S_IDLE:
            if b == 0x24 or b == 0x23:              # '$' or '#'
                self.kind = b
                self.state = _S_START2
                self.raw[0] = b
                self.nraw = 1
            return True
        if self.nraw < _MAX_FRAME:
            self.raw[self.nraw] = b
            self.nraw += 1
        if st == _S_START2:
            if b != self.kind:
                return False
            self.state = _S_SEMI1
        elif st == _S_SEMI1:
            if b != 0x3B:
                return False
            self.state = _S_LEN
            self.x = 0
            self.nb = 0
        elif st == _S_LEN:
            if 0x30 <= b <= 0x39 and self.nb < 4 and (self.nb > 0 or b != 0x30):     # X > 0: no leading zero
                self.x = self.x * 10 + (b - 0x30)
                self.nb += 1
            elif (b == 0x3B and self.nb > 0 and 0 < self.x <= MAX_CONTENT
                  and (self.kind == 0x24 or self.data_x == 0 or self.x == self.data_x)):
                self.state = _S_BODY
                self.nb = 0
                self.ck = 0
            else:
                return False
        elif st == _S_BODY:
            self.body[self.nb] = b
            self.nb += 1
            self.ck += b
            if self.nb == self.x:
                self.state = _S_CK
        elif st == _S_CK:
            if b != (self.ck & 0xFF) or self.body[self.x - 1] != 0x3B:
                return False
            self.state = _S_SEMI2
        elif st == _S_SEMI2:
            if b != 0x3B:
                return False
            self.state = _S_CR
        elif st == _S_CR:
            if b != 0x0D:
                return False
            self.state = _S_LF
        elif st == _S_LF:
            if b != 0x0A:
                return False
            self.state = _S_IDLE
            self.nraw = 0
            self._dispatch()
        return True

    def _rescan(self):
        """Scan the failed candidate's bytes again, starting after its first byte."""
        self.bad += 1
        n = self.nraw
        sc = self.scratch
        sc[0:n] = self.raw[0:n]
        self.state = _S_IDLE
        self.nraw = 0
        self._scan(sc, 1, n, True)

    def _rescan_bytewise(self):
        """``_rescan`` one byte at a time (the reference of ``feed_bytewise``)."""
        self.bad += 1
        n = self.nraw
        sc = self.scratch
        for i in range(n):
            sc[i] = self.raw[i]
        start = 1
        while True:
            self.state = _S_IDLE
            self.nraw = 0
            j = start
            while j < n and sc[j] != 0x24 and sc[j] != 0x23:
                j += 1
            if j >= n:
                return
            cand = j
            failed = False
            for k in range(j, n):
                if self.state == _S_IDLE and (sc[k] == 0x24 or sc[k] == 0x23):
                    cand = k                          # a new candidate after a completed message
                if not self._advance(sc[k]):
                    failed = True
                    break
            if not failed:
                return
            self.bad += 1
            start = cand + 1

    def _dispatch(self):
        x = self.x
        if self.kind == 0x24:
            self.text += 1
            if self.on_text is not None:
                fields = []
                s = 0
                b = self.body
                for i in range(x):
                    if b[i] == 0x3B:
                        fields.append(bytes(b[s:i]))
                        s = i + 1
                self.on_text(fields)
        else:
            self.data += 1
            if self.on_data is not None:
                self.on_data(self.body, x)
