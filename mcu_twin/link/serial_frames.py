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

from mcu_twin.compat import const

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
THESIS_F64_FIELDS = tuple((n, 10 if n in ("LAT[deg]", "LON[deg]") else t) for n, t in THESIS_FIELDS)
EXTENDED_FIELDS = THESIS_F64_FIELDS + STD_FIELDS + AIDING_FIELDS


def layout_fields(layout, sigmas=True):
    """The fields of output layout ``layout``: "thesis" (SPEC 6.1) or "extended" (``EXTENDED_FIELDS``;
    without ``STD_FIELDS`` when ``sigmas`` is False: the filter has no covariance to give them)."""
    if layout == "thesis":
        return THESIS_FIELDS
    if layout == "extended":
        return EXTENDED_FIELDS if sigmas else THESIS_F64_FIELDS + AIDING_FIELDS
    raise ValueError("unknown output layout %r" % layout)


MAX_CONTENT = const(512)      # the info message is 257; a false length claim delays <= 44 ms at 115200
_MAX_FRAME = MAX_CONTENT + 16


def checksum(buf, start, end):
    """Sum of ``buf[start:end]`` mod 256."""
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

    @classmethod
    def from_info(cls, fields):
        """From the decoded fields of an info message: [id, name, n, n codes, n names]."""
        n = int(fields[2])
        if len(fields) < 3 + 2 * n:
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
    """``##`` data messages for one layout into a preallocated buffer (the 100 Hz path)."""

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

    def encode(self, values):
        """Pack ``values`` (one per field, in order); returns the message buffer (valid until next call)."""
        struct.pack_into(self.layout.fmt, self.buf, self.off, *values)
        x = self.layout.size + 1
        self.buf[self.off + x] = checksum(self.buf, self.off, self.off + x)
        return self.buf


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
    bytes; call ``flush()`` at the end of a capture).  Counters: ``text``,
    ``data``, ``bad``.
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

    def feed(self, data, n=-1):
        """Bytes ``data[0:n]`` (default: all), as they arrive.  A message body -- nothing in it
        can break the candidate -- is taken as one run (a slice copy and a sum) instead of byte
        by byte: the same state, ~10x faster on a capture."""
        if n < 0:
            n = len(data)
        mv = memoryview(data)
        i = 0
        while i < n:
            if self.state == _S_BODY:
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
            if not self._advance(data[i]):
                self._rescan()
            i += 1

    def feed_bytewise(self, data, n=-1):
        """``feed`` strictly one byte at a time through the state machine, the body included: the
        reference the run-at-once path is tested and benchmarked against."""
        for i in range(len(data) if n < 0 else n):
            if not self._advance(data[i]):
                self._rescan()

    def flush(self):
        """End of the stream (a capture file): give up the pending candidate and re-scan its bytes."""
        while self.state != _S_IDLE:
            n = self.nraw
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
            if 0x30 <= b <= 0x39 and self.nb < 4:
                self.x = self.x * 10 + (b - 0x30)
                self.nb += 1
            elif b == 0x3B and self.nb > 0 and 0 < self.x <= MAX_CONTENT:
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
