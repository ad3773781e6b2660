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

    def more(self):
        """Records left (a whole log in memory: up to its end)."""
        return self.i < len(self.d)

    def ensure(self):
        pass

    def take(self, tag):
        """The next record must be ``tag`` (the firmware asked for it): its header values; ``at`` is
        then the offset of its data bytes."""
        self.ensure()
        d = self.d
        if self.i >= len(d) or d[self.i] != tag:
            got = chr(d[self.i]) if self.i < len(d) else "end"
            raise Divergence("at byte %d: firmware did %s, recorded %s" % (self.i, chr(tag), got))
        _, header, self.at, self.i = hf.parse(d, self.i)
        self.count += 1
        return header

    def data(self, n):
        return self.d[self.at:self.at + n]


MAX_RECORD = 4096     # bytes: the longest record a log holds (a UART burst of <= 512, an SPI transfer)


class StreamLog(Log):
    """A log read from ``stream`` (``readinto``) as it is consumed, ``total`` bytes: a fixed buffer,
    refilled when less than a record is left -- for a board-sized heap (the QEMU runs stream the log
    over the UART).  ``d`` stays the same bytearray (compacted in place)."""

    def __init__(self, stream, total, size=16384):
        Log.__init__(self, bytearray(size))
        self.stream = stream
        self.total = total
        self.base = 0              # stream offset of d[0]
        self.fill = 0              # valid bytes in d
        self.mv = memoryview(self.d)
        self.ensure()

    def more(self):
        return self.base + self.i < self.total

    def ensure(self):
        if self.fill - self.i >= MAX_RECORD or self.base + self.fill >= self.total:
            return
        d, i, n = self.d, self.i, self.fill - self.i
        d[0:n] = d[i:self.fill]
        self.base += i
        self.i = 0
        self.fill = n
        want = min(len(d), self.total - self.base)
        while self.fill < want:
            k = self.stream.readinto(self.mv[self.fill:want])
            if not k:
                raise Divergence("the log stream ended at byte %d of %d" % (self.base + self.fill, self.total))
            self.fill += k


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


def apply(f, a, b=None, c=None):
    """f(a), f(a, b) or f(a, b, c): a handler's call without building an argument tuple."""
    if b is None:
        f(a)
    elif c is None:
        f(a, b)
    else:
        f(a, b, c)


class NoStats:
    """``run``'s measuring hook that measures nothing (the WebAssembly replay)."""

    def call(self, tag, f, a, b=None, c=None):
        apply(f, a, b, c)


def run(log, unit, timer, rx_ports, extra, stats=None, every=None, each=0):
    """Feed the recorded inputs to the firmware until the log ends.

    V: ``unit.service(t)``; T: the timer's callback; R: the rx callback of ``rx_ports[k]``;
    ``extra``: {tag: handler(header, data offset)} for the unit's own inputs.  ``stats``: a hook
    whose ``call(tag, f, args...)`` runs each input's handler (and may measure it); ``every``:
    called every ``each`` records (to flush outputs)."""
    d = log.d
    rxbuf = bytearray(512)
    st = stats or NoStats()
    k_each = 0
    while log.more():
        log.ensure()
        if every is not None:
            k_each += 1
            if k_each >= each:
                k_each = 0
                every()
        tag, header, at, nxt = hf.parse(d, log.i)
        log.i = nxt
        log.count += 1
        if tag == hf.V:
            st.call(tag, unit.service, header[0])
        elif tag == hf.T:
            st.call(tag, timer.cb, timer)
        elif tag == hf.R:
            k, n = header
            for j in range(n):
                rxbuf[j] = d[at + j]
            st.call(tag, rx_ports[k].cb, rxbuf, n)
        elif tag in extra:
            st.call(tag, extra[tag], header, at)
        else:
            raise Divergence("at byte %d: recorded %s, but the firmware did not ask for it" % (at - 1, chr(tag)))
