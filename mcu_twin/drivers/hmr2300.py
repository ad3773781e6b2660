"""Honeywell HMR-2300 magnetometer: commands, replies, sample format (SPEC.md 3.3).

RS-232 19200 baud 8N1.  The configuration is sent in order; each entry is
(command, expected reply or None).  A binary sample is X, Y, Z as signed
16-bit big-endian followed by ``\\r`` (7 bytes); data bytes may themselves be
0x0D, so a parser must not sync on ``\\r`` alone.  15000 counts = 1 Gauss.
"""
from mcu_twin.compat import const

BAUD = const(19200)
BITS_PER_CHAR = const(10)        # 8N1
SAMPLE_LEN = const(7)
COUNTS_PER_GAUSS = const(15000)
MGAUSS_PER_COUNT = 1.0 / 15.0    # [mGauss per count]
RANGE_COUNTS = const(30000)      # +-2 Gauss
RATES_HZ = (10, 20, 25, 30, 40, 50, 60, 100, 123, 154)
RATE_HZ = const(100)

CONFIG_SEQUENCE = (
    (b"\x1b\r", None),                # stop continuous output
    (b"*99P\r", None),                # poll mode
    (b"*99WE *99B\r", b"BINARY ON\r"),
    (b"*99WE *99TN\r", b"S/R ON\r"),
    (b"*99WE *99R=100\r", b"OK\r"),
    (b"*99WE *99VN\r", b"AVG ON\r"),
    (b"*99C\r", None),                # continuous output
)
