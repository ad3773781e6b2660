"""Replay ports (runs INSIDE MicroPython): the recorded port traffic fed to the firmware.

A ``Log`` walks a HAL log (``hal_format``); the port objects give the firmware the recorded
answers and raise ``Divergence`` at the first request that differs from the recording.
"""
from hil.replay.mpy import hal_format as hf


class Divergence(Exception):
    pass


class Log:
    def __init__(self, data):
        self.d = data
        self.i = 0
        self.count = 0

    def take(self, tag):
        """The next record must be ``tag`` (the firmware asked for it): its header values; ``at`` is
        then the offset of its data bytes."""
        d = self.d
        if self.i >= len(d) or d[self.i] != tag:
            got = chr(d[self.i]) if self.i < len(d) else "end"
            raise Divergence("at byte %d: firmware did %s, recorded %s" % (self.i, chr(tag), got))
        _, header, self.at, self.i = hf.parse(d, self.i)
        self.count += 1
        return header

    def data(self, n):
        return self.d[self.at:self.at + n]


class Uart:
    def __init__(self, log, k):
        self.log = log
        self.k = k
        self.cb = None

    def on_rx(self, cb):
        self.cb = cb

    def write(self, buf):
        k, n = self.log.take(hf.W)
        if k != self.k or bytes(self.log.data(n)) != bytes(buf):
            raise Divergence("UART %d write differs" % self.k)

    def set_baud(self, baud):
        k, b = self.log.take(hf.B)
        if k != self.k or b != baud:
            raise Divergence("UART %d baud %d, recorded %d" % (self.k, baud, b))


class Out:
    """A serial port whose writes are collected (the JN's UART and VCP).

    Writes must come in the same order and with the same lengths as recorded; their bytes are not
    compared here (float results may differ in the last bit between libm builds) but on the host,
    value by value (``hil.replay.jn``)."""

    def __init__(self, log, k):
        self.log = log
        self.k = k
        self.cb = None
        self.out = bytearray()

    def on_rx(self, cb):
        self.cb = cb

    def write(self, buf):
        k, n = self.log.take(hf.W)
        if k != self.k or n != len(buf):
            raise Divergence("port %d write of %d bytes, recorded port %d %d bytes" % (self.k, len(buf), k, n))
        self.out += buf


class Spi:
    def __init__(self, log):
        self.log = log

    def transfer(self, cs, tx, rx, n):
        lg = self.log
        rcs, rn = lg.take(hf.S)
        if rcs != cs or rn != n:
            raise Divergence("SPI transfer cs %d n %d, recorded cs %d n %d" % (cs, n, rcs, rn))
        d, i = lg.d, lg.at
        for k in range(n):
            if d[i + k] != tx[k]:
                raise Divergence("SPI MOSI differs at byte %d" % (i + k))
        for k in range(n):
            rx[k] = d[i + n + k]


class Pin:
    def __init__(self, log):
        self.log = log

    def value(self, v=None):
        if v is not None and self.log.take(hf.P)[0] != (1 if v else 0):
            raise Divergence("RESET pin level differs")
        return 1


class Timer:
    def __init__(self, log):
        self.log = log
        self.cb = None

    def start(self, period_us, cb):
        self.log.take(hf.M)
        self.cb = cb


class Can:
    """The JSD's CAN controller: send results from the log; frames collected as id<H> + 8 bytes."""

    def __init__(self, log):
        self.log = log
        self.err_cb = None
        self.rx_cb = None
        self.frames = bytearray()

    def on_error(self, cb):
        self.err_cb = cb

    def on_rx(self, cb):
        self.rx_cb = cb

    def reinit(self):
        pass

    def send(self, can_id, data, n):
        ok, code = self.log.take(hf.C)
        if not ok:
            self.err_cb(code)
            return False
        self.frames += bytes((can_id & 0xFF, can_id >> 8)) + bytes(data[:n])
        return True


class Ports:
    pass


def run(log, unit, timer, rx_ports, extra):
    """Feed the recorded inputs to the firmware until the log ends.

    V: ``unit.service(t)``; T: the timer's callback; R: the rx callback of ``rx_ports[k]``;
    ``extra``: {tag: handler(header, data offset)} for the unit's own inputs."""
    d = log.d
    end = len(d)
    rxbuf = bytearray(512)
    while log.i < end:
        tag, header, at, nxt = hf.parse(d, log.i)
        log.i = nxt
        log.count += 1
        if tag == hf.V:
            unit.service(header[0])
        elif tag == hf.T:
            timer.cb(timer)
        elif tag == hf.R:
            k, n = header
            for j in range(n):
                rxbuf[j] = d[at + j]
            rx_ports[k].cb(rxbuf, n)
        elif tag in extra:
            extra[tag](header, at)
        else:
            raise Divergence("at byte %d: recorded %s, but the firmware did not ask for it" % (at - 1, chr(tag)))
