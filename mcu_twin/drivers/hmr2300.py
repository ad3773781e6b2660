"""Honeywell HMR-2300 magnetometer: commands, replies, sample format (SPEC.md 3.3).

RS-232 19200 baud 8N1.  The configuration is sent in order; each entry is
(command, expected reply or None).  A binary sample is X, Y, Z as signed
16-bit big-endian followed by ``\\r`` (7 bytes); data bytes may themselves be
0x0D, so a parser must not sync on ``\\r`` alone.  15000 counts = 1 Gauss.
"""
from array import array

from mcu_twin.compat import const

try:                                    # a Cortex-M4F board: counts to mGauss on its FPU (scale_thumb)
    from mcu_twin.dsp.scale_thumb import scale3 as _scale3
except (ImportError, SyntaxError, ValueError):      # CPython; a MicroPython without the Thumb assembler
    _scale3 = None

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

# driver states
ST_CONFIG = const(0)
ST_RUNNING = const(1)
ST_FAILED = const(2)
# [ms] the device answers within a few ms; a host in the loop (HIL: the world in another process,
# ptys, a loaded machine) answers up to a few hundred ms late, and a timeout shorter than that made
# the retries chase their own late replies until the sensor was marked failed (found in CI)
REPLY_TIMEOUT_MS = const(300)
SILENT_STEP_MS = const(20)       # commands without a reply: wait this long before the next
MAX_TRIES = const(3)


class Hmr2300Driver:
    """Configures the magnetometer per CONFIG_SEQUENCE, then decodes binary samples.

    ``poll(now_ms)`` advances the configuration from the main loop: send a
    command, wait for its expected reply (``REPLY_TIMEOUT_MS``), retry a wrong
    or missing reply up to ``MAX_TRIES`` times, then mark the sensor failed.
    ``on_burst(buf, n)`` is the UART idle-line callback: while configuring,
    a burst is compared with the expected reply; when running, a burst that is
    a whole number of 7-byte samples each ending in ``\\r`` is decoded (a data
    byte may be 0x0D, so samples are framed by length and idle, never by
    ``\\r`` alone); anything else is counted as junk.
    Results: ``mag_mgauss`` (array('f', 3)) [mGauss], ``new``, ``samples``,
    ``junk``, ``retries``, ``state``.
    """

    def __init__(self, uart):
        self.uart = uart
        self.mag_mgauss = array("f", [0.0, 0.0, 0.0])
        self.counts = array("i", [0, 0, 0])        # the last sample [counts]
        self.k = array("f", [MGAUSS_PER_COUNT])
        self.new = False
        self.samples = 0
        self.junk = 0
        self.retries = 0
        self.state = ST_CONFIG
        self._step = 0
        self._tries = 0
        self._sent_ms = -1
        self._reply_ok = False

    def poll(self, now_ms):
        if self.state != ST_CONFIG:
            return
        cmd, expect = CONFIG_SEQUENCE[self._step]
        if self._sent_ms < 0:
            self._reply_ok = False
            self.uart.write(cmd)
            self._sent_ms = now_ms
            return
        waited = now_ms - self._sent_ms
        if expect is None:
            if waited >= SILENT_STEP_MS:
                self._next()
        elif self._reply_ok:
            self._next()
        elif waited >= REPLY_TIMEOUT_MS:
            self._tries += 1
            self.retries += 1
            if self._tries >= MAX_TRIES:
                self.state = ST_FAILED
            else:
                self._sent_ms = -1          # resend on the next poll

    def _next(self):
        self._step += 1
        self._tries = 0
        self._sent_ms = -1
        if self._step >= len(CONFIG_SEQUENCE):
            self.state = ST_RUNNING

    def on_burst(self, buf, n):
        if self.state == ST_CONFIG:
            expect = CONFIG_SEQUENCE[self._step][1]
            if expect is not None and n == len(expect) and not self._reply_ok:
                ok = True               # (a reply once seen stays seen: a late duplicate may follow it)
                for i in range(n):
                    if buf[i] != expect[i]:
                        ok = False
                        break
                self._reply_ok = ok
            return
        if self.state != ST_RUNNING:
            return
        if n == 0 or n % SAMPLE_LEN:
            self.junk += 1
            return
        for off in range(0, n, SAMPLE_LEN):
            if buf[off + 6] != 0x0D:
                self.junk += 1
                continue
            c = self.counts
            for k in range(3):
                v = (buf[off + 2 * k] << 8) | buf[off + 2 * k + 1]
                if v & 0x8000:
                    v -= 0x10000
                c[k] = v
            if _scale3 is None:
                for k in range(3):
                    self.mag_mgauss[k] = c[k] * MGAUSS_PER_COUNT
            else:                                   # the same products, no float objects
                _scale3(c, self.mag_mgauss, self.k)
            self.new = True
            self.samples += 1
