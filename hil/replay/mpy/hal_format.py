"""The HAL-log record format, defined once: written by ``hil.replay.hal_log`` (CPython), read by
the replay ports inside MicroPython (``ports.py``) and by the host (``hal_log.writes``).

A log is the firmware's port traffic in the order it happened, one record after another: a tag
byte, a little-endian header (``struct`` format), then ``PER`` x (the header's last field) +
``FIXED`` data bytes.  Inputs drive the firmware; expectations are what the firmware must ask of
the hardware next, with the hardware's answer.  Ports: 0-2 gyro UARTs, 3 magnetometer, 4 GPS
(JSD); 5 UART, 6 VCP (JN).

Runs under CPython and MicroPython (imports only ``struct``).
"""
import struct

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
SIZES = {}
for _tag in RECORDS:
    SIZES[_tag] = struct.calcsize(RECORDS[_tag][0]) if RECORDS[_tag][0] else 0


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
