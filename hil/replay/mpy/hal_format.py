"""The HAL-log record format, defined once: written by ``hil.replay.hal_log`` (CPython), read by
the replay ports inside MicroPython (``ports.py``) and by the host (``hal_log.writes``).

A log is the firmware's port traffic in the order it happened, one record after another: a tag
byte, a little-endian header (``struct`` format), then ``PER`` x (the header's last field) +
``FIXED`` data bytes.  Inputs drive the firmware; expectations are what the firmware must ask of
the hardware next, with the hardware's answer.  Ports: 0-2 gyro UARTs, 3 magnetometer, 4 GPS
(JSD); 5 UART, 6 VCP (JN).

Runs under CPython and MicroPython (imports only ``struct`` and ``array``).
"""
import struct
from array import array

V = 0x56       # input: one pass of the main loop                      now_us<q>
R = 0x52       # input: UART burst to the firmware                     port<B> n<H> + n bytes
T = 0x54       # input: timer tick
D = 0x44       # input: ADS1282 DRDY edge                              axis<B>
K = 0x4B       # input: CAN frame to the firmware (JN)                 id<H> + 8 bytes
S = 0x53       # expectation: SPI transfer (check MOSI, return MISO)   cs<B> n<B> + n MOSI + n MISO bytes
W = 0x57       # expectation: UART write                               port<B> n<H> + n bytes
B = 0x42       # expectation: UART baud change                         port<B> baud<I>
P = 0x50       # expectation: RESET pin level                          level<B>
M = 0x4D       # expectation: timer start
C = 0x43       # expectation: CAN send result (and error code, if any) ok<B> code<B>

# tag -> (header format, PER, FIXED): the record's data bytes are PER * header[-1] + FIXED
RECORDS = {
    V: ("<q", 0, 0), R: ("<BH", 1, 0), T: ("", 0, 0), D: ("<B", 0, 0), K: ("<H", 0, 8),
    S: ("<BB", 2, 0), W: ("<BH", 1, 0), B: ("<BI", 0, 0), P: ("<B", 0, 0), M: ("", 0, 0), C: ("<BB", 0, 0),
}
INPUT_NAMES = {V: "main-loop pass", T: "timer interrupt", R: "UART rx interrupt", D: "ADC DRDY interrupt",
               K: "CAN rx interrupt"}     # the inputs as the firmware sees them (the budgets' rows)
SIZES = {}
FIELDS = {}                 # tag -> the header's field sizes [bytes] (``parse_into``)
for _tag in RECORDS:
    SIZES[_tag] = struct.calcsize(RECORDS[_tag][0]) if RECORDS[_tag][0] else 0
    FIELDS[_tag] = tuple(struct.calcsize("<" + c) for c in RECORDS[_tag][0][1:])
MAX_FIELDS = 2


def record(tag, header=(), data=b""):
    """One record's bytes (the recorder's side)."""
    fmt, per, fixed = RECORDS[tag]
    head = struct.pack(fmt, *header) if fmt else b""
    if len(data) != (per * header[-1] if per else 0) + fixed:
        raise ValueError("record %s: %d data bytes do not fit its header" % (chr(tag), len(data)))
    return bytes((tag,)) + head + bytes(data)


def parse(buf, i):
    """The record at ``buf[i]``: (tag, header values, offset of its data, offset of the next record)."""
    tag = buf[i]
    if tag not in RECORDS:
        raise ValueError("corrupt hal log at byte %d" % i)
    fmt, per, fixed = RECORDS[tag]
    i += 1
    header = struct.unpack_from(fmt, buf, i) if fmt else ()
    i += SIZES[tag]
    n = (per * header[-1] if per else 0) + fixed
    return tag, header, i, i + n


def cursor():
    """The array ``parse_into`` fills: tag, data offset, next offset, then the header values."""
    return array("i", [0] * (3 + MAX_FIELDS))


def parse_into(buf, i, h):
    """``parse`` without allocating (the board replay measures the firmware's heap): the record at
    ``buf[i]`` into ``h`` (``cursor()``): h[0] tag, h[1] offset of its data, h[2] offset of the next
    record, h[3:] the header values.  The values are unsigned little-endian below 2**30 (a board's
    small int; a time stamp is a wrapping tick): anything else is a corrupt log here."""
    tag = buf[i]
    sizes = FIELDS.get(tag)
    if sizes is None:
        raise ValueError("corrupt hal log at byte %d" % i)
    j = i + 1
    k = 3
    v = 0
    for size in sizes:
        if size == 1:
            v = buf[j]
        elif size == 2:
            v = buf[j] | (buf[j + 1] << 8)
        else:
            if buf[j + 3] >= 0x40 or (size == 8 and (buf[j + 4] | buf[j + 5] | buf[j + 6] | buf[j + 7])):
                raise ValueError("hal log value at byte %d is not below 2**30" % j)
            v = buf[j] | (buf[j + 1] << 8) | (buf[j + 2] << 16) | (buf[j + 3] << 24)
        h[k] = v
        k += 1
        j += size
    fmt, per, fixed = RECORDS[tag]
    h[0] = tag
    h[1] = j
    h[2] = j + (per * v if per else 0) + fixed
