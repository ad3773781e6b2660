"""KVH DSP-3100 fibre-optic gyro: the wire format (SPEC.md 3.1).

One 5-byte frame per 1 ms period per gyro, RS-422 -> UART at 230400 baud,
8 data bits + odd parity + 1 stop bit; frames separated by line idle.

    b0 b1 b2 : rate, 24-bit two's complement, MSB first  [LSB = 2.384e-5 deg/s]
    b3       : status (bit 0 = valid)                      (Decision, SPEC 3.1)
    b4       : checksum = (0xFF - (b0+b1+b2+b3)) & 0xFF
"""
from mcu_twin.compat import const

BAUD = const(230400)
BITS_PER_CHAR = const(11)       # start + 8 data + odd parity + stop
FRAME_LEN = const(5)
SAMPLE_RATE_HZ = const(1000)    # nominal; each unit has its own clock (+-2 %)
LSB_DPS = 2.384e-5              # [deg/s per count]
STATUS_VALID = const(0x01)
COUNT_MIN = const(-0x800000)
COUNT_MAX = const(0x7FFFFF)


def checksum(b0, b1, b2, b3):
    """Frame checksum over the four payload bytes (SPEC 3.1 Decision)."""
    return (0xFF - (b0 + b1 + b2 + b3)) & 0xFF


def encode_into(buf, off, count, status):
    """Write one frame for rate ``count`` [LSB] into ``buf[off:off+5]``."""
    if count < COUNT_MIN:
        count = COUNT_MIN
    elif count > COUNT_MAX:
        count = COUNT_MAX
    v = count & 0xFFFFFF
    b0 = v >> 16
    b1 = (v >> 8) & 0xFF
    b2 = v & 0xFF
    buf[off] = b0
    buf[off + 1] = b1
    buf[off + 2] = b2
    buf[off + 3] = status
    buf[off + 4] = checksum(b0, b1, b2, status)


def decode_count(b0, b1, b2):
    """24-bit two's complement rate count from the three rate bytes."""
    v = (b0 << 16) | (b1 << 8) | b2
    if v & 0x800000:
        v -= 0x1000000
    return v


class GyroParser:
    """Frames from idle-line bursts: one UART idle interrupt = one burst = one frame.

    A burst must be a whole number of 5-byte frames (a missed idle interrupt
    joins two frames; each is checked on its own).  Any other length is junk:
    dropped and counted, so bytes of two frames are never mixed.  A bad
    checksum or a status without the valid bit drops that frame and counts it.
    Results: ``count`` [LSB] (the rate is ``count * LSB_DPS`` [deg/s], made by the reader: a float
    made here would be allocated in the receive interrupt), ``new`` (set per good frame,
    cleared by the reader), counters ``good``, ``bad_checksum``, ``bad_length``,
    ``invalid``.
    """

    def __init__(self):
        self.count = 0
        self.new = False
        self.good = 0
        self.bad_checksum = 0
        self.bad_length = 0
        self.invalid = 0

    def on_burst(self, buf, n):
        if n == 0 or n % FRAME_LEN:
            self.bad_length += 1
            return
        for off in range(0, n, FRAME_LEN):
            b0 = buf[off]
            b1 = buf[off + 1]
            b2 = buf[off + 2]
            b3 = buf[off + 3]
            if checksum(b0, b1, b2, b3) != buf[off + 4]:
                self.bad_checksum += 1
            elif not b3 & STATUS_VALID:
                self.invalid += 1
            else:
                c = decode_count(b0, b1, b2)
                self.count = c
                self.new = True
                self.good += 1
