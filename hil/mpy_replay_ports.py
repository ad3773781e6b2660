# Runs INSIDE MicroPython (not imported by CPython): replay ports shared by the unit replays.
# A Log holds the recorded port traffic (hil/hal_log.py); the port objects feed the firmware the
# recorded answers and raise Divergence at the first request that differs from the recording.
import struct


class Divergence(Exception):
    pass


class Log:
    def __init__(self, data):
        self.d = data
        self.i = 0
        self.count = 0

    def expect(self, tag):
        d = self.d
        if self.i >= len(d) or d[self.i] != tag:
            got = chr(d[self.i]) if self.i < len(d) else "end"
            raise Divergence("at byte %d: firmware did %s, recorded %s" % (self.i, chr(tag), got))
        self.i += 1
        self.count += 1

    def take_write(self):
        """The next record must be a write (W): returns (port, offset of its bytes, length)."""
        self.expect(0x57)
        k, n = struct.unpack_from("<BH", self.d, self.i)
        self.i += 3
        off = self.i
        self.i += n
        return k, off, n


class Uart:
    def __init__(self, log, k):
        self.log = log
        self.k = k
        self.cb = None

    def on_rx(self, cb):
        self.cb = cb

    def write(self, buf):
        k, off, n = self.log.take_write()
        if k != self.k or bytes(self.log.d[off:off + n]) != bytes(buf):
            raise Divergence("UART %d write differs" % self.k)

    def set_baud(self, baud):
        lg = self.log
        lg.expect(0x42)
        k, b = struct.unpack_from("<BI", lg.d, lg.i)
        lg.i += 5
        if k != self.k or b != baud:
            raise Divergence("UART %d baud %d, recorded %d" % (self.k, baud, b))


class Spi:
    def __init__(self, log):
        self.log = log

    def transfer(self, cs, tx, rx, n):
        lg = self.log
        lg.expect(0x53)
        d = lg.d
        i = lg.i
        if d[i] != cs or d[i + 1] != n:
            raise Divergence("SPI transfer cs %d n %d, recorded cs %d n %d" % (cs, n, d[i], d[i + 1]))
        i += 2
        for k in range(n):
            if d[i + k] != tx[k]:
                raise Divergence("SPI MOSI differs at byte %d" % lg.i)
        i += n
        for k in range(n):
            rx[k] = d[i + k]
        lg.i = i + n


class Pin:
    def __init__(self, log):
        self.log = log

    def value(self, v=None):
        if v is not None:
            lg = self.log
            lg.expect(0x50)
            if lg.d[lg.i] != (1 if v else 0):
                raise Divergence("RESET pin level differs")
            lg.i += 1
        return 1


class Timer:
    def __init__(self, log):
        self.log = log
        self.cb = None

    def start(self, period_us, cb):
        self.log.expect(0x4D)
        self.cb = cb


class Can:
    def __init__(self, log):
        self.log = log
        self.err_cb = None
        self.rx_cb = None
        self.frames = bytearray()
        self._cb = None

    def on_error(self, cb):
        self.err_cb = cb

    def on_rx(self, cb):
        self.rx_cb = cb

    def reinit(self):
        pass

    def send(self, can_id, data, n):
        lg = self.log
        lg.expect(0x43)
        ok = lg.d[lg.i]
        code = lg.d[lg.i + 1]
        lg.i += 2
        if not ok:
            self.err_cb(code)
            return False
        self.frames += struct.pack("<H", can_id) + bytes(data[:n])
        return True


class Ports:
    pass


class Out:
    """A serial port whose writes are collected (the JN's UART and VCP).

    Writes must come in the same order and with the same lengths as recorded; their bytes are not
    compared here (float results may differ in the last bit between libm builds) but on the host,
    value by value (hil/mpy_jsd.py: replay_jn)."""

    def __init__(self, log, k):
        self.log = log
        self.k = k
        self.cb = None
        self.out = bytearray()

    def on_rx(self, cb):
        self.cb = cb

    def write(self, buf):
        k, off, n = self.log.take_write()
        if k != self.k or n != len(buf):
            raise Divergence("port %d write of %d bytes, recorded port %d %d bytes" % (self.k, len(buf), k, n))
        self.out += buf


def run(log, unit, timer, rx_ports, extra):
    """Feed the recorded inputs to the firmware until the log ends.

    V: ``unit.service(t)``; T: the timer's callback; R: the rx callback of ``rx_ports[k]``;
    ``extra``: {tag: handler(log)} for the unit's own inputs (the handler consumes its payload)."""
    d = log.d
    end = len(d)
    rxbuf = bytearray(512)
    while log.i < end:
        tag = d[log.i]
        log.i += 1
        log.count += 1
        if tag == 0x56:                                   # V
            t = struct.unpack_from("<q", d, log.i)[0]
            log.i += 8
            unit.service(t)
        elif tag == 0x54:                                 # T
            timer.cb(timer)
        elif tag == 0x52:                                 # R
            k, n = struct.unpack_from("<BH", d, log.i)
            log.i += 3
            for j in range(n):
                rxbuf[j] = d[log.i + j]
            log.i += n
            rx_ports[k].cb(rxbuf, n)
        elif tag in extra:
            extra[tag](log)
        else:
            raise Divergence("at byte %d: recorded %s, but the firmware did not ask for it" % (log.i - 1, chr(tag)))
